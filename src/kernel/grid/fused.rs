//! The lattice's Euler step computed with its force in one pass, and the per-particle terms
//! after it.

use super::stencil::{Node, Row, Terms};
use super::{GridSprings, part, part_mut, slice};
use crate::kernel::{EulerStep, FusedTerms, Pointwise, euler_span, terms};
use crate::vector::Overflowed;
use crate::{Scalar, State};

impl<S: Scalar> GridSprings<S> {
    /// The Euler step of the lattice followed by the terms `then`, computed with the force in
    /// one pass ([`Evaluate::fused_euler`](crate::Evaluate::fused_euler)).
    /// `step.symplectic` must be `SYMPLECTIC` (else `false`).
    #[inline(always)]
    pub(crate) fn fused_step<const D: usize, const SYMPLECTIC: bool>(
        &self,
        state: &State<'_, S, D>,
        step: EulerStep<'_, S, D>,
        then: &Pointwise<S, D>,
    ) -> bool {
        if step.symplectic != SYMPLECTIC {
            return false;
        }
        // Two compiled loops per scheme (see `Pointwise::fused`): every further variant inlined
        // into the Euler step cost each variant's loop about 4 instructions per particle
        // (x86-64, f32: the lattice with gravity and drag 25.7 instead of 22.7).
        match then.fused() {
            FusedTerms::None => self.fused::<D, SYMPLECTIC, false>(state, step, S::ZERO),
            FusedTerms::GravityThenDrag(c) => self.fused::<D, SYMPLECTIC, true>(state, step, c),
            FusedTerms::Unfused => false,
        }
    }

    /// [`fused_step`](Self::fused_step) with the terms `TERMS` (drag coefficient `c`): the
    /// inner rows as one flat span that computes each force component and at once the new
    /// velocity and position; then, through `scratch`, the end nodes of every row (which the
    /// span gets wrong, its neighbours running across the row ends) and the whole first and
    /// last rows; particles outside the grid with zero force and the terms. With gravity, the
    /// loops add the step's `gravity_force`. `false` on any flag (also a false alarm of the
    /// span's wrong end values) and with gravity but no `gravity_force`.
    #[inline(always)]
    fn fused<const D: usize, const SYMPLECTIC: bool, const TERMS: bool>(
        &self,
        state: &State<'_, S, D>,
        step: EulerStep<'_, S, D>,
        c: S,
    ) -> bool {
        let Ok(range) = self.range() else { return false };
        let n = state.position.len();
        let EulerStep { inv_mass, gravity_force, dt, next_position, next_velocity, scratch, .. } = step;
        let lengths = [
            state.velocity.len(),
            state.mass.len(),
            inv_mass.len(),
            next_position.len(),
            next_velocity.len(),
            scratch.len(),
        ];
        if self.cols < 2 || range.end > n || lengths.iter().any(|&l| l < n) {
            return false;
        }
        if TERMS && gravity_force.len() < n {
            return false;
        }
        let (mut key, mut flag) = (0, Overflowed::default());
        let (a, b, total) = (range.start * D, range.end * D, n * D);
        let (x, v) = (state.position.as_flattened(), state.velocity.as_flattened());
        let w = inv_mass.as_flattened();
        // `m g` (only read with a gravity term; otherwise any slice of the same length).
        let gm = if TERMS { gravity_force.as_flattened() } else { w };
        let (nx, nv, f) =
            (next_position.as_flattened_mut(), next_velocity.as_flattened_mut(), scratch.as_flattened_mut());
        // Outside the grid: zero forces, then the terms.
        for r in [0..a, b..total] {
            let fr = f.get_mut(r.clone()).unwrap_or(&mut []);
            if TERMS {
                for (o, (&vc, &gm)) in fr.iter_mut().zip(part(v, r.clone()).iter().zip(part(gm, r.clone()))) {
                    *o = terms::<S, TERMS>(S::ZERO, gm, c, vc, &mut flag);
                }
            } else {
                fr.fill(S::ZERO);
            }
            let parts = (part(x, r.clone()), part(v, r.clone()), part(w, r.clone()), &*fr);
            let (k, o) = euler_span::<S, SYMPLECTIC>(parts, (part_mut(nx, r.clone()), part_mut(nv, r)), dt);
            key = key.max(k);
            flag.0 |= o;
        }
        let (kx, bv) = (self.stiffness, self.damping);
        let (xg, vg, wg, gg) = (part(x, a..b), part(v, a..b), part(w, a..b), part(gm, a..b));
        let (nxg, nvg, fg) = (part_mut(nx, a..b), part_mut(nv, a..b), part_mut(f, a..b));
        let width = self.cols * D;
        let inner = self.rows.saturating_sub(2) * width;
        if inner > 0 {
            let span = |s, from: usize| slice(s, from..from + inner);
            let ((xc, xl), (xn, xu)) = ((span(xg, width), span(xg, width - D)), (span(xg, width + D), span(xg, 0)));
            let ((vc, vl), (vn, vu)) = ((span(vg, width), span(vg, width - D)), (span(vg, width + D), span(vg, 0)));
            let (xd, vd, ws, gs) = (span(xg, 2 * width), span(vg, 2 * width), span(wg, width), span(gg, width));
            let (Some(x), Some(xl), Some(xn), Some(xu), Some(xd)) = (xc, xl, xn, xu, xd) else { return false };
            let (Some(v), Some(vl), Some(vn), Some(vu), Some(vd), Some(ws), Some(gs)) = (vc, vl, vn, vu, vd, ws, gs)
            else {
                return false;
            };
            let row = Row { kx, bv, x, v, xu, vu, xd, vd, first: self.offset + self.cols };
            let out = (part_mut(nxg, width..width + inner), part_mut(nvg, width..width + inner));
            let with = Terms { gravity_force: gs, drag: c };
            let (k, o) = row.flagged_euler::<SYMPLECTIC, TERMS>((xl, vl), (xn, vn), (ws, with), out, dt);
            key = key.max(k);
            flag.0 |= o;
        }
        let last = width - D;
        // The first and last rows, whole, through the scratch buffer.
        let edge_rows = [0, self.rows.saturating_sub(1)];
        for &i in edge_rows.get(..self.rows.min(2)).unwrap_or(&[]) {
            let r = i * width..(i + 1) * width;
            let (xr, vr, fr) = (part(xg, r.clone()), part(vg, r.clone()), part_mut(fg, r.clone()));
            if TERMS {
                // the row's `m g`, which the stencil below reads and overwrites with the force
                fr.iter_mut().zip(part(gg, r.clone())).for_each(|(o, &g)| *o = g);
            }
            let row = self.row(kx, bv, xg, vg, i, (xr, vr));
            let from = |at: usize| (xr.get(at..).unwrap_or(&[]), vr.get(at..).unwrap_or(&[]));
            flag.0 |= row.flagged::<TERMS>(fr, (0, D), (xr, vr), from(D), c);
            flag.0 |= row.flagged::<TERMS>(fr, (D, last - D), (xr, vr), from(2 * D), c);
            flag.0 |= row.flagged::<TERMS>(fr, (last, D), from(last - D), from(last), c);
            let (wr, nxr, nvr) = (part(wg, r.clone()), part_mut(nxg, r.clone()), part_mut(nvg, r));
            let (k, o) = euler_span::<S, SYMPLECTIC>((xr, vr, wr, fr), (nxr, nvr), dt);
            key = key.max(k);
            flag.0 |= o;
        }
        // The two end nodes of every inner row, node by node (fixed-size arrays, unrolled).
        for i in 1..self.rows.saturating_sub(1) {
            let (left, right) = (i * width, i * width + last);
            let ends = [(left, right - last + D, true), (right, right - D, false)];
            for end in ends {
                let with = Terms { gravity_force: gg, drag: c };
                let node = Node { x: xg, v: vg, w: wg, kx, bv, with, dt, width };
                let Some((k, o)) = node.euler::<D, SYMPLECTIC, TERMS>(end, (&mut *nxg, &mut *nvg)) else {
                    return false;
                };
                key = key.max(k);
                flag.0 |= o;
            }
        }
        !flag.0 && key < S::NON_FINITE_KEY
    }
}
