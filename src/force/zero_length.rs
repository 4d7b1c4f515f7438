//! Compact springs of zero rest length, for large spring lists.

use super::{DampingProfile, Derivative, Element, JacobianProduct, Spring, State, non_negative, overflow, read, slot};
use crate::vector::{add, scale, sub};
use crate::{ConfigError, Parameter, Scalar, StepError};

/// A spring of zero rest length between particles `a` and `b`, with isotropic relative-velocity
/// damping: the force on `a` is
///
/// ```text
/// f_a = -k (x_a - x_b) - b (v_a - v_b),    f_b = -f_a
/// ```
///
/// the seed's springs and a [`GridSprings`](crate::GridSprings) lattice's, for meshes that are
/// not lattices. It is a [`Spring`] with `L = 0` and no axial damping, stored in half the
/// memory: two `u32` indices and two scalars, 16 bytes in `f32` and Q16.16 (a `Spring` takes 24
/// on a 32-bit target, 32 on a 64-bit host). Every value it gives (forces, energy, Jacobian
/// products, advisor bounds) is, bit for bit, the equivalent `Spring`'s; its force loop has no
/// branch on the spring's kind and checks each index once, which makes long lists faster.
/// Lists of them (slices, arrays, `heapless::Vec`, `Vec`) are forces.
///
/// # Numeric behaviour
///
/// As [`Spring`]'s with `L = 0`: no square root, and in fixed point an overflow of a product or
/// sum is a [`StepError::Overflow`] naming particle `a` (or `b`, for its own sum).
///
/// # Examples
///
/// ```
/// use motes::{ForwardEuler, Particle, System, ZeroLengthSpring};
/// let spring = ZeroLengthSpring::new(0, 1, 2.0_f32)?.with_damping(0.5)?;
/// let particles = [Particle::free([0.0], [1.0], 1.0)?, Particle::free([3.0], [0.0], 1.0)?];
/// let mut sys = System::new(particles, [spring])?;
/// sys.step(&mut ForwardEuler, 0.5)?;
/// // f_a = -2 (0 - 3) - 0.5 (1 - 0) = 5.5
/// assert_eq!(sys.velocity(0), Some([1.0 + 0.5 * 5.5]));
/// assert_eq!(sys.velocity(1), Some([-0.5 * 5.5]));
/// # Ok::<(), motes::Error>(())
/// ```
///
/// In Q16.16:
///
/// ```
/// use motes::{Force, State, ZeroLengthSpring};
/// use motes::fixed::types::I16F16;
/// let spring = ZeroLengthSpring::new(0, 1, I16F16::lit("4"))?;
/// let (x, v, m) = ([[I16F16::lit("0.25")], [I16F16::ZERO]], [[I16F16::ZERO]; 2], [I16F16::ONE; 2]);
/// let mut f = [[I16F16::ZERO]; 2];
/// [spring].accumulate(&State { position: &x, velocity: &v, mass: &m }, &mut f)?;
/// assert_eq!(f, [[I16F16::lit("-1")], [I16F16::ONE]]);
/// # Ok::<(), motes::Error>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ZeroLengthSpring<S> {
    a: u32,
    b: u32,
    stiffness: S,
    damping: S,
}

impl<S: Scalar> ZeroLengthSpring<S> {
    /// A spring of stiffness `k` between `a` and `b`, with no damping.
    ///
    /// # Errors
    ///
    /// [`ConfigError::SelfSpring`] if `a == b`; [`ConfigError::InvalidParameter`] if `k` is
    /// negative or not finite. Indices are checked against the system when it is built.
    pub fn new(a: u32, b: u32, k: S) -> Result<Self, ConfigError> {
        if a == b {
            return Err(ConfigError::SelfSpring { particle: index(a) });
        }
        Ok(Self { a, b, stiffness: non_negative(k, Parameter::Stiffness, None)?, damping: S::ZERO })
    }

    /// A placeholder to be overwritten in place: particle 0 to itself, zero stiffness and
    /// damping. Validation rejects it ([`ConfigError::SelfSpring`]).
    ///
    /// # Examples
    ///
    /// ```
    /// use motes::{Force, ZeroLengthSpring};
    /// const NONE: ZeroLengthSpring<f32> = ZeroLengthSpring::placeholder();
    /// assert!(Force::<f32, 2>::validate(&[NONE; 3], 2).is_err());
    /// ```
    #[must_use]
    pub const fn placeholder() -> Self {
        Self { a: 0, b: 0, stiffness: S::ZERO, damping: S::ZERO }
    }

    /// Sets the isotropic relative-velocity damping `b`.
    ///
    /// # Errors
    ///
    /// [`ConfigError::InvalidParameter`] if `b` is negative or not finite.
    pub fn with_damping(mut self, damping: S) -> Result<Self, ConfigError> {
        self.damping = non_negative(damping, Parameter::Damping, None)?;
        Ok(self)
    }

    /// The two particles `(a, b)`.
    #[must_use]
    pub const fn particles(&self) -> (u32, u32) {
        (self.a, self.b)
    }
    /// Stiffness `k`.
    #[must_use]
    pub const fn stiffness(&self) -> S {
        self.stiffness
    }
    /// Isotropic damping `b`.
    #[must_use]
    pub const fn damping(&self) -> S {
        self.damping
    }

    /// The equivalent `Spring` for the methods that are not on the step's path (also for a
    /// placeholder, which validation rejects before any of them runs).
    fn spring(&self) -> Spring<S> {
        Spring::zero_length(index(self.a), index(self.b), self.stiffness, self.damping)
    }
}

/// A `u32` index as a `usize` (every supported target has at least 32-bit pointers; on a
/// smaller one an index beyond it becomes `usize::MAX`, which validation rejects).
#[inline(always)]
fn index(i: u32) -> usize {
    usize::try_from(i).unwrap_or(usize::MAX)
}

/// The error of an index beyond one of the buffers (`a` first, as `Spring` reports it).
#[cold]
fn missing(a: usize, b: usize, len: usize) -> StepError {
    StepError::ParticleOutOfRange { particle: if a >= len { a } else { b } }
}

impl<S: Scalar, const D: usize> Element<S, D> for ZeroLengthSpring<S> {
    fn validate(&self, particles: usize) -> Result<(), ConfigError> {
        Element::<S, D>::validate(&self.spring(), particles)
    }

    #[inline]
    fn accumulate(&self, state: &State<'_, S, D>, force: &mut [[S; D]]) -> Result<(), StepError> {
        let (a, b) = (index(self.a), index(self.b));
        // One comparison per index for all three buffers: the reads below then cannot fail,
        // and their own checks compile away.
        let len = state.position.len().min(state.velocity.len()).min(force.len());
        if a >= len || b >= len {
            return Err(missing(a, b, len));
        }
        let e = overflow(a);
        let d = sub(read(state.position, a)?, read(state.position, b)?).ok_or(e)?;
        let u = sub(read(state.velocity, a)?, read(state.velocity, b)?).ok_or(e)?;
        let pull = add(scale(self.stiffness, d).ok_or(e)?, scale(self.damping, u).ok_or(e)?).ok_or(e)?;
        let sa = slot(force, a)?;
        *sa = sub(*sa, pull).ok_or(e)?;
        let sb = slot(force, b)?;
        *sb = add(*sb, pull).ok_or(overflow(b))?;
        Ok(())
    }

    fn potential_energy(&self, state: &State<'_, S, D>) -> Result<S, StepError> {
        Element::<S, D>::potential_energy(&self.spring(), state)
    }

    fn jacobian_product(&self, state: &State<'_, S, D>, product: JacobianProduct<'_, S, D>) -> Result<(), StepError> {
        Element::<S, D>::jacobian_product(&self.spring(), state, product)
    }

    fn row_bounds(&self, state: &State<'_, S, D>, derivative: Derivative, rows: &mut [S]) -> Result<(), StepError> {
        Element::<S, D>::row_bounds(&self.spring(), state, derivative, rows)
    }

    fn damping_profile(&self) -> Option<DampingProfile> {
        Element::<S, D>::damping_profile(&self.spring())
    }
}
