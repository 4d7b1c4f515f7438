//! The stability advisor: the largest stable time step of each explicit integrator.
//!
//! Linearised, a mass-spring system is `M x'' = -K x - C x'`; each mode with squared angular
//! frequency `w^2` and damping rate `beta` (per unit mass) is the oscillator
//! `x'' = -w^2 x - beta x'`, and an integrator is stable when every mode's amplification matrix
//! has spectral radius at most 1. The advisor bounds the modes from the forces
//! ([`Force::row_bounds`], [`Force::damping_ratio`]):
//!
//! - `w^2 <= stiffness`, the largest block-Gershgorin row sum of `K` over the mass;
//! - `beta <= damping`, the same for `C`;
//! - `min_ratio w^2 <= beta <= max_ratio w^2 + unpaired`, from the range of damping / stiffness
//!   over the stiff elements ([`DampingProfile`]); `unpaired` is `damping` when some damping
//!   comes without stiffness (drag), else 0.
//!
//! and takes, over that region of `(w^2, beta)`, the smallest limit of the integrator, found by
//! bisecting on the spectral radius of its amplification matrix on that oscillator
//! ([`Scheme::amplification`], in `f64`). For a single damped mode the region is the one
//! point `(k / m, b / m)` (a spring with axial damping along its axis: `(k / m, (b + c) / m)`;
//! drag alone: `(0, c / m)`), so the limit is exact (e.g. `b / k` for Forward Euler when
//! underdamped, `2 m / c` for drag); for networks it is conservative.

use crate::{DampingProfile, Scheme};

/// Bounds on the modes of a configured system, from [`System::stability_bounds`](crate::System::stability_bounds).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct StabilityBounds {
    /// Upper bound on any mode's squared angular frequency `w^2` (1/s^2).
    pub stiffness: f64,
    /// Upper bound on any mode's damping rate `beta` (1/s).
    pub damping: f64,
    /// How damping relates to stiffness; `None` without stiffness or damping.
    pub profile: Option<DampingProfile>,
}

/// Grid of the `(w^2, beta)` region sampled for networks.
const STIFFNESS_SAMPLES: u32 = 32;
const DAMPING_SAMPLES: u32 = 8;

impl StabilityBounds {
    /// Bounds from the row bounds and the forces' damping profile.
    #[must_use]
    pub const fn new(stiffness: f64, damping: f64, profile: Option<DampingProfile>) -> Self {
        Self { stiffness, damping, profile }
    }

    /// Bounds for one oscillator `m x'' = -k x - b x'` (exact).
    ///
    /// # Examples
    ///
    /// ```
    /// use motes::{ForwardEuler, StabilityBounds};
    /// let b = StabilityBounds::oscillator(1.0, 4.0, 0.4);
    /// assert!((b.stable_dt::<ForwardEuler>() - 0.1).abs() < 1e-8); // b / k, less a stated margin
    /// ```
    #[must_use]
    pub fn oscillator(m: f64, k: f64, b: f64) -> Self {
        Self::new(k / m, b / m, DampingProfile::element(k, b))
    }

    /// The range `[low, high]` of damping rates a mode of squared frequency `w2` can have.
    fn damping_range(&self, w2: f64) -> (f64, f64) {
        let cap = self.damping.max(0.0);
        match self.profile {
            None => (0.0, 0.0),
            Some(p) => {
                let low = if p.min_ratio.is_finite() { (p.min_ratio * w2).min(cap) } else { 0.0 };
                let unpaired = if p.unpaired { cap } else { 0.0 };
                let high = (p.max_ratio * w2 + unpaired).min(cap).max(low);
                (low, high)
            }
        }
    }

    /// The largest `dt` for which integrator `I` is stable on every mode within these bounds
    /// (spectral radius of its amplification matrix at most `1 + 1e-12`): `f64::INFINITY` for
    /// unconditionally stable (implicit) schemes and for systems without stiffness or damping;
    /// a tiny value when practically no `dt` is stable (Forward Euler, midpoint or Heun on an
    /// undamped spring, whose energy grows at any `dt`); 0 for a scheme without an
    /// [`amplification`](Scheme::amplification) matrix. At the points sampled it is the exact
    /// limit less one part in 1e9 (so that bisection and rounding never put it above): the
    /// segment `beta = (b / k) w^2` for proportional damping (which makes a single mode's limit
    /// exact), a 33 x 9 grid of the region otherwise.
    ///
    /// # Examples
    ///
    /// ```
    /// use motes::{Rk4, StabilityBounds, SymplecticEuler};
    /// let undamped = StabilityBounds::oscillator(1.0, 4.0, 0.0); // w = 2
    /// assert!((undamped.stable_dt::<SymplecticEuler>() - 1.0).abs() < 1e-8); // 2 / w
    /// assert!((undamped.stable_dt::<Rk4>() - 2.0_f64.sqrt()).abs() < 1e-8); // 2 sqrt 2 / w
    /// ```
    #[must_use]
    pub fn stable_dt<I: Scheme>(&self) -> f64 {
        if I::UNCONDITIONALLY_STABLE {
            return f64::INFINITY;
        }
        if I::amplification(1.0, 1.0, 0.0).is_none() {
            return 0.0;
        }
        let omega2 = self.stiffness.max(0.0);
        let mut worst = f64::INFINITY;
        for i in 0..=STIFFNESS_SAMPLES {
            let w2 = omega2 * f64::from(i) / f64::from(STIFFNESS_SAMPLES);
            let (low, high) = self.damping_range(w2);
            let samples = if high > low { DAMPING_SAMPLES } else { 0 };
            for j in 0..=samples {
                let beta = low + (high - low) * f64::from(j) / f64::from(DAMPING_SAMPLES);
                worst = worst.min(mode_limit::<I>(w2, beta));
            }
        }
        worst
    }
}

/// The spectral radius of integrator `I`'s amplification matrix on `x'' = -w2 x - beta x'`
/// (infinity when it has none or it is not finite). The eigenvalues come from
/// `(a - d)^2 + 4 b c`, not `trace^2 - 4 det`: for a mode of a free direction (`w2 = 0`) the
/// latter cancels to rounding noise and puts the neutral eigenvalue 1 at `1 + 1e-10`.
#[inline(never)]
fn spectral_radius<I: Scheme>(w2: f64, beta: f64, h: f64) -> f64 {
    let Some([[a, b], [c, d]]) = I::amplification(h, w2, beta) else {
        return f64::INFINITY;
    };
    let half_trace = 0.5 * (a + d);
    let disc = 0.25 * (a - d) * (a - d) + b * c;
    let radius = if disc >= 0.0 {
        let root = libm::sqrt(disc);
        libm::fabs(half_trace + root).max(libm::fabs(half_trace - root))
    } else {
        // complex pair: |lambda|^2 = half_trace^2 - disc (the determinant)
        libm::sqrt(half_trace * half_trace - disc)
    };
    if radius.is_finite() { radius } else { f64::INFINITY }
}

/// The first `h > 0` at which `I` becomes unstable on the mode `(w2, beta)`.
#[inline(never)]
fn mode_limit<I: Scheme>(w2: f64, beta: f64) -> f64 {
    // 1e-12 absorbs rounding for the symplectic schemes, whose radius is exactly 1 undamped.
    let stable = |h: f64| spectral_radius::<I>(w2, beta, h) <= 1.0 + 1e-12;
    let rate = libm::sqrt(w2).max(beta);
    if rate.is_nan() || rate <= 0.0 {
        return f64::INFINITY;
    }
    let lo = 1e-6 / rate;
    if !stable(lo) {
        return 0.0;
    }
    let mut radius = |h: f64| Ok::<f64, core::convert::Infallible>(spectral_radius::<I>(w2, beta, h));
    match crossing(lo, 1.5, 1e6 / rate, 60, &mut radius) {
        Ok(limit) => limit,
        Err(never) => match never {},
    }
}

/// The largest `h` at which `radius(h) <= 1 + 1e-12`, searched from `lo` (which must satisfy
/// it): `h` grows by factors of `growth` up to the first that does not (`f64::INFINITY` when
/// that passes `ceiling`), the bracket is bisected `bisections` times, and the result is moved
/// to where the radius is 1 ([`to_radius_one`]). Both advisors search this way: the bound on
/// sampled modes and the exact limit of a linearised system.
pub(crate) fn crossing<E>(
    mut lo: f64,
    growth: f64,
    ceiling: f64,
    bisections: u32,
    radius: &mut dyn FnMut(f64) -> Result<f64, E>,
) -> Result<f64, E> {
    let mut stable = |h: f64| radius(h).map(|r| r <= 1.0 + 1e-12);
    let mut hi = lo * growth;
    loop {
        if hi > ceiling {
            return Ok(f64::INFINITY);
        }
        if !stable(hi)? {
            break;
        }
        lo = hi;
        hi = lo * growth;
    }
    for _ in 0..bisections {
        let mid = 0.5 * (lo + hi);
        if stable(mid)? {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let (at, below) = (radius(lo)?, radius(lo * (1.0 - 1e-8))?);
    Ok(to_radius_one(lo, at, below))
}

/// The limit `h` found where the spectral radius first exceeds `1 + 1e-12` (the slack lets a
/// symplectic scheme's exact 1 pass rounding), moved to where the radius is 1: that slack puts
/// `h` above the true limit by `1e-12 / (dr/dh)`, a part in `1e-12 / (2 zeta^2)` for a mode of
/// damping ratio `zeta` (5e-10 at `zeta = 0.03`). The slope comes from the radius `below` at
/// `h (1 - 1e-8)`; the correction is doubled, at most `1e-7` of `h`, and one part in 1e9 more
/// is taken off, so that the result is never above the limit.
pub(crate) fn to_radius_one(h: f64, at: f64, below: f64) -> f64 {
    let excess = at - 1.0;
    let slope = (at - below) / 1e-8; // d radius / d(ln h)
    let correction = if excess > 0.0 && slope > 0.0 { (2.0 * excess / slope).min(1e-7) } else { 0.0 };
    h * (1.0 - correction) * (1.0 - 1e-9)
}

/// The largest value of `S` at most `limit` seconds (see `stable_dt_as_scalar`).
pub(crate) fn round_down<S: crate::Scalar>(limit: f64) -> Option<S> {
    if limit.is_nan() || limit <= 0.0 || limit.is_infinite() {
        return None;
    }
    // beyond the range: the largest power of two that fits
    let mut target = limit;
    let mut value = S::from_f64(target);
    while value.is_none() && target > 1.0 {
        target = libm::floor(target * 0.5);
        value = S::from_f64(target);
    }
    let mut value = value?;
    // from_f64 rounds to nearest: step down while above the limit (at most a few units)
    for _ in 0..4 {
        if value.to_f64() <= limit {
            break;
        }
        let unit = if S::IS_FIXED { S::EPSILON } else { S::from_f64(value.to_f64() * S::EPSILON.to_f64())? };
        value = value.checked_sub(unit)?;
    }
    if value.to_f64() > limit {
        return None;
    }
    if value <= S::ZERO {
        // the smallest positive value, when it is stable
        return (S::EPSILON.to_f64() <= limit && S::IS_FIXED)
            .then_some(S::EPSILON)
            .or_else(|| S::from_f64(limit).filter(|v| *v > S::ZERO && v.to_f64() <= limit));
    }
    Some(value)
}
