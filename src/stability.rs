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
//! running the integrator itself on that oscillator (in `f64`) and bisecting on the spectral
//! radius of its amplification matrix. For a single damped oscillator the region is the one
//! point `(k / m, b / m)`, so the limit is exact (e.g. `b / k` for Forward Euler when
//! underdamped); for networks it is conservative.

use crate::{AnchorSpring, DampingProfile, Integrator, Particle, StepError, System};

/// Bounds on the modes of a configured system, from [`System::stability_bounds`].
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
    /// use mote::{ForwardEuler, StabilityBounds};
    /// let b = StabilityBounds::oscillator(1.0, 4.0, 0.4);
    /// assert!((b.stable_dt::<ForwardEuler>() - 0.1).abs() < 1e-9); // b / k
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
    /// undamped spring, whose energy grows at any `dt`). Relative accuracy about 1e-10 at the
    /// points sampled: the segment `beta = (b / k) w^2` for proportional damping (which makes a
    /// single oscillator's limit exact), a 33 x 9 grid of the region otherwise.
    ///
    /// # Examples
    ///
    /// ```
    /// use mote::{Rk4, StabilityBounds, SymplecticEuler};
    /// let undamped = StabilityBounds::oscillator(1.0, 4.0, 0.0); // w = 2
    /// assert!((undamped.stable_dt::<SymplecticEuler>() - 1.0).abs() < 1e-9); // 2 / w
    /// assert!((undamped.stable_dt::<Rk4>() - 2.0_f64.sqrt()).abs() < 1e-9); // 2 sqrt 2 / w
    /// ```
    #[must_use]
    pub fn stable_dt<I: Integrator<f64, 1> + Default>(&self) -> f64 {
        if I::UNCONDITIONALLY_STABLE {
            return f64::INFINITY;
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

/// The probe: one unit-mass particle on an anchor of stiffness `w2` and damping `beta`.
type Probe = System<f64, [AnchorSpring<f64, 1>; 1], 1, 1, 8>;

/// The spectral radius of integrator `I`'s amplification matrix on `x'' = -w2 x - beta x'`.
fn spectral_radius<I: Integrator<f64, 1> + Default>(w2: f64, beta: f64, h: f64) -> f64 {
    let column = |x: f64, v: f64| -> Result<(f64, f64), StepError> {
        let particle = Particle::free([x], [v], 1.0).map_err(|_| StepError::InvalidTimeStep)?;
        let anchor = AnchorSpring::new(0, [0.0], w2, beta).map_err(|_| StepError::InvalidTimeStep)?;
        let mut probe: Probe =
            System::new([particle], [anchor]).map_err(|_| StepError::InvalidTimeStep)?.with_scratch();
        probe.step(&mut I::default(), h)?;
        Ok((
            probe.positions().first().map_or(f64::NAN, |p| p[0]),
            probe.velocities().first().map_or(f64::NAN, |p| p[0]),
        ))
    };
    let (Ok((a, c)), Ok((b, d))) = (column(1.0, 0.0), column(0.0, 1.0)) else {
        return f64::INFINITY;
    };
    let trace = a + d;
    let det = a * d - b * c;
    let disc = trace * trace - 4.0 * det;
    if disc >= 0.0 {
        let root = libm::sqrt(disc);
        libm::fabs(trace + root).max(libm::fabs(trace - root)) / 2.0
    } else {
        libm::sqrt(det.max(0.0))
    }
}

/// The first `h > 0` at which `I` becomes unstable on the mode `(w2, beta)`.
fn mode_limit<I: Integrator<f64, 1> + Default>(w2: f64, beta: f64) -> f64 {
    // 1e-12 absorbs rounding for the symplectic schemes, whose radius is exactly 1 undamped.
    let stable = |h: f64| spectral_radius::<I>(w2, beta, h) <= 1.0 + 1e-12;
    let rate = libm::sqrt(w2).max(beta);
    if rate.is_nan() || rate <= 0.0 {
        return f64::INFINITY;
    }
    let (mut lo, mut hi) = (1e-6 / rate, 1e-6 / rate);
    if !stable(lo) {
        return 0.0;
    }
    loop {
        hi *= 1.5;
        if hi > 1e6 / rate {
            return f64::INFINITY;
        }
        if !stable(hi) {
            break;
        }
        lo = hi;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if stable(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}
