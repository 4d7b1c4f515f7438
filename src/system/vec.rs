//! A system of runtime size, backed by `Vec` (feature `alloc`).

use alloc::vec::Vec;

use core::marker::PhantomData;

use super::SystemInner;
use super::sealed::Buffers;
use crate::aligned::LineAligned;
use crate::integrate::{Integrator, NextState, Workspace};
use crate::particle::{at_index, check_state, inverse_mass};
use crate::state::VecStorage;
use crate::{ConfigError, Force, Kernel, Particle, Pointwise, Scalar, State, StepError};

/// `n` particles in `D` dimensions, `n` chosen at run time: the same kernels and methods as
/// [`System`](crate::System), with `Vec` storage. Scratch memory grows on the first step with an
/// integrator that needs more (or in [`reserve`](Self::reserve)); later steps allocate nothing.
///
/// The Euler schemes ([`Integrator::WRITES_NEXT`]) step a `DynSystem` through
/// [`Integrator::step_into`]: the system keeps a second copy of its positions and velocities,
/// the step writes the new state there, computed together with the force where the force has
/// a fused step ([`Evaluate::fused_euler`](crate::Evaluate::fused_euler), e.g. [`GridSprings`](crate::GridSprings)) and
/// otherwise block by block while the forces are in cache ([`Evaluate::assign_blocks`](crate::Evaluate::assign_blocks)), and the
/// two copies are swapped, so that no pass copies the new state back. That costs 3 `D`-vectors
/// per particle more than a [`System`](crate::System) (the second copy and the inverse masses
/// per component); the results are bit for bit those of `System`'s in-place step.
///
/// # Examples
///
/// ```
/// use motes::{DynSystem, ForwardEuler, Gravity, Particle};
/// let particles = (0..3).map(|i| Particle::free([f64::from(i), 0.0], [0.0; 2], 1.0));
/// let particles: Result<Vec<_>, _> = particles.collect();
/// let mut sys = DynSystem::new(&particles?, Gravity::new([0.0, -1.0])?)?;
/// sys.step(&mut ForwardEuler, 1.0)?;
/// assert_eq!(sys.velocity(2), Some([0.0, -1.0]));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub type DynSystem<S, F, const D: usize> = SystemInner<S, F, D, VecStorage<S, D>>;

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
        let storage = VecStorage {
            position: particles.iter().map(|p| p.position).collect(),
            velocity: particles.iter().map(|p| p.velocity).collect(),
            mass: particles.iter().map(|p| p.mass).collect(),
            inv_mass_components: inv_mass.iter().map(|&w| [w; D]).collect(),
            inv_mass: LineAligned::new(&inv_mass),
            gravity_force: LineAligned::new(&[]),
            gravity_for: None,
            scratch: LineAligned::new(&[]),
            next_position: LineAligned::new(&[]),
            next_velocity: LineAligned::new(&[]),
        };
        Ok(Self { storage, forces, scalar: PhantomData })
    }

    /// Allocates now the memory that steps with integrator `I` need (scratch buffers, and the
    /// second copy of the state for [`WRITES_NEXT`](Integrator::WRITES_NEXT) integrators), so
    /// that no step allocates; otherwise the first step allocates it.
    ///
    /// # Examples
    ///
    /// ```
    /// use motes::{DynSystem, ForwardEuler, Gravity, Particle};
    /// let mut sys = DynSystem::new(&[Particle::free([0.0_f32], [0.0], 1.0)?], Gravity::new([-1.0])?)?;
    /// sys.reserve::<ForwardEuler>();
    /// sys.step(&mut ForwardEuler, 0.5)?; // allocates nothing
    /// assert_eq!(sys.velocity(0), Some([-0.5]));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn reserve<I: Integrator<S, D>>(&mut self) {
        self.storage.reserve::<I>();
    }
}

impl<F: Force<f64, D>, const D: usize> DynSystem<f64, F, D> {
    /// The largest stable `dt` of integrator `I` for the system linearised at its current state,
    /// computed from the integrator's own step rather than bounded: the host-side, tight
    /// counterpart of [`stable_dt`](Self::stable_dt) (which is cheap, allocation-free and
    /// conservative). The step matrix `G(h)` of the linearised system (forces replaced by
    /// their Jacobian products, [`Force::jacobian_product`]; pinned particles are not degrees
    /// of freedom) is built column by column by stepping `I` itself, its spectral radius is
    /// found by repeated squaring (`||G^(2^48)||^(2^-48)`, which also handles complex and
    /// repeated eigenvalues), and `h` is bracketed upwards from the cheap bound by factors of
    /// 1.25 and bisected to where the radius first exceeds `1 + 1e-12`, then moved back to
    /// where it is 1 (by the radius's slope) and one part in 1e9 further. `f64::INFINITY` for unconditionally stable schemes and when
    /// no limit is found below `1e6` times the cheap bound.
    ///
    /// Exact for linear forces (zero-rest-length springs, anchors, drag, gravity); for springs
    /// with rest length it is the limit of the Jacobian the implicit solvers use (a compressed
    /// spring's transverse stiffness clamped at zero, axial damping's position derivative
    /// left out), at the current state. It assumes, as for the classic schemes, that the
    /// stable `dt` form one interval from 0. Cost: `2 n D` steps and about 48 products of
    /// dense `2 n D` square matrices per bisection point, with `n` the free particles; memory
    /// two such matrices (`2 (2 n D)^2` doubles): for small and medium systems on a host.
    ///
    /// # Examples
    ///
    /// ```
    /// use motes::{AnchorSpring, DynSystem, ForwardEuler, Particle, Spring};
    /// // two masses, one anchored, damping only on the anchor: not proportional
    /// let particles = [Particle::free([0.0], [0.0], 1.0)?, Particle::free([1.0], [0.0], 2.0)?];
    /// let forces = ([AnchorSpring::new(0, [0.0], 10.0, 1.0)?], [Spring::new(0, 1, 5.0)?]);
    /// let sys = DynSystem::new(&particles, forces)?;
    /// let (cheap, exact) = (sys.stable_dt::<ForwardEuler>()?, sys.stable_dt_exact::<ForwardEuler>()?);
    /// assert!(cheap <= exact);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    ///
    /// # Errors
    ///
    /// As [`stability_bounds`](Self::stability_bounds), and any error of a step of the
    /// linearised system (a force without the particle it refers to).
    pub fn stable_dt_exact<I: Integrator<f64, D> + Default>(&self) -> Result<f64, StepError> {
        if I::UNCONDITIONALLY_STABLE {
            return Ok(f64::INFINITY);
        }
        let cheap = self.stable_dt::<I>()?;
        let linear = crate::exact::Linearised {
            forces: &self.forces,
            position: &self.storage.position,
            velocity: &self.storage.velocity,
            mass: &self.storage.mass,
        };
        let free: Vec<usize> = (0..self.len()).filter(|&i| !self.is_pinned(i)).collect();
        let particles: Vec<Particle<f64, D>> = (0..self.len())
            .map(|i| match self.mass(i) {
                Some(m) => Particle::free([0.0; D], [0.0; D], m),
                None => Particle::pinned([0.0; D], [0.0; D]),
            })
            .collect::<Result<_, _>>()
            .map_err(|_| StepError::ParticleOutOfRange { particle: 0 })?;
        let mut probe =
            DynSystem::new(&particles, linear).map_err(|_| StepError::ParticleOutOfRange { particle: 0 })?;
        let n = 2 * D * free.len();
        let mut g = alloc::vec![0.0; n * n];
        let mut scratch = alloc::vec![0.0; n * n];
        let mut integrator = I::default();
        let mut radius = |h: f64| -> Result<f64, StepError> {
            for column in 0..n {
                // unknowns: positions of the free particles, then their velocities
                let (dof, velocity) = (column % (n / 2), column >= n / 2);
                let unit_particle = free.get(dof / D).copied();
                for (i, (x, v)) in probe.storage.position.iter_mut().zip(probe.storage.velocity.iter_mut()).enumerate()
                {
                    let mut unit = [0.0; D];
                    if unit_particle == Some(i)
                        && let Some(c) = unit.get_mut(dof % D)
                    {
                        *c = 1.0;
                    }
                    (*x, *v) = if velocity { ([0.0; D], unit) } else { (unit, [0.0; D]) };
                }
                probe.step(&mut integrator, h)?;
                for (k, &i) in free.iter().enumerate() {
                    let (Some(x), Some(v)) = (probe.storage.position.get(i), probe.storage.velocity.get(i)) else {
                        continue;
                    };
                    for (c, (xc, vc)) in x.iter().zip(v).enumerate() {
                        let row = k * D + c;
                        if let Some(e) = g.get_mut(row * n + column) {
                            *e = *xc;
                        }
                        if let Some(e) = g.get_mut((n / 2 + row) * n + column) {
                            *e = *vc;
                        }
                    }
                }
            }
            Ok(crate::exact::spectral_radius(&mut g, &mut scratch, n))
        };
        crate::exact::limit(cheap, &mut radius)
    }
}

impl<S: Scalar, const D: usize> VecStorage<S, D> {
    /// Allocates what steps with `I` need: its scratch buffers, and the second copy of the
    /// state when it [`WRITES_NEXT`](Integrator::WRITES_NEXT).
    fn reserve<I: Integrator<S, D>>(&mut self) {
        let n = self.position.len();
        if I::WRITES_NEXT && (self.next_position.len() < n || self.next_velocity.len() < n) {
            self.next_position.resize(n, [S::ZERO; D]);
            self.next_velocity.resize(n, [S::ZERO; D]);
        }
        let needed = I::SCRATCH.saturating_mul(n);
        if self.scratch.len() < needed {
            self.scratch.resize(needed, [S::ZERO; D]);
        }
    }

    /// Brings `gravity_force` up to date with the terms of the force's speed path (the lattice
    /// followed by gravity or drag; `g = 0` without gravity): recomputed when `g` changed, as
    /// [`Gravity`](crate::Gravity) computes each `m g`; left empty (`gravity_for` `None`,
    /// so the step is not fused) when a product overflows.
    fn update_gravity_force<F: Force<S, D>>(&mut self, forces: &F) {
        let g = match forces.kernel() {
            Kernel::Grid(_, then) if then != Pointwise::NONE => then.gravity_vector().unwrap_or([S::ZERO; D]),
            _ => return,
        };
        // compared bit for bit (0 and -0 give products of different signs)
        let key = g.map(|c| c.to_f64().to_bits());
        if self.gravity_for == Some(key) {
            return;
        }
        self.gravity_for = None;
        let products: Option<Vec<[S; D]>> = self.mass.iter().map(|&m| crate::vector::scale(m, g)).collect();
        if let Some(products) = products {
            self.gravity_force = LineAligned::new(&products);
            self.gravity_for = Some(key);
        }
    }
}

impl<S: Scalar, const D: usize> Buffers<S, D> for VecStorage<S, D> {
    type Row = Vec<S>;

    fn state(&self) -> State<'_, S, D> {
        State { position: &self.position, velocity: &self.velocity, mass: &self.mass }
    }

    fn inv_mass(&self) -> &[S] {
        &self.inv_mass
    }

    fn position_velocity_mut(&mut self) -> (&mut [[S; D]], &mut [[S; D]]) {
        (&mut self.position, &mut self.velocity)
    }

    fn row_buffer(&self) -> Vec<S> {
        alloc::vec![S::ZERO; self.position.len()]
    }

    fn step<F: Force<S, D>, I: Integrator<S, D>>(
        &mut self,
        forces: &F,
        integrator: &mut I,
        dt: S,
    ) -> Result<(), StepError> {
        self.reserve::<I>();
        if !I::WRITES_NEXT {
            let ws = Workspace {
                position: &mut self.position,
                velocity: &mut self.velocity,
                mass: &self.mass,
                inv_mass: &self.inv_mass,
                scratch: &mut self.scratch,
            };
            return integrator.step(ws, forces, dt);
        }
        self.update_gravity_force(forces);
        let next = NextState {
            position: &self.position,
            velocity: &self.velocity,
            mass: &self.mass,
            inv_mass: &self.inv_mass,
            inv_mass_components: &self.inv_mass_components,
            gravity_force: if self.gravity_for.is_some() { &self.gravity_force } else { &[] },
            next_position: &mut self.next_position,
            next_velocity: &mut self.next_velocity,
            scratch: &mut self.scratch,
        };
        integrator.step_into(next, forces, dt)?;
        core::mem::swap(&mut self.position, &mut self.next_position);
        core::mem::swap(&mut self.velocity, &mut self.next_velocity);
        Ok(())
    }
}
