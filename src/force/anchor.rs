//! A damped Hookean spring from one particle to a fixed point.

use super::{DampingProfile, Derivative, Element, JacobianProduct, State, add_row, non_negative, overflow, read, slot};
use crate::vector::half;
use crate::vector::{add, dot, scale, sub};
use crate::{ConfigError, Parameter, Scalar, StepError};

/// A damped Hookean spring on one particle: `f = -k (x - x0) - b v`, with `x0` a fixed anchor point.
///
/// Lists of anchor springs (slices, arrays, `heapless::Vec`, `Vec`) are forces.
///
/// Potential energy `k |x - x0|^2 / 2`. The anchor point can be moved between steps with
/// [`set_anchor`](Self::set_anchor) for prescribed motion.
///
/// # Examples
///
/// ```
/// use motes::{AnchorSpring, ForwardEuler, Particle, System};
/// let anchors = [AnchorSpring::new(0, [0.0_f64], 4.0, 0.4)?];
/// let mut sys = System::new([Particle::free([1.0], [0.0], 1.0)?], anchors)?;
/// sys.step(&mut ForwardEuler, 0.01)?;
/// assert_eq!(sys.velocity(0), Some([-0.04]));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct AnchorSpring<S, const D: usize> {
    particle: usize,
    anchor: [S; D],
    stiffness: S,
    damping: S,
}

impl<S: Scalar, const D: usize> AnchorSpring<S, D> {
    /// A spring of stiffness `k` and damping `b` from `particle` to the point `anchor`.
    ///
    /// # Errors
    ///
    /// [`ConfigError::InvalidParameter`] if `k` or `b` is negative or not finite, or `anchor` is
    /// not finite. The particle index is checked when the system is built.
    pub fn new(particle: usize, anchor: [S; D], k: S, b: S) -> Result<Self, ConfigError> {
        Self::check_anchor(&anchor, particle)?;
        Ok(Self {
            particle,
            anchor,
            stiffness: non_negative(k, Parameter::Stiffness, Some(particle))?,
            damping: non_negative(b, Parameter::Damping, Some(particle))?,
        })
    }

    fn check_anchor(anchor: &[S; D], particle: usize) -> Result<(), ConfigError> {
        if crate::vector::is_finite(anchor) {
            Ok(())
        } else {
            Err(ConfigError::InvalidParameter { parameter: Parameter::Anchor, index: Some(particle) })
        }
    }

    /// Moves the anchor point.
    ///
    /// # Errors
    ///
    /// [`ConfigError::InvalidParameter`] if `anchor` is not finite; the spring is unchanged.
    pub fn set_anchor(&mut self, anchor: [S; D]) -> Result<(), ConfigError> {
        Self::check_anchor(&anchor, self.particle)?;
        self.anchor = anchor;
        Ok(())
    }

    /// The particle this spring acts on.
    #[must_use]
    pub const fn particle(&self) -> usize {
        self.particle
    }
    /// The anchor point `x0`.
    #[must_use]
    pub const fn anchor(&self) -> [S; D] {
        self.anchor
    }
    /// Stiffness `k`.
    #[must_use]
    pub const fn stiffness(&self) -> S {
        self.stiffness
    }
    /// Damping `b`.
    #[must_use]
    pub const fn damping(&self) -> S {
        self.damping
    }
}

impl<S: Scalar, const D: usize> Element<S, D> for AnchorSpring<S, D> {
    fn validate(&self, particles: usize) -> Result<(), ConfigError> {
        if self.particle < particles {
            Ok(())
        } else {
            Err(ConfigError::ParticleOutOfRange { particle: self.particle, len: particles })
        }
    }

    #[inline]
    fn accumulate(&self, state: &State<'_, S, D>, force: &mut [[S; D]]) -> Result<(), StepError> {
        let i = self.particle;
        let x = read(state.position, i)?;
        let v = read(state.velocity, i)?;
        let f = slot(force, i)?;
        let e = overflow(i);
        // f += -k (x - x0) - b v, written as f - (k d + b v).
        let d = sub(x, self.anchor).ok_or(e)?;
        let pull = add(scale(self.stiffness, d).ok_or(e)?, scale(self.damping, v).ok_or(e)?).ok_or(e)?;
        *f = sub(*f, pull).ok_or(e)?;
        Ok(())
    }

    fn potential_energy(&self, state: &State<'_, S, D>) -> Result<S, StepError> {
        let i = self.particle;
        let e = overflow(i);
        let d = sub(read(state.position, i)?, self.anchor).ok_or(e)?;
        half(self.stiffness.checked_mul(dot(d, d).ok_or(e)?).ok_or(e)?).ok_or(e)
    }

    fn jacobian_product(&self, _: &State<'_, S, D>, product: JacobianProduct<'_, S, D>) -> Result<(), StepError> {
        // df/dx = -k I, df/dv = -b I
        let JacobianProduct { cx, cv, w, out } = product;
        let i = self.particle;
        let e = overflow(i);
        let c =
            cx.checked_mul(self.stiffness).ok_or(e)?.checked_add(cv.checked_mul(self.damping).ok_or(e)?).ok_or(e)?;
        let wi = read(w, i)?;
        let o = slot(out, i)?;
        *o = sub(*o, scale(c, wi).ok_or(e)?).ok_or(e)?;
        Ok(())
    }

    fn row_bounds(&self, state: &State<'_, S, D>, derivative: Derivative, rows: &mut [S]) -> Result<(), StepError> {
        let value = match derivative {
            Derivative::Position => self.stiffness,
            Derivative::Velocity => self.damping,
        };
        add_row(rows, state.mass, self.particle, value)
    }

    fn damping_profile(&self) -> Option<DampingProfile> {
        DampingProfile::element(self.stiffness.to_f64(), self.damping.to_f64())
    }
}
