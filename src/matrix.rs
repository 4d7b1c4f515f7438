//! Checked arithmetic on small square matrices `[[S; D]; D]` (row-major: `m[row][column]`),
//! for the finite elements. Each function returns `None` exactly when one [`Scalar`] operation
//! does (fixed-point overflow, division by zero); for floats only the inverse can fail.

use crate::Scalar;

/// A `D x D` matrix, row-major.
pub(crate) type Matrix<S, const D: usize> = [[S; D]; D];

/// Entry `(r, c)`, zero outside the matrix (never asked for).
#[inline(always)]
pub(crate) fn at<S: Scalar, const D: usize>(m: &Matrix<S, D>, r: usize, c: usize) -> S {
    m.get(r).and_then(|row| row.get(c)).copied().unwrap_or(S::ZERO)
}

/// `a b`, each entry summed in index order.
#[inline]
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

/// Floats: `op(a) op(b)`, `op` the transpose where asked (`ta`, `tb`), each entry summed in
/// index order as [`mul`] sums it. Float operations never fail, so the product is returned
/// as it is, not in an `Option` (which the float element paths avoid: a matrix in one is
/// kept in memory and read back by vector loads that stall).
#[inline(always)]
pub(crate) fn mul_float<S: Scalar, const D: usize>(
    a: &Matrix<S, D>,
    b: &Matrix<S, D>,
    ta: bool,
    tb: bool,
) -> Matrix<S, D> {
    let op = |x: Option<S>| x.unwrap_or(S::ZERO);
    let mut out = [[S::ZERO; D]; D];
    for (r, row) in out.iter_mut().enumerate() {
        for (c, o) in row.iter_mut().enumerate() {
            let mut acc = S::ZERO;
            for j in 0..D {
                let x = if ta { at(a, j, r) } else { at(a, r, j) };
                let y = if tb { at(b, c, j) } else { at(b, j, c) };
                acc = op(acc.checked_add(op(x.checked_mul(y))));
            }
            *o = acc;
        }
    }
    out
}

/// `a^T`.
#[inline]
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
#[inline]
pub(crate) fn add<S: Scalar, const D: usize>(a: &Matrix<S, D>, b: &Matrix<S, D>) -> Option<Matrix<S, D>> {
    let mut out = *a;
    for (o, b) in out.iter_mut().zip(b) {
        *o = crate::vector::add(*o, *b)?;
    }
    Some(out)
}

/// `s a`.
#[inline]
pub(crate) fn scale<S: Scalar, const D: usize>(s: S, a: &Matrix<S, D>) -> Option<Matrix<S, D>> {
    let mut out = *a;
    for o in &mut out {
        *o = crate::vector::scale(s, *o)?;
    }
    Some(out)
}

/// `a + s I`.
#[inline]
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
#[inline]
pub(crate) fn trace<S: Scalar, const D: usize>(a: &Matrix<S, D>) -> Option<S> {
    (0..D).try_fold(S::ZERO, |acc, i| acc.checked_add(at(a, i, i)))
}

/// `a : b`, the sum of the entries' products, in row order.
#[inline]
pub(crate) fn contract<S: Scalar, const D: usize>(a: &Matrix<S, D>, b: &Matrix<S, D>) -> Option<S> {
    let mut acc = S::ZERO;
    for (ra, rb) in a.iter().zip(b) {
        acc = acc.checked_add(crate::vector::dot(*ra, *rb)?)?;
    }
    Some(acc)
}

/// `(a + a^T) / 2`.
#[inline]
pub(crate) fn symmetric_part<S: Scalar, const D: usize>(a: &Matrix<S, D>) -> Option<Matrix<S, D>> {
    // row by row, not through a flattening iterator (which the optimiser leaves as a loop
    // through memory)
    let mut out = [[S::ZERO; D]; D];
    for (r, row) in out.iter_mut().enumerate() {
        for (c, o) in row.iter_mut().enumerate() {
            *o = crate::vector::half(at(a, r, c).checked_add(at(a, c, r))?)?;
        }
    }
    Some(out)
}

/// The determinant of a matrix of size 1, 2 or 3 (cofactor expansion along the first row);
/// `None` for another size or on overflow.
pub(crate) fn determinant<S: Scalar, const D: usize>(m: &Matrix<S, D>) -> Option<S> {
    let e = |r: usize, c: usize| at(m, r, c);
    let minor = |r0: usize, r1: usize, c0: usize, c1: usize| {
        e(r0, c0).checked_mul(e(r1, c1))?.checked_sub(e(r0, c1).checked_mul(e(r1, c0))?)
    };
    match D {
        1 => Some(e(0, 0)),
        2 => minor(0, 1, 0, 1),
        3 => e(0, 0)
            .checked_mul(minor(1, 2, 1, 2)?)?
            .checked_sub(e(0, 1).checked_mul(minor(1, 2, 0, 2)?)?)?
            .checked_add(e(0, 2).checked_mul(minor(1, 2, 0, 1)?)?),
        _ => None,
    }
}

/// The determinant and inverse of a matrix of size 1, 2 or 3 (cofactors over the
/// determinant); `None` for another size, a zero determinant or on overflow.
pub(crate) fn inverse<S: Scalar, const D: usize>(m: &Matrix<S, D>) -> Option<(S, Matrix<S, D>)> {
    let det = determinant(m)?;
    if det == S::ZERO {
        return None;
    }
    let e = |r: usize, c: usize| at(m, r, c);
    let mut inv = [[S::ZERO; D]; D];
    for (r, row) in inv.iter_mut().enumerate() {
        for (c, o) in row.iter_mut().enumerate() {
            // inverse (r, c) = cofactor (c, r) / det
            let cofactor = match D {
                1 => S::ONE,
                2 => {
                    let value = e(1 - c, 1 - r);
                    if r == c { value } else { value.checked_neg()? }
                }
                _ => {
                    let (r0, r1) = ([1, 0, 0].get(c).copied()?, [2, 2, 1].get(c).copied()?);
                    let (c0, c1) = ([1, 0, 0].get(r).copied()?, [2, 2, 1].get(r).copied()?);
                    let minor = e(r0, c0).checked_mul(e(r1, c1))?.checked_sub(e(r0, c1).checked_mul(e(r1, c0))?)?;
                    if (r + c) % 2 == 0 { minor } else { minor.checked_neg()? }
                }
            };
            *o = cofactor.checked_div(det)?;
        }
    }
    Some((det, inv))
}

/// Rotates rows (`left`) or columns of `m` in the plane `(p, q)` by `(c, s)`:
/// `m_p <- c m_p - s m_q`, `m_q <- s m_p + c m_q` on the rows (`m <- J^T m` with
/// `J_pp = J_qq = c`, `J_pq = s`, `J_qp = -s`), the same on the columns (`m <- m J`).
fn rotate<S: Scalar, const D: usize>(
    m: &mut Matrix<S, D>,
    (p, q): (usize, usize),
    (c, s): (S, S),
    rows: bool,
) -> Option<()> {
    for k in 0..D {
        let (ip, iq) = if rows { ((p, k), (q, k)) } else { ((k, p), (k, q)) };
        let (a, b) = (at(m, ip.0, ip.1), at(m, iq.0, iq.1));
        let new_a = c.checked_mul(a)?.checked_sub(s.checked_mul(b)?)?;
        let new_b = s.checked_mul(a)?.checked_add(c.checked_mul(b)?)?;
        *m.get_mut(ip.0)?.get_mut(ip.1)? = new_a;
        *m.get_mut(iq.0)?.get_mut(iq.1)? = new_b;
    }
    Some(())
}

/// `sqrt(a^2 + b^2)`, scaled by the larger magnitude first so that fixed-point squares of
/// small values keep their precision.
fn hypot<S: Scalar>(a: S, b: S) -> Option<S> {
    let (a, b) = (a.checked_abs()?, b.checked_abs()?);
    let m = if a > b { a } else { b };
    if m == S::ZERO {
        return Some(S::ZERO);
    }
    let (x, y) = (a.checked_div(m)?, b.checked_div(m)?);
    m.checked_mul(x.checked_mul(x)?.checked_add(y.checked_mul(y)?)?.checked_sqrt()?)
}

/// Orthonormal columns from `columns` (Gram-Schmidt on the first `D - 1`; a zero column is
/// replaced by a unit vector perpendicular to the ones before), the last completing a
/// rotation (2D: the first turned by 90 degrees; 3D: the cross product of the first two).
fn orthonormal_frame<S: Scalar, const D: usize>(columns: &[[S; D]; D]) -> Option<[[S; D]; D]> {
    let mut out = [[S::ZERO; D]; D];
    for k in 0..D - 1 {
        let mut c = *columns.get(k)?;
        for prev in out.get(..k)? {
            let along = crate::vector::dot(*prev, c)?;
            c = crate::vector::sub(c, crate::vector::scale(along, *prev)?)?;
        }
        let length = norm(&c)?;
        let unit = if length == S::ZERO {
            perpendicular(out.get(..k)?)?
        } else {
            let mut u = c;
            for x in &mut u {
                *x = x.checked_div(length)?;
            }
            u
        };
        *out.get_mut(k)? = unit;
    }
    let (a, b) = (out.first().copied()?, out.get(1).copied()?);
    let last = match D {
        2 => [S::ZERO.checked_sub(at_vec(&a, 1))?, at_vec(&a, 0), S::ZERO],
        _ => cross(&a, &b)?,
    };
    let last: [S; D] = core::array::from_fn(|i| last.get(i).copied().unwrap_or(S::ZERO));
    *out.get_mut(D - 1)? = last;
    Some(out)
}

/// Component `i` of `a`, zero outside it.
fn at_vec<S: Scalar, const D: usize>(a: &[S; D], i: usize) -> S {
    a.get(i).copied().unwrap_or(S::ZERO)
}

/// The cross product of the first three components.
fn cross<S: Scalar, const D: usize>(a: &[S; D], b: &[S; D]) -> Option<[S; 3]> {
    let (a0, a1, a2) = (at_vec(a, 0), at_vec(a, 1), at_vec(a, 2));
    let (b0, b1, b2) = (at_vec(b, 0), at_vec(b, 1), at_vec(b, 2));
    let term = |x: S, y: S, z: S, w: S| x.checked_mul(y)?.checked_sub(z.checked_mul(w)?);
    Some([term(a1, b2, a2, b1)?, term(a2, b0, a0, b2)?, term(a0, b1, a1, b0)?])
}

/// The length of `a`, by nested [`hypot`].
pub(crate) fn norm<S: Scalar, const D: usize>(a: &[S; D]) -> Option<S> {
    a.iter().try_fold(S::ZERO, |acc, &x| hypot(acc, x))
}

/// A unit vector perpendicular to the unit vectors `before` (none or one; two are completed
/// by the cross product instead): a coordinate axis without one, otherwise the axis least
/// aligned with it, orthogonalised and normalised.
fn perpendicular<S: Scalar, const D: usize>(before: &[[S; D]]) -> Option<[S; D]> {
    let axis = |i: usize| -> [S; D] { core::array::from_fn(|k| if k == i { S::ONE } else { S::ZERO }) };
    let Some(first) = before.first() else { return Some(axis(0)) };
    let mut least = 0;
    for i in 1..D {
        if at_vec(first, i).checked_abs()? < at_vec(first, least).checked_abs()? {
            least = i;
        }
    }
    let e = axis(least);
    let c = crate::vector::sub(e, crate::vector::scale(at_vec(first, least), *first)?)?;
    let length = norm(&c)?;
    let mut u = c;
    for x in &mut u {
        *x = x.checked_div(length)?;
    }
    Some(u)
}

/// The index pairs `i < j`, the planes of the cyclic sweeps.
const PAIRS: [(usize, usize); 3] = [(0, 1), (0, 2), (1, 2)];

/// The index pairs `i < j` of a `D x D` matrix: `(0, 1)` in 2D; `(0, 1), (0, 2), (1, 2)` in 3D
/// (none for another size).
pub(crate) fn pairs<const D: usize>() -> &'static [(usize, usize)] {
    PAIRS.get(..if D == 2 { 1 } else { 3 }).filter(|_| D == 2 || D == 3).unwrap_or(&[])
}

/// Cyclic Jacobi sweeps that diagonalise a symmetric matrix of size 2 (one sweep, exact up to
/// rounding) or 3.
const SWEEPS_3D: usize = 6;

/// The eigen-decomposition of a symmetric 2 x 2 or 3 x 3 matrix `a` by cyclic Jacobi
/// rotations (one in 2D, [`SWEEPS_3D`] sweeps in 3D: a fixed count, the same in every
/// scalar): `(J^T a J, J)` with `J` the product of the rotations: the first is diagonal up to
/// rounding, its diagonal the eigenvalues, and the columns of `J` are their eigenvectors. Not
/// sorted. `None` on overflow or for another size.
pub(crate) fn symmetric_eigen<S: Scalar, const D: usize>(a: &Matrix<S, D>) -> Option<(Matrix<S, D>, Matrix<S, D>)> {
    if !(D == 2 || D == 3) {
        return None;
    }
    let two = S::ONE.checked_add(S::ONE)?;
    let mut a = *a;
    let mut v = [[S::ZERO; D]; D];
    for (r, row) in v.iter_mut().enumerate() {
        *row.get_mut(r)? = S::ONE;
    }
    let pairs = pairs::<D>();
    for _ in 0..if D == 2 { 1 } else { SWEEPS_3D } {
        for &(p, q) in pairs {
            // tan 2 phi = 2 a_pq / (a_qq - a_pp), |phi| <= pi / 4, from its cosine and sine
            let (h, g) = (at(&a, q, q).checked_sub(at(&a, p, p))?, two.checked_mul(at(&a, p, q))?);
            if g == S::ZERO {
                continue;
            }
            let r = hypot(h, g)?;
            let (cos2, sin2) = if h < S::ZERO {
                (h.checked_neg()?.checked_div(r)?, g.checked_neg()?.checked_div(r)?)
            } else {
                (h.checked_div(r)?, g.checked_div(r)?)
            };
            let c = S::ONE.checked_add(cos2)?.checked_div(two)?.checked_sqrt()?;
            let s = sin2.checked_div(two.checked_mul(c)?)?;
            // a <- J^T a J, v <- v J (J_pp = J_qq = c, J_pq = s, J_qp = -s)
            rotate(&mut a, (p, q), (c, s), true)?;
            rotate(&mut a, (p, q), (c, s), false)?;
            rotate(&mut v, (p, q), (c, s), false)?;
        }
    }
    Some((a, v))
}

/// The signed singular value decomposition `F = U diag(s) V^T` of a 2 x 2 or 3 x 3 matrix:
/// `U` and `V` rotations (determinant +1), `s[0] >= s[1] >= |s[D - 1]|`, and a reflection
/// (`det F < 0`) in the sign of `s[D - 1]`.
///
/// In 2D a closed form ([`signed_svd_2d`]). In 3D cyclic Jacobi rotations diagonalise
/// `F^T F` (six sweeps: a fixed count, the same in every scalar); its eigenvectors, sorted by
/// eigenvalue, are orthonormalised into `V` (Gram-Schmidt, the last column completing a
/// rotation), and the columns of `F V` likewise into `U`; `s_k = u_k . (F v_k)`. Normalising
/// each frame after the rotations keeps `U` and `V` orthonormal to the format's rounding
/// (rounded rotations alone drift: 18 of them put Q16.16 singular values 5e-4 off), and
/// lengths are measured by [`hypot`], scaled, so that fixed-point squares keep their
/// precision. `None` on overflow or for another size.
pub(crate) fn signed_svd<S: Scalar, const D: usize>(f: &Matrix<S, D>) -> Option<(Matrix<S, D>, [S; D], Matrix<S, D>)> {
    if D == 2 {
        return signed_svd_2d(f);
    }
    let (a, v) = symmetric_eigen(&mul(&transpose(f), f)?)?;
    // The eigenvalues' order, largest first.
    let mut order = [0, 1, 2];
    for _ in 0..D {
        for i in 0..D - 1 {
            let (x, y) = (*order.get(i)?, *order.get(i + 1)?);
            if at(&a, x, x) < at(&a, y, y) {
                order.swap(i, i + 1);
            }
        }
    }
    // V: the first D - 1 eigenvectors in that order, orthonormalised, and the last one
    // completing a rotation; then U from the columns of F V the same way, whose lengths
    // along U are the singular values (the last one signed).
    let column = |m: &Matrix<S, D>, k: usize| -> [S; D] { core::array::from_fn(|r| at(m, r, k)) };
    let sorted: [[S; D]; D] = core::array::from_fn(|k| column(&v, order.get(k).copied().unwrap_or(0)));
    let v_columns = orthonormal_frame(&sorted)?;
    let fv: [[S; D]; D] = core::array::from_fn(|k| {
        core::array::from_fn(|r| v_columns.get(k).and_then(|c| crate::vector::dot(*f.get(r)?, *c)).unwrap_or(S::ZERO))
    });
    let u_columns = orthonormal_frame(&fv)?;
    let mut s = [S::ZERO; D];
    for (o, (uk, bk)) in s.iter_mut().zip(u_columns.iter().zip(&fv)) {
        *o = crate::vector::dot(*uk, *bk)?;
    }
    let u = transpose(&u_columns);
    let v = transpose(&v_columns);
    Some((u, s, v))
}

/// [`signed_svd`] of a 2 x 2 matrix in closed form, without iterations or trigonometry.
///
/// `F = [[a, b], [c, d]]` is the sum of a conformal part `[[e, -h], [h, e]]` (a rotation by
/// the angle `alpha` of `(e, h) = (a + d, c - b) / 2`, scaled by `q = |(e, h)|`) and an
/// anti-conformal one `[[g, k], [k, -g]]` (a reflection; `beta` the angle of `(g, k) =
/// (a - d, c + b) / 2`, `r = |(g, k)|`). Then `F = R(phi) diag(q + r, q - r) R(theta)` with
/// `phi = (alpha + beta) / 2`, `theta = (alpha - beta) / 2` and `R` the rotation matrix:
/// `U = R(phi)`, `V = R(-theta)`, and `s = (q + r, q - r)` is signed as `det F = q^2 - r^2`.
/// The angles are kept as unit vectors: `R(phi)` from the half angle of the unit vector of
/// `alpha + beta` (a product of unit complex numbers), and `R(theta) = R(alpha) R(-phi)`
/// (normalised), so that `phi + theta = alpha` holds to rounding whichever branch the half
/// angle takes. A zero part takes the angle 0. `None` on overflow.
#[inline(never)]
fn signed_svd_2d<S: Scalar, const D: usize>(f: &Matrix<S, D>) -> Option<(Matrix<S, D>, [S; D], Matrix<S, D>)> {
    let (a, b, c, d) = (at(f, 0, 0), at(f, 0, 1), at(f, 1, 0), at(f, 1, 1));
    // twice the parts, so that fixed point rounds no halving before the lengths
    let (e, h) = (a.checked_add(d)?, c.checked_sub(b)?);
    let (g, k) = (a.checked_sub(d)?, c.checked_add(b)?);
    let (q, r) = (hypot(e, h)?, hypot(g, k)?);
    let alpha = direction(e, h, q)?;
    let beta = direction(g, k, r)?;
    let (cp, sp) = half_angle(turn(alpha, beta)?)?;
    let (ct, st) = turn(alpha, (cp, sp.checked_neg()?))?;
    // the product of two rounded unit vectors, normalised again
    let (ct, st) = direction(ct, st, hypot(ct, st)?)?;
    let s0 = crate::vector::half(q.checked_add(r)?)?;
    let s1 = crate::vector::half(q.checked_sub(r)?)?;
    let rotation = |cos: S, sin: S| -> Option<Matrix<S, D>> {
        let entries = [[cos, sin.checked_neg()?], [sin, cos]];
        Some(core::array::from_fn(|i| {
            core::array::from_fn(|j| entries.get(i).and_then(|row| row.get(j)).copied().unwrap_or(S::ZERO))
        }))
    };
    let singular = core::array::from_fn(|i| [s0, s1].get(i).copied().unwrap_or(S::ZERO));
    Some((rotation(cp, sp)?, singular, rotation(ct, st.checked_neg()?)?))
}

/// `(x, y) / length`, the unit vector along `(x, y)` (`length` its length), or `(1, 0)` for
/// the zero vector.
fn direction<S: Scalar>(x: S, y: S, length: S) -> Option<(S, S)> {
    if length == S::ZERO {
        return Some((S::ONE, S::ZERO));
    }
    Some((x.checked_div(length)?, y.checked_div(length)?))
}

/// The product of the complex numbers `(a0, a1)` and `(b0, b1)`: for unit vectors, the one
/// at the sum of their angles.
fn turn<S: Scalar>((a0, a1): (S, S), (b0, b1): (S, S)) -> Option<(S, S)> {
    Some((a0.checked_mul(b0)?.checked_sub(a1.checked_mul(b1)?)?, a0.checked_mul(b1)?.checked_add(a1.checked_mul(b0)?)?))
}

/// The unit vector at half the angle of the unit vector `(c, s)` (the half angle in
/// `(-pi/2, pi/2]`): along `(1 + c, s)`, or, when `c < 0`, along the same direction written
/// `(|s|, +-(1 - c))`, which does not cancel.
fn half_angle<S: Scalar>((c, s): (S, S)) -> Option<(S, S)> {
    let (x, y) = if c >= S::ZERO {
        (S::ONE.checked_add(c)?, s)
    } else {
        let t = S::ONE.checked_sub(c)?;
        (s.checked_abs()?, if s < S::ZERO { t.checked_neg()? } else { t })
    };
    direction(x, y, hypot(x, y)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use fixed::types::I16F16;

    #[allow(clippy::cast_precision_loss)] // 53-bit integers, exact in f64
    fn numbers(seed: &mut u64) -> f64 {
        *seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }

    /// `F = U diag(s) V^T` with `U`, `V` rotations, `s` sorted by magnitude with the sign of
    /// `det F` in the last, in `S`, within `tol` (entries of `F` below 2 in magnitude).
    fn check<S: Scalar, const D: usize>(f: &Matrix<f64, D>, tol: f64) -> f64 {
        let mut worst = 0.0_f64;
        let fs = f.map(|r| r.map(|x| S::from_f64(x).unwrap()));
        let (u, s, v) = signed_svd(&fs).unwrap();
        let wide = |m: &Matrix<S, D>| m.map(|r| r.map(Scalar::to_f64));
        let (u, s, v) = (wide(&u), s.map(Scalar::to_f64), wide(&v));
        for (i, row) in f.iter().enumerate() {
            for (j, x) in row.iter().enumerate() {
                let rebuilt: f64 = (0..D).map(|k| u[i][k] * s[k] * v[j][k]).sum();
                worst = worst.max((rebuilt - x).abs());
                assert!((rebuilt - x).abs() <= tol, "{} {f:?}: ({i}, {j}) {rebuilt} vs {x}", S::NAME);
                let (uu, vv): (f64, f64) =
                    ((0..D).map(|k| u[k][i] * u[k][j]).sum(), (0..D).map(|k| v[k][i] * v[k][j]).sum());
                let id = if i == j { 1.0 } else { 0.0 };
                assert!((uu - id).abs() <= tol && (vv - id).abs() <= tol, "{} {f:?}: not orthogonal", S::NAME);
            }
        }
        for k in 0..D - 1 {
            assert!(s[k] + tol >= s[k + 1].abs() && s[k] >= -tol, "{} {f:?}: {s:?}", S::NAME);
        }
        let e = |r, c| at(f, r, c);
        let det = if D == 2 {
            e(0, 0) * e(1, 1) - e(0, 1) * e(1, 0)
        } else {
            e(0, 0) * (e(1, 1) * e(2, 2) - e(1, 2) * e(2, 1)) - e(0, 1) * (e(1, 0) * e(2, 2) - e(1, 2) * e(2, 0))
                + e(0, 2) * (e(1, 0) * e(2, 1) - e(1, 1) * e(2, 0))
        };
        if det.abs() > 10.0 * tol {
            assert_eq!(s[D - 1] < 0.0, det < 0.0, "{} {f:?}: {s:?}", S::NAME);
        }
        worst
    }

    /// `m m^-1 = I` within `1e-14` relative to how close `m` is to singular (`|det|`).
    fn check_inverse<const D: usize>(m: &Matrix<f64, D>) {
        let Some((det, inv)) = inverse(m) else { return };
        let tol = 1e-14 / det.abs().min(1.0);
        for (r, row) in mul(m, &inv).unwrap().iter().enumerate() {
            for (c, x) in row.iter().enumerate() {
                let id = if r == c { 1.0 } else { 0.0 };
                assert!((x - id).abs() <= tol, "{m:?}: {x} at ({r}, {c})");
            }
        }
    }

    #[test]
    fn inverse_times_matrix_is_the_identity() {
        let mut seed = 5;
        for _ in 0..200 {
            let m2: Matrix<f64, 2> = core::array::from_fn(|_| core::array::from_fn(|_| numbers(&mut seed)));
            let m3: Matrix<f64, 3> = core::array::from_fn(|_| core::array::from_fn(|_| numbers(&mut seed)));
            check_inverse(&m2);
            check_inverse(&m3);
        }
        assert_eq!(inverse(&[[1.0, 2.0], [2.0, 4.0]]), None);
        assert_eq!(determinant(&[[2.0, 0.0, 0.0], [0.0, 3.0, 0.0], [1.0, 1.0, 0.5]]), Some(3.0));
    }

    #[test]
    fn signed_svd_rebuilds_random_matrices() {
        let mut seed = 11;
        let mut worst = [0.0_f64; 6];
        for case in 0..400 {
            let f2: Matrix<f64, 2> = core::array::from_fn(|_| core::array::from_fn(|_| numbers(&mut seed)));
            let f3: Matrix<f64, 3> = core::array::from_fn(|_| core::array::from_fn(|_| numbers(&mut seed)));
            // every fourth: near a rotation, as elements mostly are
            let near =
                |f: f64, i: usize, j: usize| if case % 4 == 0 { 0.05 * f + if i == j { 1.0 } else { 0.0 } } else { f };
            let f2 = core::array::from_fn(|i| core::array::from_fn(|j| near(f2[i][j], i, j)));
            let f3 = core::array::from_fn(|i| core::array::from_fn(|j| near(f3[i][j], i, j)));
            // Measured worst reconstruction errors over these 400 cases (2D, 3D): f64 6.7e-16
            // and 1.1e-15, f32 2.8e-7 and 5.3e-7, Q16.16 4.9e-5 (3.2 LSB: the closed form's
            // rounded unit vectors) and 3.1e-4 (20 LSB: 18 rounded rotations of F^T F, whose
            // eigenvectors the rounding moves by about LSB / gap when two singular values are
            // close); tolerances about 1.3x those.
            let errors = [
                check::<f64, 2>(&f2, 9e-16),
                check::<f64, 3>(&f3, 1.5e-15),
                check::<f32, 2>(&f2, 3.6e-7),
                check::<f32, 3>(&f3, 7e-7),
                check::<I16F16, 2>(&f2, 6.5e-5),
                check::<I16F16, 3>(&f3, 4e-4),
            ];
            for (w, e) in worst.iter_mut().zip(errors) {
                *w = w.max(e);
            }
        }
        assert!(worst.iter().all(|&w| w > 0.0), "{worst:?}");
        // exact cases: reflections, a half turn, rank-one matrices, zero, the identity
        check::<f64, 2>(&[[1.0, 0.0], [0.0, -2.0]], 1e-15);
        check::<f64, 2>(&[[0.0, 1.0], [1.0, 0.0]], 1e-15);
        check::<f64, 2>(&[[-1.0, 0.0], [0.0, -1.0]], 1e-15);
        check::<f64, 2>(&[[1.0, 2.0], [2.0, 4.0]], 1e-15);
        check::<I16F16, 2>(&[[0.0; 2]; 2], 0.0);
        check::<I16F16, 2>(&[[1.0, 0.0], [0.0, 1.0]], 0.0);
        check::<f64, 3>(&[[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 0.0]], 1e-12);
        check::<f64, 3>(&[[0.0; 3]; 3], 0.0);
        check::<I16F16, 3>(&[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], 0.0);
    }
}
