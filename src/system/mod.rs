//! Systems of particles: one type, [`SystemInner`], over its storage, with two names:
//! [`System`] (fixed arrays, [`ArrayStorage`](crate::ArrayStorage)) and, with `alloc`,
//! `DynSystem` (vectors, `VecStorage`). The methods here are written once for both; each
//! storage adds its own construction and step (`array.rs`, `vec.rs`).

mod array;
#[cfg(feature = "alloc")]
mod vec;

use core::marker::PhantomData;

pub use array::System;
#[cfg(feature = "alloc")]
pub use vec::DynSystem;

use crate::diagnostics::Diagnostics;
use crate::integrate::Integrator;
use crate::particle::{at_index, check_state};
use crate::{AdvanceError, ConfigError, Force, Scalar, State, StepError};

pub(crate) mod sealed {
    use crate::{Force, Integrator, Scalar, State, StepError};

    /// What a system needs of its storage. Public in a private module, so that it cannot be
    /// named or implemented outside the crate: the storages stay the two of the crate.
    pub trait Buffers<S: Scalar, const D: usize> {
        /// One scalar per particle, for the stability advisor's row sums.
        type Row: AsMut<[S]>;

        /// Positions, velocities and masses.
        fn state(&self) -> State<'_, S, D>;

        /// The inverse masses (zero for pinned particles).
        fn inv_mass(&self) -> &[S];

        /// Positions and velocities, mutably.
        fn position_velocity_mut(&mut self) -> (&mut [[S; D]], &mut [[S; D]]);

        /// A zeroed [`Row`](Self::Row).
        fn row_buffer(&self) -> Self::Row;

        /// One step of `integrator` with the forces `forces`, `dt` already checked; on error
        /// the state is as before.
        fn step<F: Force<S, D>, I: Integrator<S, D>>(
            &mut self,
            forces: &F,
            integrator: &mut I,
            dt: S,
        ) -> Result<(), StepError>;
    }
}

/// The storage of a [`SystemInner`]: [`ArrayStorage`](crate::ArrayStorage) (fixed arrays, for
/// [`System`]) or, with `alloc`, `VecStorage` (vectors, for `DynSystem`).
/// Sealed: no other type implements it.
pub trait Storage<S: Scalar, const D: usize>: sealed::Buffers<S, D> {}

impl<S: Scalar, const D: usize, B: sealed::Buffers<S, D>> Storage<S, D> for B {}

/// A system of particles in `D` dimensions acted on by the force `F`, its state kept in the
/// storage `B`. Use it through its names: [`System`] (`N` particles in fixed arrays) and
/// `DynSystem` (feature `alloc`: a number of particles chosen at run time, in vectors); the
/// methods below are those of both.
///
/// # Examples
///
/// ```
/// use motes::{ForwardEuler, Gravity, Particle, System};
/// let mut sys = System::new([Particle::free([0.0_f32, 1.0], [1.0, 0.0], 2.0)?], Gravity::new([0.0, -9.75])?)?;
/// sys.step(&mut ForwardEuler, 0.5)?;
/// assert_eq!(sys.position(0), Some([0.5, 1.0]));
/// assert_eq!(sys.velocity(0), Some([1.0, -4.875]));
/// assert_eq!(sys.momentum()?, [2.0, -9.75]);
/// # Ok::<(), motes::Error>(())
/// ```
#[derive(Clone, Debug)]
pub struct SystemInner<S, F, const D: usize, B> {
    pub(crate) storage: B,
    pub(crate) forces: F,
    pub(crate) scalar: PhantomData<S>,
}

impl<S: Scalar, F: Force<S, D>, const D: usize, B: Storage<S, D>> SystemInner<S, F, D, B> {
    /// Number of particles.
    #[must_use]
    pub fn len(&self) -> usize {
        self.storage.state().position.len()
    }

    /// `true` when the system has no particles.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.storage.state().position.is_empty()
    }

    /// All positions.
    #[must_use]
    pub fn positions(&self) -> &[[S; D]] {
        self.storage.state().position
    }

    /// All velocities.
    #[must_use]
    pub fn velocities(&self) -> &[[S; D]] {
        self.storage.state().velocity
    }

    /// Position of particle `i`, `None` if out of range.
    #[must_use]
    pub fn position(&self, i: usize) -> Option<[S; D]> {
        self.storage.state().position.get(i).copied()
    }

    /// Velocity of particle `i`, `None` if out of range.
    #[must_use]
    pub fn velocity(&self, i: usize) -> Option<[S; D]> {
        self.storage.state().velocity.get(i).copied()
    }

    /// Mass of particle `i`: `None` if out of range or pinned.
    #[must_use]
    pub fn mass(&self, i: usize) -> Option<S> {
        self.storage.state().mass.get(i).copied().filter(|m| *m != S::ZERO)
    }

    /// `true` if particle `i` exists and is pinned.
    #[must_use]
    pub fn is_pinned(&self, i: usize) -> bool {
        self.storage.state().mass.get(i).is_some_and(|m| *m == S::ZERO)
    }

    /// Moves particle `i` (normally a pinned one, for prescribed motion) between steps.
    ///
    /// # Errors
    ///
    /// [`ConfigError::ParticleOutOfRange`] or [`ConfigError::InvalidParameter`] for a
    /// non-finite coordinate; nothing changes then.
    pub fn set_position(&mut self, i: usize, position: [S; D]) -> Result<(), ConfigError> {
        self.set_state(i, Some(position), None)
    }

    /// Sets the velocity of particle `i`.
    ///
    /// # Errors
    ///
    /// As [`set_position`](Self::set_position).
    pub fn set_velocity(&mut self, i: usize, velocity: [S; D]) -> Result<(), ConfigError> {
        self.set_state(i, None, Some(velocity))
    }

    /// Sets particle `i`'s position, velocity or both, after checking the pair they make with
    /// what is kept; on error nothing changes.
    fn set_state(&mut self, i: usize, position: Option<[S; D]>, velocity: Option<[S; D]>) -> Result<(), ConfigError> {
        let missing = ConfigError::ParticleOutOfRange { particle: i, len: self.len() };
        let (Some(x), Some(v)) = (position.or(self.position(i)), velocity.or(self.velocity(i))) else {
            return Err(missing);
        };
        check_state(&x, &v).map_err(|e| at_index(e, i))?;
        let (positions, velocities) = self.storage.position_velocity_mut();
        match (positions.get_mut(i), velocities.get_mut(i)) {
            (Some(p), Some(q)) => {
                (*p, *q) = (x, v);
                Ok(())
            }
            _ => Err(missing),
        }
    }

    /// The forces.
    #[must_use]
    pub fn forces(&self) -> &F {
        &self.forces
    }

    /// The forces, mutably (e.g. to move an anchor). Particle indices are not re-validated:
    /// a force changed to refer to a missing particle makes the next step fail with
    /// [`StepError::ParticleOutOfRange`] (state unchanged), never panic.
    pub fn forces_mut(&mut self) -> &mut F {
        &mut self.forces
    }

    /// Replaces the forces after validating them; on error nothing changes.
    ///
    /// # Errors
    ///
    /// The new force's validation error.
    pub fn replace_forces(&mut self, forces: F) -> Result<F, ConfigError> {
        forces.validate(self.len())?;
        Ok(core::mem::replace(&mut self.forces, forces))
    }

    /// Advances the state by one step `dt`.
    ///
    /// For [`System`], `K` must be at least the integrator's [`Integrator::SCRATCH`] (checked
    /// at compile time); `DynSystem` grows its scratch memory on the first step that needs
    /// more, and steps the Euler schemes ([`Integrator::WRITES_NEXT`]) into a second copy of
    /// its state, bit for bit as `System` does.
    ///
    /// # Errors
    ///
    /// [`StepError::InvalidTimeStep`] if `dt` is not finite and positive, or the integrator's
    /// error. On error the state is exactly as before the call.
    pub fn step<I: Integrator<S, D>>(&mut self, integrator: &mut I, dt: S) -> Result<(), StepError> {
        check_dt(dt)?;
        self.storage.step(&self.forces, integrator, dt)
    }

    /// Advances a frame of length `frame` in `substeps` equal sub-steps `frame / substeps`.
    ///
    /// # Errors
    ///
    /// [`AdvanceError`] with the failing sub-step; the state is the one after the last
    /// successful sub-step (each sub-step is atomic). Zero sub-steps, or a frame that is
    /// not finite and positive, fail with [`StepError::InvalidTimeStep`] before any change.
    pub fn advance<I: Integrator<S, D>>(
        &mut self,
        integrator: &mut I,
        frame: S,
        substeps: u32,
    ) -> Result<(), AdvanceError> {
        let dt = substep(frame, substeps).map_err(|error| AdvanceError { completed: 0, error })?;
        for completed in 0..substeps {
            self.step(integrator, dt).map_err(|error| AdvanceError { completed, error })?;
        }
        Ok(())
    }

    /// The state as forces see it.
    #[must_use]
    pub fn state(&self) -> State<'_, S, D> {
        self.storage.state()
    }

    /// Kinetic energy `sum m |v|^2 / 2` of the free particles.
    ///
    /// # Errors
    ///
    /// [`StepError::Overflow`] on fixed-point overflow.
    pub fn kinetic_energy(&self) -> Result<S, StepError> {
        crate::diagnostics::kinetic_energy(self.storage.state().velocity, self.storage.state().mass)
    }

    /// Total potential energy of the system's forces.
    ///
    /// # Errors
    ///
    /// [`StepError::Overflow`] on fixed-point overflow.
    pub fn potential_energy(&self) -> Result<S, StepError> {
        self.forces.potential_energy(&self.state())
    }

    /// Potential energy of any force (e.g. one member of the system's force tuple, to split
    /// spring and gravity potential) at the current state.
    ///
    /// # Errors
    ///
    /// [`StepError::Overflow`] on fixed-point overflow.
    pub fn potential_energy_of<G: Force<S, D> + ?Sized>(&self, force: &G) -> Result<S, StepError> {
        force.potential_energy(&self.state())
    }

    /// Total momentum `sum m v` of the free particles.
    ///
    /// # Errors
    ///
    /// [`StepError::Overflow`] on fixed-point overflow.
    pub fn momentum(&self) -> Result<[S; D], StepError> {
        crate::diagnostics::momentum(self.storage.state().velocity, self.storage.state().mass)
    }

    /// Bounds on the system's modes for the stability advisor, at the current state (springs
    /// with rest length depend on it). Needs one scalar per particle of working memory: on
    /// the stack for [`System`](crate::System) (`N * size_of::<S>()` bytes), on the heap for `DynSystem`.
    ///
    /// # Errors
    ///
    /// [`StepError::Overflow`] on fixed-point overflow.
    pub fn stability_bounds(&self) -> Result<crate::StabilityBounds, StepError> {
        let state = self.state();
        let mut buffer = self.storage.row_buffer();
        let rows: &mut [S] = buffer.as_mut();
        let mut bounds = [0.0_f64; 2];
        for (bound, derivative) in bounds.iter_mut().zip([crate::Derivative::Position, crate::Derivative::Velocity]) {
            rows.fill(S::ZERO);
            self.forces.row_bounds(&state, derivative, rows)?;
            for (row, &w) in rows.iter().zip(self.storage.inv_mass().iter()) {
                *bound = bound.max(row.to_f64() * w.to_f64());
            }
        }
        Ok(crate::StabilityBounds::new(bounds[0], bounds[1], self.forces.damping_profile()))
    }

    /// The largest stable `dt` of integrator `I` for this system, in seconds (see
    /// [`crate::StabilityBounds`]): exact for a single damped mode, conservative for
    /// networks; `f64::INFINITY` for unconditionally stable schemes.
    ///
    /// # Errors
    ///
    /// As [`stability_bounds`](Self::stability_bounds).
    pub fn stable_dt<I: Integrator<S, D>>(&self) -> Result<f64, StepError> {
        Ok(self.stability_bounds()?.stable_dt::<I>())
    }

    /// [`stable_dt`](Self::stable_dt) as a time step of the system's scalar: the largest
    /// value of `S` at most the limit (rounded down, never up), clamped to the largest
    /// representable power of two for a limit beyond the range; never zero when a
    /// positive value of `S` is stable (`S::EPSILON` then for fixed point); `None` when no
    /// positive `dt` is known to be stable or the scheme has no limit (implicit ones).
    ///
    /// # Errors
    ///
    /// As [`stability_bounds`](Self::stability_bounds).
    pub fn stable_dt_as_scalar<I: Integrator<S, D>>(&self) -> Result<Option<S>, StepError> {
        Ok(crate::stability::round_down::<S>(self.stable_dt::<I>()?))
    }

    /// Kinetic, potential and total energy and momentum at once.
    ///
    /// # Errors
    ///
    /// [`StepError::Overflow`] on fixed-point overflow.
    pub fn diagnostics(&self) -> Result<Diagnostics<S, D>, StepError> {
        Diagnostics::new(self.kinetic_energy()?, self.potential_energy()?, self.momentum()?)
    }
}

/// Rejects a time step that is not finite and positive.
pub(crate) fn check_dt<S: Scalar>(dt: S) -> Result<(), StepError> {
    if dt.is_finite() && dt > S::ZERO { Ok(()) } else { Err(StepError::InvalidTimeStep) }
}

/// `frame / substeps`, validated.
pub(crate) fn substep<S: Scalar>(frame: S, substeps: u32) -> Result<S, StepError> {
    check_dt(frame)?;
    let n = S::from_f64(f64::from(substeps)).ok_or(StepError::InvalidTimeStep)?;
    let dt = if substeps == 0 { None } else { frame.checked_div(n) };
    let dt = dt.ok_or(StepError::InvalidTimeStep)?;
    check_dt(dt)?;
    Ok(dt)
}
