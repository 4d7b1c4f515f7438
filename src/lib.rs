//! # motes
//!
//! Dynamics of particle systems for microcontroller firmware: `#![no_std]`, no heap, no panics,
//! generic over `f32`, `f64` and fixed-point numbers, with the number of particles fixed at
//! compile time.
//!
//! A particle has a position `x`, a velocity `v = x'` and a mass `m`, and forces `f(x, v)` act
//! on it. Newton's law `m x'' = f` becomes the first-order system `Y' = F(Y)` with `Y = (x, v)`,
//! and an [`Integrator`] approximates its integral over each time step; the left-rectangle rule
//! gives [`ForwardEuler`].
//!
//! ```
//! use motes::{AnchorSpring, DampedOscillator, ForwardEuler, Particle, System};
//!
//! // One particle on a damped Hookean spring to the origin, f = -k (x - x0) - b v.
//! let (m, k, b) = (1.0_f64, 4.0, 0.4);
//! let spring = AnchorSpring::new(0, [0.0], k, b)?;
//! let mut sys = System::new([Particle::free([1.0], [0.0], m)?], [spring])?;
//!
//! // One frame of 0.1 s in 10 sub-steps, checked against the exact solution.
//! sys.advance(&mut ForwardEuler, 0.1, 10)?;
//! let exact = DampedOscillator::new(m, k, b)?.state_at(1.0, 0.0, 0.1);
//! // Forward Euler is first order: here the error is about 2e-3 (0.5 dt t |x''|).
//! assert!((sys.position(0).unwrap()[0] - exact.position).abs() < 3e-3);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! - State: [`System`] (fixed arrays, `N` particles in `D` dimensions) or, with the `alloc`
//!   feature, `DynSystem` (runtime size, `Vec`); both run the same slice kernels.
//! - Scalars: [`Scalar`] for `f32`, `f64`, and `fixed`'s `FixedI32<Frac>` / `FixedI64<Frac>`
//!   (Q16.16 = `I16F16`, Q8.24 = `I8F24`, ...). Fixed-point overflow is an error, never a wrap.
//! - Forces: [`AnchorSpring`], [`Spring`], [`ZeroLengthSpring`] (compact, for long lists), [`GridSprings`] (a lattice without a spring list), [`FiniteElements`] (elastic triangles and tetrahedra), [`Gravity`], [`Drag`], tuples of forces, and your own
//!   through [`Force`].
//! - Errors: building validates everything ([`ConfigError`]); a step that fails returns a
//!   [`StepError`] and leaves the state exactly as it was.
#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs)]
#![warn(clippy::pedantic)]
// Physics code names its quantities as the formulas do (x, v, k, b, d...), and the tiny
// vector helpers must inline into every kernel for the scalar checks to vanish.
#![allow(clippy::many_single_char_names, clippy::similar_names, clippy::inline_always)]

#[cfg(feature = "alloc")]
extern crate alloc;

/// The `fixed` crate this one is built with (`motes::fixed::types::I16F16`), so that fixed-point
/// scalars always match the library's.
pub use fixed;
/// The `heapless` crate this one is built with, for `heapless::Vec` force lists that are
/// [`Force`]s whatever `heapless` version the application itself uses.
pub use heapless;

/// The value of a `Result` computed at compile time: `constant!(Drag::new_const(0.5))`. An
/// `Err` is a compile error (the expression is evaluated in a `const` block, so this never
/// panics at run time). For the `const fn` constructors of the float scalars
/// (`Drag::new_const`, `Gravity::new_const`, `Spring::new_const`); for fixed point, build
/// parameters with `I16F16::lit("0.5")` (a `const fn` too) and the fallible constructors.
///
/// # Examples
///
/// ```
/// use motes::{Drag, Spring, constant};
/// const SPRINGS: [Spring<f32>; 2] =
///     [constant!(Spring::<f32>::new_const(0, 1, 40.0, 0.1, 0.2)), constant!(Spring::<f32>::new_const(1, 2, 40.0, 0.1, 0.2))];
/// let drag = constant!(Drag::<f64>::new_const(0.25));
/// assert_eq!((SPRINGS[1].particles(), drag.coefficient()), ((1, 2), 0.25));
/// ```
///
/// ```compile_fail
/// let drag = motes::constant!(motes::Drag::<f32>::new_const(-1.0)); // negative: does not build
/// ```
#[macro_export]
macro_rules! constant {
    ($e:expr) => {
        const {
            match $e {
                Ok(value) => value,
                Err(_) => panic!(concat!("invalid motes parameter: ", stringify!($e))),
            }
        }
    };
}

/// The names most programs use: `use motes::prelude::*;`.
///
/// # Examples
///
/// ```
/// use motes::prelude::*;
/// let mut sys = System::new([Particle::free([0.0_f32], [0.0], 1.0)?], Gravity::new([-9.75])?)?;
/// sys.step(&mut ForwardEuler, 0.5)?;
/// assert_eq!(sys.velocity(0), Some([-4.875]));
/// let q = System::new([Particle::free([I16F16::ZERO], [I16F16::ZERO], I16F16::ONE)?], Drag::new(I16F16::lit("0.5"))?)?;
/// assert_eq!(q.len(), 1);
/// # Ok::<(), Error>(())
/// ```
pub mod prelude {
    #[cfg(feature = "alloc")]
    pub use crate::DynSystem;
    pub use crate::fixed::types::{I8F24, I16F16};
    pub use crate::{
        AnchorSpring, Collide, Collider, ConfigError, Drag, Error, Evaluate, Force, ForwardEuler, Gravity, GridSprings,
        Integrator, Particle, PenaltyContact, ProjectionContact, Rk4, Scalar, Side, Spring, State, StepError,
        SymplecticEuler, System, VelocityVerlet, ZeroLengthSpring,
    };
}

#[cfg(feature = "alloc")]
mod aligned;
mod analytic;
mod cloth;
mod collider;
mod diagnostics;
mod error;
#[cfg(feature = "alloc")]
mod exact;
mod force;
mod integrate;
mod kernel;
mod matrix;
mod particle;
mod scalar;
mod stability;
mod state;
mod system;
mod vector;

pub use analytic::{DampedOscillator, OscillatorState, Regime};
pub use cloth::{Cloth, Links, Pin};
pub use collider::{AllParticles, Collider, Contact, ParticleSet, Side};
pub use diagnostics::Diagnostics;
pub use error::{AdvanceError, ConfigError, Error, Parameter, StepError};
pub use force::{
    AnchorSpring, DampingProfile, Derivative, Drag, Element, Evaluate, FiniteElements, Force, Gravity, JacobianProduct,
    Material, Model, PenaltyContact, Simplex, Spring, StiffnessCache, ZeroLengthSpring,
};
pub use integrate::{
    BackwardEuler, Collide, ForwardEuler, Guarded, Heun, ImplicitMidpoint, Integrator, Midpoint, NextState,
    ParticleCollisions, ProjectionContact, Repeat, Response, Rk4, Scheme, SolveStats, SolverSettings, SymplecticEuler,
    VelocityVerlet, Workspace,
};
pub use kernel::{BlockVisitor, EulerStep, GridSprings, Kernel, Pointwise, SpeedPath};
pub use particle::Particle;
pub use scalar::Scalar;
pub use stability::StabilityBounds;
#[cfg(feature = "alloc")]
pub use state::VecStorage;
pub use state::{ArrayStorage, State};
#[cfg(feature = "alloc")]
pub use system::DynSystem;
pub use system::{Storage, System, SystemInner};

/// The README's examples, compiled and run as doc-tests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;

/// The examples of `docs/numerics.md`, compiled and run as doc-tests.
#[cfg(doctest)]
#[doc = include_str!("../docs/numerics.md")]
pub struct NumericsDoctests;
