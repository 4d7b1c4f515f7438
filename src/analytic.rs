//! The closed-form damped harmonic oscillator, the reference the integrators are tested against.

use crate::{ConfigError, Parameter};

/// The damping regime of `m x'' = -k x - b x'`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Regime {
    /// `b^2 < 4 k m`: decaying oscillation.
    Underdamped,
    /// `b^2 = 4 k m` exactly (in `f64`): fastest non-oscillating decay.
    CriticallyDamped,
    /// `b^2 > 4 k m`: non-oscillating decay.
    Overdamped,
}

/// Position and velocity at one time.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct OscillatorState {
    /// `x(t)`.
    pub position: f64,
    /// `x'(t)`.
    pub velocity: f64,
}

/// The exact solution of `m x'' = -k x - b x'` for any `x(0)`, `v(0)`, in `f64`.
///
/// With `g = b / 2m`, `w0^2 = k / m` and `B = v0 + g x0`:
///
/// ```text
/// underdamped (w = sqrt(w0^2 - g^2)): x = e^{-g t} (x0 cos wt + B sin(wt) / w)
/// critical:                            x = e^{-g t} (x0 + B t)
/// overdamped  (s = sqrt(g^2 - w0^2)): x = e^{-g t} (x0 cosh st + B sinh(st) / s)
/// ```
///
/// and `v = x'`. The overdamped branch is evaluated as `e^{(s-g)t} (...)` with `expm1`, so it
/// neither overflows for large `t` nor cancels when `s` is small; the three forms join
/// continuously at the regime boundary. Accuracy: a few ulp times the number of operations for
/// moderate `w t` (libm's `cos`, `sin`, `exp`, `expm1`, `sqrt` are faithfully rounded); for very
/// large `w t` the phase error of `cos(w t)` grows like `|w t|` ulp.
///
/// # Examples
///
/// ```
/// use motes::{DampedOscillator, Regime};
/// let osc = DampedOscillator::new(1.0, 1.0, 0.0)?; // x'' = -x
/// assert_eq!(osc.regime(), Regime::Underdamped);
/// let s = osc.state_at(1.0, 0.0, core::f64::consts::PI);
/// assert!((s.position + 1.0).abs() < 1e-15 && s.velocity.abs() < 1e-15);
/// # Ok::<(), motes::ConfigError>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct DampedOscillator {
    mass: f64,
    stiffness: f64,
    damping: f64,
}

impl DampedOscillator {
    /// The oscillator of mass `m`, stiffness `k`, damping `b`.
    ///
    /// # Errors
    ///
    /// [`ConfigError::InvalidParameter`] unless `m` is finite and `> 0` and `k`, `b` are finite
    /// and `>= 0`.
    pub fn new(m: f64, k: f64, b: f64) -> Result<Self, ConfigError> {
        if !(m.is_finite() && m > 0.0) {
            return Err(ConfigError::InvalidParameter { parameter: Parameter::Mass, index: None });
        }
        for (value, parameter) in [(k, Parameter::Stiffness), (b, Parameter::Damping)] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(ConfigError::InvalidParameter { parameter, index: None });
            }
        }
        Ok(Self { mass: m, stiffness: k, damping: b })
    }

    /// Mass `m`.
    #[must_use]
    pub const fn mass(&self) -> f64 {
        self.mass
    }
    /// Stiffness `k`.
    #[must_use]
    pub const fn stiffness(&self) -> f64 {
        self.stiffness
    }
    /// Damping `b`.
    #[must_use]
    pub const fn damping(&self) -> f64 {
        self.damping
    }

    /// `4 k m - b^2`: positive underdamped, zero critical, negative overdamped.
    fn discriminant(&self) -> f64 {
        4.0 * self.stiffness * self.mass - self.damping * self.damping
    }

    /// The damping regime.
    #[must_use]
    pub fn regime(&self) -> Regime {
        let d = self.discriminant();
        if d > 0.0 {
            Regime::Underdamped
        } else if d == 0.0 {
            Regime::CriticallyDamped
        } else {
            Regime::Overdamped
        }
    }

    /// Energy `m v^2 / 2 + k x^2 / 2` of a state.
    #[must_use]
    pub fn energy(&self, state: OscillatorState) -> f64 {
        0.5 * self.mass * state.velocity * state.velocity + 0.5 * self.stiffness * state.position * state.position
    }

    /// Position and velocity at time `t` from `x(0) = x0`, `v(0) = v0`. Meant for `t >= 0`;
    /// non-finite input gives non-finite output.
    #[must_use]
    pub fn state_at(&self, x0: f64, v0: f64, t: f64) -> OscillatorState {
        let g = self.damping / (2.0 * self.mass);
        let b = v0 + g * x0;
        let d = self.discriminant();
        // e^{-gt} times: c = "cos" part, s = "sin(wt)/w" part, and c' = sigma s.
        let (c, s, c_dot) = if d > 0.0 {
            let w = libm::sqrt(d) / (2.0 * self.mass);
            let decay = libm::exp(-g * t);
            let (sin, cos) = (libm::sin(w * t), libm::cos(w * t));
            (decay * cos, decay * sin / w, -decay * w * sin)
        } else if d == 0.0 {
            let decay = libm::exp(-g * t);
            (decay, decay * t, 0.0)
        } else {
            let r = libm::sqrt(-d) / (2.0 * self.mass);
            let lead = libm::exp((r - g) * t);
            let q = libm::exp(-2.0 * r * t);
            let m1 = -libm::expm1(-2.0 * r * t);
            (lead * (1.0 + q) / 2.0, lead * m1 / (2.0 * r), lead * r * m1 / 2.0)
        };
        let position = x0 * c + b * s;
        let velocity = -g * position + x0 * c_dot + b * c;
        OscillatorState { position, velocity }
    }
}
