//! Linear drag.

use super::{DampingProfile, Derivative, Force, JacobianProduct, State, add_row, non_negative, overflow};
use crate::kernel::{Kernel, Pointwise};
use crate::vector::{scale, sub};
use crate::{ConfigError, Parameter, Scalar, StepError};

/// Linear drag `f = -c v` on every particle (it does not move pinned ones). No potential energy.
///
/// Accumulated, a zero coefficient adds nothing and takes no pass over the particles. (Subtracting `0 v`
/// would change a float force only by turning a `-0` component into `+0`; no built-in force
/// gives `-0`.)
///
/// # Examples
///
/// ```
/// use motes::{Drag, ForwardEuler, Particle, System};
/// let mut sys = System::new([Particle::free([0.0_f32], [2.0], 1.0)?], Drag::new(0.5)?)?;
/// sys.step(&mut ForwardEuler, 0.1)?;
/// assert_eq!(sys.velocity(0), Some([2.0 - 0.1 * 0.5 * 2.0]));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Drag<S> {
    coefficient: S,
}

impl<S: Scalar> Drag<S> {
    /// Drag with coefficient `c`.
    ///
    /// # Errors
    ///
    /// [`ConfigError::InvalidParameter`] if `c` is negative or not finite.
    pub fn new(c: S) -> Result<Self, ConfigError> {
        Ok(Self { coefficient: non_negative(c, Parameter::Drag, None)? })
    }
    /// No drag (`c = 0`), a constant for systems built in place.
    ///
    /// # Examples
    ///
    /// ```
    /// const NONE: motes::Drag<f32> = motes::Drag::zero();
    /// assert_eq!(NONE.coefficient(), 0.0);
    /// ```
    #[must_use]
    pub const fn zero() -> Self {
        Self { coefficient: S::ZERO }
    }

    /// The coefficient `c`.
    #[must_use]
    pub const fn coefficient(&self) -> S {
        self.coefficient
    }
}

impl<S: Scalar, const D: usize> Force<S, D> for Drag<S> {
    #[inline]
    fn accumulate(&self, state: &State<'_, S, D>, force: &mut [[S; D]]) -> Result<(), StepError> {
        if self.coefficient == S::ZERO {
            return Ok(());
        }
        crate::kernel::drag_accumulate(self.coefficient, state, force)
    }

    fn kernel(&self) -> Kernel<'_, S, D> {
        Kernel::Pointwise(Pointwise::drag(self.coefficient))
    }

    fn jacobian_product(&self, _: &State<'_, S, D>, product: JacobianProduct<'_, S, D>) -> Result<(), StepError> {
        // df/dv = -c I
        let JacobianProduct { cv, w, out, .. } = product;
        let c = cv.checked_mul(self.coefficient).ok_or(StepError::Overflow { particle: None })?;
        for (i, (o, w)) in out.iter_mut().zip(w).enumerate() {
            *o = sub(*o, scale(c, *w).ok_or(overflow(i))?).ok_or(overflow(i))?;
        }
        Ok(())
    }

    fn row_bounds(&self, state: &State<'_, S, D>, derivative: Derivative, rows: &mut [S]) -> Result<(), StepError> {
        if derivative == Derivative::Velocity && self.coefficient > S::ZERO {
            for i in 0..state.mass.len() {
                add_row(rows, state.mass, i, self.coefficient)?;
            }
        }
        Ok(())
    }

    fn damping_profile(&self) -> Option<DampingProfile> {
        (self.coefficient > S::ZERO).then(DampingProfile::unpaired)
    }
}

/// `const` constructors for the float scalars (see [`constant!`](crate::constant)).
macro_rules! drag_const {
    ($($t:ty),*) => {$(
        impl Drag<$t> {
            /// [`new`](Self::new) as a `const fn`: in a `const` item or through
            /// [`constant!`](crate::constant), an invalid `c` is a compile error.
            ///
            /// # Errors
            ///
            /// As [`new`](Self::new).
            ///
            /// # Examples
            ///
            /// ```
            #[doc = concat!("const DRAG: motes::Drag<", stringify!($t), "> = motes::constant!(motes::Drag::<", stringify!($t), ">::new_const(0.5));")]
            /// assert_eq!(DRAG.coefficient(), 0.5);
            /// ```
            pub const fn new_const(c: $t) -> Result<Self, ConfigError> {
                if c.is_finite() && c >= 0.0 {
                    Ok(Self { coefficient: c })
                } else {
                    Err(ConfigError::InvalidParameter { parameter: Parameter::Drag, index: None })
                }
            }
        }
    )*};
}
drag_const!(f32, f64);
