//! The Euler update, component by component: shared by the integrators' Euler kernels and the
//! fused lattice step, so that both compute the same bits.

use crate::Scalar;
use crate::vector::Overflowed;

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
    let mut flag = Overflowed::default();
    for (o, f) in out.iter_mut().zip(f) {
        let increment = increment_flagged(dt, w, f, &mut flag);
        *o = flag.add(*o, increment);
    }
    (out, flag.0)
}

/// One component of [`kick`]'s increment, `dt (w f)` in fixed point and `(dt w) f` in floats,
/// with an overflow flag (in floats `dt w` is the same for every component of a particle, and
/// the compiler computes it once).
#[inline(always)]
fn increment_flagged<S: Scalar>(dt: S, w: S, f: S, flag: &mut Overflowed) -> S {
    if S::IS_FIXED {
        let acceleration = flag.mul(w, f);
        flag.mul(dt, acceleration)
    } else {
        let coefficient = flag.mul(dt, w);
        flag.mul(coefficient, f)
    }
}

/// One component of an Euler step with overflow flags: `(x', v', overflow)` for
/// `v' = v + dt (w f)` (in the order of [`kick`]) and `x' = x + dt v` (`SYMPLECTIC`: `x + dt v'`), each operation as
/// [`kick`] and [`vector::add_scaled`](crate::vector::add_scaled) compute it. Shared by the
/// Euler kernels and the fused grid step, so that both compute the same bits.
#[inline(always)]
pub(crate) fn euler_component<S: Scalar, const SYMPLECTIC: bool>(
    (x, v, w, f): (S, S, S, S),
    dt: S,
    flag: &mut Overflowed,
) -> (S, S) {
    let increment = increment_flagged(dt, w, f, flag);
    let nv = flag.add(v, increment);
    let displacement = flag.mul(dt, if SYMPLECTIC { nv } else { v });
    (flag.add(x, displacement), nv)
}

/// [`euler_component`] over flat components, with the finiteness key maximum and the overflow
/// flag of the new values.
#[inline(always)]
pub(crate) fn euler_span<S: Scalar, const SYMPLECTIC: bool>(
    (x, v, w, f): (&[S], &[S], &[S], &[S]),
    (nx, nv): (&mut [S], &mut [S]),
    dt: S,
) -> (u32, bool) {
    let (mut key, mut flag) = (0, Overflowed::default());
    let out = nx.iter_mut().zip(nv.iter_mut());
    for ((ox, ov), (((&x, &v), &w), &f)) in out.zip(x.iter().zip(v).zip(w).zip(f)) {
        let (new_x, new_v) = euler_component::<S, SYMPLECTIC>((x, v, w, f), dt, &mut flag);
        key = key.max(new_x.finiteness_key()).max(new_v.finiteness_key());
        (*ox, *ov) = (new_x, new_v);
    }
    (key, flag.0)
}
