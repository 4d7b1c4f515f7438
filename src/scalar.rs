//! The number types a system can be simulated in.
//!
//! Every algorithm in the crate is written once over [`Scalar`]. The trait is implemented for
//! `f32` and `f64` (by a small macro) and generically for the signed 32- and 64-bit fixed-point
//! types of the [`fixed`] crate (`FixedI32<Frac>`, `FixedI64<Frac>`; Q16.16 is
//! [`fixed::types::I16F16`], Q8.24 is [`fixed::types::I8F24`]).
//!
//! # Numeric behaviour
//!
//! Kernels only use the `checked_*` methods. For floats these always return `Some` (IEEE 754
//! arithmetic, round to nearest; overflow gives an infinity, invalid operations give NaN) and the
//! step then rejects any non-finite result. For fixed-point types they return `None` on overflow
//! (never wrap, never saturate silently), and the step reports
//! [`StepError::Overflow`](crate::StepError::Overflow). The operator supertraits are there for
//! callers' convenience; with fixed-point they panic in debug builds and wrap in release builds on
//! overflow, exactly as the `fixed` crate defines them, so the library never uses them.

use core::fmt::{Debug, Display};
use core::ops::{Add, Div, Mul, Neg, Sub};

use fixed::types::extra::{LeEqU32, LeEqU64};
use fixed::{FixedI32, FixedI64};

/// A real-number type the crate can simulate in: `f32`, `f64` or a signed fixed-point type.
///
/// # Examples
///
/// ```
/// use fixed::types::I16F16;
/// use motes::Scalar;
///
/// fn half<S: Scalar>(x: S) -> Option<S> {
///     x.checked_mul(S::from_f64(0.5)?)
/// }
/// assert_eq!(half(3.0_f64), Some(1.5));
/// assert_eq!(half(I16F16::from_bits(3 << 16)), Some(I16F16::from_bits(3 << 15)));
/// // Fixed-point overflow is reported, never wrapped:
/// assert_eq!(I16F16::MAX.checked_add(I16F16::ONE), None);
/// ```
pub trait Scalar:
    Copy
    + Default
    + PartialEq
    + PartialOrd
    + Debug
    + Display
    + Send
    + Sync
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// Additive identity.
    const ZERO: Self;
    /// Multiplicative identity.
    const ONE: Self;
    /// Short name used in reports: `"f32"`, `"f64"`, `"q16.16"`, `"q8.24"`...
    const NAME: &'static str;
    /// `true` for fixed-point types (exact, deterministic, range-limited arithmetic).
    const IS_FIXED: bool;
    /// The resolution at 1: the distance from 1 to the next larger value (`f32::EPSILON`,
    /// `f64::EPSILON`, or one step of the fixed-point format).
    const EPSILON: Self;

    /// `self + rhs`; `None` on fixed-point overflow. Floats always return `Some`.
    fn checked_add(self, rhs: Self) -> Option<Self>;
    /// `self - rhs`; `None` on fixed-point overflow. Floats always return `Some`.
    fn checked_sub(self, rhs: Self) -> Option<Self>;
    /// `self * rhs`; `None` on fixed-point overflow. Floats always return `Some` (IEEE, round
    /// to nearest even). Fixed-point rounds the exact product to nearest, ties to even (the
    /// `fixed` crate's own `*` truncates, which biases long runs).
    fn checked_mul(self, rhs: Self) -> Option<Self>;
    /// `self / rhs`; `None` on fixed-point overflow or division by zero. Floats always return
    /// `Some` (IEEE, round to nearest even; division by zero gives an infinity or NaN, which the
    /// step rejects as non-finite). Fixed point rounds the exact quotient to nearest, ties to
    /// even (the `fixed` crate's own `/` truncates towards zero, which biases long runs).
    fn checked_div(self, rhs: Self) -> Option<Self>;
    /// `-self`; `None` on fixed-point overflow (`-MIN`). Floats always return `Some`.
    fn checked_neg(self) -> Option<Self>;
    /// Square root; `None` for negative input. Floats: NaN input gives `Some(NaN)`. With the
    /// `micromath` feature, `f32` uses micromath's bit-manipulation approximation (relative error
    /// up to 6.1 %, see the README); otherwise the correctly rounded `libm` result.
    /// Fixed-point: exact floor of the true root.
    fn checked_sqrt(self) -> Option<Self>;
    /// `false` for infinities and NaN; always `true` for fixed-point.
    fn is_finite(self) -> bool;

    /// Natural logarithm; `None` for zero or negative input, or on fixed-point overflow.
    /// Floats: `libm`'s `logf` / `log` (within 1 ulp). The default, used by fixed point:
    /// `x = 2^k m` with `m` in `[1/sqrt 2, sqrt 2]` (exact doublings, rounded halvings), then
    /// `ln m = 2 atanh(z)`, `z = (m - 1)/(m + 1)`, `|z| <= 0.172`, by its series to `z^11`
    /// (truncation below `1.3e-10`), plus `k ln 2`: in Q16.16 and Q8.24 within 2 LSB on
    /// `[0.5, 2]`, plus half an LSB of `ln 2` per halving or doubling outside it.
    ///
    /// # Examples
    ///
    /// ```
    /// use fixed::types::I16F16;
    /// use motes::Scalar;
    /// let x = I16F16::lit("1.5").checked_ln().unwrap();
    /// assert!((x.to_f64() - 1.5_f64.ln()).abs() <= 2.0 / 65536.0);
    /// assert_eq!(Scalar::checked_ln(0.0_f32), None);
    /// ```
    fn checked_ln(self) -> Option<Self> {
        if self <= Self::ZERO {
            return None;
        }
        let two = Self::ONE.checked_add(Self::ONE)?;
        let (high, low) =
            (Self::from_f64(core::f64::consts::SQRT_2)?, Self::from_f64(core::f64::consts::FRAC_1_SQRT_2)?);
        let (mut m, mut k) = (self, Self::ZERO);
        // at most 128 halvings or doublings: enough for every format with up to 64 bits
        for _ in 0..128 {
            if m > high {
                m = m.checked_div(two)?;
                k = k.checked_add(Self::ONE)?;
            } else if m < low {
                m = m.checked_mul(two)?;
                k = k.checked_sub(Self::ONE)?;
            } else {
                break;
            }
        }
        // ln m = w (1 + z^2/3 + z^4/5 + ...), w = 2z, by Horner: every rounding after the
        // first is scaled down by z^2 <= 0.03
        let w = m.checked_sub(Self::ONE)?.checked_mul(two)?.checked_div(m.checked_add(Self::ONE)?)?;
        let z2 = w.checked_mul(w)?.checked_div(two.checked_mul(two)?)?;
        let mut series = Self::ZERO;
        for n in [11.0, 9.0, 7.0, 5.0, 3.0] {
            series = series.checked_add(Self::from_f64(1.0 / n)?)?.checked_mul(z2)?;
        }
        let ln2 = Self::from_f64(core::f64::consts::LN_2)?;
        w.checked_add(w.checked_mul(series)?)?.checked_add(k.checked_mul(ln2)?)
    }

    /// The value's exponent field as an integer key: a set of values is finite exactly when
    /// the largest key is below [`NON_FINITE_KEY`](Self::NON_FINITE_KEY). A maximum is a
    /// branch-free reduction that vectorises well (two integer operations a value). Default:
    /// 0 for finite values, 1 otherwise (fixed point: always 0).
    ///
    /// # Examples
    ///
    /// ```
    /// use motes::Scalar;
    /// let key = [1.0_f32, -3e38, 5e-45].iter().map(|v| v.finiteness_key()).max().unwrap();
    /// assert!(key < f32::NON_FINITE_KEY);
    /// assert_eq!(f32::NAN.finiteness_key(), f32::NON_FINITE_KEY);
    /// ```
    #[inline(always)]
    fn finiteness_key(self) -> u32 {
        u32::from(!self.is_finite())
    }
    /// The smallest [`finiteness_key`](Self::finiteness_key) of a non-finite value.
    const NON_FINITE_KEY: u32 = 1;
    /// Converts from `f64`, rounding to nearest; `None` if `value` is NaN, infinite, or out of
    /// the type's range (never panics, unlike `fixed`'s `from_num`). `f32` returns `None` when
    /// the rounded value overflows to infinity.
    fn from_f64(value: f64) -> Option<Self>;
    /// Converts to `f64` (exact for every type here but `FixedI64` with more than 53 significant
    /// bits, which rounds to nearest).
    fn to_f64(self) -> f64;
    /// Absolute value; `None` on fixed-point overflow (`MIN`).
    fn checked_abs(self) -> Option<Self> {
        if self < Self::ZERO { self.checked_neg() } else { Some(self) }
    }

    /// `self + rhs` with an overflow flag instead of an `Option`: `(sum, false)` exactly when
    /// [`checked_add`](Self::checked_add) gives `Some(sum)`, and `(unspecified, true)` when it
    /// gives `None`. Kernels that OR the flags together run without early exits, which lets the
    /// compiler vectorise them (fixed point: a wrapping add and a sign test, no branch). The
    /// default derives it from `checked_add`.
    ///
    /// # Examples
    ///
    /// ```
    /// use fixed::types::I16F16;
    /// use motes::Scalar;
    /// assert_eq!(Scalar::overflowing_add(1.5_f32, 2.0), (3.5, false));
    /// assert_eq!(Scalar::overflowing_add(I16F16::MAX, I16F16::DELTA).1, true);
    /// ```
    #[inline(always)]
    fn overflowing_add(self, rhs: Self) -> (Self, bool) {
        self.checked_add(rhs).map_or((Self::ZERO, true), |r| (r, false))
    }

    /// `self - rhs` with an overflow flag, as [`overflowing_add`](Self::overflowing_add) is to
    /// [`checked_add`](Self::checked_add).
    ///
    /// # Examples
    ///
    /// ```
    /// use fixed::types::I16F16;
    /// use motes::Scalar;
    /// assert_eq!(Scalar::overflowing_sub(1.5_f64, 2.0), (-0.5, false));
    /// assert_eq!(Scalar::overflowing_sub(I16F16::MIN, I16F16::DELTA).1, true);
    /// ```
    #[inline(always)]
    fn overflowing_sub(self, rhs: Self) -> (Self, bool) {
        self.checked_sub(rhs).map_or((Self::ZERO, true), |r| (r, false))
    }

    /// `self * rhs` with an overflow flag, as [`overflowing_add`](Self::overflowing_add) is to
    /// [`checked_add`](Self::checked_add): the same rounding as
    /// [`checked_mul`](Self::checked_mul) (fixed point: to nearest, ties to even, branch-free).
    ///
    /// # Examples
    ///
    /// ```
    /// use fixed::types::I16F16;
    /// use motes::Scalar;
    /// let q = I16F16::from_bits;
    /// assert_eq!(Scalar::overflowing_mul(q(3), q(1 << 15)), (q(2), false)); // 1.5 ulp -> 2
    /// assert_eq!(Scalar::overflowing_mul(q(300 << 16), q(300 << 16)).1, true);
    /// ```
    #[inline(always)]
    fn overflowing_mul(self, rhs: Self) -> (Self, bool) {
        self.checked_mul(rhs).map_or((Self::ZERO, true), |r| (r, false))
    }

    /// What [`checked_mul`](Self::checked_mul) rounds off, in units of the last place:
    /// `(self rhs - self.checked_mul(rhs)) / EPSILON`, exact, in `[-1/2, 1/2]`. Fixed point
    /// only (the implicit solvers evaluate forces at positions `x + h v` that round to the
    /// format, and correct the residual for the part rounded off); zero for floats, whose
    /// rounding is relative, and when the product overflows. The default is zero.
    ///
    /// # Examples
    ///
    /// ```
    /// use fixed::types::I16F16;
    /// use motes::Scalar;
    /// let q = I16F16::from_bits;
    /// // 3 ulp times 1/4 is 0.75 ulp: rounded to 1 ulp, a quarter of a unit below it
    /// assert_eq!(q(3).mul_rounding(q(1 << 14)), I16F16::from_num(-0.25));
    /// assert_eq!(I16F16::ONE.mul_rounding(q(5)), I16F16::ZERO); // exact
    /// assert_eq!(1.5_f32.mul_rounding(0.1), 0.0);
    /// ```
    #[inline]
    #[must_use]
    fn mul_rounding(self, rhs: Self) -> Self {
        let _ = rhs;
        Self::ZERO
    }
}

macro_rules! impl_float {
    ($t:ty, $bits:ty, $name:literal, $sqrt:expr, $ln:expr) => {
        impl Scalar for $t {
            const ZERO: Self = 0.0;
            const ONE: Self = 1.0;
            const NAME: &'static str = $name;
            const IS_FIXED: bool = false;
            const EPSILON: Self = <$t>::EPSILON;

            #[inline(always)]
            fn checked_add(self, rhs: Self) -> Option<Self> {
                Some(self + rhs)
            }
            #[inline(always)]
            fn checked_sub(self, rhs: Self) -> Option<Self> {
                Some(self - rhs)
            }
            #[inline(always)]
            fn checked_mul(self, rhs: Self) -> Option<Self> {
                Some(self * rhs)
            }
            #[inline(always)]
            fn checked_div(self, rhs: Self) -> Option<Self> {
                Some(self / rhs)
            }
            #[inline(always)]
            fn checked_abs(self) -> Option<Self> {
                // branch-free (the default's sign test mispredicts on residuals of random sign)
                Some(<$t>::abs(self))
            }
            #[inline(always)]
            fn checked_neg(self) -> Option<Self> {
                Some(-self)
            }
            #[inline(always)]
            fn overflowing_add(self, rhs: Self) -> (Self, bool) {
                (self + rhs, false)
            }
            #[inline(always)]
            fn overflowing_sub(self, rhs: Self) -> (Self, bool) {
                (self - rhs, false)
            }
            #[inline(always)]
            fn overflowing_mul(self, rhs: Self) -> (Self, bool) {
                (self * rhs, false)
            }
            #[inline]
            fn checked_sqrt(self) -> Option<Self> {
                if self < 0.0 { None } else { Some($sqrt(self)) }
            }
            #[inline]
            fn checked_ln(self) -> Option<Self> {
                if self > 0.0 { Some($ln(self)) } else { None }
            }
            #[inline(always)]
            fn is_finite(self) -> bool {
                // On the exponent bits, not a float comparison: on cores without an FPU a
                // comparison is a soft-float library call.
                const EXPONENT: $bits = (<$bits>::MAX >> 1) & !((1 << (<$t>::MANTISSA_DIGITS - 1)) - 1);
                self.to_bits() & EXPONENT != EXPONENT
            }
            // The exponent field in the top 32 bits of the representation (the whole word of
            // an f32, the high word of an f64).
            const NON_FINITE_KEY: u32 = {
                const EXPONENT: $bits = (<$bits>::MAX >> 1) & !((1 << (<$t>::MANTISSA_DIGITS - 1)) - 1);
                (EXPONENT >> (<$bits>::BITS - 32)) as u32
            };
            #[inline(always)]
            #[allow(clippy::cast_possible_truncation)]
            fn finiteness_key(self) -> u32 {
                (self.to_bits() >> (<$bits>::BITS - 32)) as u32 & Self::NON_FINITE_KEY
            }
            #[inline]
            #[allow(clippy::cast_possible_truncation)]
            fn from_f64(value: f64) -> Option<Self> {
                let v = value as $t;
                if Scalar::is_finite(v) { Some(v) } else { None }
            }
            #[inline(always)]
            fn to_f64(self) -> f64 {
                f64::from(self)
            }
        }
    };
}

#[cfg(not(feature = "micromath"))]
impl_float!(f32, u32, "f32", libm::sqrtf, libm::logf);
#[cfg(feature = "micromath")]
impl_float!(f32, u32, "f32", |x: f32| micromath::F32(x).sqrt().0, libm::logf);
impl_float!(f64, u64, "f64", libm::sqrt, libm::log);

/// Round-half-to-even fixed-point product of raw bits `a * b >> frac`, `None` if the rounded
/// result does not fit. Symmetric (`mul(-a, b) == -mul(a, b)`) and unbiased, unlike truncation,
/// so rounding errors do not drift in one direction over many steps.
/// The exact product `a b` of two `i32`, widened: `i64::from(a) * i64::from(b)`, except on
/// ARMv6-M (Cortex-M0/M0+, the Arm targets without 32-bit atomics), which has no 32 x 32 -> 64
/// multiply: there LLVM calls the general 64 x 64 `__aeabi_lmul` (about 45 instructions with
/// its call), and [`wide_mul_halves`] does it inline in about 20.
#[inline(always)]
fn wide_mul_i32(a: i32, b: i32) -> i64 {
    if cfg!(all(target_arch = "arm", not(target_has_atomic = "32"))) {
        wide_mul_halves(a, b)
    } else {
        i64::from(a) * i64::from(b)
    }
}

/// `a b` from 16-bit halves, `a = ah 2^16 + al` with `ah` signed and `al` unsigned: four
/// 32-bit products, none of which overflows (`|ah bh| <= 2^30`, `|ah bl|, |al bh| < 2^31`,
/// `al bl < 2^32`), summed exactly in `i64`.
#[inline(always)]
#[allow(clippy::cast_possible_wrap, clippy::cast_sign_loss)]
fn wide_mul_halves(a: i32, b: i32) -> i64 {
    let (ah, al) = (a >> 16, (a & 0xffff) as u32);
    let (bh, bl) = (b >> 16, (b & 0xffff) as u32);
    let high = i64::from(ah * bh) << 32;
    let middle = (i64::from(ah * bl as i32) + i64::from(al as i32 * bh)) << 16;
    high + middle + i64::from(al * bl)
}

macro_rules! round_mul {
    ($name:ident, $bits:ty, $wide:ty, $product:expr) => {
        #[inline(always)]
        fn $name(a: $bits, b: $bits, frac: u32) -> Option<$bits> {
            let p = $product(a, b); // |a b| < 2^(2 bits - 2): no overflow
            if frac == 0 {
                return <$bits>::try_from(p).ok();
            }
            // Branch-free round half to even: adding `half - 1` carries into the integer part
            // exactly when the remainder exceeds one half, and the integer part's lowest bit
            // tips a tie up when that part is odd. `|p| < 2^(2 bits - 2)`: no overflow.
            let half: $wide = 1 << (frac - 1);
            let odd = (p >> frac) & 1;
            <$bits>::try_from((p + (half - 1) + odd) >> frac).ok()
        }
    };
}
round_mul!(mul_i32, i32, i64, wide_mul_i32);
round_mul!(mul_i64, i64, i128, |a: i64, b: i64| i128::from(a) * i128::from(b));

/// What [`round_mul!`]'s product rounds off, as raw bits of the same format: the exact
/// product less the rounded one, `p - (r << frac)` in units of `2^-2 frac`, which is `2^frac`
/// times the remainder in units of the last place, so as bits of the format it is that
/// remainder. `None` when the rounded product overflows.
macro_rules! round_rem {
    ($name:ident, $bits:ty, $wide:ty, $product:expr) => {
        #[inline]
        fn $name(a: $bits, b: $bits, frac: u32) -> Option<$bits> {
            let p = $product(a, b);
            if frac == 0 {
                return Some(0);
            }
            let half: $wide = 1 << (frac - 1);
            let r = (p + (half - 1) + ((p >> frac) & 1)) >> frac;
            <$bits>::try_from(r).ok()?;
            // |p - (r << frac)| <= 2^(frac - 1): fits the narrow type
            <$bits>::try_from(p - (r << frac)).ok()
        }
    };
}
round_rem!(rem_i32, i32, i64, wide_mul_i32);
round_rem!(rem_i64, i64, i128, |a: i64, b: i64| i128::from(a) * i128::from(b));

/// [`round_mul!`]'s product with an overflow flag instead of an `Option`, without a branch:
/// `(bits, false)` exactly when the checked product is `Some(bits)`.
macro_rules! round_mul_flag {
    ($name:ident, $bits:ty, $wide:ty, $product:expr) => {
        #[inline(always)]
        #[allow(clippy::cast_possible_truncation)]
        fn $name(a: $bits, b: $bits, frac: u32) -> ($bits, bool) {
            let p = $product(a, b);
            let r = if frac == 0 {
                p
            } else {
                let half: $wide = 1 << (frac - 1);
                (p + (half - 1) + ((p >> frac) & 1)) >> frac
            };
            let narrow = r as $bits;
            (narrow, <$wide>::from(narrow) != r)
        }
    };
}
round_mul_flag!(mul_flag_i32, i32, i64, wide_mul_i32);
round_mul_flag!(mul_flag_i64, i64, i128, |a: i64, b: i64| i128::from(a) * i128::from(b));

/// Round-half-to-even fixed-point quotient of raw bits `(a << frac) / b`, `None` if `b` is
/// zero or the rounded result does not fit. Symmetric and unbiased, like [`round_mul!`].
macro_rules! round_div {
    ($name:ident, $bits:ty, $wide:ty) => {
        #[inline]
        fn $name(a: $bits, b: $bits, frac: u32) -> Option<$bits> {
            if b == 0 {
                return None;
            }
            // |a << frac| <= 2^(2 bits - 1): fits the wide type, and so do the quotient and
            // twice the remainder (|r| < |b| <= 2^(bits - 1)).
            let (n, d) = (<$wide>::from(a) << frac, <$wide>::from(b));
            let (Some(q), Some(r)) = (n.checked_div(d), n.checked_rem(d)) else { return None };
            let (twice, size) = ((2 * r).abs(), d.abs());
            let up = twice > size || (twice == size && q & 1 != 0);
            // away from zero by one: the sign of the exact quotient is that of n * d
            let q = if up { if (n < 0) == (d < 0) { q + 1 } else { q - 1 } } else { q };
            <$bits>::try_from(q).ok()
        }
    };
}
round_div!(div_i32, i32, i64);
round_div!(div_i64, i64, i128);

macro_rules! impl_fixed {
    ($fixed:ident, $leq:ident, $mul:ident, $mul_flag:ident, $div:ident, $rem:ident) => {
        impl<Frac> Scalar for $fixed<Frac>
        where
            Frac: $leq + Send + Sync + 'static,
        {
            const ZERO: Self = Self::ZERO;
            const ONE: Self = {
                assert!(Self::INT_NBITS >= 2, "a fixed-point Scalar needs at least 2 integer bits to hold 1");
                Self::from_bits(1 << Self::FRAC_NBITS)
            };
            const NAME: &'static str = fixed_name(Self::INT_NBITS, Self::FRAC_NBITS);
            const IS_FIXED: bool = true;
            const EPSILON: Self = Self::DELTA;

            #[inline(always)]
            fn checked_add(self, rhs: Self) -> Option<Self> {
                $fixed::checked_add(self, rhs)
            }
            #[inline(always)]
            fn checked_sub(self, rhs: Self) -> Option<Self> {
                $fixed::checked_sub(self, rhs)
            }
            #[inline(always)]
            fn checked_mul(self, rhs: Self) -> Option<Self> {
                $mul(self.to_bits(), rhs.to_bits(), Self::FRAC_NBITS).map(Self::from_bits)
            }
            // Thumb tests the overflow flag of the add itself (the intrinsic); elsewhere a sign
            // test on the wrapped result, which vectorises (the intrinsic does not). Measured:
            // fewer Cortex-M instructions, and the host's vector loops.
            #[inline(always)]
            fn overflowing_add(self, rhs: Self) -> (Self, bool) {
                let (a, b) = (self.to_bits(), rhs.to_bits());
                if cfg!(target_arch = "arm") {
                    let (r, overflow) = a.overflowing_add(b);
                    return (Self::from_bits(r), overflow);
                }
                // Overflow exactly when both operands differ in sign from the wrapped sum.
                let r = a.wrapping_add(b);
                (Self::from_bits(r), (a ^ r) & (b ^ r) < 0)
            }
            #[inline(always)]
            fn overflowing_sub(self, rhs: Self) -> (Self, bool) {
                let (a, b) = (self.to_bits(), rhs.to_bits());
                if cfg!(target_arch = "arm") {
                    let (r, overflow) = a.overflowing_sub(b);
                    return (Self::from_bits(r), overflow);
                }
                // Overflow exactly when the operands differ in sign and the result's sign is not
                // the minuend's.
                let r = a.wrapping_sub(b);
                (Self::from_bits(r), (a ^ b) & (a ^ r) < 0)
            }
            #[inline(always)]
            fn overflowing_mul(self, rhs: Self) -> (Self, bool) {
                let (r, overflow) = $mul_flag(self.to_bits(), rhs.to_bits(), Self::FRAC_NBITS);
                (Self::from_bits(r), overflow)
            }
            #[inline(always)]
            fn checked_div(self, rhs: Self) -> Option<Self> {
                $div(self.to_bits(), rhs.to_bits(), Self::FRAC_NBITS).map(Self::from_bits)
            }
            #[inline]
            fn mul_rounding(self, rhs: Self) -> Self {
                $rem(self.to_bits(), rhs.to_bits(), Self::FRAC_NBITS).map_or(Self::ZERO, Self::from_bits)
            }
            #[inline(always)]
            fn checked_neg(self) -> Option<Self> {
                $fixed::checked_neg(self)
            }
            #[inline]
            fn checked_sqrt(self) -> Option<Self> {
                $fixed::checked_sqrt(self)
            }
            #[inline(always)]
            fn is_finite(self) -> bool {
                true
            }
            #[inline]
            fn from_f64(value: f64) -> Option<Self> {
                $fixed::checked_from_num(value)
            }
            #[inline]
            fn to_f64(self) -> f64 {
                $fixed::to_num::<f64>(self)
            }
        }
    };
}

impl_fixed!(FixedI32, LeEqU32, mul_i32, mul_flag_i32, div_i32, rem_i32);
impl_fixed!(FixedI64, LeEqU64, mul_i64, mul_flag_i64, div_i64, rem_i64);

/// Report name of a fixed-point format, `"q<int>.<frac>"`, for the formats that have a short
/// name here; others are reported as `"fixed"`.
const fn fixed_name(int_bits: u32, frac_bits: u32) -> &'static str {
    match (int_bits, frac_bits) {
        (16, 16) => "q16.16",
        (8, 24) => "q8.24",
        (24, 8) => "q24.8",
        (32, 32) => "q32.32",
        _ => "fixed",
    }
}

#[cfg(test)]
#[allow(clippy::cast_possible_truncation, clippy::cast_possible_wrap, clippy::cast_sign_loss)]
mod tests {
    use super::*;
    use fixed::types::{I8F24, I16F16};
    use motes_testkit::rng::Xorshift;

    /// The fixed-point logarithm against `f64`'s, in LSB: on `[0.5, 2]` (the stretches of
    /// elements) within 2 LSB; over the whole positive range within 2 LSB plus half an LSB per
    /// halving or doubling (`|k|`, the exponent of the range reduction).
    fn ln_error<S: Scalar>(lsb: f64, max: f64) {
        let mut worst_near = 0.0_f64;
        let mut x = lsb;
        while x < max {
            let got = S::from_f64(x).unwrap();
            let exact = got.to_f64().ln();
            let err = (got.checked_ln().unwrap().to_f64() - exact).abs() / lsb;
            let k = got.to_f64().log2().round().abs();
            assert!(err <= 2.0 + 0.5 * k, "{} ln {x}: {err} LSB", S::NAME);
            if (0.5..=2.0).contains(&x) {
                worst_near = worst_near.max(err);
            }
            x *= 1.001;
        }
        assert!(worst_near <= 2.0, "{}: {worst_near} LSB", S::NAME);
        assert_eq!(S::ZERO.checked_ln(), None);
    }

    #[test]
    fn fixed_point_ln_is_accurate() {
        ln_error::<I16F16>(1.0 / 65536.0, 32767.0);
        ln_error::<I8F24>(1.0 / 16_777_216.0, 127.0);
        assert_eq!(Scalar::checked_ln(-1.0_f64), None);
        assert_eq!(Scalar::checked_ln(1.0_f32), Some(0.0));
    }

    /// Random operands of every magnitude (a random number of the low bits, random sign), from
    /// a xorshift generator started at `seed`.
    fn operands(seed: u64) -> impl FnMut() -> i64 {
        let mut rng = Xorshift(seed);
        move || {
            let seed = rng.next_u64();
            let v = (seed as i64) >> (seed >> 58).min(62);
            if seed & 1 == 0 { v } else { -v }
        }
    }

    #[test]
    fn float_finiteness_by_bits() {
        for x in [0.0_f32, -0.0, 1.0, f32::MAX, f32::MIN_POSITIVE, 1e-45, -3.5] {
            assert!(Scalar::is_finite(x), "{x}");
        }
        for x in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -f32::NAN] {
            assert!(!Scalar::is_finite(x), "{x}");
        }
        for x in [0.0_f64, f64::MAX, -f64::MIN_POSITIVE, 5e-324] {
            assert!(Scalar::is_finite(x), "{x}");
        }
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert!(!Scalar::is_finite(x), "{x}");
        }
    }

    /// The finiteness key tells finite from non-finite exactly: every special value and
    /// random bit patterns (fixed seed) of both float widths, and fixed point.
    #[test]
    fn finiteness_key_matches_is_finite() {
        fn agree<S: Scalar + core::fmt::Debug>(x: S) {
            assert_eq!(x.finiteness_key() < S::NON_FINITE_KEY, Scalar::is_finite(x), "{x:?}");
        }
        for x in [0.0_f32, -0.0, 1e-45, f32::MAX, f32::MIN, f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -f32::NAN] {
            agree(x);
        }
        for x in [0.0_f64, 5e-324, f64::MAX, f64::MIN, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            agree(x);
        }
        agree(I16F16::MAX);
        agree(I16F16::MIN);
        let mut rng = Xorshift(0x1234_5678_9abc_def1);
        for _ in 0..100_000 {
            let seed = rng.next_u64();
            agree(f64::from_bits(seed));
            agree(f32::from_bits(seed as u32));
            agree(f32::from_bits((seed >> 32) as u32 | 0x7f80_0000)); // all-ones exponents
        }
    }

    #[test]
    fn fixed_conversion_never_panics() {
        assert_eq!(I16F16::from_f64(f64::NAN), None);
        assert_eq!(I16F16::from_f64(f64::INFINITY), None);
        assert_eq!(I16F16::from_f64(40_000.0), None);
        assert_eq!(I8F24::from_f64(128.0), None);
        assert_eq!(I8F24::from_f64(-128.0), Some(I8F24::MIN));
        assert_eq!(<I16F16 as Scalar>::NAME, "q16.16");
        assert_eq!(<I8F24 as Scalar>::NAME, "q8.24");
        assert_eq!(f32::from_f64(1e300), None);
    }

    #[test]
    fn fixed_multiplication_rounds_to_nearest_even() {
        let q = |bits: i32| I16F16::from_bits(bits);
        // 3 ulp * 0.5 = 1.5 ulp -> 2 (even); 5 * 0.5 = 2.5 -> 2; 7 * 0.5 = 3.5 -> 4
        let half = q(1 << 15);
        assert_eq!(Scalar::checked_mul(q(3), half), Some(q(2)));
        assert_eq!(Scalar::checked_mul(q(5), half), Some(q(2)));
        assert_eq!(Scalar::checked_mul(q(7), half), Some(q(4)));
        assert_eq!(Scalar::checked_mul(q(-3), half), Some(q(-2)));
        assert_eq!(Scalar::checked_mul(q(-7), half), Some(q(-4)));
        // 0.75 ulp -> 1, 0.25 ulp -> 0, and symmetric
        assert_eq!(Scalar::checked_mul(q(3), q(1 << 14)), Some(q(1)));
        assert_eq!(Scalar::checked_mul(q(-3), q(1 << 14)), Some(q(-1)));
        assert_eq!(Scalar::checked_mul(q(1), q(1 << 14)), Some(q(0)));
        // exact products are exact; the largest in range fits, one more does not
        assert_eq!(Scalar::checked_mul(q(3 << 16), q(-5 << 15)), Some(q(-15 << 15)));
        assert_eq!(Scalar::checked_mul(I16F16::MAX, I16F16::ONE), Some(I16F16::MAX));
        assert_eq!(Scalar::checked_mul(I16F16::MIN, -I16F16::ONE), None);
        assert_eq!(
            Scalar::checked_mul(fixed::types::I32F32::MIN, fixed::types::I32F32::ONE),
            Some(fixed::types::I32F32::MIN)
        );
    }

    /// The branch-free rounding against the definition (floor, remainder, tie to even), in
    /// i128, on random operands of every magnitude (fixed seed) and on ties and extremes.
    #[test]
    fn fixed_multiplication_matches_the_definition() {
        fn reference(a: i128, b: i128, frac: u32, min: i128, max: i128) -> Option<i128> {
            let (p, one) = (a * b, 1_i128 << frac);
            let (floor, rem) = (p.div_euclid(one), p.rem_euclid(one));
            let up = rem > one / 2 || (rem == one / 2 && floor % 2 != 0);
            Some(floor + i128::from(up)).filter(|r| (min..=max).contains(r))
        }
        let mut next = operands(0x2545_f491_4f6c_dd1d_u64);
        let check32 = |a: i32, b: i32| {
            let want = reference(a.into(), b.into(), 16, i32::MIN.into(), i32::MAX.into());
            let got = Scalar::checked_mul(I16F16::from_bits(a), I16F16::from_bits(b)).map(|r| i128::from(r.to_bits()));
            assert_eq!(got, want, "q16.16 {a} * {b}");
            let want = reference(a.into(), b.into(), 24, i32::MIN.into(), i32::MAX.into());
            let got = Scalar::checked_mul(I8F24::from_bits(a), I8F24::from_bits(b)).map(|r| i128::from(r.to_bits()));
            assert_eq!(got, want, "q8.24 {a} * {b}");
        };
        let check64 = |a: i64, b: i64| {
            let want = reference(a.into(), b.into(), 32, i64::MIN.into(), i64::MAX.into());
            let q = fixed::types::I32F32::from_bits;
            let got = Scalar::checked_mul(q(a), q(b)).map(|r| i128::from(r.to_bits()));
            assert_eq!(got, want, "q32.32 {a} * {b}");
        };
        let edges32 = [0, 1, -1, 1 << 15, -(1 << 15), 3 << 15, i32::MAX, i32::MIN, i32::MAX - 1, i32::MIN + 1];
        let edges64 = [0, 1, -1, 1 << 31, -(1 << 31), 3 << 31, i64::MAX, i64::MIN, i64::MAX - 1, i64::MIN + 1];
        for (a, b) in edges32.iter().flat_map(|&a| edges32.iter().map(move |&b| (a, b))) {
            check32(a, b);
        }
        for (a, b) in edges64.iter().flat_map(|&a| edges64.iter().map(move |&b| (a, b))) {
            check64(a, b);
        }
        for _ in 0..100_000 {
            let (a, b) = (next(), next());
            check32(a as i32, b as i32);
            check64(a, b);
        }
    }

    /// `mul_rounding` is the exact product less the rounded one, in units of the last place
    /// (as raw bits of the format: `a b - r 2^frac`), zero where the product overflows.
    #[test]
    fn fixed_mul_rounding_is_what_the_product_rounds_off() {
        fn reference(a: i128, b: i128, frac: u32, min: i128, max: i128) -> i128 {
            let (p, one) = (a * b, 1_i128 << frac);
            let (floor, rem) = (p.div_euclid(one), p.rem_euclid(one));
            let r = floor + i128::from(rem > one / 2 || (rem == one / 2 && floor % 2 != 0));
            if (min..=max).contains(&r) { p - r * one } else { 0 }
        }
        let mut next = operands(0x9e37_79b9_7f4a_7c15_u64);
        for i in 0..100_000 {
            let (a, b) = if i < 100 { ((i % 10) - 5, 1 << (i / 10)) } else { (next() as i32, next() as i32) };
            let (a, b) = if i % 2 == 0 { (a >> 12, b >> 12) } else { (a, b) }; // products that fit, too
            let want = reference(a.into(), b.into(), 16, i32::MIN.into(), i32::MAX.into());
            let got = I16F16::from_bits(a).mul_rounding(I16F16::from_bits(b)).to_bits();
            assert_eq!(i128::from(got), want, "q16.16 {a} * {b}");
            assert!(2 * i128::from(got).abs() <= 1 << 16);
            let want = reference(a.into(), b.into(), 24, i32::MIN.into(), i32::MAX.into());
            assert_eq!(i128::from(I8F24::from_bits(a).mul_rounding(I8F24::from_bits(b)).to_bits()), want, "q8.24");
            let (a, b) = (next(), next() >> 20);
            let want = reference(a.into(), b.into(), 32, i64::MIN.into(), i64::MAX.into());
            let q = fixed::types::I32F32::from_bits;
            assert_eq!(i128::from(q(a).mul_rounding(q(b)).to_bits()), want, "q32.32 {a} * {b}");
        }
        assert_eq!(0.1_f64.mul_rounding(0.3).to_bits(), 0);
    }

    /// The Cortex-M0's product from 16-bit halves is the exact product, on edges and random
    /// operands (it only runs on that target, so it is checked here directly).
    #[test]
    fn wide_product_from_halves_is_exact() {
        let edges =
            [0, 1, -1, 0xffff, -0xffff, 0x1_0000, -0x1_0000, 0x7fff_ffff, i32::MIN, i32::MIN + 1, 0x8000, -0x8000];
        for &a in &edges {
            for &b in &edges {
                assert_eq!(wide_mul_halves(a, b), i64::from(a) * i64::from(b), "{a} * {b}");
            }
        }
        let mut rng = Xorshift(0x51f1_5eed);
        for _ in 0..1_000_000 {
            let seed = rng.next_u64();
            let (a, b) = ((seed >> 32) as i32 >> (seed & 31), seed as i32);
            assert_eq!(wide_mul_halves(a, b), i64::from(a) * i64::from(b), "{a} * {b}");
        }
    }

    /// The rounded division against the definition (exact rational quotient, nearest, ties to
    /// even), in i128, on random operands of every magnitude (fixed seed), ties and extremes.
    #[test]
    fn fixed_division_rounds_to_nearest_even() {
        fn reference(a: i128, b: i128, frac: u32, min: i128, max: i128) -> Option<i128> {
            if b == 0 {
                return None;
            }
            let (n, d) = (a << frac, b);
            let (n, d) = if d < 0 { (-n, -d) } else { (n, d) };
            let (floor, rem) = (n.div_euclid(d), n.rem_euclid(d));
            let up = 2 * rem > d || (2 * rem == d && floor % 2 != 0);
            Some(floor + i128::from(up)).filter(|r| (min..=max).contains(r))
        }
        let q = I16F16::from_bits;
        assert_eq!(Scalar::checked_div(q(3), q(2 << 16)), Some(q(2))); // 1.5 ulp -> 2
        assert_eq!(Scalar::checked_div(q(5), q(2 << 16)), Some(q(2))); // 2.5 ulp -> 2
        assert_eq!(Scalar::checked_div(q(-5), q(2 << 16)), Some(q(-2)));
        assert_eq!(Scalar::checked_div(q(1 << 16), q(3 << 16)), Some(q(21845))); // 21845.33
        assert_eq!(Scalar::checked_div(q(2 << 16), q(3 << 16)), Some(q(43691))); // 43690.67
        assert_eq!(Scalar::checked_div(I16F16::MIN, q(-1 << 16)), None);
        assert_eq!(Scalar::checked_div(I16F16::ONE, I16F16::ZERO), None);
        let mut next = operands(0x0bad_5eed_1234_5678_u64);
        let edges = [0_i64, 1, -1, 2, -2, 3, i64::from(i32::MAX), i64::from(i32::MIN), 1 << 16, i64::MAX, i64::MIN];
        let pairs = edges.iter().flat_map(|&a| edges.iter().map(move |&b| (a, b)));
        for (a, b) in pairs.chain((0..100_000).map(|_| (next(), next()))) {
            let (a32, b32) = (a as i32, b as i32);
            let want = reference(a32.into(), b32.into(), 16, i32::MIN.into(), i32::MAX.into());
            let got = Scalar::checked_div(q(a32), q(b32)).map(|r| i128::from(r.to_bits()));
            assert_eq!(got, want, "q16.16 {a32} / {b32}");
            let want = reference(a32.into(), b32.into(), 24, i32::MIN.into(), i32::MAX.into());
            let got =
                Scalar::checked_div(I8F24::from_bits(a32), I8F24::from_bits(b32)).map(|r| i128::from(r.to_bits()));
            assert_eq!(got, want, "q8.24 {a32} / {b32}");
            let want = reference(a.into(), b.into(), 32, i64::MIN.into(), i64::MAX.into());
            let got = Scalar::checked_div(fixed::types::I32F32::from_bits(a), fixed::types::I32F32::from_bits(b))
                .map(|r| i128::from(r.to_bits()));
            assert_eq!(got, want, "q32.32 {a} / {b}");
        }
    }

    /// The flagged operations agree with the checked ones: the same value when there is no
    /// overflow, the flag exactly when there is (random operands, fixed seed, and extremes).
    #[test]
    fn overflowing_operations_agree_with_checked() {
        fn agree<S: Scalar + core::fmt::Debug>(a: S, b: S) {
            let pairs = [
                (a.checked_add(b), a.overflowing_add(b)),
                (a.checked_sub(b), a.overflowing_sub(b)),
                (a.checked_mul(b), a.overflowing_mul(b)),
            ];
            for (op, (checked, (value, overflow))) in ["+", "-", "*"].into_iter().zip(pairs) {
                match checked {
                    Some(c) => {
                        assert!(!overflow && c.to_f64().to_bits() == value.to_f64().to_bits(), "{a:?} {op} {b:?}");
                    }
                    None => assert!(overflow, "{a:?} {op} {b:?}: overflow not flagged"),
                }
            }
        }
        let mut next = operands(0x9e37_79b9_7f4a_7c15_u64);
        let edges = [0_i64, 1, -1, i64::from(i32::MAX), i64::from(i32::MIN), i64::MAX, i64::MIN, 1 << 31];
        for &a in &edges {
            for &b in &edges {
                agree(I16F16::from_bits(a as i32), I16F16::from_bits(b as i32));
                agree(fixed::types::I32F32::from_bits(a), fixed::types::I32F32::from_bits(b));
            }
        }
        for _ in 0..100_000 {
            let (a, b) = (next(), next());
            agree(I16F16::from_bits(a as i32), I16F16::from_bits(b as i32));
            agree(I8F24::from_bits(a as i32), I8F24::from_bits(b as i32));
            agree(fixed::types::I32F32::from_bits(a), fixed::types::I32F32::from_bits(b));
            agree(fixed::types::I64F0::from_bits(a), fixed::types::I64F0::from_bits(b));
            agree(f64::from_bits(a as u64), f64::from_bits(b as u64));
            agree(f32::from_bits(a as u32), f32::from_bits(b as u32));
        }
    }

    #[test]
    fn fixed_overflow_is_detected() {
        let big = I16F16::from_bits(i32::MAX / 2 + 1);
        assert_eq!(Scalar::checked_add(big, big), None);
        assert_eq!(Scalar::checked_mul(I16F16::from_bits(300 << 16), I16F16::from_bits(300 << 16)), None);
        assert_eq!(Scalar::checked_div(I16F16::ONE, I16F16::ZERO), None);
        assert_eq!(Scalar::checked_neg(I16F16::MIN), None);
        assert_eq!(Scalar::checked_sqrt(-I16F16::ONE), None);
        assert_eq!(Scalar::checked_sqrt(I16F16::from_bits(4 << 16)), Some(I16F16::from_bits(2 << 16)));
    }
}
