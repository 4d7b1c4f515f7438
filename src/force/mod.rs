//! Forces: the [`Force`] trait, the built-in forces, and their composition.
//!
//! A force adds its contribution for every particle into a force buffer. Forces compose: a tuple
//! of forces is a force (up to eight elements), `()` is no force, and a reference to a force is a
//! force, so any combination can act on one system.
//!
//! # Writing your own force
//!
//! ```
//! use mote::{ConfigError, Force, ForwardEuler, Particle, Scalar, State, StepError, System};
//!
//! /// A constant push along the first axis on particle 0 (a thruster).
//! struct Thrust(f64);
//!
//! impl<const D: usize> Force<f64, D> for Thrust {
//!     fn validate(&self, particles: usize) -> Result<(), ConfigError> {
//!         if particles == 0 {
//!             return Err(ConfigError::ParticleOutOfRange { particle: 0, len: 0 });
//!         }
//!         Ok(())
//!     }
//!     fn accumulate(&self, _state: &State<'_, f64, D>, force: &mut [[f64; D]]) -> Result<(), StepError> {
//!         // `get_mut` instead of indexing: a force must never panic.
//!         let f = force.get_mut(0).ok_or(StepError::ParticleOutOfRange { particle: 0 })?;
//!         if let Some(c) = f.first_mut() {
//!             *c += self.0;
//!         }
//!         Ok(())
//!     }
//! }
//!
//! let mut sys = System::new([Particle::free([0.0], [0.0], 2.0)?], Thrust(4.0))?;
//! sys.step(&mut ForwardEuler, 0.5)?;
//! assert_eq!(sys.velocity(0), Some([1.0])); // v += dt * f / m
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod anchor;
mod drag;
mod gravity;
mod spring;

pub use anchor::AnchorSpring;
pub(crate) use anchor::half;
pub use drag::Drag;
pub use gravity::Gravity;
pub use spring::Spring;

use crate::{ConfigError, Scalar, StepError};

/// A read-only view of a system's state, as forces see it.
///
/// All three slices have the system's particle count as length. Pinned particles have mass zero.
#[derive(Clone, Copy, Debug)]
pub struct State<'a, S, const D: usize> {
    /// Positions.
    pub position: &'a [[S; D]],
    /// Velocities.
    pub velocity: &'a [[S; D]],
    /// Masses; zero for pinned particles.
    pub mass: &'a [S],
}

/// Something that pushes particles: springs, gravity, drag, or your own.
///
/// Implementations must not panic: use `get`/`get_mut` rather than indexing, and checked
/// [`Scalar`] arithmetic, returning [`StepError::Overflow`] when it fails.
///
/// # Examples
///
/// Combine built-in forces with a tuple:
///
/// ```
/// use mote::{AnchorSpring, Drag, Force, Gravity, Particle, State};
/// let springs = [AnchorSpring::new(0, [0.0, 0.0], 4.0, 0.0)?];
/// let forces = (springs, Gravity::new([0.0, -9.81])?, Drag::new(0.5)?);
/// let (x, v, m) = ([[1.0, 0.0]], [[2.0, 0.0]], [1.0]);
/// let mut f = [[0.0; 2]];
/// forces.accumulate(&State { position: &x, velocity: &v, mass: &m }, &mut f)?;
/// assert_eq!(f, [[-4.0 - 1.0, -9.81]]);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub trait Force<S: Scalar, const D: usize> {
    /// Checks the force against a system of `particles` particles (index ranges). Called when a
    /// system is built, so that stepping needs no such checks.
    ///
    /// # Errors
    ///
    /// [`ConfigError::ParticleOutOfRange`] (or another [`ConfigError`]) when the force cannot act
    /// on such a system.
    fn validate(&self, particles: usize) -> Result<(), ConfigError> {
        let _ = particles;
        Ok(())
    }

    /// Adds this force's contribution for every particle to `force` (same length as the state).
    ///
    /// # Errors
    ///
    /// [`StepError::Overflow`] on fixed-point overflow; [`StepError::ParticleOutOfRange`] if the
    /// force refers to a particle `force` does not have.
    fn accumulate(&self, state: &State<'_, S, D>, force: &mut [[S; D]]) -> Result<(), StepError>;

    /// The potential energy of the force at this state; zero for non-conservative forces (drag,
    /// damping), which is the default.
    ///
    /// # Errors
    ///
    /// [`StepError::Overflow`] on fixed-point overflow.
    fn potential_energy(&self, state: &State<'_, S, D>) -> Result<S, StepError> {
        let _ = state;
        Ok(S::ZERO)
    }
}

impl<S: Scalar, const D: usize> Force<S, D> for () {
    fn accumulate(&self, _: &State<'_, S, D>, _: &mut [[S; D]]) -> Result<(), StepError> {
        Ok(())
    }
}

impl<S: Scalar, const D: usize, T: Force<S, D> + ?Sized> Force<S, D> for &T {
    fn validate(&self, particles: usize) -> Result<(), ConfigError> {
        (**self).validate(particles)
    }
    fn accumulate(&self, state: &State<'_, S, D>, force: &mut [[S; D]]) -> Result<(), StepError> {
        (**self).accumulate(state, force)
    }
    fn potential_energy(&self, state: &State<'_, S, D>) -> Result<S, StepError> {
        (**self).potential_energy(state)
    }
}

macro_rules! impl_tuple {
    ($($name:ident . $idx:tt),+) => {
        impl<S: Scalar, const D: usize, $($name: Force<S, D>),+> Force<S, D> for ($($name,)+) {
            fn validate(&self, particles: usize) -> Result<(), ConfigError> {
                $(self.$idx.validate(particles)?;)+
                Ok(())
            }
            fn accumulate(&self, state: &State<'_, S, D>, force: &mut [[S; D]]) -> Result<(), StepError> {
                $(self.$idx.accumulate(state, force)?;)+
                Ok(())
            }
            fn potential_energy(&self, state: &State<'_, S, D>) -> Result<S, StepError> {
                let mut total = S::ZERO;
                $(total = total
                    .checked_add(self.$idx.potential_energy(state)?)
                    .ok_or(StepError::Overflow { particle: None })?;)+
                Ok(total)
            }
        }
    };
}

impl_tuple!(A.0);
impl_tuple!(A.0, B.1);
impl_tuple!(A.0, B.1, C.2);
impl_tuple!(A.0, B.1, C.2, E.3);
impl_tuple!(A.0, B.1, C.2, E.3, G.4);
impl_tuple!(A.0, B.1, C.2, E.3, G.4, H.5);
impl_tuple!(A.0, B.1, C.2, E.3, G.4, H.5, I.6);
impl_tuple!(A.0, B.1, C.2, E.3, G.4, H.5, I.6, J.7);

/// A force made of a list of elements (springs), each acting on particles by index. Implementing
/// it for an element type gives `Force` for slices, arrays, `heapless::Vec` and (with `alloc`)
/// `Vec` of that element, all through the one slice kernel.
pub trait Element<S: Scalar, const D: usize> {
    /// Checks the element's indices against a system of `particles` particles.
    ///
    /// # Errors
    ///
    /// [`ConfigError::ParticleOutOfRange`] when an index is `>= particles`.
    fn validate(&self, particles: usize) -> Result<(), ConfigError>;
    /// Adds the element's force.
    ///
    /// # Errors
    ///
    /// As [`Force::accumulate`].
    fn accumulate(&self, state: &State<'_, S, D>, force: &mut [[S; D]]) -> Result<(), StepError>;
    /// The element's potential energy.
    ///
    /// # Errors
    ///
    /// As [`Force::potential_energy`].
    fn potential_energy(&self, state: &State<'_, S, D>) -> Result<S, StepError>;
}

impl<S: Scalar, const D: usize, T: Element<S, D>> Force<S, D> for [T] {
    fn validate(&self, particles: usize) -> Result<(), ConfigError> {
        self.iter().try_for_each(|e| e.validate(particles))
    }
    fn accumulate(&self, state: &State<'_, S, D>, force: &mut [[S; D]]) -> Result<(), StepError> {
        self.iter().try_for_each(|e| e.accumulate(state, force))
    }
    fn potential_energy(&self, state: &State<'_, S, D>) -> Result<S, StepError> {
        self.iter().try_fold(S::ZERO, |acc, e| {
            acc.checked_add(e.potential_energy(state)?).ok_or(StepError::Overflow { particle: None })
        })
    }
}

macro_rules! impl_list {
    ($(#[$attr:meta])* [$($gen:tt)*] $ty:ty) => {
        $(#[$attr])*
        impl<S: Scalar, const D: usize, T: Element<S, D>, $($gen)*> Force<S, D> for $ty {
            fn validate(&self, particles: usize) -> Result<(), ConfigError> {
                self[..].validate(particles)
            }
            fn accumulate(&self, state: &State<'_, S, D>, force: &mut [[S; D]]) -> Result<(), StepError> {
                self[..].accumulate(state, force)
            }
            fn potential_energy(&self, state: &State<'_, S, D>) -> Result<S, StepError> {
                self[..].potential_energy(state)
            }
        }
    };
}

impl_list!([const M: usize] [T; M]);
impl_list!([const M: usize] heapless::Vec<T, M>);
impl_list!(#[cfg(feature = "alloc")] [] alloc::vec::Vec<T>);

/// `force[i]`, or the typed error a force returns for a missing particle.
#[inline(always)]
pub(crate) fn slot<S, const D: usize>(force: &mut [[S; D]], i: usize) -> Result<&mut [S; D], StepError> {
    force.get_mut(i).ok_or(StepError::ParticleOutOfRange { particle: i })
}

/// `items[i]`, or the typed error for a missing particle.
#[inline(always)]
pub(crate) fn read<T: Copy>(items: &[T], i: usize) -> Result<T, StepError> {
    items.get(i).copied().ok_or(StepError::ParticleOutOfRange { particle: i })
}

/// Checks a force parameter: finite and not negative.
pub(crate) fn non_negative<S: Scalar>(
    value: S,
    parameter: crate::Parameter,
    index: Option<usize>,
) -> Result<S, ConfigError> {
    if value.is_finite() && value >= S::ZERO {
        Ok(value)
    } else {
        Err(ConfigError::InvalidParameter { parameter, index })
    }
}

/// The overflow error of particle `i`.
#[inline(always)]
pub(crate) const fn overflow(i: usize) -> StepError {
    StepError::Overflow { particle: Some(i) }
}
