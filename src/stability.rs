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
//! - `beta >= damping_ratio * w^2`, the smallest damping / stiffness of any stiff element.
//!
//! and takes, over that region of `(w^2, beta)`, the smallest limit of the integrator, found by
//! running the integrator itself on that oscillator (in `f64`) and bisecting on the spectral
//! radius of its amplification matrix. For a single damped oscillator the region is the one
//! point `(k / m, b / m)`, so the limit is exact (e.g. `b / k` for Forward Euler when
//! underdamped); for networks it is conservative.

use crate::{AnchorSpring, Integrator, Particle, StepError, System};

/// Bounds on the modes of a configured system, from [`System::stability_bounds`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct StabilityBounds {
    /// Upper bound on any mode's squared angular frequency `w^2` (1/s^2).
    pub stiffness: f64,
    /// Upper bound on any mode's damping rate `beta` (1/s).
    pub damping: f64,
    /// Lower bound on `beta / w^2` (s); 0 when some stiff element is undamped.
    pub damping_ratio: f64,
}

/// Grid of the `(w^2, beta)` region sampled for networks.
const STIFFNESS_SAMPLES: u32 = 32;
const DAMPING_SAMPLES: u32 = 8;

impl StabilityBounds {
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
        Self { stiffness: k / m, damping: b / m, damping_ratio: if k > 0.0 { b / k } else { 0.0 } }
    }

    /// The largest `dt` for which integrator `I` is stable on every mode within these bounds:
    /// `f64::INFINITY` for unconditionally stable (implicit) schemes and for systems without
    /// stiffness or damping; about 0 when no `dt` is stable (Forward Euler on an undamped
    /// spring, whose energy grows at any `dt`). Relative accuracy about 1e-12 at the grid points
    /// sampled (exact region for a single oscillator; a 32 x 8 grid of the region otherwise).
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
        let (omega2, beta_max, ratio) = (self.stiffness.max(0.0), self.damping.max(0.0), self.damping_ratio.max(0.0));
        let mut worst = f64::INFINITY;
        if ratio * omega2 >= beta_max {
            // The stiffest possible mode is pinned down: w^2 = stiffness forces beta = damping.
            worst = mode_limit::<I>(omega2, beta_max);
        }
        for i in 0..=STIFFNESS_SAMPLES {
            let w2 = omega2 * f64::from(i) / f64::from(STIFFNESS_SAMPLES);
            let low = (ratio * w2).min(beta_max);
            for j in 0..=DAMPING_SAMPLES {
                let beta = low + (beta_max - low) * f64::from(j) / f64::from(DAMPING_SAMPLES);
                if i == STIFFNESS_SAMPLES && ratio * omega2 >= beta_max && j > 0 {
                    break;
                }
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
        let mut probe: Probe = System::new([particle], [anchor]).map_err(|_| StepError::InvalidTimeStep)?.with_scratch();
        probe.step(&mut I::default(), h)?;
        Ok((probe.positions().first().map_or(f64::NAN, |p| p[0]), probe.velocities().first().map_or(f64::NAN, |p| p[0])))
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
    // 1e-9 absorbs rounding for the symplectic schemes, whose radius is exactly 1 undamped.
    let stable = |h: f64| spectral_radius::<I>(w2, beta, h) <= 1.0 + 1e-9;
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
