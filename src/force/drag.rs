//! Linear drag.

use super::{Force, State, non_negative, overflow};
use crate::vector::{scale, sub};
use crate::{ConfigError, Parameter, Scalar, StepError};

/// Linear drag `f = -c v` on every particle (it does not move pinned ones). No potential energy.
///
/// # Examples
///
/// ```
/// use mote::{Drag, ForwardEuler, Particle, System};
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
    /// The coefficient `c`.
    #[must_use]
    pub const fn coefficient(&self) -> S {
        self.coefficient
    }
}

impl<S: Scalar, const D: usize> Force<S, D> for Drag<S> {
    #[inline]
    fn accumulate(&self, state: &State<'_, S, D>, force: &mut [[S; D]]) -> Result<(), StepError> {
        for (i, (f, v)) in force.iter_mut().zip(state.velocity).enumerate() {
            *f = sub(*f, scale(self.coefficient, *v).ok_or(overflow(i))?).ok_or(overflow(i))?;
        }
        Ok(())
    }
}
