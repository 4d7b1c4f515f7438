//! A system of runtime size, backed by `Vec` (feature `alloc`).

use alloc::vec::Vec;

use crate::aligned::LineAligned;
use crate::diagnostics::Diagnostics;
use crate::integrate::{Integrator, NextState, Workspace};
use crate::particle::{at_index, check_state, inverse_mass};
use crate::system::{check_dt, system_api};
use crate::{AdvanceError, ConfigError, Force, Particle, Scalar, State, StepError};

/// `n` particles in `D` dimensions, `n` chosen at run time: the same kernels and methods as
/// [`System`](crate::System), with `Vec` storage. Scratch memory grows on the first step with an
/// integrator that needs more (or in [`reserve`](Self::reserve)); later steps allocate nothing.
///
/// The Euler schemes ([`Integrator::WRITES_NEXT`]) step a `DynSystem` through
/// [`Integrator::step_into`]: the system keeps a second copy of its positions and velocities,
/// the step writes the new state there, computed together with the force where the force has
/// a fused step ([`Force::fused_euler`], e.g. [`GridSprings`](crate::GridSprings)) and
/// otherwise block by block while the forces are in cache ([`Force::assign_blocks`]), and the
/// two copies are swapped, so that no pass copies the new state back. That costs 3 `D`-vectors
/// per particle more than a [`System`](crate::System) (the second copy and the inverse masses
/// per component); the results are bit for bit those of `System`'s in-place step.
///
/// # Examples
///
/// ```
/// use mote::{DynSystem, ForwardEuler, Gravity, Particle};
/// let particles = (0..3).map(|i| Particle::free([f64::from(i), 0.0], [0.0; 2], 1.0));
/// let particles: Result<Vec<_>, _> = particles.collect();
/// let mut sys = DynSystem::new(&particles?, Gravity::new([0.0, -1.0])?)?;
/// sys.step(&mut ForwardEuler, 1.0)?;
/// assert_eq!(sys.velocity(2), Some([0.0, -1.0]));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug)]
pub struct DynSystem<S, F, const D: usize> {
    position: LineAligned<[S; D]>,
    velocity: LineAligned<[S; D]>,
    mass: LineAligned<S>,
    inv_mass: LineAligned<S>,
    /// `inv_mass`, each repeated `D` times (for [`Force::fused_euler`]).
    inv_mass_components: LineAligned<[S; D]>,
    forces: F,
    scratch: LineAligned<[S; D]>,
    /// The second copy of the state, which integrators with
    /// [`WRITES_NEXT`](Integrator::WRITES_NEXT) write into (allocated on their first step);
    /// swapped with the state when a step succeeds.
    next_position: LineAligned<[S; D]>,
    next_velocity: LineAligned<[S; D]>,
}

impl<S: Scalar, F: Force<S, D>, const D: usize> DynSystem<S, F, D> {
    /// Builds a system, validating as [`System::new`](crate::System::new) does.
    ///
    /// # Errors
    ///
    /// As [`System::new`](crate::System::new).
    pub fn new(particles: &[Particle<S, D>], forces: F) -> Result<Self, ConfigError> {
        const { assert!(D >= 1, "a system needs at least one dimension") };
        let mut inv_mass = Vec::with_capacity(particles.len());
        for (i, p) in particles.iter().enumerate() {
            check_state(&p.position, &p.velocity).map_err(|e| at_index(e, i))?;
            inv_mass.push(inverse_mass(p.mass, i)?);
        }
        forces.validate(particles.len())?;
        Ok(Self {
            position: particles.iter().map(|p| p.position).collect(),
            velocity: particles.iter().map(|p| p.velocity).collect(),
            mass: particles.iter().map(|p| p.mass).collect(),
            inv_mass_components: inv_mass.iter().map(|&w| [w; D]).collect(),
            inv_mass: LineAligned::new(&inv_mass),
            forces,
            scratch: LineAligned::new(&[]),
            next_position: LineAligned::new(&[]),
            next_velocity: LineAligned::new(&[]),
        })
    }

    /// Advances the state by one step `dt`.
    ///
    /// # Errors
    ///
    /// As [`System::step`](crate::System::step); the state is unchanged on error.
    pub fn step<I: Integrator<S, D>>(&mut self, integrator: &mut I, dt: S) -> Result<(), StepError> {
        check_dt(dt)?;
        if !I::WRITES_NEXT {
            let (ws, forces) = self.workspace(I::SCRATCH);
            return integrator.step(ws, forces, dt);
        }
        self.reserve::<I>();
        let next = NextState {
            position: &self.position,
            velocity: &self.velocity,
            mass: &self.mass,
            inv_mass: &self.inv_mass,
            inv_mass_components: &self.inv_mass_components,
            next_position: &mut self.next_position,
            next_velocity: &mut self.next_velocity,
            scratch: &mut self.scratch,
        };
        integrator.step_into(next, &self.forces, dt)?;
        core::mem::swap(&mut self.position, &mut self.next_position);
        core::mem::swap(&mut self.velocity, &mut self.next_velocity);
        Ok(())
    }

    /// The state and at least `buffers` scratch buffers (grown here when short), and the forces.
    /// One scalar per particle for [`stability_bounds`](Self::stability_bounds).
    fn row_buffer(&self) -> Vec<S> {
        alloc::vec![S::ZERO; self.position.len()]
    }

    fn workspace(&mut self, buffers: usize) -> (Workspace<'_, S, D>, &F) {
        self.grow_scratch(buffers);
        let ws = Workspace {
            position: &mut self.position,
            velocity: &mut self.velocity,
            mass: &self.mass,
            inv_mass: &self.inv_mass,
            scratch: &mut self.scratch,
        };
        (ws, &self.forces)
    }

    /// Allocates now the memory that steps with integrator `I` need (scratch buffers, and the
    /// second copy of the state for [`WRITES_NEXT`](Integrator::WRITES_NEXT) integrators), so
    /// that no step allocates; otherwise the first step allocates it.
    ///
    /// # Examples
    ///
    /// ```
    /// use mote::{DynSystem, ForwardEuler, Gravity, Particle};
    /// let mut sys = DynSystem::new(&[Particle::free([0.0_f32], [0.0], 1.0)?], Gravity::new([-1.0])?)?;
    /// sys.reserve::<ForwardEuler>();
    /// sys.step(&mut ForwardEuler, 0.5)?; // allocates nothing
    /// assert_eq!(sys.velocity(0), Some([-0.5]));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn reserve<I: Integrator<S, D>>(&mut self) {
        let n = self.position.len();
        if I::WRITES_NEXT && (self.next_position.len() < n || self.next_velocity.len() < n) {
            self.next_position.resize(n, [S::ZERO; D]);
            self.next_velocity.resize(n, [S::ZERO; D]);
        }
        self.grow_scratch(I::SCRATCH);
    }

    /// Grows the scratch memory to at least `buffers` buffers.
    fn grow_scratch(&mut self, buffers: usize) {
        let needed = buffers.saturating_mul(self.position.len());
        if self.scratch.len() < needed {
            self.scratch.resize(needed, [S::ZERO; D]);
        }
    }

    system_api!();
}
