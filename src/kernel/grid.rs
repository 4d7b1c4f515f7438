//! The 4-neighbour lattice's stencil: its force written over a buffer, block by block, and
//! fused with an Euler step and per-particle terms.

use super::{BlockVisitor, EulerStep, FusedTerms, Pointwise, euler_component, euler_span, terms};
use crate::vector::{non_negative, overflow};
use crate::{ConfigError, Parameter, Scalar, State, StepError};

/// Zero-rest-length damped springs between the 4-neighbours of a `rows` x `cols` grid of
/// particles (a lattice mesh), without a stored spring list.
///
/// Node `(i, j)` is particle `offset + i * cols + j` (row-major). Every pair of horizontal or
/// vertical neighbours is joined by a spring of stiffness `k` and isotropic relative-velocity
/// damping `b`, so the force on node `c` is
///
/// ```text
/// f_c = -k sum_nb (x_c - x_nb) - b sum_nb (v_c - v_nb)
/// ```
///
/// over its 2 to 4 neighbours: the same physics as the list of [`Spring`](crate::Spring)s
/// `Spring::new(a, b, k)?.with_damping(b)?` over the same pairs, at a fraction of the cost and
/// with no memory per spring. Potential energy `k |x_a - x_b|^2 / 2` per spring.
///
/// # Numeric behaviour
///
/// The sums run in a fixed order (left, right, up, down neighbour), so results are
/// reproducible, but not bit-identical to a spring list in floating point (which adds the same
/// terms in another order; the two agree to rounding). A missing neighbour (on the grid's
/// edge) contributes `x_c - x_c`, exactly zero for finite states. In fixed point every
/// difference and sum is checked and an overflow is reported for the node where it happens.
///
/// The loops are written so that the compiler vectorises them (no bounds checks, no branches).
/// [`assign`](crate::Evaluate::assign), which the integrators call, runs the inner rows as one flat span
/// with overflow flags and then recomputes the two end nodes of each inner row; on a flag it
/// recomputes the whole grid row by row with checked operations (a flag can also come from the
/// span's neighbours across row ends, which are no springs). Both paths perform the same
/// operations on the same values, so the result does not depend on which one ran.
///
/// # Examples
///
/// ```
/// use motes::{ForwardEuler, GridSprings, Particle, System};
/// // A 1 x 3 chain: the middle node is pulled by both neighbours.
/// let grid = GridSprings::new(1, 3, 2.0_f64)?.with_damping(0.5)?;
/// let particles = [
///     Particle::pinned([0.0], [0.0])?,
///     Particle::free([1.5], [0.0], 1.0)?,
///     Particle::pinned([2.0], [0.0])?,
/// ];
/// let mut sys = System::new(particles, grid)?;
/// sys.step(&mut ForwardEuler, 0.1)?;
/// // f = -2 ((1.5 - 0) + (1.5 - 2)) = -2
/// assert_eq!(sys.velocity(1), Some([-0.2]));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct GridSprings<S> {
    pub(crate) rows: usize,
    pub(crate) cols: usize,
    pub(crate) offset: usize,
    pub(crate) stiffness: S,
    pub(crate) damping: S,
}

impl<S: Scalar> GridSprings<S> {
    /// Springs of stiffness `k` (no damping) over a `rows` x `cols` grid of particles
    /// `0..rows * cols`.
    ///
    /// # Errors
    ///
    /// [`ConfigError::InvalidParameter`] if `k` is negative or not finite. The grid's size is
    /// checked against the system when it is built.
    pub fn new(rows: usize, cols: usize, k: S) -> Result<Self, ConfigError> {
        let stiffness = non_negative(k, Parameter::Stiffness, None)?;
        Ok(Self { rows, cols, offset: 0, stiffness, damping: S::ZERO })
    }

    /// Sets the relative-velocity damping `b` of every spring.
    ///
    /// # Errors
    ///
    /// [`ConfigError::InvalidParameter`] if `b` is negative or not finite.
    pub fn with_damping(mut self, damping: S) -> Result<Self, ConfigError> {
        self.damping = non_negative(damping, Parameter::Damping, None)?;
        Ok(self)
    }

    /// Places the grid at particles `offset..offset + rows * cols` (default 0), e.g. after
    /// other particles of the same system.
    ///
    /// # Examples
    ///
    /// ```
    /// let grid = motes::GridSprings::new(2, 2, 1.0_f32)?.with_offset(5);
    /// assert_eq!(grid.node(1, 0), Some(7));
    /// # Ok::<(), motes::ConfigError>(())
    /// ```
    #[must_use]
    pub const fn with_offset(mut self, offset: usize) -> Self {
        self.offset = offset;
        self
    }

    /// The particle index of node `(row, col)`; `None` outside the grid.
    #[must_use]
    pub const fn node(&self, row: usize, col: usize) -> Option<usize> {
        if row < self.rows && col < self.cols { Some(self.offset + row * self.cols + col) } else { None }
    }
    /// `(rows, cols)`.
    #[must_use]
    pub const fn shape(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }
    /// Number of springs, `rows (cols - 1) + cols (rows - 1)`.
    #[must_use]
    pub const fn springs(&self) -> usize {
        self.rows * self.cols.saturating_sub(1) + self.cols * self.rows.saturating_sub(1)
    }
    /// Stiffness `k`.
    #[must_use]
    pub const fn stiffness(&self) -> S {
        self.stiffness
    }
    /// Damping `b`.
    #[must_use]
    pub const fn damping(&self) -> S {
        self.damping
    }

    /// The grid's particle range, or the error for a state that lacks it.
    pub(crate) fn range(&self) -> Result<core::ops::Range<usize>, StepError> {
        let last = self.rows.checked_mul(self.cols).and_then(|n| n.checked_add(self.offset));
        last.map(|end| self.offset..end).ok_or(StepError::ParticleOutOfRange { particle: usize::MAX })
    }

    /// `out_c -= kx sum_nb (x_c - x_nb) + bv sum_nb (v_c - v_nb)` for every node `c` (with
    /// `ASSIGN`, `out_c = 0 - ...`, and zero outside the grid): the force with `(k, b, x, v)`,
    /// its Jacobian product with `(cx k, cv b, w, w)`.
    pub(crate) fn apply<const D: usize, const ASSIGN: bool>(
        &self,
        kx: S,
        bv: S,
        x: &[[S; D]],
        v: &[[S; D]],
        out: &mut [[S; D]],
    ) -> Result<(), StepError> {
        let range = self.range()?;
        let missing = StepError::ParticleOutOfRange { particle: range.end.saturating_sub(1) };
        let x = x.get(range.clone()).ok_or(missing)?.as_flattened();
        let v = v.get(range.clone()).ok_or(missing)?.as_flattened();
        if out.len() < range.end {
            return Err(missing);
        }
        let (before, rest) = out.split_at_mut(range.start);
        let (out, after) = rest.split_at_mut(range.end - range.start);
        if ASSIGN {
            before.fill([S::ZERO; D]);
            after.fill([S::ZERO; D]);
        }
        let out = out.as_flattened_mut();
        let width = self.cols * D;
        if width == 0 {
            return Ok(());
        }
        // When overwriting (the integrators' path): with overflow flags, no early exits, so
        // that the loops vectorise in fixed point too. On a flag, which the span's neighbours
        // across row ends can also raise, the checked row loop below computes the grid again
        // and finds the exact error (or none). Both perform the same operations on the same
        // values, so the result does not depend on the path.
        if ASSIGN && self.cols >= 2 && !self.flagged_rows::<D>(kx, bv, x, v, 0..self.rows, out) {
            return Ok(());
        }
        self.checked_rows::<D, ASSIGN>(kx, bv, x, v, 0..self.rows, out)
    }

    /// The stencil on grid rows `rows` (flat components of the grid `x`, `v`) into `out`, which
    /// holds exactly those rows, with checked operations: the exact first overflow, or none.
    fn checked_rows<const D: usize, const ASSIGN: bool>(
        &self,
        kx: S,
        bv: S,
        x: &[S],
        v: &[S],
        rows: core::ops::Range<usize>,
        out: &mut [S],
    ) -> Result<(), StepError> {
        let width = self.cols * D;
        let (xs, vs) = (part(x, rows.start * width..rows.end * width), part(v, rows.start * width..rows.end * width));
        let row_slices = xs.chunks_exact(width).zip(vs.chunks_exact(width));
        for (i, (out_row, (xr, vr))) in (rows.start..).zip(out.chunks_exact_mut(width).zip(row_slices)) {
            let row = self.row(kx, bv, x, v, i, (xr, vr));
            if self.cols == 1 {
                row.nodes::<D, ASSIGN>(out_row, 0, D, (xr, vr), (xr, vr))?;
                continue;
            }
            // One loop over the whole row, whose left and right neighbour slices run across
            // the row ends; there, the node itself replaces the missing neighbour.
            let start = i * width;
            let shifted = |s| {
                start.checked_sub(D).and_then(|l| slice(s, l..l + width)).zip(slice(s, start + D..start + D + width))
            };
            if let (Some((xl, xn)), Some((vl, vn))) = (shifted(x), shifted(v)) {
                row.whole::<D, ASSIGN>(out_row, (xl, vl), (xn, vn))?;
                continue;
            }
            // Column 0 (no left neighbour), the interior columns, the last column (no right).
            let last = width - D;
            let from = |at: usize| (xr.get(at..).unwrap_or(&[]), vr.get(at..).unwrap_or(&[]));
            row.nodes::<D, ASSIGN>(out_row, 0, D, (xr, vr), from(D))?;
            row.nodes::<D, ASSIGN>(out_row, D, last - D, (xr, vr), from(2 * D))?;
            row.nodes::<D, ASSIGN>(out_row, last, D, from(last - D), from(last))?;
        }
        Ok(())
    }

    /// Row `i` (flat components `xr`, `vr`) with its neighbour rows; a missing neighbour row
    /// is the row itself, whose differences are zero.
    fn row<'a>(&self, kx: S, bv: S, x: &'a [S], v: &'a [S], i: usize, (xr, vr): (&'a [S], &'a [S])) -> Row<'a, S> {
        let width = xr.len();
        let up = i.checked_sub(1).map(|u| u * width..i * width);
        let down = Some((i + 1) * width..(i + 2) * width);
        let neighbour = |s, r: Option<core::ops::Range<usize>>, own| r.and_then(|r| slice(s, r)).unwrap_or(own);
        let (xu, vu) = (neighbour(x, up.clone(), xr), neighbour(v, up, vr));
        let (xd, vd) = (neighbour(x, down.clone(), xr), neighbour(v, down, vr));
        Row { kx, bv, x: xr, v: vr, xu, vu, xd, vd, first: self.offset + i * self.cols }
    }

    /// The force on grid rows `rows` (`cols >= 2`; flat components of the grid `x`, `v`),
    /// overwriting `out`, which holds exactly those rows, with overflow flags; `true` if any
    /// operation overflowed. The inner rows among them run as one flat span, one long loop
    /// (many short row loops spend much of their time in remainders); its left and right
    /// neighbours run across the row ends, so the two end nodes of every inner row are
    /// computed again afterwards, like those of the grid's first and last rows.
    fn flagged_rows<const D: usize>(
        &self,
        kx: S,
        bv: S,
        x: &[S],
        v: &[S],
        rows: core::ops::Range<usize>,
        out: &mut [S],
    ) -> bool {
        let width = self.cols * D;
        let (first, end) = (rows.start.max(1), rows.end.min(self.rows.saturating_sub(1)));
        let inner = end.saturating_sub(first) * width;
        let mut overflow = false;
        if inner > 0 {
            let at = first * width;
            let span = |s, from: usize| slice(s, from..from + inner);
            let ((xc, xl), (xn, xu)) = ((span(x, at), span(x, at - D)), (span(x, at + D), span(x, at - width)));
            let ((vc, vl), (vn, vu)) = ((span(v, at), span(v, at - D)), (span(v, at + D), span(v, at - width)));
            let (xd, vd) = (span(x, at + width), span(v, at + width));
            let o = out.get_mut((first - rows.start) * width..(first - rows.start) * width + inner);
            if let (Some(o), Some(x), Some(xl), Some(xn), Some(xu), Some(xd)) = (o, xc, xl, xn, xu, xd)
                && let (Some(v), Some(vl), Some(vn), Some(vu), Some(vd)) = (vc, vl, vn, vu, vd)
            {
                let row = Row { kx, bv, x, v, xu, vu, xd, vd, first: self.offset + first * self.cols };
                overflow |= row.flagged::<false>(o, 0, inner, (xl, vl), (xn, vn), S::ZERO);
            } else {
                return true;
            }
        }
        let (xs, vs) = (part(x, rows.start * width..rows.end * width), part(v, rows.start * width..rows.end * width));
        let row_slices = xs.chunks_exact(width).zip(vs.chunks_exact(width));
        for (i, (out_row, (xr, vr))) in (rows.start..).zip(out.chunks_exact_mut(width).zip(row_slices)) {
            let row = self.row(kx, bv, x, v, i, (xr, vr));
            let last = width - D;
            let from = |at: usize| (xr.get(at..).unwrap_or(&[]), vr.get(at..).unwrap_or(&[]));
            overflow |= row.flagged::<false>(out_row, 0, D, (xr, vr), from(D), S::ZERO);
            if i == 0 || i + 1 == self.rows {
                overflow |= row.flagged::<false>(out_row, D, last - D, (xr, vr), from(2 * D), S::ZERO);
            }
            overflow |= row.flagged::<false>(out_row, last, D, from(last - D), from(last), S::ZERO);
        }
        overflow
    }

    /// The stencil over the whole buffer, then the terms `then`: the force of the lattice
    /// followed by per-particle terms, overwriting `force`.
    pub(crate) fn assign_then<const D: usize>(
        &self,
        state: &State<'_, S, D>,
        force: &mut [[S; D]],
        then: &Pointwise<S, D>,
    ) -> Result<(), StepError> {
        self.apply::<D, true>(self.stiffness, self.damping, state.position, state.velocity, force)?;
        then.accumulate(state, force)
    }

    /// [`assign_then`](Self::assign_then) in blocks of whole rows of about [`BLOCK`] particles (at least
    /// one row), each computed into the start of `force` with its terms while it is in cache;
    /// particles outside the grid get zero forces and the terms, in blocks of at most `force`'s
    /// length. When a term overflows, the error is that of [`assign_then`](Self::assign_then) (computed
    /// again over the whole buffer), so that both name the same particle.
    pub(crate) fn assign_rows<const D: usize>(
        &self,
        state: &State<'_, S, D>,
        force: &mut [[S; D]],
        then: &Pointwise<S, D>,
        visit: &mut BlockVisitor<'_, S, D>,
    ) -> Result<(), StepError> {
        let mut failed = false;
        let result = self.assign_rows_with(state, force, then, &mut failed, visit);
        if failed {
            return self.assign_then(state, force, then).and(result);
        }
        result
    }

    /// [`assign_rows`](Self::assign_rows); a term's overflow sets `failed` and ends it.
    fn assign_rows_with<const D: usize>(
        &self,
        state: &State<'_, S, D>,
        force: &mut [[S; D]],
        then: &Pointwise<S, D>,
        failed: &mut bool,
        visit: &mut BlockVisitor<'_, S, D>,
    ) -> Result<(), StepError> {
        let failure = StepError::Overflow { particle: None };
        let mut visit = |range: core::ops::Range<usize>, block: &mut [[S; D]]| {
            if *then != Pointwise::NONE {
                let sub = State {
                    position: part(state.position, range.clone()),
                    velocity: part(state.velocity, range.clone()),
                    mass: part(state.mass, range.clone()),
                };
                if sub.velocity.len() != block.len()
                    || sub.mass.len() != block.len()
                    || then.accumulate(&sub, block).is_err()
                {
                    *failed = true;
                    return Err(failure);
                }
            }
            visit(range, &*block)
        };
        let range = self.range()?;
        let n = state.position.len();
        let missing = StepError::ParticleOutOfRange { particle: range.end.saturating_sub(1) };
        let x = state.position.get(range.clone()).ok_or(missing)?.as_flattened();
        let v = state.velocity.get(range.clone()).ok_or(missing)?.as_flattened();
        if force.len() < n || n < range.end {
            return Err(missing);
        }
        zero_blocks(0..range.start, force, &mut visit)?;
        let width = self.cols * D;
        let rows_per_block = (BLOCK / self.cols.max(1)).max(1);
        let mut row = 0;
        while row < self.rows && width > 0 {
            let rows = row..(row + rows_per_block).min(self.rows);
            let block = force.get_mut(..(rows.end - rows.start) * self.cols).ok_or(missing)?;
            let out = block.as_flattened_mut();
            if self.cols < 2 || self.flagged_rows::<D>(self.stiffness, self.damping, x, v, rows.clone(), out) {
                self.checked_rows::<D, true>(self.stiffness, self.damping, x, v, rows.clone(), out)?;
            }
            let first = self.offset + rows.start * self.cols;
            visit(first..first + block.len(), block)?;
            row = rows.end;
        }
        zero_blocks(range.end..n, force, &mut visit)
    }
}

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
        let (mut key, mut overflow) = (0, false);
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
                    let (t, flag) = terms::<S, TERMS>(S::ZERO, gm, c, vc);
                    overflow |= flag;
                    *o = t;
                }
            } else {
                fr.fill(S::ZERO);
            }
            let parts = (part(x, r.clone()), part(v, r.clone()), part(w, r.clone()), &*fr);
            let (k, o) = euler_span::<S, SYMPLECTIC>(parts, (part_mut(nx, r.clone()), part_mut(nv, r)), dt);
            key = key.max(k);
            overflow |= o;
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
            let (k, o) = row.flagged_euler::<SYMPLECTIC, TERMS>((xl, vl), (xn, vn), (ws, gs, c), out, dt);
            key = key.max(k);
            overflow |= o;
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
            overflow |= row.flagged::<TERMS>(fr, 0, D, (xr, vr), from(D), c);
            overflow |= row.flagged::<TERMS>(fr, D, last - D, (xr, vr), from(2 * D), c);
            overflow |= row.flagged::<TERMS>(fr, last, D, from(last - D), from(last), c);
            let (wr, nxr, nvr) = (part(wg, r.clone()), part_mut(nxg, r.clone()), part_mut(nvg, r));
            let (k, o) = euler_span::<S, SYMPLECTIC>((xr, vr, wr, fr), (nxr, nvr), dt);
            key = key.max(k);
            overflow |= o;
        }
        // The two end nodes of every inner row, node by node (fixed-size arrays, unrolled).
        for i in 1..self.rows.saturating_sub(1) {
            let (left, right) = (i * width, i * width + last);
            let ends = [(left, right - last + D, true), (right, right - D, false)];
            for (at, side, is_left) in ends {
                let node = Node { x: xg, v: vg, w: wg, g: gg, kx, bv, c, dt, width };
                let Some((k, o)) = node.euler::<D, SYMPLECTIC, TERMS>(at, side, is_left, (&mut *nxg, &mut *nvg)) else {
                    return false;
                };
                key = key.max(k);
                overflow |= o;
            }
        }
        !overflow && key < S::NON_FINITE_KEY
    }
}

/// One end node of an inner grid row for the fused Euler step: the grid's flat positions,
/// velocities and inverse masses, the coefficients and the row width in components.
struct Node<'a, S> {
    x: &'a [S],
    v: &'a [S],
    w: &'a [S],
    /// The particles' `m g` (read only with a gravity term).
    g: &'a [S],
    kx: S,
    bv: S,
    /// The drag coefficient (read only with a drag term).
    c: S,
    dt: S,
    width: usize,
}

impl<S: Scalar> Node<'_, S> {
    /// The force and the Euler step of the node at flat component `at`, whose one horizontal
    /// neighbour starts at `side` (its right one when `is_left`, the node being the row's first;
    /// the missing neighbour is the node itself, as in [`differences`]), written to `nx`, `nv`;
    /// the finiteness key maximum and overflow flag, `None` if out of range (never).
    #[inline(always)]
    fn euler<const D: usize, const SYMPLECTIC: bool, const TERMS: bool>(
        &self,
        at: usize,
        side: usize,
        is_left: bool,
        (nx, nv): (&mut [S], &mut [S]),
    ) -> Option<(u32, bool)> {
        let chunk = |s: &[S], from: usize| s.get(from..).and_then(|t| t.first_chunk::<D>()).copied();
        let (up, down) = (at.checked_sub(self.width)?, at + self.width);
        let (xc, xs, xu, xd) = (chunk(self.x, at)?, chunk(self.x, side)?, chunk(self.x, up)?, chunk(self.x, down)?);
        let (vc, vs, vu, vd) = (chunk(self.v, at)?, chunk(self.v, side)?, chunk(self.v, up)?, chunk(self.v, down)?);
        let w = chunk(self.w, at)?;
        let gm = if TERMS { chunk(self.g, at)? } else { [S::ZERO; D] };
        let nx = nx.get_mut(at..).and_then(|t| t.first_chunk_mut::<D>())?;
        let nv = nv.get_mut(at..).and_then(|t| t.first_chunk_mut::<D>())?;
        let (mut key, mut overflow) = (0, false);
        for d in 0..D {
            let stencil = |c: &S, s: &S, u: &S, b: &S| {
                let (l, r) = if is_left { (c, s) } else { (s, c) };
                flagged_differences(((((c, l), r), u), b))
            };
            let ((dx, a), (dv, b)) = (stencil(&xc[d], &xs[d], &xu[d], &xd[d]), stencil(&vc[d], &vs[d], &vu[d], &vd[d]));
            let ((tx, c), (tv, e)) = (self.kx.overflowing_mul(dx), self.bv.overflowing_mul(dv));
            let (t, g) = tx.overflowing_add(tv);
            let (f, h) = S::ZERO.overflowing_sub(t);
            let (f, j) = terms::<S, TERMS>(f, gm[d], self.c, vc[d]);
            let (new_x, new_v, i) = euler_component::<S, SYMPLECTIC>(xc[d], vc[d], w[d], f, self.dt);
            key = key.max(new_x.finiteness_key()).max(new_v.finiteness_key());
            overflow |= a | b | c | e | g | h | i | j;
            (nx[d], nv[d]) = (new_x, new_v);
        }
        Some((key, overflow))
    }
}

/// Visits particles `range` with zero forces, in blocks of at most `force`'s length.
fn zero_blocks<S: Scalar, const D: usize>(
    range: core::ops::Range<usize>,
    force: &mut [[S; D]],
    visit: &mut impl FnMut(core::ops::Range<usize>, &mut [[S; D]]) -> Result<(), StepError>,
) -> Result<(), StepError> {
    let mut at = range.start;
    while at < range.end {
        let len = (range.end - at).min(force.len());
        let block = force.get_mut(..len).filter(|b| !b.is_empty());
        let block = block.ok_or(StepError::ParticleOutOfRange { particle: at })?;
        block.fill([S::ZERO; D]);
        visit(at..at + len, block)?;
        at += len;
    }
    Ok(())
}

/// Particles per block of [`GridSprings`]' [`Evaluate::assign_blocks`](crate::Evaluate::assign_blocks): a block's forces (12 B per
/// 3D f32 particle) and the state it is used with stay in the core's caches.
const BLOCK: usize = 2048;

/// `s[r]`, empty when out of range (never, by construction).
fn part<S>(s: &[S], r: core::ops::Range<usize>) -> &[S] {
    s.get(r).unwrap_or(&[])
}

/// `s[r]`, mutable, empty when out of range (never, by construction).
fn part_mut<S>(s: &mut [S], r: core::ops::Range<usize>) -> &mut [S] {
    s.get_mut(r).unwrap_or(&mut [])
}

/// `s[r]`, if in range.
fn slice<S>(s: &[S], r: core::ops::Range<usize>) -> Option<&[S]> {
    s.get(r)
}

/// One grid row (flat components) with its neighbour rows and coefficients.
struct Row<'a, S> {
    kx: S,
    bv: S,
    x: &'a [S],
    v: &'a [S],
    xu: &'a [S],
    vu: &'a [S],
    xd: &'a [S],
    vd: &'a [S],
    /// The row's first particle (for errors).
    first: usize,
}

impl<'a, S: Scalar> Row<'a, S> {
    /// The stencil values of `len` flat components of the row from `start`, positions and
    /// velocities: each component with its left, right, up and down neighbour. `xl`/`vl` and
    /// `xn`/`vn` start at the left and right neighbours of component `start`.
    #[inline(always)]
    fn window(
        &self,
        start: usize,
        len: usize,
        (xl, vl): (&'a [S], &'a [S]),
        (xn, vn): (&'a [S], &'a [S]),
    ) -> (impl Iterator<Item = Stencil<'a, S>>, impl Iterator<Item = Stencil<'a, S>>) {
        let own = |s| part(s, start..start + len);
        let head = |s| part(s, 0..len);
        let zip = |[c, l, r, u, d]: [&'a [S]; 5]| c.iter().zip(l).zip(r).zip(u).zip(d);
        (
            zip([own(self.x), head(xl), head(xn), own(self.xu), own(self.xd)]),
            zip([own(self.v), head(vl), head(vn), own(self.vu), own(self.vd)]),
        )
    }

    /// `o - (kx dx + bv dv)` (`0 - ...` with `ASSIGN`), the one update of both row loops;
    /// `None` on overflow.
    #[inline(always)]
    fn update<const ASSIGN: bool>(&self, o: S, dx: Option<S>, dv: Option<S>) -> Option<S> {
        let t = self.kx.checked_mul(dx?)?.checked_add(self.bv.checked_mul(dv?)?)?;
        (if ASSIGN { S::ZERO } else { o }).checked_sub(t)
    }

    /// The stencil on `len` flat components of the row from `start`; the left and right
    /// neighbour slices start at the components of the neighbours of component `start`.
    #[inline(always)]
    fn nodes<const D: usize, const ASSIGN: bool>(
        &self,
        out: &mut [S],
        start: usize,
        len: usize,
        (xl, vl): (&[S], &[S]),
        (xn, vn): (&[S], &[S]),
    ) -> Result<(), StepError> {
        let out = out.get_mut(start..start + len).unwrap_or(&mut []);
        let (positions, velocities) = self.window(start, len, (xl, vl), (xn, vn));
        for (k, (o, (p, q))) in out.iter_mut().zip(positions.zip(velocities)).enumerate() {
            *o = self
                .update::<ASSIGN>(*o, differences(p), differences(q))
                .ok_or(overflow(self.first + (start + k) / D))?;
        }
        Ok(())
    }
}

impl<S: Scalar> Row<'_, S> {
    /// The stencil on a whole row, given left and right neighbour slices that run one node
    /// across the row's ends; at the ends the node itself replaces them (a select, which keeps
    /// the loop vectorised).
    #[inline(always)]
    fn whole<const D: usize, const ASSIGN: bool>(
        &self,
        out: &mut [S],
        (xl, vl): (&[S], &[S]),
        (xn, vn): (&[S], &[S]),
    ) -> Result<(), StepError> {
        let last = out.len().saturating_sub(D);
        let (positions, velocities) = self.window(0, out.len(), (xl, vl), (xn, vn));
        for (k, (o, (p, q))) in out.iter_mut().zip(positions.zip(velocities)).enumerate() {
            let ends = |((((&c, &l), &r), &u), &d): Stencil<'_, S>| {
                let l = if k < D { c } else { l };
                let r = if k >= last { c } else { r };
                differences(((((&c, &l), &r), &u), &d))
            };
            *o = self.update::<ASSIGN>(*o, ends(p), ends(q)).ok_or(overflow(self.first + k / D))?;
        }
        Ok(())
    }
}

impl<S: Scalar> Row<'_, S> {
    /// The stencil, overwriting, on `len` flat components of the row from `start` (the
    /// neighbour slices as for [`nodes`](Self::nodes)), with overflow flags instead of early
    /// returns; `true` if any operation overflowed.
    #[inline(always)]
    fn flagged<const TERMS: bool>(
        &self,
        out: &mut [S],
        start: usize,
        len: usize,
        (xl, vl): (&[S], &[S]),
        (xn, vn): (&[S], &[S]),
        drag: S,
    ) -> bool {
        let out = out.get_mut(start..start + len).unwrap_or(&mut []);
        let (positions, velocities) = self.window(start, len, (xl, vl), (xn, vn));
        let mut overflow = false;
        for (o, (p, q)) in out.iter_mut().zip(positions.zip(velocities)) {
            let ((((&vc, _), _), _), _) = q;
            let ((dx, a), (dv, b)) = (flagged_differences(p), flagged_differences(q));
            let ((tx, c), (tv, d)) = (self.kx.overflowing_mul(dx), self.bv.overflowing_mul(dv));
            let (t, e) = tx.overflowing_add(tv);
            let (r, f) = S::ZERO.overflowing_sub(t);
            let (r, g) = terms::<S, TERMS>(r, *o, drag, vc);
            overflow |= a | b | c | d | e | f | g;
            *o = r;
        }
        overflow
    }
}

impl<S: Scalar> Row<'_, S> {
    /// [`flagged`](Self::flagged) on the whole row slices (from component 0) fused with an
    /// Euler step: each force component goes at once into the new velocity and position
    /// (inverse masses `w` per component), which are written to `nx` and `nv`; returns the
    /// finiteness key maximum and the overflow flag.
    #[inline(always)]
    fn flagged_euler<const SYMPLECTIC: bool, const TERMS: bool>(
        &self,
        (xl, vl): (&[S], &[S]),
        (xn, vn): (&[S], &[S]),
        (w, gm, drag): (&[S], &[S], S),
        (nx, nv): (&mut [S], &mut [S]),
        dt: S,
    ) -> (u32, bool) {
        let (positions, velocities) = self.window(0, self.x.len(), (xl, vl), (xn, vn));
        let (mut key, mut overflow) = (0, false);
        let out = w.iter().zip(gm).zip(nx.iter_mut().zip(nv.iter_mut()));
        for ((p, q), ((&w, &gm), (ox, ov))) in positions.zip(velocities).zip(out) {
            let (new_x, new_v, o) = self.fused_component::<SYMPLECTIC, TERMS>(p, q, (w, gm, drag), dt);
            key = key.max(new_x.finiteness_key()).max(new_v.finiteness_key());
            overflow |= o;
            (*ox, *ov) = (new_x, new_v);
        }
        (key, overflow)
    }

    /// One component of [`flagged_euler`](Self::flagged_euler): the force from the stencil
    /// values `p` (positions) and `q` (velocities), the terms, and the Euler update; the new
    /// position and velocity and the overflow flag.
    #[inline(always)]
    fn fused_component<const SYMPLECTIC: bool, const TERMS: bool>(
        &self,
        p: Stencil<'_, S>,
        q: Stencil<'_, S>,
        (w, gm, drag): (S, S, S),
        dt: S,
    ) -> (S, S, bool) {
        let ((((&xc, _), _), _), _) = p;
        let ((((&vc, _), _), _), _) = q;
        let ((dx, a), (dv, b)) = (flagged_differences(p), flagged_differences(q));
        let ((tx, c), (tv, d)) = (self.kx.overflowing_mul(dx), self.bv.overflowing_mul(dv));
        let (t, e) = tx.overflowing_add(tv);
        let (r, f) = S::ZERO.overflowing_sub(t);
        let (r, h) = terms::<S, TERMS>(r, gm, drag, vc);
        let (new_x, new_v, g) = euler_component::<S, SYMPLECTIC>(xc, vc, w, r, dt);
        (new_x, new_v, a | b | c | d | e | f | g | h)
    }
}

/// [`differences`] with an overflow flag.
#[inline(always)]
fn flagged_differences<S: Scalar>(((((&c, &l), &r), &u), &d): Stencil<'_, S>) -> (S, bool) {
    let ((cl, a), (cr, b)) = (c.overflowing_sub(l), c.overflowing_sub(r));
    let ((cu, e), (cd, f)) = (c.overflowing_sub(u), c.overflowing_sub(d));
    let ((h, g), (w, i)) = (cl.overflowing_add(cr), cu.overflowing_add(cd));
    let (sum, j) = h.overflowing_add(w);
    (sum, a | b | e | f | g | i | j)
}

/// One component of a node and of its left, right, up and down neighbours, as the zipped
/// slice iterators yield it.
type Stencil<'a, S> = ((((&'a S, &'a S), &'a S), &'a S), &'a S);

/// `(c - l) + (c - r) + (c - u) + (c - d)`.
#[inline(always)]
fn differences<S: Scalar>(((((&c, &l), &r), &u), &d): Stencil<'_, S>) -> Option<S> {
    let a = c.checked_sub(l)?.checked_add(c.checked_sub(r)?)?;
    let b = c.checked_sub(u)?.checked_add(c.checked_sub(d)?)?;
    a.checked_add(b)
}
