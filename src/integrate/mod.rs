//! Time integrators: the [`Integrator`] trait and its implementations.
//!
//! An integrator advances positions and velocities by one step `dt` under a [`Force`]. It works
//! on slices ([`Workspace`]), so its code exists once per scalar and dimension, whatever the
//! number of particles; the system that owns the storage lends it the scratch buffers it needs.
//!
//! Every integrator leaves the state exactly as it was when a step fails: new values are
//! computed into scratch, checked (fixed-point overflow, non-finite floats), and only then
//! written back.

mod forward_euler;
mod guarded;
mod heun;
mod implicit;
mod midpoint;
mod rk4;
mod symplectic_euler;
mod velocity_verlet;

pub use forward_euler::ForwardEuler;
pub use guarded::Guarded;
pub use heun::Heun;
pub use implicit::{BackwardEuler, ImplicitMidpoint, SolverSettings};
pub use midpoint::Midpoint;
pub use rk4::Rk4;
pub use symplectic_euler::SymplecticEuler;
pub use velocity_verlet::VelocityVerlet;

use crate::{Force, Scalar, StepError};

/// The mutable state an integrator advances, plus its scratch memory. All per-particle slices
/// have the same length `n`; `scratch` holds at least [`Integrator::SCRATCH`] buffers of `n`
/// vectors each, one after another.
#[derive(Debug)]
pub struct Workspace<'a, S, const D: usize> {
    /// Positions, advanced in place.
    pub position: &'a mut [[S; D]],
    /// Velocities, advanced in place.
    pub velocity: &'a mut [[S; D]],
    /// Masses (zero for pinned particles).
    pub mass: &'a [S],
    /// Inverse masses (zero for pinned particles, which therefore keep their velocity).
    pub inv_mass: &'a [S],
    /// Scratch buffers.
    pub scratch: &'a mut [[S; D]],
}

/// A time-stepping scheme.
///
/// # Examples
///
/// ```
/// use mote::{AnchorSpring, ForwardEuler, Integrator, Particle, System};
/// fn run<I: Integrator<f64, 1>>(mut integrator: I) -> Result<f64, mote::StepError> {
///     let anchors = [AnchorSpring::new(0, [0.0], 1.0, 0.0).unwrap()];
///     let mut sys = System::new([Particle::free([1.0], [0.0], 1.0).unwrap()], anchors).unwrap();
///     for _ in 0..10 {
///         sys.step(&mut integrator, 0.1)?;
///     }
///     Ok(sys.position(0).unwrap()[0])
/// }
/// assert!((run(ForwardEuler)? - 1.0_f64.cos()).abs() < 0.05);
/// # Ok::<(), mote::StepError>(())
/// ```
pub trait Integrator<S: Scalar, const D: usize> {
    /// The scheme's name as used in docs and in the host tool, e.g. `"forward-euler"`.
    const NAME: &'static str;
    /// Scratch buffers (each one vector per particle) that a step needs.
    const SCRATCH: usize;
    /// `true` for A-stable implicit schemes, stable for every `dt` on damped linear systems;
    /// the stability advisor reports no limit for them.
    const UNCONDITIONALLY_STABLE: bool = false;

    /// Advances the workspace's state by `dt` under `forces`. The caller (the system) has
    /// checked that `dt` is finite and positive.
    ///
    /// # Errors
    ///
    /// [`StepError::NonFinite`] when a float result is NaN or infinite, [`StepError::Overflow`]
    /// on fixed-point overflow, [`StepError::ScratchTooSmall`] when `scratch` is short, and any
    /// error of the force. On error the state is unchanged.
    fn step<F: Force<S, D> + ?Sized>(&mut self, ws: Workspace<'_, S, D>, forces: &F, dt: S) -> Result<(), StepError>;
}

/// Splits the first `count` buffers of `n` vectors off `scratch`.
pub(crate) fn buffers<'s, S, const D: usize, const COUNT: usize>(
    scratch: &'s mut [[S; D]],
    n: usize,
) -> Result<[&'s mut [[S; D]]; COUNT], StepError> {
    let available = scratch.len().checked_div(n).unwrap_or(COUNT);
    let short = StepError::ScratchTooSmall { needed: COUNT, available };
    let mut rest = scratch;
    let mut out: [&'s mut [[S; D]]; COUNT] = core::array::from_fn(|_| -> &'s mut [[S; D]] { &mut [] });
    for slot in &mut out {
        let (head, tail) = rest.split_at_mut_checked(n).ok_or(short)?;
        *slot = head;
        rest = tail;
    }
    Ok(out)
}

/// Evaluates `forces` at (`x`, `v`) into `f` (overwritten, [`Force::assign`]).
#[inline]
pub(crate) fn evaluate<S: Scalar, const D: usize, F: Force<S, D> + ?Sized>(
    forces: &F,
    position: &[[S; D]],
    velocity: &[[S; D]],
    mass: &[S],
    f: &mut [[S; D]],
) -> Result<(), StepError> {
    forces.assign(&crate::State { position, velocity, mass }, f)
}

/// `x + h v`, the building block of every stage; `None` on fixed-point overflow.
#[inline(always)]
pub(crate) fn axpy<S: Scalar, const D: usize>(x: [S; D], h: S, v: [S; D]) -> Option<[S; D]> {
    crate::vector::add_scaled(x, h, v)
}

/// `h / 2`.
#[inline(always)]
pub(crate) fn halve<S: Scalar>(h: S) -> Result<S, StepError> {
    crate::force::half(h).ok_or(StepError::Overflow { particle: None })
}

/// Writes the new state (`nx`, `nv`) after checking that it is finite everywhere; on error
/// nothing is written.
pub(crate) fn commit<S: Scalar, const D: usize>(
    position: &mut [[S; D]],
    velocity: &mut [[S; D]],
    nx: &[[S; D]],
    nv: &[[S; D]],
) -> Result<(), StepError> {
    use crate::vector::{all_finite, is_finite};
    let (flat_x, flat_v) = (nx.as_flattened(), nv.as_flattened());
    if !(all_finite(flat_x) & all_finite(flat_v)) {
        let particle = nx.iter().zip(nv).position(|(x, v)| !is_finite(x) || !is_finite(v)).unwrap_or(0);
        return Err(StepError::NonFinite { particle });
    }
    let state = position.as_flattened_mut().iter_mut().zip(velocity.as_flattened_mut());
    for ((x, v), (nx, nv)) in state.zip(flat_x.iter().zip(flat_v)) {
        *x = *nx;
        *v = *nv;
    }
    Ok(())
}

/// The overflow error of particle `i`.
#[inline(always)]
pub(crate) const fn overflow(i: usize) -> StepError {
    StepError::Overflow { particle: Some(i) }
}
