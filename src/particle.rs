//! One particle's initial configuration.

use crate::{ConfigError, Parameter, Scalar};

/// A particle as given to a system: position, velocity, and either a mass (free) or pinned.
///
/// A pinned (kinematic) particle has zero inverse mass: forces do not move it, it keeps its
/// velocity (normally zero), and the caller may move it between steps with
/// [`System::set_position`](crate::System::set_position).
///
/// # Examples
///
/// ```
/// use motes::Particle;
/// let p = Particle::free([0.0_f32, 1.0], [0.0; 2], 0.5)?;
/// assert!(!p.is_pinned());
/// let wall = Particle::pinned([0.0_f32, 0.0], [0.0; 2])?;
/// assert!(wall.is_pinned());
/// assert!(Particle::free([f32::NAN, 0.0], [0.0; 2], 1.0).is_err());
/// # Ok::<(), motes::ConfigError>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Particle<S, const D: usize> {
    pub(crate) position: [S; D],
    pub(crate) velocity: [S; D],
    /// Zero when pinned.
    pub(crate) mass: S,
}

impl<S: Scalar, const D: usize> Particle<S, D> {
    /// A free particle of mass `mass`.
    ///
    /// # Errors
    ///
    /// [`ConfigError::InvalidParameter`] if `mass <= 0`, NaN or infinite, or if a coordinate of
    /// `position` or `velocity` is not finite.
    pub fn free(position: [S; D], velocity: [S; D], mass: S) -> Result<Self, ConfigError> {
        if !(mass.is_finite() && mass > S::ZERO) {
            return Err(ConfigError::InvalidParameter { parameter: Parameter::Mass, index: None });
        }
        check_state(&position, &velocity)?;
        Ok(Self { position, velocity, mass })
    }

    /// A pinned particle: it moves only with its own velocity, or where the caller puts it.
    ///
    /// # Errors
    ///
    /// [`ConfigError::InvalidParameter`] if a coordinate is not finite.
    pub fn pinned(position: [S; D], velocity: [S; D]) -> Result<Self, ConfigError> {
        check_state(&position, &velocity)?;
        Ok(Self { position, velocity, mass: S::ZERO })
    }

    /// Position.
    #[must_use]
    pub const fn position(&self) -> [S; D] {
        self.position
    }
    /// Velocity.
    #[must_use]
    pub const fn velocity(&self) -> [S; D] {
        self.velocity
    }
    /// Mass; `None` when pinned.
    #[must_use]
    pub fn mass(&self) -> Option<S> {
        if self.is_pinned() { None } else { Some(self.mass) }
    }
    /// `true` for a pinned particle.
    #[must_use]
    pub fn is_pinned(&self) -> bool {
        self.mass == S::ZERO
    }
}

pub(crate) fn check_state<S: Scalar, const D: usize>(position: &[S; D], velocity: &[S; D]) -> Result<(), ConfigError> {
    if !crate::vector::is_finite(position) {
        return Err(ConfigError::InvalidParameter { parameter: Parameter::Position, index: None });
    }
    if !crate::vector::is_finite(velocity) {
        return Err(ConfigError::InvalidParameter { parameter: Parameter::Velocity, index: None });
    }
    Ok(())
}

/// `1 / mass` (zero for pinned), with the particle index in errors.
pub(crate) fn inverse_mass<S: Scalar>(mass: S, index: usize) -> Result<S, ConfigError> {
    if mass == S::ZERO {
        Ok(S::ZERO)
    } else {
        S::ONE.checked_div(mass).ok_or(ConfigError::Overflow { parameter: Parameter::Mass, index: Some(index) })
    }
}

/// Re-labels an element-less error with the particle's index.
pub(crate) fn at_index(err: ConfigError, i: usize) -> ConfigError {
    match err {
        ConfigError::InvalidParameter { parameter, index: None } => {
            ConfigError::InvalidParameter { parameter, index: Some(i) }
        }
        other => other,
    }
}
