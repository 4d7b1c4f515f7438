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
mod gravity;
mod grid;
mod spring;

pub use anchor::AnchorSpring;
pub(crate) use anchor::half;
pub use drag::Drag;
pub use gravity::Gravity;
pub use grid::GridSprings;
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
/// Only [`accumulate`](Self::accumulate) is required. [`assign`](Self::assign) is the same
/// force written over the buffer (override it only to save the default's zeroing pass). The
/// other methods serve energy diagnostics, the implicit integrators (force-Jacobian products)
/// and the stability advisor; their defaults describe a force with no potential, no Jacobian
/// and no stiffness.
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

    /// Writes this force's contribution for every particle into `force`, overwriting what it
    /// held: the same values, bit for bit, as [`accumulate`](Self::accumulate) into a zeroed
    /// buffer. The integrators evaluate forces through it. The default zeroes `force` and
    /// accumulates; a force that can write every value directly overrides it to save that pass
    /// ([`GridSprings`] does). A tuple assigns its first element and accumulates the others.
    ///
    /// # Errors
    ///
    /// As [`accumulate`](Self::accumulate); `force` may then hold partial values.
    ///
    /// # Examples
    ///
    /// ```
    /// use motes::{Force, Gravity, State};
    /// let (x, v, m) = ([[0.0_f32, 0.0]], [[0.0, 0.0]], [2.0]);
    /// let mut f = [[5.0, 5.0]]; // stale values are overwritten
    /// Gravity::new([0.0, -9.75])?.assign(&State { position: &x, velocity: &v, mass: &m }, &mut f)?;
    /// assert_eq!(f, [[0.0, -19.5]]);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    #[inline(always)]
    fn assign(&self, state: &State<'_, S, D>, force: &mut [[S; D]]) -> Result<(), StepError> {
        force.fill([S::ZERO; D]);
        self.accumulate(state, force)
    }

    /// The forces of [`assign`](Self::assign), bit for bit, handed out block by block while
    /// they are in cache: `visit(range, forces)` is called for consecutive ranges of particles
    /// that cover `0..n` in order (`n` the state's length), each with the final forces of its
    /// particles (`forces.len() == range.len()`), which are stored somewhere in the scratch
    /// buffer `force` (`n` vectors long). [`DynSystem`](crate::DynSystem)'s Euler steps use the
    /// forces of each block as soon as they are computed. The default assigns every force and
    /// visits them as one block; [`GridSprings`] visits a few grid rows at a time, reusing the
    /// start of `force`, so that a large grid's forces never leave the cache.
    ///
    /// # Errors
    ///
    /// As [`assign`](Self::assign), and the first error `visit` returns (which ends the
    /// evaluation).
    ///
    /// # Examples
    ///
    /// ```
    /// use motes::{Force, Gravity, State};
    /// let (x, v, m) = ([[0.0_f32]; 3], [[0.0]; 3], [1.0, 2.0, 0.0]);
    /// let mut f = [[0.0]; 3];
    /// let mut seen = Vec::new();
    /// Gravity::new([-2.0])?.assign_blocks(&State { position: &x, velocity: &v, mass: &m }, &mut f, &mut |r, fb| {
    ///     seen.push((r, fb.to_vec()));
    ///     Ok(())
    /// })?;
    /// assert_eq!(seen, [(0..3, vec![[-2.0], [-4.0], [0.0]])]);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    fn assign_blocks(
        &self,
        state: &State<'_, S, D>,
        force: &mut [[S; D]],
        visit: &mut BlockVisitor<'_, S, D>,
    ) -> Result<(), StepError> {
        self.assign(state, force)?;
        visit(0..force.len(), force)
    }

    /// Computes an Euler step together with the force, in one pass over the state, without
    /// storing the forces. Returns `true` when it wrote every new position and velocity and
    /// every operation succeeded with a finite result: then they are, bit for bit, what the
    /// step computes from [`assign`](Self::assign)'s forces. Returns `false` when the force has
    /// no fused step (the default) or a check failed or may have failed; the caller then takes
    /// the general path, which computes the same values and the exact error, and must not use
    /// what this wrote. [`GridSprings`] implements it; `DynSystem`'s Euler steps call it.
    ///
    /// # Examples
    ///
    /// ```
    /// use motes::{EulerStep, Force, Gravity, GridSprings, State};
    /// let (x, v, m) = ([[0.0_f32], [1.0], [3.0]], [[0.0]; 3], [1.0; 3]);
    /// let state = State { position: &x, velocity: &v, mass: &m };
    /// let (mut nx, mut nv, mut f) = ([[0.0]; 3], [[0.0]; 3], [[0.0]; 3]);
    /// let inv_mass = [[1.0]; 3];
    /// let step = EulerStep {
    ///     inv_mass: &inv_mass,
    ///     dt: 0.5,
    ///     symplectic: false,
    ///     next_position: &mut nx,
    ///     next_velocity: &mut nv,
    ///     scratch: &mut f,
    /// };
    /// assert!(GridSprings::new(1, 3, 1.0)?.fused_euler(&state, step));
    /// // f = -((x - x_left) + (x - x_right)), a missing neighbour counting as the node itself
    /// assert_eq!(nv, [[0.5], [0.5], [-1.0]]);
    /// assert_eq!(nx, x);
    /// let step = EulerStep {
    ///     inv_mass: &inv_mass,
    ///     dt: 0.5,
    ///     symplectic: false,
    ///     next_position: &mut nx,
    ///     next_velocity: &mut nv,
    ///     scratch: &mut f,
    /// };
    /// assert!(!Gravity::new([-1.0])?.fused_euler(&state, step)); // no fused step
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    fn fused_euler(&self, state: &State<'_, S, D>, step: EulerStep<'_, S, D>) -> bool {
        let _ = (state, step);
        false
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

    /// Adds `cx (df/dx) w + cv (df/dv) w` to `out`: the force-Jacobian products the implicit
    /// integrators need (Baraff and Witkin 1998). Built-in springs make `df/dx` negative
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
    fn jacobian_product(
        &self,
        state: &State<'_, S, D>,
        cx: S,
        cv: S,
        w: &[[S; D]],
        out: &mut [[S; D]],
    ) -> Result<(), StepError> {
        let _ = (state, cx, cv, w, out);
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

/// An Euler step for [`Force::fused_euler`] to compute together with the force: the new
/// state `next_velocity = v + (dt w) f(x, v)` and `next_position = x + dt v` (with
/// `symplectic`, `x + dt next_velocity`), component by component, each operation as the
/// checked [`Scalar`] operation computes it.
///
/// # Examples
///
/// See [`Force::fused_euler`].
#[derive(Debug)]
pub struct EulerStep<'a, S, const D: usize> {
    /// Inverse masses, each repeated for the particle's `D` components.
    pub inv_mass: &'a [[S; D]],
    /// The time step.
    pub dt: S,
    /// Symplectic Euler (positions advanced with the new velocities) instead of Forward Euler.
    pub symplectic: bool,
    /// Receives the new positions.
    pub next_position: &'a mut [[S; D]],
    /// Receives the new velocities.
    pub next_velocity: &'a mut [[S; D]],
    /// Scratch memory, one vector per particle.
    pub scratch: &'a mut [[S; D]],
}

/// The visitor of [`Force::assign_blocks`]: called with each block's particle range and
/// forces; an error ends the evaluation.
///
/// # Examples
///
/// ```
/// use motes::{BlockVisitor, StepError};
/// let mut total = 0.0;
/// let visit: &mut BlockVisitor<'_, f32, 1> = &mut |_range, forces| {
///     total += forces.iter().map(|f| f[0]).sum::<f32>();
///     Ok::<(), StepError>(())
/// };
/// visit(0..2, &[[1.0], [2.5]])?;
/// assert_eq!(total, 3.5);
/// # Ok::<(), StepError>(())
/// ```
pub type BlockVisitor<'a, S, const D: usize> =
    dyn FnMut(core::ops::Range<usize>, &[[S; D]]) -> Result<(), StepError> + 'a;

/// Implements `Force` by delegating every method to `$inner` (an expression of `self`).
macro_rules! delegate_force {
    ($self:ident => $inner:expr) => {
        fn validate(&$self, particles: usize) -> Result<(), ConfigError> {
            $inner.validate(particles)
        }
        fn accumulate(&$self, state: &State<'_, S, D>, force: &mut [[S; D]]) -> Result<(), StepError> {
            $inner.accumulate(state, force)
        }
        #[inline(always)]
        fn assign(&$self, state: &State<'_, S, D>, force: &mut [[S; D]]) -> Result<(), StepError> {
            $inner.assign(state, force)
        }
        fn assign_blocks(
            &$self,
            state: &State<'_, S, D>,
            force: &mut [[S; D]],
            visit: &mut BlockVisitor<'_, S, D>,
        ) -> Result<(), StepError> {
            $inner.assign_blocks(state, force, visit)
        }
        fn fused_euler(&$self, state: &State<'_, S, D>, step: EulerStep<'_, S, D>) -> bool {
            $inner.fused_euler(state, step)
        }
        fn potential_energy(&$self, state: &State<'_, S, D>) -> Result<S, StepError> {
            $inner.potential_energy(state)
        }
        fn jacobian_product(
            &$self,
            state: &State<'_, S, D>,
            cx: S,
            cv: S,
            w: &[[S; D]],
            out: &mut [[S; D]],
        ) -> Result<(), StepError> {
            $inner.jacobian_product(state, cx, cv, w, out)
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
            fn assign(&self, state: &State<'_, S, D>, force: &mut [[S; D]]) -> Result<(), StepError> {
                $(if $idx == 0 { self.$idx.assign(state, force)? } else { self.$idx.accumulate(state, force)? })+
                Ok(())
            }
            fn potential_energy(&self, state: &State<'_, S, D>) -> Result<S, StepError> {
                let mut total = S::ZERO;
                $(total = total
                    .checked_add(self.$idx.potential_energy(state)?)
                    .ok_or(StepError::Overflow { particle: None })?;)+
                Ok(total)
            }
            fn jacobian_product(
                &self,
                state: &State<'_, S, D>,
                cx: S,
                cv: S,
                w: &[[S; D]],
                out: &mut [[S; D]],
            ) -> Result<(), StepError> {
                $(self.$idx.jacobian_product(state, cx, cv, w, out)?;)+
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
    fn jacobian_product(
        &self,
        state: &State<'_, S, D>,
        cx: S,
        cv: S,
        w: &[[S; D]],
        out: &mut [[S; D]],
    ) -> Result<(), StepError>;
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
        cx: S,
        cv: S,
        w: &[[S; D]],
        out: &mut [[S; D]],
    ) -> Result<(), StepError> {
        self.iter().try_for_each(|e| e.jacobian_product(state, cx, cv, w, out))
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

/// Adds `value` to `rows[i]` when particle `i` is free (pinned rows are not degrees of freedom).
pub(crate) fn add_row<S: Scalar>(rows: &mut [S], mass: &[S], i: usize, value: S) -> Result<(), StepError> {
    if read(mass, i)? != S::ZERO {
        let r = rows.get_mut(i).ok_or(StepError::ParticleOutOfRange { particle: i })?;
        *r = r.checked_add(value).ok_or(overflow(i))?;
    }
    Ok(())
}

/// The overflow error of particle `i`.
#[inline(always)]
pub(crate) const fn overflow(i: usize) -> StepError {
    StepError::Overflow { particle: Some(i) }
}
