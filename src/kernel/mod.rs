//! Step kernels: the fast evaluations of forces and the Euler update they fuse with.
//!
//! A force describes its speed path, if it has one, through one hook,
//! [`Force::kernel`](crate::Force::kernel), which returns a [`Kernel`]: nothing (the force is
//! accumulated into a zeroed buffer), per-particle terms ([`Pointwise`]: gravity, drag), the
//! 4-neighbour lattice's stencil ([`GridSprings`]) followed by such terms, or a speed path of
//! the force's own ([`SpeedPath`]). Descriptions compose: a tuple `(GridSprings, Gravity,
//! Drag)` is the lattice followed by two terms, and its Euler step runs in one pass over the
//! state with the terms folded into the stencil's loop. The forces layer turns a `Kernel` into
//! calls ([`Evaluate`](crate::Evaluate)); every path computes the same values, bit for bit,
//! as accumulating the force into a zeroed buffer.

mod euler;
mod grid;

pub(crate) use euler::{euler_component, euler_span, kick, kick_flagged};
pub use grid::GridSprings;

use crate::vector::{Overflowed, add_scaled, overflow, scale, sub};
use crate::{Scalar, State, StepError};

/// A force's speed path, as [`Force::kernel`](crate::Force::kernel) describes it.
///
/// # Examples
///
/// ```
/// use motes::{Drag, Force, Gravity, GridSprings, Kernel};
/// let forces = (GridSprings::new(3, 3, 1.0_f32)?, Gravity::new([0.0, -9.81])?, Drag::new(0.1)?);
/// // the lattice, then gravity, then drag: one fused pass
/// assert!(matches!(Force::<f32, 2>::kernel(&forces), Kernel::Grid(_, _)));
/// // a lattice after other forces is not fused (the terms' order fixes the result's bits)
/// let forces = (Gravity::new([0.0, -9.81])?, GridSprings::new(3, 3, 1.0_f32)?);
/// assert!(matches!(Force::<f32, 2>::kernel(&forces), Kernel::None));
/// # Ok::<(), motes::ConfigError>(())
/// ```
#[derive(Clone, Copy)]
#[non_exhaustive]
pub enum Kernel<'a, S, const D: usize> {
    /// No speed path: the force is accumulated into a zeroed buffer.
    None,
    /// Per-particle terms only.
    Pointwise(Pointwise<S, D>),
    /// The lattice's stencil (written over the buffer), then per-particle terms.
    Grid(&'a GridSprings<S>, Pointwise<S, D>),
    /// A speed path of the force's own.
    Custom(&'a dyn SpeedPath<S, D>),
}

impl<S: core::fmt::Debug, const D: usize> core::fmt::Debug for Kernel<'_, S, D> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::None => f.write_str("None"),
            Self::Pointwise(p) => f.debug_tuple("Pointwise").field(p).finish(),
            Self::Grid(g, p) => f.debug_tuple("Grid").field(g).field(p).finish(),
            Self::Custom(_) => f.write_str("Custom(..)"),
        }
    }
}

impl<S: Scalar, const D: usize> Kernel<'_, S, D> {
    /// The speed path of `self` followed by `next` (a tuple's elements in order), when the two
    /// compose into one description: per-particle terms after terms or after a lattice, at
    /// most one gravity and one drag. `None` otherwise.
    #[must_use]
    pub fn then(self, next: Self) -> Option<Self> {
        match (self, next) {
            (Self::Pointwise(p), Self::Pointwise(q)) => p.then(q).map(Self::Pointwise),
            (Self::Grid(g, p), Self::Pointwise(q)) => p.then(q).map(|t| Self::Grid(g, t)),
            _ => None,
        }
    }
}

/// Per-particle force terms a kernel applies in order after what precedes them: uniform
/// gravity `f += m g` and drag `f -= c v`, at most one of each. Each term's operations are
/// those of [`Gravity`](crate::Gravity) and [`Drag`](crate::Drag).
///
/// # Examples
///
/// ```
/// use motes::Pointwise;
/// let terms = Pointwise::gravity([0.0_f64, -1.0]).then(Pointwise::drag(0.5));
/// assert!(terms.is_some());
/// assert!(Pointwise::drag(0.5_f64).then(Pointwise::<f64, 2>::drag(0.1)).is_none()); // two drags
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Pointwise<S, const D: usize> {
    gravity: Option<[S; D]>,
    drag: Option<S>,
    drag_first: bool,
}

impl<S: Scalar, const D: usize> Pointwise<S, D> {
    /// No terms.
    pub const NONE: Self = Self { gravity: None, drag: None, drag_first: false };

    /// Gravity of acceleration `g`: `f += m g`.
    #[must_use]
    pub const fn gravity(g: [S; D]) -> Self {
        Self { gravity: Some(g), drag: None, drag_first: false }
    }

    /// Drag of coefficient `c`: `f -= c v`.
    #[must_use]
    pub const fn drag(c: S) -> Self {
        Self { gravity: None, drag: Some(c), drag_first: false }
    }

    /// The terms of `self`, then those of `next`; `None` when both have gravity or both drag.
    #[must_use]
    pub fn then(self, next: Self) -> Option<Self> {
        if (self.gravity.is_some() && next.gravity.is_some()) || (self.drag.is_some() && next.drag.is_some()) {
            return None;
        }
        let drag_first = match (self.gravity.is_some(), self.drag.is_some()) {
            (false, true) => true,
            (true, false) => false,
            _ => self.drag_first || next.drag_first,
        };
        Some(Self { gravity: self.gravity.or(next.gravity), drag: self.drag.or(next.drag), drag_first })
    }

    /// Adds the terms to `force`, each over every particle, in order, with checked operations.
    ///
    /// # Errors
    ///
    /// [`StepError::Overflow`] naming the first particle of the first term that overflows.
    pub fn accumulate(&self, state: &State<'_, S, D>, force: &mut [[S; D]]) -> Result<(), StepError> {
        let gravity = |force: &mut [[S; D]]| self.gravity.map_or(Ok(()), |g| gravity_accumulate(g, state, force));
        let drag = |force: &mut [[S; D]]| self.drag.map_or(Ok(()), |c| drag_accumulate(c, state, force));
        if self.drag_first {
            drag(force)?;
            gravity(force)
        } else {
            gravity(force)?;
            drag(force)
        }
    }

    /// The acceleration of the gravity term, if there is one.
    #[must_use]
    pub const fn gravity_vector(&self) -> Option<[S; D]> {
        self.gravity
    }

    /// How the fused loops take the terms. They compile two variants, no terms and gravity
    /// then drag ([`terms`]); an absent term is exact as zero in the second: `m 0` adds
    /// nothing, and `0 v` (`+-0`) subtracts nothing from a force that is never -0 (the float
    /// force `0 - t` is +0 for `t = +-0`, and `a + b` is -0 only when both are); in fixed
    /// point both are exact. Gravity comes as each particle's `m g`
    /// ([`EulerStep::gravity_force`], with `g = 0` when there is none). A zero gravity or
    /// drag counts as absent, for the same reason (and [`Gravity`](crate::Gravity) and
    /// [`Drag`](crate::Drag) skip it in `accumulate`): the loop without terms then runs, which
    /// does not read `gravity_force`.
    pub(crate) fn fused(&self) -> FusedTerms<S> {
        let gravity = self.gravity.filter(|g| g.iter().any(|&c| c != S::ZERO));
        match (gravity.is_some(), self.drag.filter(|&c| c != S::ZERO)) {
            (false, None) => FusedTerms::None,
            (true, Some(_)) if self.drag_first => FusedTerms::Unfused,
            (_, c) => FusedTerms::GravityThenDrag(c.unwrap_or(S::ZERO)),
        }
    }
}

/// The terms of a lattice as its fused Euler step takes them ([`Pointwise::fused`]).
pub(crate) enum FusedTerms<S> {
    /// No terms.
    None,
    /// Gravity (each particle's `m g`), then drag of this coefficient (zero when absent).
    GravityThenDrag(S),
    /// Drag before gravity: not fused.
    Unfused,
}

/// `f += m g` on every particle, as [`Gravity`](crate::Gravity) accumulates it.
#[inline]
pub(crate) fn gravity_accumulate<S: Scalar, const D: usize>(
    g: [S; D],
    state: &State<'_, S, D>,
    force: &mut [[S; D]],
) -> Result<(), StepError> {
    for (i, (f, &m)) in force.iter_mut().zip(state.mass).enumerate() {
        *f = add_scaled(*f, m, g).ok_or(overflow(i))?;
    }
    Ok(())
}

/// `f -= c v` on every particle, as [`Drag`](crate::Drag) accumulates it.
#[inline]
pub(crate) fn drag_accumulate<S: Scalar, const D: usize>(
    c: S,
    state: &State<'_, S, D>,
    force: &mut [[S; D]],
) -> Result<(), StepError> {
    for (i, (f, v)) in force.iter_mut().zip(state.velocity).enumerate() {
        *f = sub(*f, scale(c, *v).ok_or(overflow(i))?).ok_or(overflow(i))?;
    }
    Ok(())
}

/// One component of the fused terms after a force component `f`: with `TERMS`, gravity then
/// drag, `(f + gm) - c v` (`gm` the component of the particle's `m g`, computed as
/// [`gravity_accumulate`] computes it; `v` the particle's velocity component), as
/// [`Pointwise::accumulate`] computes them; without, `f`.
#[inline(always)]
pub(crate) fn terms<S: Scalar, const TERMS: bool>(f: S, gm: S, c: S, v: S, flag: &mut Overflowed) -> S {
    if !TERMS {
        return f;
    }
    let with_gravity = flag.add(f, gm);
    let drag = flag.mul(c, v);
    flag.sub(with_gravity, drag)
}

/// A speed path a force provides itself, through [`Kernel::Custom`]. Every method must
/// compute, bit for bit, the values of accumulating the force into a zeroed buffer.
///
/// # Examples
///
/// ```
/// use motes::{Evaluate, Force, Kernel, SpeedPath, State, StepError};
/// /// A constant push on every particle, written directly over the buffer.
/// struct Push(f32);
/// impl Force<f32, 1> for Push {
///     fn accumulate(&self, _: &State<'_, f32, 1>, f: &mut [[f32; 1]]) -> Result<(), StepError> {
///         f.iter_mut().for_each(|f| f[0] += self.0);
///         Ok(())
///     }
///     fn kernel(&self) -> Kernel<'_, f32, 1> {
///         Kernel::Custom(self)
///     }
/// }
/// impl SpeedPath<f32, 1> for Push {
///     fn write(&self, _: &State<'_, f32, 1>, f: &mut [[f32; 1]]) -> Result<(), StepError> {
///         f.fill([0.0 + self.0]); // the bits of 0 + push
///         Ok(())
///     }
/// }
/// let (x, v, m) = ([[0.0]; 2], [[0.0]; 2], [1.0; 2]);
/// let mut f = [[7.0]; 2];
/// Push(2.0).assign(&State { position: &x, velocity: &v, mass: &m }, &mut f)?;
/// assert_eq!(f, [[2.0]; 2]);
/// # Ok::<(), StepError>(())
/// ```
pub trait SpeedPath<S: Scalar, const D: usize> {
    /// Writes the force for every particle into `force`, overwriting what it held.
    ///
    /// # Errors
    ///
    /// The force's error ([`StepError::Overflow`], ...); `force` may then hold partial values.
    fn write(&self, state: &State<'_, S, D>, force: &mut [[S; D]]) -> Result<(), StepError>;

    /// The forces of [`write`](Self::write) handed out in blocks of consecutive particles
    /// covering `0..n` in order, each with its final forces, stored somewhere in `force` (`n`
    /// vectors long). The default assigns every force and visits one block.
    ///
    /// # Errors
    ///
    /// As [`write`](Self::write), and the first error `visit` returns.
    fn write_blocks(
        &self,
        state: &State<'_, S, D>,
        force: &mut [[S; D]],
        visit: &mut BlockVisitor<'_, S, D>,
    ) -> Result<(), StepError> {
        self.write(state, force)?;
        visit(0..force.len(), force)
    }

    /// An Euler step computed together with the force ([`EulerStep`]): `true` when it wrote
    /// every new position and velocity and every operation succeeded with a finite result,
    /// `false` (the default) when the caller must take the general path.
    fn euler(&self, state: &State<'_, S, D>, step: EulerStep<'_, S, D>) -> bool {
        let _ = (state, step);
        false
    }
}

/// An Euler step for a kernel to compute together with the force: the new state
/// `next_velocity = v + (dt w) f(x, v)` (in fixed point `v + dt (w f)`) and
/// `next_position = x + dt v` (with `symplectic`, `x + dt next_velocity`), component by
/// component, each operation as the checked [`Scalar`] operation computes it.
///
/// # Examples
///
/// ```
/// use motes::{EulerStep, Evaluate, Gravity, GridSprings, State};
/// let (x, v, m) = ([[0.0_f32], [1.0], [3.0]], [[0.0]; 3], [1.0; 3]);
/// let state = State { position: &x, velocity: &v, mass: &m };
/// let (mut nx, mut nv, mut f) = ([[0.0]; 3], [[0.0]; 3], [[0.0]; 3]);
/// let inv_mass = [[1.0]; 3];
/// let step = EulerStep {
///     inv_mass: &inv_mass,
///     gravity_force: &[],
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
///     gravity_force: &[],
///     dt: 0.5,
///     symplectic: false,
///     next_position: &mut nx,
///     next_velocity: &mut nv,
///     scratch: &mut f,
/// };
/// assert!(!Gravity::new([-1.0])?.fused_euler(&state, step)); // no fused step of its own
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct EulerStep<'a, S, const D: usize> {
    /// Inverse masses, each repeated for the particle's `D` components.
    pub inv_mass: &'a [[S; D]],
    /// For a lattice followed by terms ([`Pointwise`]): every particle's `m g`, each
    /// component computed as [`Gravity`](crate::Gravity) computes it, with `g` the terms'
    /// gravity ([`Pointwise::gravity_vector`]) or zero when they have none; unused (may be
    /// empty) otherwise. A step with terms whose `gravity_force` is shorter than the state is
    /// not fused. `DynSystem` (feature `alloc`) keeps it, recomputed when `g` changes, so
    /// that the step does not spend a pass on it.
    pub gravity_force: &'a [[S; D]],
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

/// The visitor of [`Evaluate::assign_blocks`](crate::Evaluate::assign_blocks) and
/// [`SpeedPath::write_blocks`]: called with each block's particle range and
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
