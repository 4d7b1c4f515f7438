//! The lattice's stencil, defined once: [`Stencil::force`] is the arithmetic of every variant
//! (checked, flagged, fused with the Euler step, node by node); the loops below only differ in
//! how they walk the grid and what they do with the overflow flag.

use super::part;
use crate::kernel::{euler_component, terms};
use crate::vector::{Arithmetic, Checked, Overflowed, overflow};
use crate::{Scalar, StepError};

/// One component of a node and of its left, right, up and down neighbours.
#[derive(Clone, Copy)]
pub(super) struct Stencil<S> {
    pub(super) centre: S,
    pub(super) left: S,
    pub(super) right: S,
    pub(super) up: S,
    pub(super) down: S,
}

/// A [`Stencil`] as the zipped slice iterators of [`Row::window`] yield it.
type Zipped<'a, S> = ((((&'a S, &'a S), &'a S), &'a S), &'a S);

impl<S: Scalar> Stencil<S> {
    #[inline(always)]
    fn from_zipped(((((&centre, &left), &right), &up), &down): Zipped<'_, S>) -> Self {
        Self { centre, left, right, up, down }
    }

    /// `(c - l) + (c - r) + (c - u) + (c - d)`.
    #[inline(always)]
    fn differences(self, ops: &mut impl Arithmetic<S>) -> Option<S> {
        let c = self.centre;
        let (cl, cr) = (ops.minus(c, self.left)?, ops.minus(c, self.right)?);
        let (cu, cd) = (ops.minus(c, self.up)?, ops.minus(c, self.down)?);
        let (horizontal, vertical) = (ops.plus(cl, cr)?, ops.plus(cu, cd)?);
        ops.plus(horizontal, vertical)
    }

    /// `base - (kx dx + bv dv)` with `dx`, `dv` the [`differences`](Self::differences) of the
    /// positions `x` and velocities `v`: the spring force component of a node added to `base`
    /// (zero, or what the buffer holds). The one formula of every variant of the stencil:
    /// checked ([`Checked`], `None` on overflow) or flagged ([`Overflowed`], never `None`).
    #[inline(always)]
    pub(super) fn force(base: S, (kx, bv): (S, S), x: Self, v: Self, ops: &mut impl Arithmetic<S>) -> Option<S> {
        let (dx, dv) = (x.differences(ops)?, v.differences(ops)?);
        let (tx, tv) = (ops.times(kx, dx)?, ops.times(bv, dv)?);
        let total = ops.plus(tx, tv)?;
        ops.minus(base, total)
    }

    /// [`force`](Self::force), flagged.
    #[inline(always)]
    pub(super) fn flagged_force(base: S, k: (S, S), x: Self, v: Self, flag: &mut Overflowed) -> S {
        Self::force(base, k, x, v, flag).unwrap_or(S::ZERO)
    }
}

/// One grid row (flat components) with its neighbour rows and coefficients.
pub(super) struct Row<'a, S> {
    pub(super) kx: S,
    pub(super) bv: S,
    pub(super) x: &'a [S],
    pub(super) v: &'a [S],
    pub(super) xu: &'a [S],
    pub(super) vu: &'a [S],
    pub(super) xd: &'a [S],
    pub(super) vd: &'a [S],
    /// The row's first particle (for errors).
    pub(super) first: usize,
}

/// The per-particle terms after the stencil, for the loops that add them: each component's
/// `m g` (read only with `TERMS`) and the drag coefficient.
#[derive(Clone, Copy)]
pub(super) struct Terms<'a, S> {
    pub(super) gravity_force: &'a [S],
    pub(super) drag: S,
}

impl<'a, S: Scalar> Row<'a, S> {
    /// The stencils of `len` flat components of the row from `start`, positions and
    /// velocities. `xl`/`vl` and `xn`/`vn` start at the left and right neighbours of
    /// component `start`.
    #[inline(always)]
    fn window(
        &self,
        start: usize,
        len: usize,
        (xl, vl): (&'a [S], &'a [S]),
        (xn, vn): (&'a [S], &'a [S]),
    ) -> impl Iterator<Item = (Stencil<S>, Stencil<S>)> {
        let own = |s| part(s, start..start + len);
        let head = |s| part(s, 0..len);
        let zip = |[c, l, r, u, d]: [&'a [S]; 5]| c.iter().zip(l).zip(r).zip(u).zip(d).map(Stencil::from_zipped);
        let positions = zip([own(self.x), head(xl), head(xn), own(self.xu), own(self.xd)]);
        positions.zip(zip([own(self.v), head(vl), head(vn), own(self.vu), own(self.vd)]))
    }

    /// The stencil on `len` flat components of the row from `start` (with `ASSIGN`
    /// overwriting `out`, else adding to it), stopping at the first overflow with its error.
    #[inline(always)]
    pub(super) fn nodes<const D: usize, const ASSIGN: bool>(
        &self,
        out: &mut [S],
        start: usize,
        len: usize,
        left: (&[S], &[S]),
        right: (&[S], &[S]),
    ) -> Result<(), StepError> {
        let out = out.get_mut(start..start + len).unwrap_or(&mut []);
        for (k, (o, (p, q))) in out.iter_mut().zip(self.window(start, len, left, right)).enumerate() {
            let base = if ASSIGN { S::ZERO } else { *o };
            let force = Stencil::force(base, (self.kx, self.bv), p, q, &mut Checked);
            *o = force.ok_or(overflow(self.first + (start + k) / D))?;
        }
        Ok(())
    }

    /// [`nodes`](Self::nodes) on a whole row, given left and right neighbour slices that run
    /// one node across the row's ends; at the ends the node itself replaces them (a select,
    /// which keeps the loop vectorised).
    #[inline(always)]
    pub(super) fn whole<const D: usize, const ASSIGN: bool>(
        &self,
        out: &mut [S],
        left: (&[S], &[S]),
        right: (&[S], &[S]),
    ) -> Result<(), StepError> {
        let last = out.len().saturating_sub(D);
        let len = out.len();
        for (k, (o, (p, q))) in out.iter_mut().zip(self.window(0, len, left, right)).enumerate() {
            let ends = |mut s: Stencil<S>| {
                if k < D {
                    s.left = s.centre;
                }
                if k >= last {
                    s.right = s.centre;
                }
                s
            };
            let base = if ASSIGN { S::ZERO } else { *o };
            let force = Stencil::force(base, (self.kx, self.bv), ends(p), ends(q), &mut Checked);
            *o = force.ok_or(overflow(self.first + k / D))?;
        }
        Ok(())
    }

    /// The stencil, overwriting, on `len` flat components of the row from `start` (the
    /// neighbour slices as for [`nodes`](Self::nodes)), then with `TERMS` the terms, whose
    /// `m g` is what `out` holds on entry; no early exit: `true` if any operation overflowed.
    #[inline(always)]
    pub(super) fn flagged<const TERMS: bool>(
        &self,
        out: &mut [S],
        (start, len): (usize, usize),
        left: (&[S], &[S]),
        right: (&[S], &[S]),
        drag: S,
    ) -> bool {
        let out = out.get_mut(start..start + len).unwrap_or(&mut []);
        let mut flag = Overflowed::default();
        for (o, (p, q)) in out.iter_mut().zip(self.window(start, len, left, right)) {
            let force = Stencil::flagged_force(S::ZERO, (self.kx, self.bv), p, q, &mut flag);
            *o = terms::<S, TERMS>(force, *o, drag, q.centre, &mut flag);
        }
        flag.0
    }

    /// [`flagged`](Self::flagged) on the whole row slices (from component 0) fused with an
    /// Euler step: each force component goes at once into the new velocity and position
    /// (inverse masses `w` per component), which are written to `nx` and `nv`; returns the
    /// finiteness key maximum and the overflow flag.
    #[inline(always)]
    pub(super) fn flagged_euler<const SYMPLECTIC: bool, const TERMS: bool>(
        &self,
        left: (&[S], &[S]),
        right: (&[S], &[S]),
        (w, with): (&[S], Terms<'_, S>),
        (nx, nv): (&mut [S], &mut [S]),
        dt: S,
    ) -> (u32, bool) {
        let (mut key, mut flag) = (0, Overflowed::default());
        let out = w.iter().zip(with.gravity_force).zip(nx.iter_mut().zip(nv.iter_mut()));
        for ((p, q), ((&w, &gm), (ox, ov))) in self.window(0, self.x.len(), left, right).zip(out) {
            let force = Stencil::flagged_force(S::ZERO, (self.kx, self.bv), p, q, &mut flag);
            let force = terms::<S, TERMS>(force, gm, with.drag, q.centre, &mut flag);
            let (new_x, new_v) = euler_component::<S, SYMPLECTIC>((p.centre, q.centre, w, force), dt, &mut flag);
            key = key.max(new_x.finiteness_key()).max(new_v.finiteness_key());
            (*ox, *ov) = (new_x, new_v);
        }
        (key, flag.0)
    }
}

/// One end node of an inner grid row for the fused Euler step: the grid's flat positions,
/// velocities and inverse masses, the coefficients and the row width in components.
pub(super) struct Node<'a, S> {
    pub(super) x: &'a [S],
    pub(super) v: &'a [S],
    pub(super) w: &'a [S],
    pub(super) kx: S,
    pub(super) bv: S,
    pub(super) with: Terms<'a, S>,
    pub(super) dt: S,
    pub(super) width: usize,
}

impl<S: Scalar> Node<'_, S> {
    /// The force and the Euler step of the node at flat component `at`, whose one horizontal
    /// neighbour starts at `side` (its right one when `is_left`, the node being the row's
    /// first; the missing neighbour is the node itself, as in [`Row::whole`]), written to
    /// `nx`, `nv`; the finiteness key maximum and overflow flag, `None` if out of range
    /// (never).
    #[inline(always)]
    pub(super) fn euler<const D: usize, const SYMPLECTIC: bool, const TERMS: bool>(
        &self,
        (at, side, is_left): (usize, usize, bool),
        (nx, nv): (&mut [S], &mut [S]),
    ) -> Option<(u32, bool)> {
        let chunk = |s: &[S], from: usize| s.get(from..).and_then(|t| t.first_chunk::<D>()).copied();
        let (up, down) = (at.checked_sub(self.width)?, at + self.width);
        let (xc, xs, xu, xd) = (chunk(self.x, at)?, chunk(self.x, side)?, chunk(self.x, up)?, chunk(self.x, down)?);
        let (vc, vs, vu, vd) = (chunk(self.v, at)?, chunk(self.v, side)?, chunk(self.v, up)?, chunk(self.v, down)?);
        let w = chunk(self.w, at)?;
        let gm = if TERMS { chunk(self.with.gravity_force, at)? } else { [S::ZERO; D] };
        let nx = nx.get_mut(at..).and_then(|t| t.first_chunk_mut::<D>())?;
        let nv = nv.get_mut(at..).and_then(|t| t.first_chunk_mut::<D>())?;
        let (mut key, mut flag) = (0, Overflowed::default());
        for d in 0..D {
            let stencil = |centre: S, side: S, up: S, down: S| {
                let (left, right) = if is_left { (centre, side) } else { (side, centre) };
                Stencil { centre, left, right, up, down }
            };
            let (p, q) = (stencil(xc[d], xs[d], xu[d], xd[d]), stencil(vc[d], vs[d], vu[d], vd[d]));
            let force = Stencil::flagged_force(S::ZERO, (self.kx, self.bv), p, q, &mut flag);
            let force = terms::<S, TERMS>(force, gm[d], self.with.drag, vc[d], &mut flag);
            let (new_x, new_v) = euler_component::<S, SYMPLECTIC>((xc[d], vc[d], w[d], force), self.dt, &mut flag);
            key = key.max(new_x.finiteness_key()).max(new_v.finiteness_key());
            (nx[d], nv[d]) = (new_x, new_v);
        }
        Some((key, flag.0))
    }
}
