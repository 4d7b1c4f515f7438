//! Finite elements: elastic triangles (2D) and tetrahedra (3D) on the particles, with
//! stiffness-proportional (Rayleigh) damping.

use super::{DampingProfile, Derivative, Force, JacobianProduct, State, non_negative, overflow, read, slot};
use crate::matrix::{self, Matrix};
use crate::vector::{add, sub};
use crate::{ConfigError, Parameter, Scalar, StepError};

/// The constitutive model of a [`Material`]: the first Piola-Kirchhoff stress `P(F)` of the
/// deformation gradient `F`, and its energy density `psi(F)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum Model {
    /// Linear elasticity: `e = (F + F^T)/2 - I`, `P = 2 mu e + lambda tr(e) I`,
    /// `psi = mu e:e + lambda tr(e)^2 / 2`. Not invariant under rotation: a rigidly rotated
    /// element feels a force.
    Linear,
    /// St. Venant-Kirchhoff: `E = (F^T F - I)/2`, `P = F (2 mu E + lambda tr(E) I)`,
    /// `psi = mu E:E + lambda tr(E)^2 / 2`.
    StVenantKirchhoff,
    /// Corotated (the seed repository's MembraneStretch3): with the signed singular value
    /// decomposition `F = U diag(s) V^T` (rotations `U`, `V`; a reflection in the sign of the
    /// smallest `s`), each `s` optionally clamped from below at the material's threshold,
    /// `P = U diag(2 mu (s - 1) + lambda sum(s - 1)) V^T`,
    /// `psi = mu sum (s - 1)^2 + lambda (sum (s - 1))^2 / 2`. The decomposition is a closed
    /// form in 2D (square roots and divisions, no iteration) and six Jacobi sweeps of `F^T F`
    /// in 3D; both rebuild `F` to a few units of the scalar's last place.
    Corotated,
    /// Neo-Hookean: `P = mu (F - F^-T) + lambda ln(J) F^-T`, `J = det F`,
    /// `psi = mu (F:F - D)/2 - mu ln J + lambda (ln J)^2 / 2`. An element with `J <= 0` is a
    /// [`StepError::InvertedElement`]. In fixed point `ln` is [`Scalar::checked_ln`]'s series.
    NeoHookean,
}

/// An elastic material: its model, the Lame parameters `mu` and `lambda`, and the Rayleigh
/// damping coefficient `rayleigh` (the damping force is `-rayleigh K v`, `K = -df/dx` the
/// model's stiffness at the current state).
///
/// # Examples
///
/// ```
/// use motes::{Material, Model};
/// let m = Material::new(Model::StVenantKirchhoff, 1.0_f32, 4.0)?.with_rayleigh(0.05)?;
/// assert_eq!((m.model(), m.mu(), m.lambda(), m.rayleigh()), (Model::StVenantKirchhoff, 1.0, 4.0, 0.05));
/// # Ok::<(), motes::ConfigError>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Material<S> {
    model: Model,
    mu: S,
    lambda: S,
    rayleigh: S,
    threshold: Option<S>,
}

impl<S: Scalar> Material<S> {
    /// A material of `model` with Lame parameters `mu` (shear modulus) and `lambda`, undamped.
    ///
    /// # Errors
    ///
    /// [`ConfigError::InvalidParameter`] ([`Parameter::Stiffness`]) if `mu` or `lambda` is
    /// negative or not finite.
    pub fn new(model: Model, mu: S, lambda: S) -> Result<Self, ConfigError> {
        Ok(Self {
            model,
            mu: non_negative(mu, Parameter::Stiffness, None)?,
            lambda: non_negative(lambda, Parameter::Stiffness, None)?,
            rayleigh: S::ZERO,
            threshold: None,
        })
    }

    /// Sets the lower clamp of the singular values (the corotated model only; the others
    /// ignore it).
    ///
    /// # Errors
    ///
    /// [`ConfigError::InvalidParameter`] ([`Parameter::Stiffness`]) if it is not finite.
    pub fn with_threshold(mut self, threshold: S) -> Result<Self, ConfigError> {
        if !threshold.is_finite() {
            return Err(ConfigError::InvalidParameter { parameter: Parameter::Stiffness, index: None });
        }
        self.threshold = Some(threshold);
        Ok(self)
    }

    /// The lower clamp of the singular values, if any.
    #[must_use]
    pub const fn threshold(&self) -> Option<S> {
        self.threshold
    }

    /// Sets the Rayleigh damping coefficient.
    ///
    /// # Errors
    ///
    /// [`ConfigError::InvalidParameter`] ([`Parameter::Damping`]) if it is negative or not
    /// finite.
    pub fn with_rayleigh(mut self, rayleigh: S) -> Result<Self, ConfigError> {
        self.rayleigh = non_negative(rayleigh, Parameter::Damping, None)?;
        Ok(self)
    }

    /// The model.
    #[must_use]
    pub const fn model(&self) -> Model {
        self.model
    }
    /// The shear modulus `mu`.
    #[must_use]
    pub const fn mu(&self) -> S {
        self.mu
    }
    /// The Lame parameter `lambda`.
    #[must_use]
    pub const fn lambda(&self) -> S {
        self.lambda
    }
    /// The Rayleigh damping coefficient.
    #[must_use]
    pub const fn rayleigh(&self) -> S {
        self.rayleigh
    }

    /// `2 mu X + lambda tr(X) I`, the linear stress of a strain `X`.
    fn linear_stress<const D: usize>(&self, x: &Matrix<S, D>) -> Option<Matrix<S, D>> {
        let two_mu = self.mu.checked_add(self.mu)?;
        matrix::add_diagonal(&matrix::scale(two_mu, x)?, self.lambda.checked_mul(matrix::trace(x)?)?)
    }

    /// `mu X:X + lambda tr(X)^2 / 2`, the energy density of a strain `X`.
    fn linear_energy<const D: usize>(&self, x: &Matrix<S, D>) -> Option<S> {
        let t = matrix::trace(x)?;
        let volumetric = crate::vector::half(self.lambda.checked_mul(t.checked_mul(t)?)?)?;
        self.mu.checked_mul(matrix::contract(x, x)?)?.checked_add(volumetric)
    }

    /// The strain of the linear and St. Venant-Kirchhoff models at `F`: `(F + F^T)/2 - I` or
    /// `(F^T F - I)/2`.
    fn strain<const D: usize>(&self, f: &Matrix<S, D>) -> Option<Matrix<S, D>> {
        let minus_one = S::ZERO.checked_sub(S::ONE)?;
        if self.model == Model::Linear {
            return matrix::add_diagonal(&matrix::symmetric_part(f)?, minus_one);
        }
        let c = matrix::mul(&matrix::transpose(f), f)?;
        let mut e = matrix::add_diagonal(&c, minus_one)?;
        for row in &mut e {
            for x in row {
                *x = crate::vector::half(*x)?;
            }
        }
        Some(e)
    }

    /// The corotated model's decomposition at `F`: `U`, the clamped singular values `s`, `V`,
    /// and the principal stresses `p = 2 mu (s - 1) + lambda sum(s - 1)`.
    fn principal<const D: usize>(&self, f: &Matrix<S, D>) -> Option<Principal<S, D>> {
        let (u, mut s, v) = matrix::signed_svd(f)?;
        if let Some(t) = self.threshold {
            for x in &mut s {
                if *x < t {
                    *x = t;
                }
            }
        }
        let mut stretch = [S::ZERO; D];
        let mut sum = S::ZERO;
        for (o, x) in stretch.iter_mut().zip(s) {
            *o = x.checked_sub(S::ONE)?;
            sum = sum.checked_add(*o)?;
        }
        let two_mu = self.mu.checked_add(self.mu)?;
        let volumetric = self.lambda.checked_mul(sum)?;
        let mut p = [S::ZERO; D];
        for (o, e) in p.iter_mut().zip(stretch) {
            *o = two_mu.checked_mul(e)?.checked_add(volumetric)?;
        }
        Some(Principal { u, s, v, stretch, sum, p })
    }

    /// The energy density `psi(F)`.
    fn energy_density<const D: usize>(&self, f: &Matrix<S, D>) -> Option<S> {
        if self.model == Model::NeoHookean {
            let ln_j = matrix::determinant(f)?.checked_ln()?;
            let d = S::from_f64(if D == 2 { 2.0 } else { 3.0 })?;
            let stretch = crate::vector::half(self.mu.checked_mul(matrix::contract(f, f)?.checked_sub(d)?)?)?;
            let volumetric = crate::vector::half(self.lambda.checked_mul(ln_j.checked_mul(ln_j)?)?)?;
            return stretch.checked_sub(self.mu.checked_mul(ln_j)?)?.checked_add(volumetric);
        }
        if self.model != Model::Corotated {
            return self.linear_energy(&self.strain(f)?);
        }
        let k = self.principal(f)?;
        let squares = k.stretch.iter().try_fold(S::ZERO, |acc, e| acc.checked_add(e.checked_mul(*e)?))?;
        let volumetric = crate::vector::half(self.lambda.checked_mul(k.sum.checked_mul(k.sum)?)?)?;
        self.mu.checked_mul(squares)?.checked_add(volumetric)
    }

    /// The stress `P(F)`.
    fn stress<const D: usize>(&self, f: &Matrix<S, D>) -> Option<Matrix<S, D>> {
        match self.model {
            Model::Linear => self.linear_stress(&self.strain(f)?),
            Model::StVenantKirchhoff => matrix::mul(f, &self.linear_stress(&self.strain(f)?)?),
            Model::NeoHookean => {
                let (j, inv) = matrix::inverse(f)?;
                let inv_t = matrix::transpose(&inv);
                let c = self.lambda.checked_mul(j.checked_ln()?)?.checked_sub(self.mu)?;
                matrix::add(&matrix::scale(self.mu, f)?, &matrix::scale(c, &inv_t)?)
            }
            Model::Corotated => {
                let k = self.principal(f)?;
                let mut scaled = k.u;
                for row in &mut scaled {
                    for (x, p) in row.iter_mut().zip(k.p) {
                        *x = x.checked_mul(p)?;
                    }
                }
                matrix::mul(&scaled, &matrix::transpose(&k.v))
            }
        }
    }

    /// The stress differential `dP(F; dF)`, made positive semi-definite (so that the stiffness
    /// `K` and the Rayleigh damping `-gamma K v` it gives never add energy): exact for the
    /// linear model; for the others the exact derivative where that is positive semi-definite,
    /// and otherwise its part on the non-negative eigenvalues, block by block in the frame of
    /// the signed decomposition `F = U diag(s) V^T` ([`Frame`]). Triangles of St.
    /// Venant-Kirchhoff and neo-Hookean material whose exact derivative is definite
    /// ([`Material::definite_in_2d`]) take its closed form, without the decomposition.
    #[inline(always)]
    fn stress_differential<const D: usize>(&self, f: &Matrix<S, D>, df: &Matrix<S, D>) -> Option<Matrix<S, D>> {
        if self.model == Model::Linear {
            return self.linear_stress(&matrix::symmetric_part(df)?);
        }
        self.nonlinear_differential(f, df)
    }

    /// [`Material::stress_differential`] of the nonlinear models (kept out of line, so that the
    /// linear model's stays small enough to inline).
    #[inline(never)]
    fn nonlinear_differential<const D: usize>(&self, f: &Matrix<S, D>, df: &Matrix<S, D>) -> Option<Matrix<S, D>> {
        self.differential_at(&self.linearisation(f)?, f, df)
    }

    /// Floats: [`Material::differential_at`] in a frame, the same operations in straight-line
    /// scalar code (float operations never fail; an `Option` of a matrix is kept in memory and
    /// read back by vector loads that stall, see `Simplex::float_gradient`).
    #[inline(always)]
    fn float_frame_differential<const D: usize>(&self, k: &Frame<S, D>, df: &Matrix<S, D>) -> Matrix<S, D> {
        let op = |x: Option<S>| x.unwrap_or(S::ZERO);
        let at = |m: &Matrix<S, D>, r: usize, c: usize| matrix::at(m, r, c);
        let g = matrix::mul_float(&matrix::mul_float(&k.u, df, true, false), &k.v, false, false);
        let diagonal: [S; D] = core::array::from_fn(|i| at(&g, i, i));
        let dot = |a: &[S; D], b: &[S; D]| {
            let mut acc = S::ZERO;
            for (a, b) in a.iter().zip(b) {
                acc = op(acc.checked_add(op(a.checked_mul(*b))));
            }
            acc
        };
        let mut dp = [[S::ZERO; D]; D];
        match &k.block {
            Block::RankOne { d, a } => {
                let along = op(self.lambda.checked_mul(dot(a, &diagonal)));
                for (i, row) in dp.iter_mut().enumerate() {
                    if let (Some(o), Some(&di), Some(&gi), Some(&ai)) =
                        (row.get_mut(i), d.get(i), diagonal.get(i), a.get(i))
                    {
                        *o = op(op(di.checked_mul(gi)).checked_add(op(along.checked_mul(ai))));
                    }
                }
            }
            Block::Full(m) => {
                for (i, row) in dp.iter_mut().enumerate() {
                    if let (Some(o), Some(mi)) = (row.get_mut(i), m.get(i)) {
                        *o = dot(mi, &diagonal);
                    }
                }
            }
        }
        let half = op(S::from_f64(0.5));
        for (n, &(i, j)) in matrix::pairs::<D>().iter().enumerate() {
            let (gij, gji) = (at(&g, i, j), at(&g, j, i));
            let sym =
                op(op(op(gij.checked_add(gji)).checked_mul(half))
                    .checked_mul(k.sym.get(n).copied().unwrap_or(S::ZERO)));
            let anti =
                op(op(op(gij.checked_sub(gji)).checked_mul(half))
                    .checked_mul(k.anti.get(n).copied().unwrap_or(S::ZERO)));
            if let Some(o) = dp.get_mut(i).and_then(|r| r.get_mut(j)) {
                *o = op(sym.checked_add(anti));
            }
            if let Some(o) = dp.get_mut(j).and_then(|r| r.get_mut(i)) {
                *o = op(sym.checked_sub(anti));
            }
        }
        matrix::mul_float(&matrix::mul_float(&k.u, &dp, false, false), &k.v, false, true)
    }

    /// What the stress differential of a nonlinear model needs at `F`: the closed form (a St.
    /// Venant-Kirchhoff or neo-Hookean triangle whose exact derivative is definite,
    /// [`Material::definite_in_2d`]) or the [`Frame`]. `None` for the linear model or on
    /// overflow.
    fn linearisation<const D: usize>(&self, f: &Matrix<S, D>) -> Option<Linearisation<S, D>> {
        match self.model {
            Model::StVenantKirchhoff | Model::NeoHookean if self.definite_in_2d(f) == Some(true) => {
                Some(Linearisation::ClosedForm)
            }
            _ => self.frame(f).map(Linearisation::Frame),
        }
    }

    /// The stress differential `dP(F; dF)` of a nonlinear model from its linearisation at `F`.
    fn differential_at<const D: usize>(
        &self,
        linearisation: &Linearisation<S, D>,
        f: &Matrix<S, D>,
        df: &Matrix<S, D>,
    ) -> Option<Matrix<S, D>> {
        let k = match linearisation {
            Linearisation::Frame(k) => k,
            Linearisation::ClosedForm if self.model == Model::StVenantKirchhoff => {
                // dP = dF S + F (2 mu dE + lambda tr(dE) I), dE = sym(F^T dF)
                let s = self.linear_stress(&self.strain(f)?)?;
                let de = matrix::symmetric_part(&matrix::mul(&matrix::transpose(f), df)?)?;
                return matrix::add(&matrix::mul(df, &s)?, &matrix::mul(f, &self.linear_stress(&de)?)?);
            }
            Linearisation::ClosedForm => {
                // dP = mu dF + (mu - lambda ln J) F^-T dF^T F^-T + lambda tr(F^-1 dF) F^-T
                let (j, inv) = matrix::inverse(f)?;
                let inv_t = matrix::transpose(&inv);
                let c = self.mu.checked_sub(self.lambda.checked_mul(j.checked_ln()?)?)?;
                let turned = matrix::mul(&matrix::mul(&inv_t, &matrix::transpose(df))?, &inv_t)?;
                let volumetric = self.lambda.checked_mul(matrix::trace(&matrix::mul(&inv, df)?)?)?;
                let sum = matrix::add(&matrix::scale(self.mu, df)?, &matrix::scale(c, &turned)?)?;
                return matrix::add(&sum, &matrix::scale(volumetric, &inv_t)?);
            }
        };
        if !S::IS_FIXED {
            return Some(self.float_frame_differential(k, df));
        }
        let g = matrix::mul(&matrix::mul(&matrix::transpose(&k.u), df)?, &k.v)?;
        let mut dp = [[S::ZERO; D]; D];
        let diagonal: [S; D] = core::array::from_fn(|i| g.get(i).and_then(|r| r.get(i)).copied().unwrap_or(S::ZERO));
        match &k.block {
            Block::RankOne { d, a } => {
                let along = self.lambda.checked_mul(crate::vector::dot(*a, diagonal)?)?;
                for (i, row) in dp.iter_mut().enumerate() {
                    *row.get_mut(i)? =
                        d.get(i)?.checked_mul(*diagonal.get(i)?)?.checked_add(along.checked_mul(*a.get(i)?)?)?;
                }
            }
            Block::Full(m) => {
                for (i, row) in dp.iter_mut().enumerate() {
                    *row.get_mut(i)? = crate::vector::dot(*m.get(i)?, diagonal)?;
                }
            }
        }
        for (n, &(i, j)) in matrix::pairs::<D>().iter().enumerate() {
            let (gij, gji) = (*g.get(i)?.get(j)?, *g.get(j)?.get(i)?);
            // the symmetric part (g_ij + g_ji)/2 and the antisymmetric (g_ij - g_ji)/2
            let sym = crate::vector::half(gij.checked_add(gji)?)?.checked_mul(*k.sym.get(n)?)?;
            let anti = crate::vector::half(gij.checked_sub(gji)?)?.checked_mul(*k.anti.get(n)?)?;
            *dp.get_mut(i)?.get_mut(j)? = sym.checked_add(anti)?;
            *dp.get_mut(j)?.get_mut(i)? = sym.checked_sub(anti)?;
        }
        matrix::mul(&matrix::mul(&k.u, &dp)?, &matrix::transpose(&k.v))
    }

    /// Whether the exact stress derivative of a St. Venant-Kirchhoff or neo-Hookean triangle
    /// is positive semi-definite at `F`, from the invariants of `C = F^T F` (`s_0^2 + s_1^2 =
    /// tr C`, `s_0 s_1 = det F`, the smallest `s_i^2` the smaller eigenvalue of `C`) and the
    /// [`Material::frame`] coefficients: both pair coefficients non-negative and every
    /// diagonal `d_i = a s_i^2 + b >= 0` (St. Venant-Kirchhoff: `a = 3 mu`,
    /// `b = lambda tr E - mu`; neo-Hookean: `a = mu`, `b = c`), the last as
    /// `a s_min^2 >= t = -b`: `t <= 0`, or `t <= a tr C / 2` and `a^2 det C - t a tr C + t^2 >= 0`.
    /// `None` in 3D, for the other models, or on overflow (then the decomposition decides).
    fn definite_in_2d<const D: usize>(&self, f: &Matrix<S, D>) -> Option<bool> {
        if D != 2 {
            return None;
        }
        let c = matrix::mul(&matrix::transpose(f), f)?;
        let (trace, det_c, j) = (matrix::trace(&c)?, matrix::determinant(&c)?, matrix::determinant(f)?);
        let (a, b, sym, anti) = match self.model {
            Model::StVenantKirchhoff => {
                let two = S::ONE.checked_add(S::ONE)?;
                let shift =
                    self.lambda.checked_mul(crate::vector::half(trace.checked_sub(two)?)?)?.checked_sub(self.mu)?;
                let sym = self.mu.checked_mul(trace.checked_add(j)?)?.checked_add(shift)?;
                let anti = self.mu.checked_mul(trace.checked_sub(j)?)?.checked_add(shift)?;
                (self.mu.checked_add(self.mu)?.checked_add(self.mu)?, shift, sym, anti)
            }
            Model::NeoHookean => {
                let c = self.mu.checked_sub(self.lambda.checked_mul(j.checked_ln()?)?)?;
                let mu_j = self.mu.checked_mul(j)?;
                (self.mu, c, mu_j.checked_add(c)?, mu_j.checked_sub(c)?)
            }
            _ => return None,
        };
        if sym < S::ZERO || anti < S::ZERO {
            return Some(false);
        }
        let t = S::ZERO.checked_sub(b)?;
        if t <= S::ZERO {
            return Some(true);
        }
        let a_trace = a.checked_mul(trace)?;
        if t > crate::vector::half(a_trace)? {
            return Some(false);
        }
        let value = a
            .checked_mul(a)?
            .checked_mul(det_c)?
            .checked_sub(t.checked_mul(a_trace)?)?
            .checked_add(t.checked_mul(t)?)?;
        Some(value >= S::ZERO)
    }

    /// The stiffness of a nonlinear model in the frame of `F = U diag(s) V^T`, in which
    /// `dP^ = U^T dP V` depends on `G = U^T dF V` through independent blocks: the diagonal of
    /// `dP^` is `A diag(G)` with `A = d p / d s` (`p` the principal stresses, `P = U diag(p)
    /// V^T`), and each pair `i < j` scales the symmetric part of `(G_ij, G_ji)` by
    /// `(p_i - p_j) / (s_i - s_j)` and the antisymmetric part by `(p_i + p_j) / (s_i + s_j)`,
    /// the two eigenvalues of its block. With `E_k = (s_k^2 - 1)/2` and `c = mu - lambda ln J`:
    ///
    /// | model | `A` | symmetric | antisymmetric |
    /// |---|---|---|---|
    /// | St. Venant-Kirchhoff | `diag(mu (3 s_i^2 - 1) + lambda tr E) + lambda s s^T` | `mu (s_i^2 + s_i s_j + s_j^2 - 1) + lambda tr E` | `mu (s_i^2 - s_i s_j + s_j^2 - 1) + lambda tr E` |
    /// | corotated | `2 mu I + lambda 1 1^T` | `2 mu` | `(p_i + p_j) / (s_i + s_j)` |
    /// | neo-Hookean | `diag(mu + c / s_i^2) + lambda t t^T`, `t = 1/s` | `mu + c / (s_i s_j)` | `mu - c / (s_i s_j)` |
    ///
    /// Each pair's coefficients are clamped at zero from below (the corotated antisymmetric
    /// one as `max(p_i + p_j, 0) / max(s_i + s_j, 1e-4)`, the seed repository's fix adding
    /// 1e-4 to every denominator instead), and `A`, of the form `diag(d) + lambda a a^T`, is
    /// kept as it is when every `d_i >= 0` (then it is positive semi-definite) and otherwise
    /// replaced by `Q diag(max(w, 0)) Q^T` from its Jacobi eigen-decomposition `A = Q diag(w)
    /// Q^T`.
    fn frame<const D: usize>(&self, f: &Matrix<S, D>) -> Option<Frame<S, D>> {
        let pairs = matrix::pairs::<D>();
        let (mut sym, mut anti) = ([S::ZERO; 3], [S::ZERO; 3]);
        let (u, v, d, a) = match self.model {
            Model::Corotated => {
                let k = self.principal(f)?;
                let two_mu = self.mu.checked_add(self.mu)?;
                for (n, &(i, j)) in pairs.iter().enumerate() {
                    *sym.get_mut(n)? = two_mu;
                    *anti.get_mut(n)? = k.twist(i, j)?;
                }
                (k.u, k.v, [two_mu; D], [S::ONE; D])
            }
            Model::StVenantKirchhoff => {
                let (u, s, v) = matrix::signed_svd(f)?;
                let mut trace = S::ZERO;
                for x in s {
                    trace = trace.checked_add(x.checked_mul(x)?.checked_sub(S::ONE)?)?;
                }
                // lambda tr E - mu
                let shift = self.lambda.checked_mul(crate::vector::half(trace)?)?.checked_sub(self.mu)?;
                let three_mu = self.mu.checked_add(self.mu)?.checked_add(self.mu)?;
                let mut d = [S::ZERO; D];
                for (o, x) in d.iter_mut().zip(s) {
                    *o = three_mu.checked_mul(x.checked_mul(x)?)?.checked_add(shift)?;
                }
                for (n, &(i, j)) in pairs.iter().enumerate() {
                    let (si, sj) = (*s.get(i)?, *s.get(j)?);
                    let squares = si.checked_mul(si)?.checked_add(sj.checked_mul(sj)?)?;
                    let cross = si.checked_mul(sj)?;
                    *sym.get_mut(n)? = self.mu.checked_mul(squares.checked_add(cross)?)?.checked_add(shift)?;
                    *anti.get_mut(n)? = self.mu.checked_mul(squares.checked_sub(cross)?)?.checked_add(shift)?;
                }
                (u, v, d, s)
            }
            // not asked for: the linear model's differential is constant
            Model::Linear => return None,
            Model::NeoHookean => {
                let (u, s, v) = matrix::signed_svd(f)?;
                let c = self.mu.checked_sub(self.lambda.checked_mul(matrix::determinant(f)?.checked_ln()?)?)?;
                let mut t = [S::ZERO; D];
                for (o, x) in t.iter_mut().zip(s) {
                    *o = S::ONE.checked_div(x)?;
                }
                let mut d = [S::ZERO; D];
                for (o, x) in d.iter_mut().zip(t) {
                    *o = self.mu.checked_add(c.checked_mul(x.checked_mul(x)?)?)?;
                }
                for (n, &(i, j)) in pairs.iter().enumerate() {
                    let turn = c.checked_mul(t.get(i)?.checked_mul(*t.get(j)?)?)?;
                    *sym.get_mut(n)? = self.mu.checked_add(turn)?;
                    *anti.get_mut(n)? = self.mu.checked_sub(turn)?;
                }
                (u, v, d, t)
            }
        };
        for x in sym.iter_mut().chain(&mut anti) {
            if *x < S::ZERO {
                *x = S::ZERO;
            }
        }
        let block = if d.iter().all(|x| *x >= S::ZERO) {
            Block::RankOne { d, a }
        } else {
            Block::Full(self.definite_part(&d, &a)?)
        };
        Some(Frame { u, v, block, sym, anti })
    }

    /// `Q diag(max(w, 0)) Q^T` for `diag(d) + lambda a a^T = Q diag(w) Q^T`.
    fn definite_part<const D: usize>(&self, d: &[S; D], a: &[S; D]) -> Option<Matrix<S, D>> {
        let mut m = [[S::ZERO; D]; D];
        for (i, row) in m.iter_mut().enumerate() {
            let along = self.lambda.checked_mul(*a.get(i)?)?;
            for (j, x) in row.iter_mut().enumerate() {
                *x = along.checked_mul(*a.get(j)?)?;
            }
            let x = row.get_mut(i)?;
            *x = x.checked_add(*d.get(i)?)?;
        }
        let (w, q) = matrix::symmetric_eigen(&m)?;
        // Q diag(max(w, 0)), then times Q^T
        let mut scaled = q;
        for row in &mut scaled {
            for (k, x) in row.iter_mut().enumerate() {
                let wk = *w.get(k)?.get(k)?;
                *x = if wk > S::ZERO { x.checked_mul(wk)? } else { S::ZERO };
            }
        }
        matrix::mul(&scaled, &matrix::transpose(&q))
    }

    /// A bound on the spectral norm of `dF -> dP(F; dF)`, for the advisor: `2 mu + lambda` for
    /// the linear model (rank-one `dF`, as the element's blocks are); `|S|_inf + (2 mu +
    /// D lambda) |F|_F^2` for St. Venant-Kirchhoff (`|S|_inf` the largest absolute row sum of
    /// `S = 2 mu E + lambda tr(E) I`, at least its spectral norm as `S` is symmetric);
    /// `2 mu + D lambda` plus the largest twist coefficient for the corotated model;
    /// `mu + (|mu - lambda ln J| + lambda) |F^-1|_F^2` for the neo-Hookean one.
    fn stiffness_bound<const D: usize>(&self, f: &Matrix<S, D>) -> Option<S> {
        let two_mu = self.mu.checked_add(self.mu)?;
        let d = S::from_f64(if D == 2 { 2.0 } else { 3.0 })?;
        let c = two_mu.checked_add(d.checked_mul(self.lambda)?)?;
        match self.model {
            Model::Linear => two_mu.checked_add(self.lambda),
            Model::StVenantKirchhoff => {
                let s = self.linear_stress(&self.strain(f)?)?;
                let mut row_sum = S::ZERO;
                for row in &s {
                    let sum = l1_norm(row)?;
                    row_sum = if sum > row_sum { sum } else { row_sum };
                }
                row_sum.checked_add(c.checked_mul(matrix::contract(f, f)?)?)
            }
            Model::NeoHookean => {
                // mu + (|mu - lambda ln J| + lambda) |F^-1|_F^2
                let (j, inv) = matrix::inverse(f)?;
                let c = self.mu.checked_sub(self.lambda.checked_mul(j.checked_ln()?)?)?.checked_abs()?;
                self.mu.checked_add(c.checked_add(self.lambda)?.checked_mul(matrix::contract(&inv, &inv)?)?)
            }
            Model::Corotated => {
                let k = self.principal(f)?;
                let mut twist = S::ZERO;
                for i in 0..D {
                    for j in i + 1..D {
                        let t = k.twist(i, j)?;
                        twist = if t > twist { t } else { twist };
                    }
                }
                c.checked_add(twist)
            }
        }
    }
}

/// The sum of the magnitudes of `values`.
fn l1_norm<S: Scalar>(values: &[S]) -> Option<S> {
    values.iter().try_fold(S::ZERO, |acc, x| acc.checked_add(x.checked_abs()?))
}

/// The corotated model's decomposition of one `F` ([`Material::principal`]).
struct Principal<S, const D: usize> {
    u: Matrix<S, D>,
    s: [S; D],
    v: Matrix<S, D>,
    /// `s - 1`.
    stretch: [S; D],
    /// `sum(s - 1)`.
    sum: S,
    /// The principal stresses.
    p: [S; D],
}

impl<S: Scalar, const D: usize> Principal<S, D> {
    /// `max(p_i + p_j, 0) / max(s_i + s_j, 1e-4)`, the clamped coefficient of the rotation
    /// between axes `i` and `j`.
    fn twist(&self, i: usize, j: usize) -> Option<S> {
        let num = self.p.get(i)?.checked_add(*self.p.get(j)?)?;
        if num <= S::ZERO {
            return Some(S::ZERO);
        }
        let floor = S::from_f64(1e-4).filter(|f| *f > S::ZERO).unwrap_or(S::EPSILON);
        let den = self.s.get(i)?.checked_add(*self.s.get(j)?)?;
        num.checked_div(if den < floor { floor } else { den })
    }
}

/// A nonlinear model's stiffness in the frame of its decomposition ([`Material::frame`]).
#[derive(Clone, Copy, Debug)]
struct Frame<S, const D: usize> {
    u: Matrix<S, D>,
    v: Matrix<S, D>,
    /// The block of the diagonal of `G`.
    block: Block<S, D>,
    /// Per pair `(0, 1), (0, 2), (1, 2)`: the coefficient of the symmetric part.
    sym: [S; 3],
    /// Per pair: the coefficient of the antisymmetric part.
    anti: [S; 3],
}

/// The diagonal block `A` of a [`Frame`].
#[derive(Clone, Copy, Debug)]
enum Block<S, const D: usize> {
    /// `diag(d) + lambda a a^T` with every `d_i >= 0`.
    RankOne { d: [S; D], a: [S; D] },
    /// The positive semi-definite part of an indefinite one.
    Full(Matrix<S, D>),
}

/// What [`Material::differential_at`] needs at a deformation `F`
/// ([`Material::linearisation`]).
#[derive(Clone, Copy, Debug)]
enum Linearisation<S, const D: usize> {
    /// The exact derivative, in closed form.
    ClosedForm,
    /// The definite derivative in the frame of the signed decomposition.
    Frame(Frame<S, D>),
}

/// One element: a triangle (`D = 2`, 3 nodes) or a tetrahedron (`D = 3`, 4 nodes), with its
/// rest shape computed once: `Dm^-1` (`Dm` has the columns `X_k - X_0`, `k = 1..D`, of the rest
/// positions), the rest area or volume `W = det(Dm) / D!`, and `G = W Dm^-T`.
///
/// # Numeric behaviour
///
/// The rest data are computed in `f64` from the rest positions and rounded once to `S`, so
/// that in fixed point `Dm^-1` and `G` (whose product with the stress is the force) are as
/// close as the format allows; `W` itself is only used for the energy.
///
/// # Examples
///
/// ```
/// use motes::Simplex;
/// let rest = [[0.0_f64, 0.0], [2.0, 0.0], [0.0, 1.0]];
/// let tri = Simplex::new(&[0, 1, 2], &rest)?;
/// assert_eq!((tri.nodes(), tri.volume()), (&[0, 1, 2][..], 1.0));
/// // clockwise: inverted
/// assert!(Simplex::new(&[0, 2, 1], &rest).is_err());
/// # Ok::<(), motes::ConfigError>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Simplex<S, const D: usize> {
    nodes: [u32; 4],
    dm_inv: Matrix<S, D>,
    g: Matrix<S, D>,
    volume: S,
}

impl<S: Scalar, const D: usize> Simplex<S, D> {
    /// The element of the `D + 1` particles `nodes` (counter-clockwise in 2D; in 3D with
    /// `(X_1 - X_0) . ((X_2 - X_0) x (X_3 - X_0)) > 0`), at rest at `rest[node]`.
    ///
    /// # Errors
    ///
    /// [`ConfigError::ParticleOutOfRange`] if a node is not an index of `rest`;
    /// [`ConfigError::InvalidElement`] if there are not `D + 1` distinct nodes (or `D` is not
    /// 2 or 3), or the rest element is degenerate (zero area or volume) or inverted; with
    /// `element: None` (a list's builder names it); [`ConfigError::Unrepresentable`] if its
    /// rest data do not fit `S`.
    pub fn new(nodes: &[u32], rest: &[[S; D]]) -> Result<Self, ConfigError> {
        let invalid = ConfigError::InvalidElement { element: None };
        if !(D == 2 || D == 3) || nodes.len() != D + 1 {
            return Err(invalid);
        }
        let mut ids = [0u32; 4];
        for (i, (slot, &n)) in ids.iter_mut().zip(nodes).enumerate() {
            if nodes.get(..i).is_some_and(|before| before.contains(&n)) {
                return Err(invalid);
            }
            *slot = n;
        }
        let position = |k: usize| -> Result<[f64; D], ConfigError> {
            let n = usize::try_from(ids.get(k).copied().unwrap_or(0)).unwrap_or(usize::MAX);
            let p = rest.get(n).ok_or(ConfigError::ParticleOutOfRange { particle: n, len: rest.len() })?;
            Ok(p.map(Scalar::to_f64))
        };
        let origin = position(0)?;
        let mut dm = [[0.0; D]; D];
        for k in 0..D {
            let x = position(k + 1)?;
            for (row, (xr, or)) in dm.iter_mut().zip(x.iter().zip(origin)) {
                if let Some(c) = row.get_mut(k) {
                    *c = xr - or;
                }
            }
        }
        let (det, inv) = matrix::inverse(&dm).ok_or(invalid)?;
        if !(det > 0.0 && det.is_finite()) {
            return Err(invalid);
        }
        let volume = det / if D == 2 { 2.0 } else { 6.0 };
        let unrepresentable = ConfigError::Unrepresentable { parameter: Parameter::Position };
        let to_s = |m: &Matrix<f64, D>| -> Result<Matrix<S, D>, ConfigError> {
            let mut out = [[S::ZERO; D]; D];
            for (o, x) in out.iter_mut().flatten().zip(m.iter().flatten()) {
                *o = S::from_f64(*x).ok_or(unrepresentable)?;
            }
            Ok(out)
        };
        let g = matrix::transpose(&inv).map(|row| row.map(|x| volume * x));
        Ok(Self { nodes: ids, dm_inv: to_s(&inv)?, g: to_s(&g)?, volume: S::from_f64(volume).ok_or(unrepresentable)? })
    }

    /// The element's particles.
    #[must_use]
    pub fn nodes(&self) -> &[u32] {
        self.nodes.get(..D + 1).unwrap_or(&[])
    }

    /// The rest area (triangle) or volume (tetrahedron) `W`.
    #[must_use]
    pub const fn volume(&self) -> S {
        self.volume
    }

    /// Particle `k` of the element as an index.
    fn node(&self, k: usize) -> usize {
        usize::try_from(self.nodes.get(k).copied().unwrap_or(u32::MAX)).unwrap_or(usize::MAX)
    }

    /// `Ds Dm^-1` for the particle vectors `of` (positions: `F`; velocities: its rate).
    fn gradient(&self, of: &[[S; D]]) -> Result<Option<Matrix<S, D>>, StepError> {
        let origin = read(of, self.node(0))?;
        let mut ds = [[S::ZERO; D]; D];
        for k in 0..D {
            let Some(column) = sub(read(of, self.node(k + 1))?, origin) else { return Ok(None) };
            for (row, c) in ds.iter_mut().zip(column) {
                if let Some(o) = row.get_mut(k) {
                    *o = c;
                }
            }
        }
        Ok(matrix::mul(&ds, &self.dm_inv))
    }

    /// Adds `-P G 2^k` to the nodes: column `k` to node `k + 1`, minus their sum to node 0
    /// (`k`: see [`FiniteElements::scaled_differential`]; 0 for a force).
    fn scatter(&self, p: &Matrix<S, D>, k: u32, out: &mut [[S; D]]) -> Result<(), StepError> {
        let e = overflow(self.node(0));
        let mut h = matrix::mul(p, &self.g).ok_or(e)?;
        for _ in 0..k {
            h = matrix::add(&h, &h).ok_or(e)?;
        }
        let mut sum = [S::ZERO; D];
        for k in 0..D {
            let mut column = [S::ZERO; D];
            for (c, row) in column.iter_mut().zip(&h) {
                *c = row.get(k).copied().unwrap_or(S::ZERO);
            }
            sum = add(sum, column).ok_or(e)?;
            let n = self.node(k + 1);
            let o = slot(out, n)?;
            *o = sub(*o, column).ok_or(overflow(n))?;
        }
        let o = slot(out, self.node(0))?;
        *o = add(*o, sum).ok_or(e)?;
        Ok(())
    }

    /// Floats only: `Ds(w) Dm^-1` in scalar arithmetic. Float operations never fail, so
    /// nothing is carried in an `Option` (an aggregate in one is kept in memory, and the vector
    /// loads that read it back stall): the linear model's fast path.
    #[inline(always)]
    fn float_gradient(&self, w: &[[S; D]]) -> Result<Matrix<S, D>, StepError> {
        let op = |x: Option<S>| x.unwrap_or(S::ZERO);
        let origin = read(w, self.node(0))?;
        let mut ds = [[S::ZERO; D]; D];
        for k in 0..D {
            let x = read(w, self.node(k + 1))?;
            for (row, (xr, or)) in ds.iter_mut().zip(x.iter().zip(origin)) {
                if let Some(c) = row.get_mut(k) {
                    *c = op(xr.checked_sub(or));
                }
            }
        }
        Ok(matrix::mul_float(&ds, &self.dm_inv, false, false))
    }

    /// Floats only: adds `-P G` to the nodes (column `k` to node `k + 1`, minus their sum to
    /// node 0) for `P = two_mu sym(X) + lambda tr(X) I`, in scalar arithmetic as
    /// [`Simplex::float_gradient`].
    #[inline(always)]
    fn float_linear_scatter(
        &self,
        x: &Matrix<S, D>,
        two_mu: S,
        lambda: S,
        out: &mut [[S; D]],
    ) -> Result<(), StepError> {
        let op = |x: Option<S>| x.unwrap_or(S::ZERO);
        let mut trace = S::ZERO;
        for r in 0..D {
            trace = op(trace.checked_add(matrix::at(x, r, r)));
        }
        let half = op(S::from_f64(0.5));
        let diagonal = op(lambda.checked_mul(trace));
        let mut p = [[S::ZERO; D]; D];
        for (r, row) in p.iter_mut().enumerate() {
            for (c, o) in row.iter_mut().enumerate() {
                let sym = op(op(matrix::at(x, r, c).checked_add(matrix::at(x, c, r))).checked_mul(half));
                let v = op(two_mu.checked_mul(sym));
                *o = if r == c { op(v.checked_add(diagonal)) } else { v };
            }
        }
        self.float_scatter(&p, out)
    }

    /// Floats only: adds `-P G` to the nodes (column `k` to node `k + 1`, minus their sum to
    /// node 0), in scalar arithmetic as [`Simplex::float_gradient`].
    #[inline(always)]
    fn float_scatter(&self, p: &Matrix<S, D>, out: &mut [[S; D]]) -> Result<(), StepError> {
        let op = |x: Option<S>| x.unwrap_or(S::ZERO);
        let pg = matrix::mul_float(p, &self.g, false, false);
        let mut sum = [S::ZERO; D];
        for k in 0..D {
            let o = slot(out, self.node(k + 1))?;
            for (r, (o, s)) in o.iter_mut().zip(sum.iter_mut()).enumerate() {
                let acc = matrix::at(&pg, r, k);
                *s = op(s.checked_add(acc));
                *o = op(o.checked_sub(acc));
            }
        }
        let o = slot(out, self.node(0))?;
        for (o, s) in o.iter_mut().zip(sum) {
            *o = op(o.checked_add(s));
        }
        Ok(())
    }

    /// The largest 1-norm of the shape-function gradients' rows, per node: `|grad N_k|_1`,
    /// from `Dm^-1` (row `k - 1` for `k >= 1`, minus their sum for node 0).
    fn gradient_norms(&self) -> Option<[S; 4]> {
        let mut norms = [S::ZERO; 4];
        let mut sum = [S::ZERO; D];
        for (k, row) in self.dm_inv.iter().enumerate() {
            sum = add(sum, *row)?;
            if let Some(n) = norms.get_mut(k + 1) {
                *n = l1_norm(row)?;
            }
        }
        norms[0] = l1_norm(&sum)?;
        Some(norms)
    }
}

/// Elastic finite elements of one [`Material`]: a list of [`Simplex`] elements in any storage
/// (an array, a slice, `heapless::Vec`, `Vec`), as a [`Force`].
///
/// Each element adds `-W P(F) Dm^-T` (column `k` to node `k`, minus their sum to node 0), and
/// with Rayleigh damping `gamma` the stress `P` also has the term `gamma dP(F; Fdot)`,
/// `Fdot = Ds(v) Dm^-1`: the force `-gamma K v`. The forces of an element sum to zero, so
/// momentum is conserved. Energy: `W psi(F)` summed. Jacobian products:
/// `-W dP(F; dF) Dm^-T` with `dF = Ds(w) Dm^-1`, times `cx + gamma cv` (the position
/// derivative of the damping term is omitted, as for springs' axial damping).
///
/// `dP` is the models' stress derivative made positive semi-definite, so that `K` is (the
/// implicit solver's conjugate gradients need it, and the damping never adds energy): exact
/// for the linear model, and for the others wherever the exact derivative is itself
/// definite; elsewhere, in the frame of the signed decomposition `F = U diag(s) V^T`, the
/// derivative's blocks keep only their non-negative eigenvalues (its diagonal block
/// `d p / d s`, `p` the principal stresses, and for each pair of axes the coefficients
/// `(p_i - p_j) / (s_i - s_j)` and `(p_i + p_j) / (s_i + s_j)` of the symmetric and
/// antisymmetric parts, clamped at zero; the corotated antisymmetric one as
/// `max(p_i + p_j, 0) / max(s_i + s_j, 1e-4)`). The St. Venant-Kirchhoff stiffness loses
/// definiteness in compression, the neo-Hookean one in expansion (`lambda ln J` large).
///
/// # Examples
///
/// ```
/// use motes::{FiniteElements, Force, Material, Model, Simplex, State};
/// let rest = [[0.0_f64, 0.0], [1.0, 0.0], [0.0, 1.0]];
/// let tri = Simplex::new(&[0, 1, 2], &rest)?;
/// let fem = FiniteElements::new(Material::new(Model::Linear, 1.0, 0.0)?, [tri])?;
/// // stretch x by 10 %: P = 2 mu e = diag(0.2, 0)
/// let x = [[0.0, 0.0], [1.1, 0.0], [0.0, 1.0]];
/// let (v, m) = ([[0.0; 2]; 3], [1.0; 3]);
/// let mut f = [[0.0; 2]; 3];
/// fem.accumulate(&State { position: &x, velocity: &v, mass: &m }, &mut f)?;
/// // W = 1/2: node 1 is pulled back by W * 0.2, node 0 forward
/// assert!((f[1][0] + 0.1).abs() < 1e-15 && (f[0][0] - 0.1).abs() < 1e-15);
/// assert_eq!(f[2], [0.0, 0.0]);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Caching the stiffness
///
/// The nonlinear models' `dP` needs a decomposition of `F` (an SVD, and in 3D a Jacobi
/// eigen-solve) that dominates a Jacobian product; an implicit solve asks for many products
/// at one state. [`FiniteElements::with_cache`] gives each element a [`StiffnessCache`] slot
/// that keeps the decomposition of the last `F` it saw, reused while `F` is the same (compared
/// bit for bit): the results are identical, with or without the cache.
#[derive(Clone, Debug)]
pub struct FiniteElements<S, const D: usize, L, C = [StiffnessCache<S, D>; 0]> {
    material: Material<S>,
    elements: L,
    cache: C,
}

/// One element's slot for [`FiniteElements::with_cache`]: the decomposition of the stress
/// derivative at the last deformation gradient `F` the element was linearised at, with that
/// `F`. A new slot is empty. It holds about `2 D^2 + 2 D + 8` scalars.
///
/// # Examples
///
/// ```
/// use motes::{FiniteElements, Material, Model, Simplex, StiffnessCache};
/// let rest = [[0.0_f32, 0.0], [1.0, 0.0], [0.0, 1.0]];
/// let tri = Simplex::new(&[0, 1, 2], &rest)?;
/// let material = Material::new(Model::Corotated, 1.0, 4.0)?;
/// let cache: [StiffnessCache<f32, 2>; 1] = Default::default();
/// let fem = FiniteElements::new(material, [tri])?.with_cache(cache);
/// assert_eq!(fem.elements().len(), 1);
/// # Ok::<(), motes::ConfigError>(())
/// ```
pub struct StiffnessCache<S, const D: usize> {
    slot: core::cell::Cell<Option<(Matrix<S, D>, Linearisation<S, D>)>>,
}

impl<S, const D: usize> Default for StiffnessCache<S, D> {
    fn default() -> Self {
        Self::new()
    }
}

impl<S: Scalar, const D: usize> Clone for StiffnessCache<S, D> {
    fn clone(&self) -> Self {
        Self { slot: core::cell::Cell::new(self.slot.get()) }
    }
}

impl<S: Scalar, const D: usize> core::fmt::Debug for StiffnessCache<S, D> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("StiffnessCache").field("filled", &self.slot.get().is_some()).finish()
    }
}

impl<S, const D: usize> StiffnessCache<S, D> {
    /// An empty slot.
    #[must_use]
    pub const fn new() -> Self {
        Self { slot: core::cell::Cell::new(None) }
    }
}

/// Whether two matrices have the same entries, bit for bit (`-0.0` is not `0.0`).
fn same<S: Scalar, const D: usize>(a: &Matrix<S, D>, b: &Matrix<S, D>) -> bool {
    a.iter().flatten().zip(b.iter().flatten()).all(|(x, y)| x.to_f64().to_bits() == y.to_f64().to_bits())
}

impl<S: Scalar, const D: usize, L: AsRef<[Simplex<S, D>]>> FiniteElements<S, D, L> {
    /// The elements `elements` of `material`.
    ///
    /// # Errors
    ///
    /// [`ConfigError::InvalidElement`] if `D` is not 2 or 3 and there are elements (an empty
    /// list is no force in any dimension).
    pub fn new(material: Material<S>, elements: L) -> Result<Self, ConfigError> {
        if !(D == 2 || D == 3 || elements.as_ref().is_empty()) {
            return Err(ConfigError::InvalidElement { element: None });
        }
        Ok(Self { material, elements, cache: [] })
    }

    /// These elements with a [`StiffnessCache`] slot per element, `cache[i]` for element `i`
    /// (elements beyond the cache's length are computed without one). The forces and products
    /// are identical; implicit solves of St. Venant-Kirchhoff, corotated and neo-Hookean
    /// elements are several times faster. The cache makes the force `!Sync`.
    pub fn with_cache<C: AsRef<[StiffnessCache<S, D>]>>(self, cache: C) -> FiniteElements<S, D, L, C> {
        FiniteElements { material: self.material, elements: self.elements, cache }
    }
}

impl<S: Scalar, const D: usize, L: AsRef<[Simplex<S, D>]>, C: AsRef<[StiffnessCache<S, D>]>>
    FiniteElements<S, D, L, C>
{
    /// The material.
    #[must_use]
    pub const fn material(&self) -> &Material<S> {
        &self.material
    }

    /// The elements.
    #[must_use]
    pub fn elements(&self) -> &[Simplex<S, D>] {
        self.elements.as_ref()
    }

    /// The lumped masses of `density`: every node gets `density W / (D + 1)` of each element it
    /// belongs to, added to `masses` (each share computed in `f64` and rounded once to `S`).
    ///
    /// # Errors
    ///
    /// [`ConfigError::InvalidParameter`] if `density` is negative or not finite and
    /// [`ConfigError::ParticleOutOfRange`] if a node is not an index of `masses` (both found
    /// before anything is added); [`ConfigError::Overflow`] if a share or a sum does not fit
    /// `S`, when `masses` holds part of the sums.
    ///
    /// # Examples
    ///
    /// ```
    /// use motes::{FiniteElements, Material, Model, Simplex};
    /// let rest = [[0.0_f32, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    /// let tris = [Simplex::new(&[0, 1, 2], &rest)?, Simplex::new(&[0, 2, 3], &rest)?];
    /// let fem = FiniteElements::new(Material::new(Model::Linear, 1.0, 1.0)?, tris)?;
    /// let mut m = [0.0; 4];
    /// fem.lumped_masses(6.0, &mut m)?;
    /// assert_eq!(m, [2.0, 1.0, 2.0, 1.0]); // 6 * 1/2 / 3 per triangle
    /// # Ok::<(), motes::ConfigError>(())
    /// ```
    pub fn lumped_masses(&self, density: f64, masses: &mut [S]) -> Result<(), ConfigError> {
        if !(density.is_finite() && density >= 0.0) {
            return Err(ConfigError::InvalidParameter { parameter: Parameter::Mass, index: None });
        }
        self.validate(masses.len())?;
        let nodes = if D == 2 { 3.0 } else { 4.0 };
        let share = |e: &Simplex<S, D>| S::from_f64(density * e.volume.to_f64() / nodes);
        for (i, e) in self.elements().iter().enumerate() {
            let overflow = ConfigError::Overflow { parameter: Parameter::Mass, index: Some(i) };
            let m = share(e).ok_or(overflow)?;
            for k in 0..=D {
                let node = e.node(k);
                let len = masses.len();
                let slot = masses.get_mut(node).ok_or(ConfigError::ParticleOutOfRange { particle: node, len })?;
                *slot = slot.checked_add(m).ok_or(overflow)?;
            }
        }
        Ok(())
    }

    /// Checks every node against a system of `particles` particles.
    fn validate(&self, particles: usize) -> Result<(), ConfigError> {
        for e in self.elements() {
            for k in 0..=D {
                let n = e.node(k);
                if n >= particles {
                    return Err(ConfigError::ParticleOutOfRange { particle: n, len: particles });
                }
            }
        }
        Ok(())
    }

    /// Element `i`'s deformation gradient `F`; for the neo-Hookean model the error of an
    /// inverted element (`det F <= 0`).
    fn deformation(&self, i: usize, e: &Simplex<S, D>, state: &State<'_, S, D>) -> Result<Matrix<S, D>, StepError> {
        let err = overflow(e.node(0));
        let f = e.gradient(state.position)?.ok_or(err)?;
        if self.material.model == Model::NeoHookean && matrix::determinant(&f).ok_or(err)? <= S::ZERO {
            return Err(StepError::InvertedElement { element: i });
        }
        Ok(f)
    }

    /// `c dP(F; dF) 2^-k` for element `i`, with `k`. In fixed point, where the stress
    /// differential of a large `dF` overflows though the product with a small `c` would not (an
    /// implicit solver's direction of order 1 through small elements, `c = -h^2`), `dF` is
    /// halved and `c` doubled until both fit; where the product itself is beyond the format
    /// (stiff small elements: it is a stress, which [`Simplex::scatter`] multiplies by the
    /// element's `W Dm^-T`), `dF` is halved alone and `k` counts the halvings, which the
    /// scatter undoes after that multiplication. Up to 16 halvings of each kind: exact up to
    /// the bits of `dF` so shifted out (the product keeps `16 - k` fractional bits of `dF`'s
    /// largest entries after `k` halvings, far more than the output's own resolution needs),
    /// and the same result as before wherever no halving is needed. Floats: `k = 0`.
    fn scaled_differential(
        &self,
        i: usize,
        f: &Matrix<S, D>,
        mut df: Matrix<S, D>,
        mut c: S,
    ) -> Option<(Matrix<S, D>, u32)> {
        let (mut doublings, mut k) = (0, 0);
        while doublings <= 16 && k <= 16 {
            let dp = self.differential(i, f, &df);
            if let Some(p) = dp.and_then(|dp| matrix::scale(c, &dp)) {
                return Some((p, k));
            }
            if !S::IS_FIXED {
                return None;
            }
            for x in df.iter_mut().flatten() {
                *x = crate::vector::half(*x)?;
            }
            if dp.is_some() {
                k += 1;
            } else {
                c = c.checked_add(c)?;
                doublings += 1;
            }
        }
        None
    }

    /// Element `i`'s stress differential `dP(F; dF)`, through its cache slot when it has one.
    #[inline(always)]
    fn differential(&self, i: usize, f: &Matrix<S, D>, df: &Matrix<S, D>) -> Option<Matrix<S, D>> {
        match self.cache.as_ref().get(i) {
            Some(slot) if self.material.model != Model::Linear => self.cached_differential(slot, f, df),
            _ => self.material.stress_differential(f, df),
        }
    }

    /// [`FiniteElements::differential`] through a cache slot (out of line: the linear model's
    /// path stays small).
    #[inline(never)]
    fn cached_differential(
        &self,
        slot: &StiffnessCache<S, D>,
        f: &Matrix<S, D>,
        df: &Matrix<S, D>,
    ) -> Option<Matrix<S, D>> {
        let linearisation = match slot.slot.get() {
            Some((seen, l)) if same(&seen, f) => l,
            _ => {
                let l = self.material.linearisation(f)?;
                slot.slot.set(Some((*f, l)));
                l
            }
        };
        self.material.differential_at(&linearisation, f, df)
    }

    /// The element's stress for the force: `P(F)`, plus `gamma dP(F; Fdot)` with damping.
    fn force_stress(&self, i: usize, e: &Simplex<S, D>, state: &State<'_, S, D>) -> Result<Matrix<S, D>, StepError> {
        let err = overflow(e.node(0));
        let f = self.deformation(i, e, state)?;
        let mut p = self.material.stress(&f).ok_or(err)?;
        if self.material.rayleigh != S::ZERO {
            let rate = e.gradient(state.velocity)?.ok_or(err)?;
            let dp = self.differential(i, &f, &rate).ok_or(err)?;
            p = matrix::add(&p, &matrix::scale(self.material.rayleigh, &dp).ok_or(err)?).ok_or(err)?;
        }
        Ok(p)
    }
}

impl<S: Scalar, const D: usize, L: AsRef<[Simplex<S, D>]>, C: AsRef<[StiffnessCache<S, D>]>> Force<S, D>
    for FiniteElements<S, D, L, C>
{
    fn validate(&self, particles: usize) -> Result<(), ConfigError> {
        FiniteElements::validate(self, particles)
    }

    fn accumulate(&self, state: &State<'_, S, D>, force: &mut [[S; D]]) -> Result<(), StepError> {
        if self.material.model == Model::Linear && !S::IS_FIXED {
            // Floats: P = 2 mu sym(X) + lambda tr(X) I of X = (F - I) + gamma Fdot, in straight
            // line (see `Simplex::float_gradient`).
            let m = &self.material;
            let two_mu = m.mu.checked_add(m.mu).ok_or(overflow(0))?;
            let damped = m.rayleigh != S::ZERO;
            for e in self.elements() {
                let mut x = e.float_gradient(state.position)?;
                let rate = if damped { e.float_gradient(state.velocity)? } else { [[S::ZERO; D]; D] };
                for (r, (row, rate)) in x.iter_mut().zip(rate).enumerate() {
                    for (c, (o, d)) in row.iter_mut().zip(rate).enumerate() {
                        let strain = if r == c { o.checked_sub(S::ONE).unwrap_or(*o) } else { *o };
                        *o = if damped {
                            strain.checked_add(m.rayleigh.checked_mul(d).unwrap_or(d)).unwrap_or(strain)
                        } else {
                            strain
                        };
                    }
                }
                e.float_linear_scatter(&x, two_mu, m.lambda, force)?;
            }
            return Ok(());
        }
        for (i, e) in self.elements().iter().enumerate() {
            let p = self.force_stress(i, e, state)?;
            e.scatter(&p, 0, force)?;
        }
        Ok(())
    }

    fn potential_energy(&self, state: &State<'_, S, D>) -> Result<S, StepError> {
        let mut total = S::ZERO;
        for (i, e) in self.elements().iter().enumerate() {
            let err = overflow(e.node(0));
            let f = self.deformation(i, e, state)?;
            let psi = self.material.energy_density(&f).ok_or(err)?;
            total = total.checked_add(e.volume.checked_mul(psi).ok_or(err)?).ok_or(err)?;
        }
        Ok(total)
    }

    fn jacobian_product(&self, state: &State<'_, S, D>, product: JacobianProduct<'_, S, D>) -> Result<(), StepError> {
        let JacobianProduct { cx, cv, w, out } = product;
        let scale = cx.checked_add(cv.checked_mul(self.material.rayleigh).ok_or(overflow(0))?).ok_or(overflow(0))?;
        if self.material.model == Model::Linear && !S::IS_FIXED {
            // Floats: the linear model's differential, which does not depend on F, in straight
            // line (no retry: float products do not overflow into `None`); the same operations
            // as below.
            let m = &self.material;
            let two_mu = scale.checked_mul(m.mu.checked_add(m.mu).ok_or(overflow(0))?).ok_or(overflow(0))?;
            let lambda = scale.checked_mul(m.lambda).ok_or(overflow(0))?;
            for e in self.elements() {
                e.float_linear_scatter(&e.float_gradient(w)?, two_mu, lambda, out)?;
            }
            return Ok(());
        }
        if !S::IS_FIXED && self.material.model != Model::NeoHookean {
            // Floats: the gradients and the scatter in straight line (see
            // `Simplex::float_gradient`); the differential as below (no retry: float products
            // do not overflow into `None`), so the same operations.
            for (i, e) in self.elements().iter().enumerate() {
                let err = overflow(e.node(0));
                let f = e.float_gradient(state.position)?;
                let dw = e.float_gradient(w)?;
                let dp = self.differential(i, &f, &dw).ok_or(err)?;
                let mut scaled = [[S::ZERO; D]; D];
                for (o, row) in scaled.iter_mut().zip(dp) {
                    for (o, x) in o.iter_mut().zip(row) {
                        *o = scale.checked_mul(x).unwrap_or(S::ZERO);
                    }
                }
                e.float_scatter(&scaled, out)?;
            }
            return Ok(());
        }
        for (i, e) in self.elements().iter().enumerate() {
            let err = overflow(e.node(0));
            let f = self.deformation(i, e, state)?;
            let dw = e.gradient(w)?.ok_or(err)?;
            let (p, k) = self.scaled_differential(i, &f, dw, scale).ok_or(err)?;
            e.scatter(&p, k, out)?;
        }
        Ok(())
    }

    fn row_bounds(&self, state: &State<'_, S, D>, derivative: Derivative, rows: &mut [S]) -> Result<(), StepError> {
        // Block (i, j) of K is W dP applied to w g_j^T, read at g_i: its norm is at most
        // W c |g_i| |g_j| (c: the material's bound), with |g| <= |g|_1.
        for (i, e) in self.elements().iter().enumerate() {
            let err = overflow(e.node(0));
            let f = self.deformation(i, e, state)?;
            let mut c = self.material.stiffness_bound(&f).ok_or(err)?;
            if derivative == Derivative::Velocity {
                c = c.checked_mul(self.material.rayleigh).ok_or(err)?;
            }
            let norms = e.gradient_norms().ok_or(err)?;
            let wc = e.volume.checked_mul(c).ok_or(err)?;
            for i in 0..=D {
                let mut sum = S::ZERO;
                for j in 0..=D {
                    if j == i || read(state.mass, e.node(j))? != S::ZERO {
                        sum = sum.checked_add(norms.get(j).copied().unwrap_or(S::ZERO)).ok_or(err)?;
                    }
                }
                let value =
                    wc.checked_mul(norms.get(i).copied().unwrap_or(S::ZERO)).ok_or(err)?.checked_mul(sum).ok_or(err)?;
                super::add_row(rows, state.mass, e.node(i), value)?;
            }
        }
        Ok(())
    }

    fn damping_profile(&self) -> Option<DampingProfile> {
        let stiff = self.material.mu > S::ZERO || self.material.lambda > S::ZERO;
        if self.elements().is_empty() || !stiff {
            return None;
        }
        let ratio = self.material.rayleigh.to_f64();
        Some(DampingProfile { min_ratio: ratio, max_ratio: ratio, unpaired: false })
    }
}
