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

/// `a / s`, component by component.
pub(crate) fn divide<S: Scalar, const D: usize>(a: [S; D], s: S) -> Option<[S; D]> {
    let mut out = a;
    for o in &mut out {
        *o = o.checked_div(s)?;
    }
    Some(out)
}

/// The unit vector along `a` given its length, or the first axis when the length is zero.
pub(crate) fn direction<S: Scalar, const D: usize>(a: [S; D], length: S) -> Option<[S; D]> {
    if length == S::ZERO {
        Some(core::array::from_fn(|i| if i == 0 { S::ONE } else { S::ZERO }))
    } else {
        divide(a, length)
    }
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

/// Whether any operation of a computation overflowed, for the loops that must not branch
/// (fixed point; float operations never overflow): each operation gives its value as the
/// checked one would, or the wrapped one with the flag raised, and the caller looks at the
/// flag once at the end.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Overflowed(pub(crate) bool);

impl Overflowed {
    /// `a + b`.
    #[inline(always)]
    pub(crate) fn add<S: Scalar>(&mut self, a: S, b: S) -> S {
        self.take(a.overflowing_add(b))
    }

    /// `a - b`.
    #[inline(always)]
    pub(crate) fn sub<S: Scalar>(&mut self, a: S, b: S) -> S {
        self.take(a.overflowing_sub(b))
    }

    /// `a * b`.
    #[inline(always)]
    pub(crate) fn mul<S: Scalar>(&mut self, a: S, b: S) -> S {
        self.take(a.overflowing_mul(b))
    }

    /// The value of a flagged result, raising the flag with it.
    #[inline(always)]
    pub(crate) fn take<T>(&mut self, (value, overflowed): (T, bool)) -> T {
        self.0 |= overflowed;
        value
    }
}

/// The arithmetic a formula is written over once and run two ways: [`Checked`] stops at the
/// first overflow (`None`), [`Overflowed`] never stops (always `Some`, the `?` then compiles
/// away) and raises its flag, for loops that must not branch.
pub(crate) trait Arithmetic<S> {
    /// `a + b`.
    fn plus(&mut self, a: S, b: S) -> Option<S>;
    /// `a - b`.
    fn minus(&mut self, a: S, b: S) -> Option<S>;
    /// `a * b`.
    fn times(&mut self, a: S, b: S) -> Option<S>;
}

/// Checked operations: `None` on the first overflow.
pub(crate) struct Checked;

impl<S: Scalar> Arithmetic<S> for Checked {
    #[inline(always)]
    fn plus(&mut self, a: S, b: S) -> Option<S> {
        a.checked_add(b)
    }
    #[inline(always)]
    fn minus(&mut self, a: S, b: S) -> Option<S> {
        a.checked_sub(b)
    }
    #[inline(always)]
    fn times(&mut self, a: S, b: S) -> Option<S> {
        a.checked_mul(b)
    }
}

impl<S: Scalar> Arithmetic<S> for Overflowed {
    #[inline(always)]
    fn plus(&mut self, a: S, b: S) -> Option<S> {
        Some(self.add(a, b))
    }
    #[inline(always)]
    fn minus(&mut self, a: S, b: S) -> Option<S> {
        Some(self.sub(a, b))
    }
    #[inline(always)]
    fn times(&mut self, a: S, b: S) -> Option<S> {
        Some(self.mul(a, b))
    }
}

/// `a + s * b` with an overflow flag instead of an `Option` ([`Scalar::overflowing_add`]):
/// `(value, false)` exactly when [`add_scaled`] gives `Some(value)`; no branch.
#[inline(always)]
pub(crate) fn add_scaled_flagged<S: Scalar, const D: usize>(a: [S; D], s: S, b: [S; D]) -> ([S; D], bool) {
    let mut out = a;
    let mut flag = Overflowed::default();
    for (o, b) in out.iter_mut().zip(b) {
        let product = flag.mul(s, b);
        *o = flag.add(*o, product);
    }
    (out, flag.0)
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

/// `x / 2`, as the product `x * 0.5` (a multiplication, not a division: the same correctly
/// rounded value): exact for floats (away from the subnormals); fixed point rounds an odd last
/// bit to even. `None` on fixed-point overflow (never for `x` in range).
#[inline(always)]
pub(crate) fn half<S: Scalar>(x: S) -> Option<S> {
    x.checked_mul(S::from_f64(0.5)?)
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
