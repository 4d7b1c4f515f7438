//! Uniform gravity.

use super::{Force, State, overflow};
use crate::kernel::{Kernel, Pointwise};
use crate::vector::dot;
use crate::{ConfigError, Parameter, Scalar, StepError};

/// Uniform gravity: `f = m g` on every free particle, potential energy `-m g . x`.
///
/// Accumulated, a zero gravity (every component zero, as [`zero`](Self::zero) makes) adds
/// nothing and takes no pass over the particles: the forces are left as they are. (Adding `m 0` would change a
/// float force only by turning a `-0` component into `+0`; no built-in force gives `-0`.)
///
/// # Examples
///
/// ```
/// use motes::{ForwardEuler, Gravity, Particle, System};
/// let mut sys = System::new([Particle::free([0.0, 10.0_f64], [0.0; 2], 2.0)?], Gravity::new([0.0, -10.0])?)?;
/// sys.step(&mut ForwardEuler, 0.5)?;
/// assert_eq!(sys.velocity(0), Some([0.0, -5.0]));
/// assert_eq!(sys.potential_energy()?, 2.0 * 10.0 * 10.0);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Gravity<S, const D: usize> {
    acceleration: [S; D],
}

impl<S: Scalar, const D: usize> Gravity<S, D> {
    /// Gravity of acceleration `g`.
    ///
    /// # Errors
    ///
    /// [`ConfigError::InvalidParameter`] if a component of `g` is not finite.
    pub fn new(g: [S; D]) -> Result<Self, ConfigError> {
        if crate::vector::is_finite(&g) {
            Ok(Self { acceleration: g })
        } else {
            Err(ConfigError::InvalidParameter { parameter: Parameter::Gravity, index: None })
        }
    }
    /// No gravity (`g = 0`), a constant for systems built in place; set the real value with
    /// [`new`](Self::new) later.
    ///
    /// # Examples
    ///
    /// ```
    /// const NONE: motes::Gravity<f32, 3> = motes::Gravity::zero();
    /// assert_eq!(NONE.acceleration(), [0.0; 3]);
    /// ```
    #[must_use]
    pub const fn zero() -> Self {
        Self { acceleration: [S::ZERO; D] }
    }

    /// The acceleration `g`.
    #[must_use]
    pub const fn acceleration(&self) -> [S; D] {
        self.acceleration
    }

    /// Every component of `g` is zero: the force adds nothing, and takes no pass over the
    /// particles.
    fn is_zero(&self) -> bool {
        self.acceleration.iter().all(|&c| c == S::ZERO)
    }
}

impl<S: Scalar, const D: usize> Force<S, D> for Gravity<S, D> {
    #[inline]
    fn accumulate(&self, state: &State<'_, S, D>, force: &mut [[S; D]]) -> Result<(), StepError> {
        if self.is_zero() {
            return Ok(());
        }
        crate::kernel::gravity_accumulate(self.acceleration, state, force)
    }

    fn kernel(&self) -> Kernel<'_, S, D> {
        Kernel::Pointwise(Pointwise::gravity(self.acceleration))
    }

    fn potential_energy(&self, state: &State<'_, S, D>) -> Result<S, StepError> {
        let mut u = S::ZERO;
        for (i, (x, &m)) in state.position.iter().zip(state.mass).enumerate() {
            let e = overflow(i);
            u = u.checked_sub(m.checked_mul(dot(self.acceleration, *x).ok_or(e)?).ok_or(e)?).ok_or(e)?;
        }
        Ok(u)
    }
}

/// `const` constructors for the float scalars (see [`constant!`](crate::constant)).
macro_rules! gravity_const {
    ($($t:ty),*) => {$(
        impl<const D: usize> Gravity<$t, D> {
            /// [`new`](Self::new) as a `const fn`: in a `const` item or through
            /// [`constant!`](crate::constant), a non-finite `g` is a compile error.
            ///
            /// # Errors
            ///
            /// As [`new`](Self::new).
            ///
            /// # Examples
            ///
            /// ```
            #[doc = concat!("const G: motes::Gravity<", stringify!($t), ", 2> = motes::constant!(motes::Gravity::<", stringify!($t), ", 2>::new_const([0.0, -9.81]));")]
            /// assert_eq!(G.acceleration(), [0.0, -9.81]);
            /// ```
            pub const fn new_const(g: [$t; D]) -> Result<Self, ConfigError> {
                let mut i = 0;
                while i < D {
                    if !g[i].is_finite() {
                        return Err(ConfigError::InvalidParameter { parameter: Parameter::Gravity, index: None });
                    }
                    i += 1;
                }
                Ok(Self { acceleration: g })
            }
        }
    )*};
}
gravity_const!(f32, f64);
