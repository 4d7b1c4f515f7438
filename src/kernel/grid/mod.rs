//! The 4-neighbour lattice: [`GridSprings`], its force written over a buffer and block by
//! block (here), its stencil defined once (`stencil.rs`) and its fused Euler step
//! (`fused.rs`).

mod fused;
mod stencil;

use stencil::Row;

use super::{BlockVisitor, Pointwise};
use crate::vector::non_negative;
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
        if ASSIGN && self.cols >= 2 && !self.flagged_rows::<D>(RowSpan { k: (kx, bv), x, v, rows: 0..self.rows }, out) {
            return Ok(());
        }
        self.checked_rows::<D, ASSIGN>(RowSpan { k: (kx, bv), x, v, rows: 0..self.rows }, out)
    }

    /// The stencil on grid rows `rows` (flat components of the grid `x`, `v`) into `out`, which
    /// holds exactly those rows, with checked operations: the exact first overflow, or none.
    fn checked_rows<const D: usize, const ASSIGN: bool>(
        &self,
        grid: RowSpan<'_, S>,
        out: &mut [S],
    ) -> Result<(), StepError> {
        let RowSpan { k: (kx, bv), x, v, rows } = grid;
        let width = self.cols * D;
        for (i, out_row, row) in self.each_row::<D>(kx, bv, (x, v), rows, out) {
            let (xr, vr) = (row.x, row.v);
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

    /// Grid rows `rows` (flat components of the grid `x`, `v`), each with its index, its part
    /// of `out` (which holds exactly those rows) and its [`Row`].
    fn each_row<'a, const D: usize>(
        &'a self,
        kx: S,
        bv: S,
        (x, v): (&'a [S], &'a [S]),
        rows: core::ops::Range<usize>,
        out: &'a mut [S],
    ) -> impl Iterator<Item = (usize, &'a mut [S], Row<'a, S>)> {
        let width = self.cols * D;
        let (xs, vs) = (part(x, rows.start * width..rows.end * width), part(v, rows.start * width..rows.end * width));
        let row_slices = xs.chunks_exact(width).zip(vs.chunks_exact(width));
        let each = (rows.start..).zip(out.chunks_exact_mut(width).zip(row_slices));
        each.map(move |(i, (out_row, (xr, vr)))| (i, out_row, self.row(kx, bv, x, v, i, (xr, vr))))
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
    fn flagged_rows<const D: usize>(&self, grid: RowSpan<'_, S>, out: &mut [S]) -> bool {
        let RowSpan { k: (kx, bv), x, v, rows } = grid;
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
                overflow |= row.flagged::<false>(o, (0, inner), (xl, vl), (xn, vn), S::ZERO);
            } else {
                return true;
            }
        }
        for (i, out_row, row) in self.each_row::<D>(kx, bv, (x, v), rows, out) {
            let (xr, vr) = (row.x, row.v);
            let last = width - D;
            let from = |at: usize| (xr.get(at..).unwrap_or(&[]), vr.get(at..).unwrap_or(&[]));
            overflow |= row.flagged::<false>(out_row, (0, D), (xr, vr), from(D), S::ZERO);
            if i == 0 || i + 1 == self.rows {
                overflow |= row.flagged::<false>(out_row, (D, last - D), (xr, vr), from(2 * D), S::ZERO);
            }
            overflow |= row.flagged::<false>(out_row, (last, D), from(last - D), from(last), S::ZERO);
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
            let grid = || RowSpan { k: (self.stiffness, self.damping), x, v, rows: rows.clone() };
            if self.cols < 2 || self.flagged_rows::<D>(grid(), out) {
                self.checked_rows::<D, true>(grid(), out)?;
            }
            let first = self.offset + rows.start * self.cols;
            visit(first..first + block.len(), block)?;
            row = rows.end;
        }
        zero_blocks(range.end..n, force, &mut visit)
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

/// Grid rows `rows` of the lattice's flat positions `x` and velocities `v`, with the
/// coefficients `k = (kx, bv)` of the stencil.
struct RowSpan<'a, S> {
    k: (S, S),
    x: &'a [S],
    v: &'a [S],
    rows: core::ops::Range<usize>,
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
