//! Time integrators: the [`Integrator`] trait and its implementations.
//!
//! An integrator advances positions and velocities by one step `dt` under a [`Force`]. It works
//! on slices ([`Workspace`]), so its code exists once per scalar and dimension, whatever the
//! number of particles; the system that owns the storage lends it the scratch buffers it needs.
//!
//! Every integrator leaves the state exactly as it was when a step fails: new values are
//! computed into scratch, checked (fixed-point overflow, non-finite floats), and only then
//! written back; or, through [`Integrator::step_into`], written into a second copy of the
//! state that the system adopts only when the step succeeds.

mod collisions;
mod contact;
mod forward_euler;
mod guarded;
mod heun;
mod implicit;
mod midpoint;
mod rk4;
mod symplectic_euler;
mod velocity_verlet;

pub use collisions::ParticleCollisions;
pub use contact::{Collide, ProjectionContact, Repeat, Response};
pub use forward_euler::ForwardEuler;
pub use guarded::Guarded;
pub use heun::Heun;
pub use implicit::{BackwardEuler, ImplicitMidpoint, SolveStats, SolverSettings};
pub use midpoint::Midpoint;
pub use rk4::Rk4;
pub use symplectic_euler::SymplecticEuler;
pub use velocity_verlet::VelocityVerlet;

use crate::{Evaluate, Force, Scalar, StepError};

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

/// The state an integrator reads and the buffers it writes the next state into, for systems
/// that keep two copies of the state (`DynSystem` (feature `alloc`)). A step through
/// [`Integrator::step_into`] writes every new position and velocity into `next_position` and
/// `next_velocity` and never writes the current state; the system swaps the two copies when
/// the step succeeds, so a step needs no pass that copies the new state back. All
/// per-particle slices have the same length `n`; `scratch` as in [`Workspace`].
///
/// # Examples
///
/// ```
/// use motes::{ForwardEuler, Gravity, Integrator, NextState};
/// let (x, v, m, w) = ([[1.0_f64]], [[0.0]], [2.0], [0.5]);
/// let (mut nx, mut nv, mut scratch) = ([[0.0]], [[0.0]], [[0.0]]);
/// let next = NextState {
///     position: &x,
///     velocity: &v,
///     mass: &m,
///     inv_mass: &w,
///     inv_mass_components: &[[0.5]],
///     gravity_force: &[],
///     next_position: &mut nx,
///     next_velocity: &mut nv,
///     scratch: &mut scratch,
/// };
/// ForwardEuler.step_into(next, &Gravity::new([-1.0])?, 0.5)?;
/// assert_eq!((nx, nv), ([[1.0]], [[-0.5]])); // v + dt (m g) / m
/// assert_eq!((x, v), ([[1.0]], [[0.0]])); // the current state is not written
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct NextState<'a, S, const D: usize> {
    /// Current positions (read only).
    pub position: &'a [[S; D]],
    /// Current velocities (read only).
    pub velocity: &'a [[S; D]],
    /// Masses (zero for pinned particles).
    pub mass: &'a [S],
    /// Inverse masses (zero for pinned particles).
    pub inv_mass: &'a [S],
    /// The same inverse masses, each repeated for the particle's `D` components (for
    /// [`Evaluate::fused_euler`](crate::Evaluate::fused_euler)).
    pub inv_mass_components: &'a [[S; D]],
    /// Every particle's `m g` for the gravity term of a force's fused step (see
    /// [`EulerStep::gravity_force`](crate::EulerStep::gravity_force)), or empty.
    pub gravity_force: &'a [[S; D]],
    /// Receives the new positions; its contents on entry are unspecified.
    pub next_position: &'a mut [[S; D]],
    /// Receives the new velocities; its contents on entry are unspecified.
    pub next_velocity: &'a mut [[S; D]],
    /// Scratch buffers.
    pub scratch: &'a mut [[S; D]],
}

/// What a time-stepping scheme is, whatever scalar and dimension it runs in: its name, and how
/// one step amplifies a damped oscillator (for the stability advisor). Every [`Integrator`]
/// is a `Scheme`, so that generic code names `I::NAME` and asks `stable_dt::<I>()` with an
/// `I: Integrator<S, D>` bound alone.
///
/// # Examples
///
/// ```
/// use motes::{ForwardEuler, Scheme};
/// assert_eq!(ForwardEuler::NAME, "forward-euler");
/// // x' = x + h v, v' = v + h (-w2 x - beta v)
/// assert_eq!(ForwardEuler::amplification(0.5, 4.0, 1.0), Some([[1.0, 0.5], [-2.0, 0.5]]));
/// ```
pub trait Scheme {
    /// The scheme's name as used in docs and in the host tool, e.g. `"forward-euler"`.
    const NAME: &'static str;
    /// `true` for A-stable implicit schemes, stable for every `dt` on damped linear systems;
    /// the stability advisor reports no limit for them.
    const UNCONDITIONALLY_STABLE: bool = false;

    /// The matrix `G` of one step `h` on the oscillator `x'' = -w2 x - beta x'`, in `f64`:
    /// `(x', v') = G (x, v)`, rows `[x', v']`. The stability advisor finds where its spectral
    /// radius first exceeds 1. `None`, the default, when the scheme does not describe it: the
    /// advisor then reports 0 (no `dt` known to be stable) unless it is
    /// [`UNCONDITIONALLY_STABLE`](Self::UNCONDITIONALLY_STABLE).
    #[must_use]
    fn amplification(h: f64, w2: f64, beta: f64) -> Option<[[f64; 2]; 2]> {
        let _ = (h, w2, beta);
        None
    }
}

/// The matrix of a linear step `(x, v) -> step(x, v)` on the oscillator, from its columns.
pub(crate) fn matrix_of(step: impl Fn(f64, f64) -> (f64, f64)) -> [[f64; 2]; 2] {
    let ((a, c), (b, d)) = (step(1.0, 0.0), step(0.0, 1.0));
    [[a, b], [c, d]]
}

/// A time-stepping scheme.
///
/// # Examples
///
/// ```
/// use motes::{AnchorSpring, ForwardEuler, Integrator, Particle, System};
/// fn run<I: Integrator<f64, 1>>(mut integrator: I) -> Result<f64, motes::StepError> {
///     let anchors = [AnchorSpring::new(0, [0.0], 1.0, 0.0).unwrap()];
///     let mut sys = System::new([Particle::free([1.0], [0.0], 1.0).unwrap()], anchors).unwrap();
///     for _ in 0..10 {
///         sys.step(&mut integrator, 0.1)?;
///     }
///     Ok(sys.position(0).unwrap()[0])
/// }
/// assert!((run(ForwardEuler)? - 1.0_f64.cos()).abs() < 0.05);
/// # Ok::<(), motes::StepError>(())
/// ```
pub trait Integrator<S: Scalar, const D: usize>: Scheme {
    /// Scratch buffers (each one vector per particle) that a step needs.
    const SCRATCH: usize;

    /// Advances the workspace's state by `dt` under `forces`. The caller (the system) has
    /// checked that `dt` is finite and positive.
    ///
    /// # Errors
    ///
    /// [`StepError::NonFinite`] when a float result is NaN or infinite, [`StepError::Overflow`]
    /// on fixed-point overflow, [`StepError::ScratchTooSmall`] when `scratch` is short, and any
    /// error of the force. On error the state is unchanged.
    fn step<F: Force<S, D> + ?Sized>(&mut self, ws: Workspace<'_, S, D>, forces: &F, dt: S) -> Result<(), StepError>;

    /// `true` when [`step_into`](Self::step_into) is the faster way to step a system that keeps
    /// two copies of its state: `DynSystem` (feature `alloc`) then steps through it, and
    /// otherwise in place through [`step`](Self::step). Both give bit-identical results.
    const WRITES_NEXT: bool = false;

    /// Advances the state of `next` by `dt` into its `next_*` buffers, leaving the current
    /// state unwritten. The default copies the current state into the `next_*` buffers and
    /// steps them in place with [`step`](Self::step); schemes with
    /// [`WRITES_NEXT`](Self::WRITES_NEXT) write the new state directly.
    ///
    /// # Errors
    ///
    /// As [`step`](Self::step), and [`StepError::ScratchTooSmall`] when a `next_*` buffer is
    /// shorter than the state. On error the current state is unchanged and the `next_*`
    /// buffers hold unspecified values.
    fn step_into<F: Force<S, D> + ?Sized>(
        &mut self,
        next: NextState<'_, S, D>,
        forces: &F,
        dt: S,
    ) -> Result<(), StepError> {
        let NextState { position, velocity, mass, inv_mass, next_position, next_velocity, scratch, .. } = next;
        let [next_position, next_velocity] = next_buffers(position.len(), next_position, next_velocity)?;
        next_position.iter_mut().zip(position).for_each(|(to, from)| *to = *from);
        next_velocity.iter_mut().zip(velocity).for_each(|(to, from)| *to = *from);
        let ws = Workspace { position: next_position, velocity: next_velocity, mass, inv_mass, scratch };
        self.step(ws, forces, dt)
    }

    /// What the last successful step's solve took, for schemes that solve (the implicit ones);
    /// `None`, the default, for the others.
    fn solve_stats(&self) -> Option<SolveStats> {
        None
    }
}

/// The first `n` vectors of both `next_*` buffers, or [`StepError::ScratchTooSmall`] (the two
/// buffers counted as scratch buffers) when one is shorter.
pub(crate) fn next_buffers<'s, S, const D: usize>(
    n: usize,
    next_position: &'s mut [[S; D]],
    next_velocity: &'s mut [[S; D]],
) -> Result<[&'s mut [[S; D]]; 2], StepError> {
    let available = usize::from(next_position.len() >= n) + usize::from(next_velocity.len() >= n);
    let short = StepError::ScratchTooSmall { needed: 2, available };
    let x = next_position.get_mut(..n).ok_or(short)?;
    let v = next_velocity.get_mut(..n).ok_or(short)?;
    Ok([x, v])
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

/// Evaluates `forces` at (`x`, `v`) into `f` (overwritten, [`Evaluate::assign`](crate::Evaluate::assign)).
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
    crate::vector::half(h).ok_or(StepError::Overflow { particle: None })
}

/// Checks that a new state (`nx`, `nv`) is finite everywhere.
pub(crate) fn check_finite<S: Scalar, const D: usize>(nx: &[[S; D]], nv: &[[S; D]]) -> Result<(), StepError> {
    use crate::vector::{all_finite, is_finite};
    if all_finite(nx.as_flattened()) & all_finite(nv.as_flattened()) {
        return Ok(());
    }
    let particle = nx.iter().zip(nv).position(|(x, v)| !is_finite(x) || !is_finite(v)).unwrap_or(0);
    Err(StepError::NonFinite { particle })
}

/// Writes the new state (`nx`, `nv`) after checking that it is finite everywhere; on error
/// nothing is written.
pub(crate) fn commit<S: Scalar, const D: usize>(
    position: &mut [[S; D]],
    velocity: &mut [[S; D]],
    nx: &[[S; D]],
    nv: &[[S; D]],
) -> Result<(), StepError> {
    check_finite(nx, nv)?;
    let (flat_x, flat_v) = (nx.as_flattened(), nv.as_flattened());
    let state = position.as_flattened_mut().iter_mut().zip(velocity.as_flattened_mut());
    for ((x, v), (nx, nv)) in state.zip(flat_x.iter().zip(flat_v)) {
        *x = *nx;
        *v = *nv;
    }
    Ok(())
}

pub(crate) use crate::kernel::{kick, kick_flagged};
pub(crate) use crate::vector::overflow;
