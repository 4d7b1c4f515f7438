//! Forces: the [`Force`] trait, the built-in forces, and their composition.
//!
//! A force adds its contribution for every particle into a force buffer. Forces compose: a tuple
//! of forces is a force (up to eight elements), `()` is no force, and a reference to a force is a
//! force, so any combination can act on one system.
//!
//! # Writing your own force
//!
//! ```
//! use motes::{ConfigError, Force, ForwardEuler, Particle, Scalar, State, StepError, System};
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
mod fem;
mod gravity;
mod grid;
mod penalty;
mod spring;
mod zero_length;

pub use anchor::AnchorSpring;
pub use drag::Drag;
pub use fem::{FiniteElements, Material, Model, Simplex, StiffnessCache};
pub use gravity::Gravity;
pub use penalty::PenaltyContact;
pub use spring::Spring;
pub use zero_length::ZeroLengthSpring;

use crate::kernel::{BlockVisitor, EulerStep, Kernel, SpeedPath};
use crate::{ConfigError, Scalar, State, StepError};

/// Which derivative of a force [`Force::row_bounds`] bounds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Derivative {
    /// `df/dx`, the stiffness.
    Position,
    /// `df/dv`, the damping.
    Velocity,
}

/// Something that pushes particles: springs, gravity, drag, or your own.
///
/// The trait holds the physics. Only [`accumulate`](Self::accumulate) is required. The other
/// methods serve validation, energy diagnostics, the implicit integrators (force-Jacobian
/// products) and the stability advisor; their defaults describe a force with no potential, no
/// Jacobian and no stiffness. One optional hook, [`kernel`](Self::kernel), describes a speed
/// path; the integrators evaluate every force through [`Evaluate`], which is derived from it.
///
/// Implementations must not panic: use `get`/`get_mut` rather than indexing, and checked
/// [`Scalar`] arithmetic, returning [`StepError::Overflow`] when it fails.
///
/// # Examples
///
/// Combine built-in forces with a tuple:
///
/// ```
/// use motes::{AnchorSpring, Drag, Force, Gravity, Particle, State};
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

    /// The force's speed path, if it has one: how the kernel layer can evaluate it faster
    /// than by accumulating it into a zeroed buffer, with the same values bit for bit
    /// ([`Kernel`]; evaluated through [`Evaluate`]). The default, [`Kernel::None`], has none.
    /// [`GridSprings`](crate::GridSprings), [`Gravity`] and [`Drag`] describe theirs, and tuples compose them: the
    /// lattice first, then gravity and drag, is one fused pass.
    fn kernel(&self) -> Kernel<'_, S, D> {
        Kernel::None
    }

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

    /// Adds `cx (df/dx) w + cv (df/dv) w` to `out` (the fields of [`JacobianProduct`]): the
    /// force-Jacobian products the implicit integrators need (Baraff and Witkin 1998). Built-in springs make `df/dx` negative
    /// semi-definite (the usual fix: a compressed spring's transverse stiffness is clamped to
    /// zero) and omit the position derivative of axial damping.
    ///
    /// The default adds nothing (a zero Jacobian). The implicit integrators still converge to
    /// the exact implicit solution, since their Newton residual uses [`accumulate`](Self::accumulate);
    /// they only need more iterations, and may report non-convergence for a very stiff force.
    ///
    /// # Errors
    ///
    /// As [`accumulate`](Self::accumulate).
    fn jacobian_product(&self, state: &State<'_, S, D>, product: JacobianProduct<'_, S, D>) -> Result<(), StepError> {
        let _ = (state, product);
        Ok(())
    }

    /// Adds, for every free particle `i`, a bound on row `i` of the block matrix `df/dx`
    /// ([`Derivative::Position`]) or `df/dv` ([`Derivative::Velocity`]): the spectral norm of
    /// the diagonal block plus those of the off-diagonal blocks to other free particles (block
    /// Gershgorin). Divided by the mass, the largest row bounds the stiffest mode; the stability
    /// advisor uses it. The default adds nothing: a force that does not implement it is taken as
    /// non-stiff by the advisor.
    ///
    /// # Errors
    ///
    /// As [`accumulate`](Self::accumulate).
    fn row_bounds(&self, state: &State<'_, S, D>, derivative: Derivative, rows: &mut [S]) -> Result<(), StepError> {
        let _ = (state, derivative, rows);
        Ok(())
    }

    /// How the force's damping relates to its stiffness, for the stability advisor: the range
    /// of damping / stiffness over its stiff elements, and whether it damps without stiffness
    /// (drag). `None`, the default, for a force with neither stiffness nor damping.
    fn damping_profile(&self) -> Option<DampingProfile> {
        None
    }
}

/// A force-Jacobian product to add to, `out += cx (df/dx) w + cv (df/dv) w`: what the implicit
/// integrators ask of a force ([`Force::jacobian_product`]).
///
/// # Examples
///
/// ```
/// use motes::{AnchorSpring, Force, JacobianProduct, State};
/// use motes::fixed::types::I16F16;
/// let spring = AnchorSpring::new(0, [I16F16::ZERO], I16F16::lit("4"), I16F16::lit("0.5"))?;
/// let (x, v, m) = ([[I16F16::ONE]], [[I16F16::ZERO]], [I16F16::ONE]);
/// let (w, mut out) = ([[I16F16::ONE]], [[I16F16::ZERO]]);
/// // df/dx = -k, df/dv = -b: out = 1 * (-4) + 2 * (-0.5)
/// let product = JacobianProduct { cx: I16F16::ONE, cv: I16F16::lit("2"), w: &w, out: &mut out };
/// [spring].jacobian_product(&State { position: &x, velocity: &v, mass: &m }, product)?;
/// assert_eq!(out, [[I16F16::lit("-5")]]);
/// # Ok::<(), motes::Error>(())
/// ```
#[derive(Debug)]
pub struct JacobianProduct<'a, S, const D: usize> {
    /// Coefficient of the position derivative `df/dx`.
    pub cx: S,
    /// Coefficient of the velocity derivative `df/dv`.
    pub cv: S,
    /// The vector the derivatives multiply, one `D`-vector per particle.
    pub w: &'a [[S; D]],
    /// Where the product is added, one `D`-vector per particle.
    pub out: &'a mut [[S; D]],
}

impl<S: Copy, const D: usize> JacobianProduct<'_, S, D> {
    /// The same product, borrowed for a shorter time: to hand it to several forces in turn
    /// (each adds its part to `out`).
    pub fn reborrow(&mut self) -> JacobianProduct<'_, S, D> {
        JacobianProduct { cx: self.cx, cv: self.cv, w: self.w, out: self.out }
    }
}

/// How a force's damping relates to its stiffness ([`Force::damping_profile`]): every mode's
/// damping rate `beta` and squared frequency `w^2` then satisfy
/// `min_ratio w^2 <= beta <= max_ratio w^2` (plus any unpaired damping).
///
/// # Examples
///
/// ```
/// use motes::{AnchorSpring, Drag, DampingProfile, Force};
/// let forces = ([AnchorSpring::new(0, [0.0_f64], 4.0, 0.4)?, AnchorSpring::new(0, [0.0], 1.0, 0.5)?], Drag::new(0.1)?);
/// let p = Force::<f64, 1>::damping_profile(&forces).unwrap();
/// assert_eq!(p, DampingProfile { min_ratio: 0.1, max_ratio: 0.5, unpaired: true });
/// # Ok::<(), motes::ConfigError>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct DampingProfile {
    /// Smallest damping / stiffness of a stiff element (s).
    pub min_ratio: f64,
    /// Largest damping / stiffness of a stiff element (s).
    pub max_ratio: f64,
    /// Some damping comes without stiffness (drag, a damper of zero stiffness).
    pub unpaired: bool,
}

impl DampingProfile {
    /// The profile of one element of stiffness `k` and damping `b`.
    #[must_use]
    pub fn element(k: f64, b: f64) -> Option<Self> {
        if k > 0.0 {
            Some(Self { min_ratio: b / k, max_ratio: b / k, unpaired: false })
        } else if b > 0.0 {
            Some(Self::unpaired())
        } else {
            None
        }
    }

    /// Damping without stiffness.
    #[must_use]
    pub const fn unpaired() -> Self {
        Self { min_ratio: f64::INFINITY, max_ratio: 0.0, unpaired: true }
    }

    /// The profile of two forces acting together.
    #[must_use]
    pub fn merge(a: Option<Self>, b: Option<Self>) -> Option<Self> {
        match (a, b) {
            (Some(a), Some(b)) => Some(Self {
                min_ratio: a.min_ratio.min(b.min_ratio),
                max_ratio: a.max_ratio.max(b.max_ratio),
                unpaired: a.unpaired || b.unpaired,
            }),
            (a, None) => a,
            (None, b) => b,
        }
    }
}

impl<S: Scalar, const D: usize> Force<S, D> for () {
    fn accumulate(&self, _: &State<'_, S, D>, _: &mut [[S; D]]) -> Result<(), StepError> {
        Ok(())
    }
}

/// The evaluations of a force that the integrators use, derived from its
/// [`kernel`](Force::kernel): every [`Force`] has them (a blanket implementation), and each
/// gives the values, bit for bit, of [`accumulate`](Force::accumulate) into a zeroed buffer.
///
/// # Examples
///
/// ```
/// use motes::{Evaluate, Force, Gravity, GridSprings, State};
/// let (x, v, m) = ([[0.0_f32], [1.0], [3.0]], [[0.0]; 3], [1.0, 2.0, 0.0]);
/// let state = State { position: &x, velocity: &v, mass: &m };
/// let forces = (GridSprings::new(1, 3, 1.0)?, Gravity::new([-1.0])?);
/// let (mut assigned, mut accumulated) = ([[9.0]; 3], [[0.0]; 3]); // stale values are overwritten
/// forces.assign(&state, &mut assigned)?;
/// forces.accumulate(&state, &mut accumulated)?;
/// assert_eq!(assigned, accumulated);
/// assert_eq!(assigned, [[1.0 - 1.0], [1.0 - 2.0], [-2.0]]);
/// let mut blocks = Vec::new();
/// forces.assign_blocks(&state, &mut [[0.0]; 3], &mut |r, f| Ok(blocks.push((r, f.to_vec()))))?;
/// assert_eq!(blocks, [(0..3, assigned.to_vec())]);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub trait Evaluate<S: Scalar, const D: usize>: Force<S, D> {
    /// Writes the force for every particle into `force` (same length as the state),
    /// overwriting what it held.
    ///
    /// # Errors
    ///
    /// As [`Force::accumulate`]; `force` may then hold partial values.
    #[inline]
    fn assign(&self, state: &State<'_, S, D>, force: &mut [[S; D]]) -> Result<(), StepError> {
        match self.kernel() {
            Kernel::Grid(grid, then) => grid.assign_then(state, force, &then),
            Kernel::Custom(path) => path.write(state, force),
            _ => {
                force.fill([S::ZERO; D]);
                self.accumulate(state, force)
            }
        }
    }

    /// The forces of [`assign`](Self::assign) handed out block by block while they are in
    /// cache: `visit(range, forces)` is called for consecutive ranges of particles that cover
    /// `0..n` in order (`n` the state's length), each with the final forces of its particles,
    /// stored somewhere in the scratch buffer `force` (`n` vectors long).
    /// `DynSystem` (feature `alloc`)'s Euler steps use each block's forces as soon as they
    /// are computed. A lattice (alone or followed by gravity and drag) visits a few grid rows
    /// at a time; other forces visit one block.
    ///
    /// # Errors
    ///
    /// As [`assign`](Self::assign), and the first error `visit` returns (which ends the
    /// evaluation).
    fn assign_blocks(
        &self,
        state: &State<'_, S, D>,
        force: &mut [[S; D]],
        visit: &mut BlockVisitor<'_, S, D>,
    ) -> Result<(), StepError> {
        match self.kernel() {
            Kernel::Grid(grid, then) => grid.assign_rows(state, force, &then, visit),
            Kernel::Custom(path) => path.write_blocks(state, force, visit),
            _ => {
                self.assign(state, force)?;
                visit(0..force.len(), force)
            }
        }
    }

    /// Computes an Euler step together with the force, in one pass over the state, without
    /// storing the forces. Returns `true` when it wrote every new position and velocity and
    /// every operation succeeded with a finite result: then they are, bit for bit, what the
    /// step computes from [`assign`](Self::assign)'s forces. Returns `false` when the force
    /// has no fused step (a lattice has one, also followed by gravity and drag) or a check
    /// failed or may have failed; the caller then takes the general path, which computes the
    /// same values and the exact error, and must not use what this wrote.
    fn fused_euler(&self, state: &State<'_, S, D>, step: EulerStep<'_, S, D>) -> bool {
        if step.symplectic {
            fused_euler::<S, D, Self, true>(self, state, step)
        } else {
            fused_euler::<S, D, Self, false>(self, state, step)
        }
    }
}

/// [`Evaluate::fused_euler`] for a scheme known at compile time (`step.symplectic` must be
/// `SYMPLECTIC`), as the Euler kernels call it: only that scheme's loops are compiled into
/// their step.
pub(crate) fn fused_euler<S: Scalar, const D: usize, F: Force<S, D> + ?Sized, const SYMPLECTIC: bool>(
    forces: &F,
    state: &State<'_, S, D>,
    step: EulerStep<'_, S, D>,
) -> bool {
    match forces.kernel() {
        Kernel::Grid(grid, then) => grid.fused_step::<D, SYMPLECTIC>(state, step, &then),
        Kernel::Custom(path) => path.euler(state, step),
        _ => false,
    }
}

impl<S: Scalar, const D: usize, F: Force<S, D> + ?Sized> Evaluate<S, D> for F {}

/// Implements `Force` by delegating every method to `$inner` (an expression of `self`).
macro_rules! delegate_force {
    ($self:ident => $inner:expr) => {
        fn validate(&$self, particles: usize) -> Result<(), ConfigError> {
            $inner.validate(particles)
        }
        fn accumulate(&$self, state: &State<'_, S, D>, force: &mut [[S; D]]) -> Result<(), StepError> {
            $inner.accumulate(state, force)
        }
        fn kernel(&$self) -> Kernel<'_, S, D> {
            $inner.kernel()
        }
        fn potential_energy(&$self, state: &State<'_, S, D>) -> Result<S, StepError> {
            $inner.potential_energy(state)
        }
        fn jacobian_product(&$self, state: &State<'_, S, D>, product: JacobianProduct<'_, S, D>) -> Result<(), StepError> {
            $inner.jacobian_product(state, product)
        }
        fn row_bounds(&$self, state: &State<'_, S, D>, derivative: Derivative, rows: &mut [S]) -> Result<(), StepError> {
            $inner.row_bounds(state, derivative, rows)
        }
        fn damping_profile(&$self) -> Option<DampingProfile> {
            $inner.damping_profile()
        }
    };
}

impl<S: Scalar, const D: usize, T: Force<S, D> + ?Sized> Force<S, D> for &T {
    delegate_force!(self => (**self));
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
            fn kernel(&self) -> Kernel<'_, S, D> {
                let first = self.0.kernel();
                let mut whole = Some(first);
                $(if $idx > 0 {
                    whole = whole.and_then(|k| k.then(self.$idx.kernel()));
                })+
                match (whole, first) {
                    (Some(kernel), _) => kernel,
                    (None, Kernel::Grid(..) | Kernel::Custom(_)) => Kernel::Custom(self),
                    (None, _) => Kernel::None,
                }
            }
            fn potential_energy(&self, state: &State<'_, S, D>) -> Result<S, StepError> {
                let mut total = S::ZERO;
                $(total = total
                    .checked_add(self.$idx.potential_energy(state)?)
                    .ok_or(StepError::Overflow { particle: None })?;)+
                Ok(total)
            }
            fn jacobian_product(&self, state: &State<'_, S, D>, mut product: JacobianProduct<'_, S, D>) -> Result<(), StepError> {
                $(self.$idx.jacobian_product(state, product.reborrow())?;)+
                Ok(())
            }
            fn row_bounds(&self, state: &State<'_, S, D>, derivative: Derivative, rows: &mut [S]) -> Result<(), StepError> {
                $(self.$idx.row_bounds(state, derivative, rows)?;)+
                Ok(())
            }
            fn damping_profile(&self) -> Option<DampingProfile> {
                let profile = None;
                $(let profile = DampingProfile::merge(profile, self.$idx.damping_profile());)+
                profile
            }
        }

        /// A tuple whose first element has a speed path the others do not compose with: the
        /// first element's path, then the others accumulated.
        impl<S: Scalar, const D: usize, $($name: Force<S, D>),+> SpeedPath<S, D> for ($($name,)+) {
            fn write(&self, state: &State<'_, S, D>, force: &mut [[S; D]]) -> Result<(), StepError> {
                $(if $idx == 0 { self.$idx.assign(state, force)? } else { self.$idx.accumulate(state, force)? })+
                Ok(())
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
/// `Vec` of that element, all through the one slice kernel. The methods mean what the
/// [`Force`] methods of the same name mean, for one element.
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
    /// Adds the element's `cx (df/dx) w + cv (df/dv) w`.
    ///
    /// # Errors
    ///
    /// As [`Force::jacobian_product`].
    fn jacobian_product(&self, state: &State<'_, S, D>, product: JacobianProduct<'_, S, D>) -> Result<(), StepError>;
    /// Adds the element's block-Gershgorin row bounds.
    ///
    /// # Errors
    ///
    /// As [`Force::row_bounds`].
    fn row_bounds(&self, state: &State<'_, S, D>, derivative: Derivative, rows: &mut [S]) -> Result<(), StepError>;
    /// The element's [`DampingProfile`].
    fn damping_profile(&self) -> Option<DampingProfile>;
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
    fn jacobian_product(
        &self,
        state: &State<'_, S, D>,
        mut product: JacobianProduct<'_, S, D>,
    ) -> Result<(), StepError> {
        self.iter().try_for_each(|e| e.jacobian_product(state, product.reborrow()))
    }
    fn row_bounds(&self, state: &State<'_, S, D>, derivative: Derivative, rows: &mut [S]) -> Result<(), StepError> {
        self.iter().try_for_each(|e| e.row_bounds(state, derivative, rows))
    }
    fn damping_profile(&self) -> Option<DampingProfile> {
        self.iter().fold(None, |acc, e| DampingProfile::merge(acc, e.damping_profile()))
    }
}

impl<S: Scalar, const D: usize, T: Element<S, D>, const M: usize> Force<S, D> for [T; M] {
    delegate_force!(self => self[..]);
}

impl<S: Scalar, const D: usize, T: Element<S, D>, const M: usize> Force<S, D> for heapless::Vec<T, M> {
    delegate_force!(self => self[..]);
}

#[cfg(feature = "alloc")]
impl<S: Scalar, const D: usize, T: Element<S, D>> Force<S, D> for alloc::vec::Vec<T> {
    delegate_force!(self => self[..]);
}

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

/// Adds `value` to `rows[i]` when particle `i` is free (pinned rows are not degrees of freedom).
pub(crate) fn add_row<S: Scalar>(rows: &mut [S], mass: &[S], i: usize, value: S) -> Result<(), StepError> {
    if read(mass, i)? != S::ZERO {
        let r = rows.get_mut(i).ok_or(StepError::ParticleOutOfRange { particle: i })?;
        *r = r.checked_add(value).ok_or(overflow(i))?;
    }
    Ok(())
}

pub(crate) use crate::vector::{half, non_negative, overflow};
