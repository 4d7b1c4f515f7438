//! The Euler update, component by component: shared by the integrators' Euler kernels and the
//! fused lattice step, so that both compute the same bits.

use crate::Scalar;

/// `v + dt (w f)`, the velocity update of the Euler schemes and the stages of midpoint. In
/// fixed point the acceleration `w f` first, then its increment: each product rounds once at
/// the format's absolute resolution, so the increment's error does not depend on `dt`, while a
/// coefficient `dt w` rounded to the format would carry an error relative to `dt` itself
/// (Q16.16 holds `2^-10 / 3` with 6 significant bits). In floats `(dt w) f`: relative rounding
/// makes both orders equally accurate, and the coefficient is one multiplication per particle
/// instead of one per component.
#[inline(always)]
pub(crate) fn kick<S: Scalar, const D: usize>(v: [S; D], dt: S, w: S, f: [S; D]) -> Option<[S; D]> {
    if S::IS_FIXED {
        crate::vector::add_scaled(v, dt, crate::vector::scale(w, f)?)
    } else {
        crate::vector::add_scaled(v, dt.checked_mul(w)?, f)
    }
}

/// [`kick`] with an overflow flag instead of an `Option`: `(value, false)` exactly when
/// [`kick`] gives `Some(value)`; no branch.
#[inline(always)]
pub(crate) fn kick_flagged<S: Scalar, const D: usize>(v: [S; D], dt: S, w: S, f: [S; D]) -> ([S; D], bool) {
    let mut out = v;
    let mut overflow = false;
    for (o, f) in out.iter_mut().zip(f) {
        let (p, a) = increment_flagged(dt, w, f);
        let (r, b) = o.overflowing_add(p);
        overflow |= a | b;
        *o = r;
    }
    (out, overflow)
}

/// One component of [`kick`]'s increment, `dt (w f)` in fixed point and `(dt w) f` in floats,
/// with an overflow flag (in floats `dt w` is the same for every component of a particle, and
/// the compiler computes it once).
#[inline(always)]
fn increment_flagged<S: Scalar>(dt: S, w: S, f: S) -> (S, bool) {
    let (p, a, b) = if S::IS_FIXED {
        let (acc, a) = w.overflowing_mul(f);
        let (p, b) = dt.overflowing_mul(acc);
        (p, a, b)
    } else {
        let (h, a) = dt.overflowing_mul(w);
        let (p, b) = h.overflowing_mul(f);
        (p, a, b)
    };
    (p, a | b)
}

/// One component of an Euler step with overflow flags: `(x', v', overflow)` for
/// `v' = v + dt (w f)` (in the order of [`kick`]) and `x' = x + dt v` (`SYMPLECTIC`: `x + dt v'`), each operation as
/// [`kick`] and [`vector::add_scaled`](crate::vector::add_scaled) compute it. Shared by the
/// Euler kernels and the fused grid step, so that both compute the same bits.
#[inline(always)]
pub(crate) fn euler_component<S: Scalar, const SYMPLECTIC: bool>(x: S, v: S, w: S, f: S, dt: S) -> (S, S, bool) {
    let (p, a) = increment_flagged(dt, w, f);
    let (nv, c) = v.overflowing_add(p);
    let (q, d) = dt.overflowing_mul(if SYMPLECTIC { nv } else { v });
    let (nx, e) = x.overflowing_add(q);
    (nx, nv, a | c | d | e)
}

/// [`euler_component`] over flat components, with the finiteness key maximum and the overflow
/// flag of the new values.
#[inline(always)]
pub(crate) fn euler_span<S: Scalar, const SYMPLECTIC: bool>(
    (x, v, w, f): (&[S], &[S], &[S], &[S]),
    (nx, nv): (&mut [S], &mut [S]),
    dt: S,
) -> (u32, bool) {
    let (mut key, mut overflow) = (0, false);
    let out = nx.iter_mut().zip(nv.iter_mut());
    for ((ox, ov), (((&x, &v), &w), &f)) in out.zip(x.iter().zip(v).zip(w).zip(f)) {
        let (a, b, o) = euler_component::<S, SYMPLECTIC>(x, v, w, f, dt);
        key = key.max(a.finiteness_key()).max(b.finiteness_key());
        overflow |= o;
        (*ox, *ov) = (a, b);
    }
    (key, overflow)
}
