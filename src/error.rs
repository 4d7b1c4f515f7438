//! Typed errors: one enum for building a configuration, one for stepping it.

use core::fmt;

/// A named parameter of a particle or force, as reported by [`ConfigError::InvalidParameter`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum Parameter {
    /// A particle's mass.
    Mass,
    /// A spring's stiffness `k`.
    Stiffness,
    /// A spring's isotropic damping `b`.
    Damping,
    /// A spring's damping along its axis.
    AxialDamping,
    /// A spring's rest length `L`.
    RestLength,
    /// A drag coefficient `c`.
    Drag,
    /// A gravitational acceleration component.
    Gravity,
    /// An anchor point coordinate.
    Anchor,
    /// A particle's position coordinate.
    Position,
    /// A particle's velocity coordinate.
    Velocity,
    /// A collider's point: a plane's point, a sphere's centre, a box's corners.
    ColliderPoint,
    /// A plane collider's normal.
    Normal,
    /// A sphere collider's radius.
    Radius,
    /// A box collider's corners (each coordinate of the minimum at most the maximum's).
    BoxCorners,
    /// A contact's coefficient of restitution `e`.
    Restitution,
    /// A contact's coefficient of friction `mu`.
    Friction,
    /// The radius of colliding particles.
    ParticleRadius,
    /// The bucket table of a collision broad phase (it needs at least one bucket).
    Buckets,
}

impl Parameter {
    /// The parameter's name, as used in messages.
    ///
    /// # Examples
    ///
    /// ```
    /// assert_eq!(motes::Parameter::RestLength.name(), "rest length");
    /// ```
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Mass => "mass",
            Self::Stiffness => "stiffness",
            Self::Damping => "damping",
            Self::AxialDamping => "axial damping",
            Self::RestLength => "rest length",
            Self::Drag => "drag coefficient",
            Self::Gravity => "gravity",
            Self::Anchor => "anchor point",
            Self::Position => "position",
            Self::Velocity => "velocity",
            Self::ColliderPoint => "collider point",
            Self::Normal => "collider normal",
            Self::Radius => "collider radius",
            Self::BoxCorners => "box corners",
            Self::Restitution => "restitution",
            Self::Friction => "friction coefficient",
            Self::ParticleRadius => "particle radius",
            Self::Buckets => "broad-phase bucket table",
        }
    }
}

impl fmt::Display for Parameter {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Why a configuration (particles, forces, oscillator parameters) was rejected when it was built.
///
/// # Examples
///
/// ```
/// use motes::{ConfigError, Parameter, Particle};
/// let err = Particle::<f64, 1>::free([0.0], [0.0], -1.0).unwrap_err();
/// assert_eq!(err, ConfigError::InvalidParameter { parameter: Parameter::Mass, index: None });
/// assert_eq!(err.to_string(), "mass must be finite and greater than zero");
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum ConfigError {
    /// A parameter is NaN, infinite, negative, or (for a free particle's mass) zero.
    InvalidParameter {
        /// Which parameter.
        parameter: Parameter,
        /// The particle or force element it belongs to, when known.
        index: Option<usize>,
    },
    /// A value cannot be represented in the chosen scalar (fixed-point range, f32 overflow, NaN).
    Unrepresentable {
        /// Which parameter.
        parameter: Parameter,
    },
    /// A force refers to a particle index that the system does not have.
    ParticleOutOfRange {
        /// The index found in the force.
        particle: usize,
        /// The number of particles in the system.
        len: usize,
    },
    /// A spring connects a particle to itself.
    SelfSpring {
        /// The particle.
        particle: usize,
    },
    /// A finite element without `D + 1` distinct nodes, or whose rest shape is degenerate
    /// (zero area or volume) or inverted.
    InvalidElement {
        /// The element's index in its list, when known.
        element: Option<usize>,
    },
    /// A fixed-point overflow while deriving a quantity (e.g. `1 / mass`) from the configuration.
    Overflow {
        /// Which parameter.
        parameter: Parameter,
        /// The particle or element, when known.
        index: Option<usize>,
    },
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::InvalidParameter { parameter, index } => {
                let rule = match parameter {
                    Parameter::Mass | Parameter::ParticleRadius => "finite and greater than zero",
                    Parameter::Gravity
                    | Parameter::Anchor
                    | Parameter::Position
                    | Parameter::Velocity
                    | Parameter::ColliderPoint => "finite",
                    Parameter::Normal => "finite and not zero",
                    Parameter::BoxCorners => "finite, the minimum at most the maximum in every coordinate",
                    Parameter::Restitution => "between 0 and 1",
                    Parameter::Buckets => "at least one bucket long",
                    _ => "finite and not negative",
                };
                write!(f, "{parameter} must be {rule}")?;
                if let Some(i) = index {
                    write!(f, " (element {i})")?;
                }
                Ok(())
            }
            Self::Unrepresentable { parameter } => {
                write!(f, "{parameter} cannot be represented in the chosen scalar type")
            }
            Self::ParticleOutOfRange { particle, len } => {
                write!(f, "particle index {particle} out of range for a system of {len} particles")
            }
            Self::SelfSpring { particle } => write!(f, "spring connects particle {particle} to itself"),
            Self::InvalidElement { element } => {
                f.write_str(
                    "finite element needs D + 1 distinct nodes at rest in a non-degenerate, positively oriented shape",
                )?;
                if let Some(i) = element {
                    write!(f, " (element {i})")?;
                }
                Ok(())
            }
            Self::Overflow { parameter, index } => {
                write!(f, "fixed-point overflow deriving a value from the {parameter}")?;
                if let Some(i) = index {
                    write!(f, " (element {i})")?;
                }
                Ok(())
            }
        }
    }
}

impl core::error::Error for ConfigError {}

/// Why a step failed. A failed step leaves the system's state exactly as it was before the step.
///
/// # Examples
///
/// ```
/// use motes::{Drag, ForwardEuler, Particle, StepError, System};
/// let mut sys = System::new([Particle::free([1.0_f64], [0.0], 1.0)?], Drag::new(0.0)?)?;
/// assert_eq!(sys.step(&mut ForwardEuler, -0.1), Err(StepError::InvalidTimeStep));
/// assert_eq!(sys.position(0), Some([1.0]));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum StepError {
    /// The time step is zero, negative, NaN or infinite, or a frame was split into zero sub-steps.
    InvalidTimeStep,
    /// The step would produce a NaN or infinite position or velocity (the simulation diverged).
    NonFinite {
        /// The first particle found with a non-finite result.
        particle: usize,
    },
    /// Fixed-point arithmetic overflowed (the value left the format's range).
    Overflow {
        /// The particle whose computation overflowed, when known.
        particle: Option<usize>,
    },
    /// A force refers to a particle the system does not have (only possible with a custom
    /// [`Force`](crate::Force) whose `validate` does not check its indices).
    ParticleOutOfRange {
        /// The index found.
        particle: usize,
    },
    /// The time step exceeds the limit of a [`Guarded`](crate::Guarded) integrator.
    TimeStepTooLarge,
    /// A finite element whose model needs `det F > 0` (neo-Hookean) is inverted or flat.
    InvertedElement {
        /// The element's index in its list.
        element: usize,
    },
    /// An implicit integrator's Newton iteration did not reach its tolerance within its cap.
    NotConverged {
        /// Newton iterations done.
        iterations: u32,
    },
    /// An implicit step whose Newton iteration stalled within the rounding of its own forces
    /// without reducing the residual of its load (the first iterate's) at all: the scalar
    /// cannot resolve the step (f32 positions far from the origin among stiff elements, whose
    /// force rounding is as large as the load). A wider scalar, positions nearer the origin or
    /// softer elements can.
    Unresolvable {
        /// The Newton iteration cap of the solve.
        iterations: u32,
    },
    /// A fixed-capacity buffer (a collision broad phase's particle list) is shorter than the
    /// number of particles it must hold.
    CapacityExceeded {
        /// Entries needed.
        needed: usize,
        /// Entries the buffer holds.
        capacity: usize,
    },
    /// The scratch memory given to the integrator is smaller than it needs.
    ScratchTooSmall {
        /// Buffers of one vector per particle that the integrator needs.
        needed: usize,
        /// Buffers available.
        available: usize,
    },
}

impl fmt::Display for StepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::InvalidTimeStep => f.write_str("time step must be finite and greater than zero"),
            Self::NonFinite { particle } => {
                write!(f, "particle {particle} diverged: position or velocity not finite")
            }
            Self::Overflow { particle: Some(p) } => write!(f, "fixed-point overflow at particle {p}"),
            Self::Overflow { particle: None } => f.write_str("fixed-point overflow"),
            Self::ParticleOutOfRange { particle } => write!(f, "force refers to missing particle {particle}"),
            Self::TimeStepTooLarge => f.write_str("time step above the integrator's stability limit"),
            Self::InvertedElement { element } => {
                write!(f, "finite element {element} is inverted (det F <= 0), which its model cannot take")
            }
            Self::NotConverged { iterations } => {
                write!(f, "implicit solve did not converge in {iterations} Newton iterations")
            }
            Self::Unresolvable { .. } => write!(
                f,
                "implicit solve stalled at the rounding of the forces without reducing the step's residual: this \
                 scalar cannot resolve the step (use a wider scalar such as f64, positions nearer the origin, or \
                 softer elements)"
            ),
            Self::CapacityExceeded { needed, capacity } => {
                write!(f, "a buffer of {capacity} entries must hold {needed} (give the broad phase a longer one)")
            }
            Self::ScratchTooSmall { needed, available } => {
                write!(f, "integrator needs {needed} scratch buffers, {available} available")
            }
        }
    }
}

impl core::error::Error for StepError {}

/// A sub-step of [`System::advance`](crate::System::advance) failed; the state is the one after
/// the last successful sub-step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct AdvanceError {
    /// Sub-steps completed before the failing one (0-based index of the failing sub-step).
    pub completed: u32,
    /// Why it failed.
    pub error: StepError,
}

impl fmt::Display for AdvanceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "sub-step {} failed: {}", self.completed, self.error)
    }
}

impl core::error::Error for AdvanceError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        Some(&self.error)
    }
}

/// Any error of the crate, for `?` in code that builds and steps systems (a `no_std` `main`
/// included): every layer's error converts into it with `From`.
///
/// # Examples
///
/// ```
/// use motes::{Drag, Error, ForwardEuler, Particle, StepError, System};
/// fn run() -> Result<f32, Error> {
///     let mut sys = System::new([Particle::free([0.0_f32], [1.0], 1.0)?], Drag::new(0.5)?)?;
///     sys.step(&mut ForwardEuler, 0.1)?;
///     sys.advance(&mut ForwardEuler, 0.1, 0)?; // zero sub-steps: an error
///     Ok(sys.position(0).unwrap_or([0.0])[0])
/// }
/// let err = run().unwrap_err();
/// assert_eq!(err, Error::Advance(motes::AdvanceError { completed: 0, error: StepError::InvalidTimeStep }));
/// assert_eq!(err.to_string(), "sub-step 0 failed: time step must be finite and greater than zero");
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum Error {
    /// Building a system or force failed.
    Config(ConfigError),
    /// A step failed (the state is as it was before it).
    Step(StepError),
    /// A sub-step of `advance` failed.
    Advance(AdvanceError),
}

impl From<ConfigError> for Error {
    fn from(e: ConfigError) -> Self {
        Self::Config(e)
    }
}

impl From<StepError> for Error {
    fn from(e: StepError) -> Self {
        Self::Step(e)
    }
}

impl From<AdvanceError> for Error {
    fn from(e: AdvanceError) -> Self {
        Self::Advance(e)
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Config(e) => e.fmt(f),
            Self::Step(e) => e.fmt(f),
            Self::Advance(e) => e.fmt(f),
        }
    }
}

impl core::error::Error for Error {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            Self::Config(e) => Some(e),
            Self::Step(e) => Some(e),
            Self::Advance(e) => Some(e),
        }
    }
}
