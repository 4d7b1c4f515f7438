//! Checked arithmetic on `[S; D]` vectors, the building block of every kernel.
//!
//! Each function returns `None` exactly when one component's [`Scalar`] operation does (fixed-point
//! overflow); for floats they always return `Some` and compile to plain arithmetic.

use crate::Scalar;

/// The zero vector.
#[inline(always)]
pub(crate) fn zero<S: Scalar, const D: usize>() -> [S; D] {
    [S::ZERO; D]
}

/// `a + b`.
#[inline(always)]
pub(crate) fn add<S: Scalar, const D: usize>(a: [S; D], b: [S; D]) -> Option<[S; D]> {
    let mut out = a;
    for (o, b) in out.iter_mut().zip(b) {
        *o = o.checked_add(b)?;
    }
    Some(out)
}

/// `a - b`.
#[inline(always)]
pub(crate) fn sub<S: Scalar, const D: usize>(a: [S; D], b: [S; D]) -> Option<[S; D]> {
    let mut out = a;
    for (o, b) in out.iter_mut().zip(b) {
        *o = o.checked_sub(b)?;
    }
    Some(out)
}

/// `s * a`.
#[inline(always)]
pub(crate) fn scale<S: Scalar, const D: usize>(s: S, a: [S; D]) -> Option<[S; D]> {
    let mut out = a;
    for o in &mut out {
        *o = s.checked_mul(*o)?;
    }
    Some(out)
}

/// `a + s * b`.
#[inline(always)]
pub(crate) fn add_scaled<S: Scalar, const D: usize>(a: [S; D], s: S, b: [S; D]) -> Option<[S; D]> {
    let mut out = a;
    for (o, b) in out.iter_mut().zip(b) {
        *o = o.checked_add(s.checked_mul(b)?)?;
    }
    Some(out)
}

/// `a + s * b` with an overflow flag instead of an `Option` ([`Scalar::overflowing_add`]):
/// `(value, false)` exactly when [`add_scaled`] gives `Some(value)`; no branch.
#[inline(always)]
pub(crate) fn add_scaled_flagged<S: Scalar, const D: usize>(a: [S; D], s: S, b: [S; D]) -> ([S; D], bool) {
    let mut out = a;
    let mut overflow = false;
    for (o, b) in out.iter_mut().zip(b) {
        let (p, m) = s.overflowing_mul(b);
        let (r, n) = o.overflowing_add(p);
        overflow |= m | n;
        *o = r;
    }
    (out, overflow)
}

/// `a . b`, summed in index order.
#[inline(always)]
pub(crate) fn dot<S: Scalar, const D: usize>(a: [S; D], b: [S; D]) -> Option<S> {
    let mut acc = S::ZERO;
    for (a, b) in a.into_iter().zip(b) {
        acc = acc.checked_add(a.checked_mul(b)?)?;
    }
    Some(acc)
}

/// `true` when every component is finite.
#[inline(always)]
pub(crate) fn is_finite<S: Scalar, const D: usize>(a: &[S; D]) -> bool {
    a.iter().all(|c| c.is_finite())
}

/// `true` when every value is finite; a branch-free reduction (unlike [`is_finite`]'s
/// short-circuit), vectorised for floats and constant `true` for fixed point.
#[inline(always)]
pub(crate) fn all_finite<S: Scalar>(values: &[S]) -> bool {
    values.iter().fold(true, |ok, v| ok & v.is_finite())
}

/// The largest [`Scalar::finiteness_key`] of `values` (0 for none): the same test as
/// [`all_finite`] as a maximum, which vectorises with fewer instructions on x86-64.
#[inline(always)]
pub(crate) fn finiteness_key<S: Scalar>(values: &[S]) -> u32 {
    values.iter().fold(0, |key, v| key.max(v.finiteness_key()))
}

/// `x / 2`: exact for floats (away from the subnormals); fixed point rounds an odd last bit
/// to even. `None` on fixed-point overflow (never for `x` in range).
#[inline(always)]
pub(crate) fn half<S: Scalar>(x: S) -> Option<S> {
    x.checked_div(S::ONE.checked_add(S::ONE)?)
}

/// The overflow error of particle `i`.
#[inline(always)]
pub(crate) const fn overflow(i: usize) -> crate::StepError {
    crate::StepError::Overflow { particle: Some(i) }
}

/// Checks a force parameter: finite and not negative.
pub(crate) fn non_negative<S: Scalar>(
    value: S,
    parameter: crate::Parameter,
    index: Option<usize>,
) -> Result<S, crate::ConfigError> {
    if value.is_finite() && value >= S::ZERO {
        Ok(value)
    } else {
        Err(crate::ConfigError::InvalidParameter { parameter, index })
    }
}
