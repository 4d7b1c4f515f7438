//! Checked arithmetic on small square matrices `[[S; D]; D]` (row-major: `m[row][column]`),
//! for the finite elements. Each function returns `None` exactly when one [`Scalar`] operation
//! does (fixed-point overflow, division by zero); for floats only the inverse can fail.

use crate::Scalar;

/// A `D x D` matrix, row-major.
pub(crate) type Matrix<S, const D: usize> = [[S; D]; D];

/// Entry `(r, c)`, zero outside the matrix (never asked for).
#[inline(always)]
fn at<S: Scalar, const D: usize>(m: &Matrix<S, D>, r: usize, c: usize) -> S {
    m.get(r).and_then(|row| row.get(c)).copied().unwrap_or(S::ZERO)
}

/// `a b`, each entry summed in index order.
pub(crate) fn mul<S: Scalar, const D: usize>(a: &Matrix<S, D>, b: &Matrix<S, D>) -> Option<Matrix<S, D>> {
    let mut out = [[S::ZERO; D]; D];
    for (r, row) in out.iter_mut().enumerate() {
        for (c, o) in row.iter_mut().enumerate() {
            let mut acc = S::ZERO;
            for k in 0..D {
                acc = acc.checked_add(at(a, r, k).checked_mul(at(b, k, c))?)?;
            }
            *o = acc;
        }
    }
    Some(out)
}

/// `a^T`.
pub(crate) fn transpose<S: Scalar, const D: usize>(a: &Matrix<S, D>) -> Matrix<S, D> {
    let mut out = *a;
    for (r, row) in out.iter_mut().enumerate() {
        for (c, o) in row.iter_mut().enumerate() {
            *o = at(a, c, r);
        }
    }
    out
}

/// `a + b`.
pub(crate) fn add<S: Scalar, const D: usize>(a: &Matrix<S, D>, b: &Matrix<S, D>) -> Option<Matrix<S, D>> {
    let mut out = *a;
    for (o, b) in out.iter_mut().zip(b) {
        *o = crate::vector::add(*o, *b)?;
    }
    Some(out)
}

/// `s a`.
pub(crate) fn scale<S: Scalar, const D: usize>(s: S, a: &Matrix<S, D>) -> Option<Matrix<S, D>> {
    let mut out = *a;
    for o in &mut out {
        *o = crate::vector::scale(s, *o)?;
    }
    Some(out)
}

/// `a + s I`.
pub(crate) fn add_diagonal<S: Scalar, const D: usize>(a: &Matrix<S, D>, s: S) -> Option<Matrix<S, D>> {
    let mut out = *a;
    for (r, row) in out.iter_mut().enumerate() {
        if let Some(c) = row.get_mut(r) {
            *c = c.checked_add(s)?;
        }
    }
    Some(out)
}

/// The trace.
pub(crate) fn trace<S: Scalar, const D: usize>(a: &Matrix<S, D>) -> Option<S> {
    (0..D).try_fold(S::ZERO, |acc, i| acc.checked_add(at(a, i, i)))
}

/// `a : b`, the sum of the entries' products, in row order.
pub(crate) fn contract<S: Scalar, const D: usize>(a: &Matrix<S, D>, b: &Matrix<S, D>) -> Option<S> {
    let mut acc = S::ZERO;
    for (ra, rb) in a.iter().zip(b) {
        acc = acc.checked_add(crate::vector::dot(*ra, *rb)?)?;
    }
    Some(acc)
}

/// `(a + a^T) / 2`.
pub(crate) fn symmetric_part<S: Scalar, const D: usize>(a: &Matrix<S, D>) -> Option<Matrix<S, D>> {
    let sum = add(a, &transpose(a))?;
    let mut out = sum;
    for o in out.iter_mut().flatten() {
        *o = crate::vector::half(*o)?;
    }
    Some(out)
}

/// The determinant and inverse of an `f64` matrix of size 1, 2 or 3 (cofactors over the
/// determinant); `None` for another size, a zero or non-finite determinant.
pub(crate) fn inverse_f64<const D: usize>(m: &Matrix<f64, D>) -> Option<(f64, Matrix<f64, D>)> {
    let e = |r: usize, c: usize| at(m, r, c);
    let mut inv = [[0.0; D]; D];
    let det = match D {
        1 => e(0, 0),
        2 => e(0, 0) * e(1, 1) - e(0, 1) * e(1, 0),
        3 => {
            e(0, 0) * (e(1, 1) * e(2, 2) - e(1, 2) * e(2, 1)) - e(0, 1) * (e(1, 0) * e(2, 2) - e(1, 2) * e(2, 0))
                + e(0, 2) * (e(1, 0) * e(2, 1) - e(1, 1) * e(2, 0))
        }
        _ => return None,
    };
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    for (r, row) in inv.iter_mut().enumerate() {
        for (c, o) in row.iter_mut().enumerate() {
            // inverse (r, c) = cofactor (c, r) / det
            let cofactor = match D {
                1 => 1.0,
                2 => [[e(1, 1), -e(1, 0)], [-e(0, 1), e(0, 0)]][c][r],
                _ => {
                    let (r0, r1) = ([1, 0, 0][c], [2, 2, 1][c]);
                    let (c0, c1) = ([1, 0, 0][r], [2, 2, 1][r]);
                    let minor = e(r0, c0) * e(r1, c1) - e(r0, c1) * e(r1, c0);
                    if (r + c) % 2 == 0 { minor } else { -minor }
                }
            };
            *o = cofactor / det;
        }
    }
    Some((det, inv))
}
