//! Springs between two particles.

use super::{DampingProfile, Derivative, Element, JacobianProduct, State, add_row, non_negative, overflow, read, slot};
use crate::vector::half;
use crate::vector::{add, dot, scale, sub};
use crate::{ConfigError, Parameter, Scalar, StepError};

/// A spring between particles `a` and `b`.
///
/// With `d = x_a - x_b`, `u = v_a - v_b` and `l = |d|`, the force on `a` is
///
/// ```text
/// f_a = -k (l - L) d / l        stiffness (L = 0: simply -k d, no square root)
///       - b u                   isotropic relative-velocity damping
///       - c (u . d / d . d) d   damping along the spring axis only
/// ```
///
/// and `f_b = -f_a`, so a spring never changes total momentum. Lists of springs (slices, arrays,
/// `heapless::Vec`, `Vec`) are forces. Potential energy `k (l - L)^2 / 2`.
///
/// # Numeric behaviour
///
/// When the two particles coincide (`d = 0`) the direction is undefined: the stiffness term of a
/// spring with `L > 0` and the axial damping term are then taken as zero. `l` is computed with
/// [`Scalar::checked_sqrt`] (with the `micromath` feature, an approximation for `f32`). In
/// fixed-point, `d . d` must fit the format (|d| < 181 in Q16.16, < 11.3 in Q8.24), or the step
/// reports an overflow.
///
/// # Examples
///
/// ```
/// use motes::{Spring, ForwardEuler, Particle, System};
/// let spring = Spring::new(0, 1, 2.0_f64)?.with_rest_length(1.0)?;
/// let particles = [Particle::free([0.0], [0.0], 1.0)?, Particle::free([3.0], [0.0], 1.0)?];
/// let mut sys = System::new(particles, [spring])?;
/// sys.step(&mut ForwardEuler, 0.5)?;
/// // stretched by 2: force 4 towards each other
/// assert_eq!(sys.velocity(0), Some([2.0]));
/// assert_eq!(sys.velocity(1), Some([-2.0]));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Spring<S> {
    a: usize,
    b: usize,
    stiffness: S,
    rest_length: S,
    damping: S,
    axial_damping: S,
}

impl<S: Scalar> Spring<S> {
    /// A zero-rest-length spring of stiffness `k` between `a` and `b`, with no damping.
    ///
    /// # Errors
    ///
    /// [`ConfigError::SelfSpring`] if `a == b`; [`ConfigError::InvalidParameter`] if `k` is
    /// negative or not finite. Indices are checked against the system when it is built.
    pub fn new(a: usize, b: usize, k: S) -> Result<Self, ConfigError> {
        if a == b {
            return Err(ConfigError::SelfSpring { particle: a });
        }
        Ok(Self {
            a,
            b,
            stiffness: non_negative(k, Parameter::Stiffness, None)?,
            rest_length: S::ZERO,
            damping: S::ZERO,
            axial_damping: S::ZERO,
        })
    }

    /// A placeholder to be overwritten in place: particle 0 to itself, zero stiffness and
    /// damping. Validation rejects it ([`ConfigError::SelfSpring`]), so a system whose spring
    /// list still holds one cannot be built or filled ([`System::fill`](crate::System::fill)).
    ///
    /// # Examples
    ///
    /// ```
    /// use motes::{Force, Spring};
    /// const NONE: Spring<f32> = Spring::placeholder();
    /// let springs = [NONE; 4];
    /// assert!(Force::<f32, 3>::validate(&springs, 2).is_err());
    /// ```
    #[must_use]
    pub const fn placeholder() -> Self {
        Self { a: 0, b: 0, stiffness: S::ZERO, rest_length: S::ZERO, damping: S::ZERO, axial_damping: S::ZERO }
    }

    /// A zero-rest-length spring without the checks of [`new`](Self::new), for
    /// [`ZeroLengthSpring`](super::ZeroLengthSpring), whose own constructors made them.
    pub(super) const fn zero_length(a: usize, b: usize, k: S, damping: S) -> Self {
        Self { a, b, stiffness: k, rest_length: S::ZERO, damping, axial_damping: S::ZERO }
    }

    /// Sets the rest length `L`.
    ///
    /// # Errors
    ///
    /// [`ConfigError::InvalidParameter`] if `L` is negative or not finite.
    pub fn with_rest_length(mut self, rest_length: S) -> Result<Self, ConfigError> {
        self.rest_length = non_negative(rest_length, Parameter::RestLength, None)?;
        Ok(self)
    }

    /// Sets the isotropic relative-velocity damping `b`.
    ///
    /// # Errors
    ///
    /// [`ConfigError::InvalidParameter`] if `b` is negative or not finite.
    pub fn with_damping(mut self, damping: S) -> Result<Self, ConfigError> {
        self.damping = non_negative(damping, Parameter::Damping, None)?;
        Ok(self)
    }

    /// Sets the damping `c` along the spring axis.
    ///
    /// # Errors
    ///
    /// [`ConfigError::InvalidParameter`] if `c` is negative or not finite.
    pub fn with_axial_damping(mut self, axial_damping: S) -> Result<Self, ConfigError> {
        self.axial_damping = non_negative(axial_damping, Parameter::AxialDamping, None)?;
        Ok(self)
    }

    /// The two particles `(a, b)`.
    #[must_use]
    pub const fn particles(&self) -> (usize, usize) {
        (self.a, self.b)
    }
    /// Stiffness `k`.
    #[must_use]
    pub const fn stiffness(&self) -> S {
        self.stiffness
    }
    /// Rest length `L`.
    #[must_use]
    pub const fn rest_length(&self) -> S {
        self.rest_length
    }
    /// Isotropic damping `b`.
    #[must_use]
    pub const fn damping(&self) -> S {
        self.damping
    }
    /// Axial damping `c`.
    #[must_use]
    pub const fn axial_damping(&self) -> S {
        self.axial_damping
    }

    /// The negated force on `a`, `-f_a = f_b`, at offset `d = x_a - x_b` and relative velocity
    /// `u = v_a - v_b`.
    #[inline]
    fn pull<const D: usize>(&self, d: [S; D], u: [S; D]) -> Option<[S; D]> {
        // Stiffness coefficient s with f = -s d.
        let s = if self.rest_length == S::ZERO {
            self.stiffness
        } else {
            let dd = dot(d, d)?;
            if dd == S::ZERO {
                S::ZERO
            } else {
                let l = dd.checked_sqrt()?;
                self.stiffness.checked_mul(l.checked_sub(self.rest_length)?)?.checked_div(l)?
            }
        };
        let mut pull = add(scale(s, d)?, scale(self.damping, u)?)?;
        if self.axial_damping != S::ZERO {
            let dd = dot(d, d)?;
            if dd != S::ZERO {
                let c = self.axial_damping.checked_mul(dot(u, d)?)?.checked_div(dd)?;
                pull = add(pull, scale(c, d)?)?;
            }
        }
        Some(pull)
    }

    /// `-(cx K + cv C) w` for the relative vector `w = w_a - w_b`: the change of `f_a`, with
    /// `K = k (s I + (1 - s) d d^T / d.d)`, `s = max(0, 1 - L / l)` (clamped: positive
    /// semi-definite), and `C = b I + c d d^T / d.d`.
    #[inline]
    fn jacobian_of_a<const D: usize>(&self, d: [S; D], w: [S; D], cx: S, cv: S) -> Option<[S; D]> {
        let kx = cx.checked_mul(self.stiffness)?;
        let bv = cv.checked_mul(self.damping)?;
        let needs_axis = self.rest_length != S::ZERO || self.axial_damping != S::ZERO;
        let dd = if needs_axis { dot(d, d)? } else { S::ZERO };
        // isotropic part coefficient, and coefficient of d (d . w) / d.d
        let (mut iso, mut axis) = (bv, S::ZERO);
        if self.rest_length == S::ZERO {
            iso = iso.checked_add(kx)?;
        } else if dd != S::ZERO {
            let l = dd.checked_sqrt()?;
            let ratio = self.rest_length.checked_div(l)?;
            let s = if ratio < S::ONE { S::ONE.checked_sub(ratio)? } else { S::ZERO };
            iso = iso.checked_add(kx.checked_mul(s)?)?;
            axis = kx.checked_mul(S::ONE.checked_sub(s)?)?;
        }
        if dd != S::ZERO {
            axis = axis.checked_add(cv.checked_mul(self.axial_damping)?)?;
        }
        let mut g = scale(iso, w)?;
        if axis != S::ZERO {
            let c = axis.checked_mul(dot(d, w)?)?.checked_div(dd)?;
            g = add(g, scale(c, d)?)?;
        }
        Some(g)
    }
}

impl<S: Scalar, const D: usize> Element<S, D> for Spring<S> {
    fn validate(&self, particles: usize) -> Result<(), ConfigError> {
        if self.a == self.b {
            // only a placeholder can be one: `new` rejects it
            return Err(ConfigError::SelfSpring { particle: self.a });
        }
        for p in [self.a, self.b] {
            if p >= particles {
                return Err(ConfigError::ParticleOutOfRange { particle: p, len: particles });
            }
        }
        Ok(())
    }

    #[inline]
    fn accumulate(&self, state: &State<'_, S, D>, force: &mut [[S; D]]) -> Result<(), StepError> {
        let (a, b) = (self.a, self.b);
        let e = overflow(a);
        let d = sub(read(state.position, a)?, read(state.position, b)?).ok_or(e)?;
        let u = sub(read(state.velocity, a)?, read(state.velocity, b)?).ok_or(e)?;
        let pull = self.pull(d, u).ok_or(e)?;
        let sa = slot(force, a)?;
        *sa = sub(*sa, pull).ok_or(e)?;
        let sb = slot(force, b)?;
        *sb = add(*sb, pull).ok_or(overflow(b))?;
        Ok(())
    }

    fn potential_energy(&self, state: &State<'_, S, D>) -> Result<S, StepError> {
        let e = overflow(self.a);
        let d = sub(read(state.position, self.a)?, read(state.position, self.b)?).ok_or(e)?;
        let dd = dot(d, d).ok_or(e)?;
        let stretch2 = if self.rest_length == S::ZERO {
            dd
        } else {
            let ext = dd.checked_sqrt().ok_or(e)?.checked_sub(self.rest_length).ok_or(e)?;
            ext.checked_mul(ext).ok_or(e)?
        };
        half(self.stiffness.checked_mul(stretch2).ok_or(e)?).ok_or(e)
    }

    fn jacobian_product(&self, state: &State<'_, S, D>, product: JacobianProduct<'_, S, D>) -> Result<(), StepError> {
        let JacobianProduct { cx, cv, w, out } = product;
        let (a, b) = (self.a, self.b);
        let e = overflow(a);
        let d = sub(read(state.position, a)?, read(state.position, b)?).ok_or(e)?;
        let rel = sub(read(w, a)?, read(w, b)?).ok_or(e)?;
        let g = self.jacobian_of_a(d, rel, cx, cv).ok_or(e)?;
        let oa = slot(out, a)?;
        *oa = sub(*oa, g).ok_or(e)?;
        let ob = slot(out, b)?;
        *ob = add(*ob, g).ok_or(overflow(b))?;
        Ok(())
    }

    fn row_bounds(&self, state: &State<'_, S, D>, derivative: Derivative, rows: &mut [S]) -> Result<(), StepError> {
        // The blocks of K (spectral norm k) and C (at most b + c) sit on both diagonals and,
        // between two free particles, off the diagonal too.
        let value = match derivative {
            Derivative::Position => self.stiffness,
            Derivative::Velocity => self.damping.checked_add(self.axial_damping).ok_or(overflow(self.a))?,
        };
        let free = |i| read(state.mass, i).map(|m| m != S::ZERO);
        let (fa, fb) = (free(self.a)?, free(self.b)?);
        let twice = value.checked_add(value).ok_or(overflow(self.a))?;
        add_row(rows, state.mass, self.a, if fb { twice } else { value })?;
        add_row(rows, state.mass, self.b, if fa { twice } else { value })
    }

    fn damping_profile(&self) -> Option<DampingProfile> {
        let (k, b, c) = (self.stiffness.to_f64(), self.damping.to_f64(), self.axial_damping.to_f64());
        // Along the axis: stiffness k, damping b + c (the only direction in 1D).
        let axial = DampingProfile::element(k, b + c);
        if D == 1 {
            return axial;
        }
        // Across it: damping b with stiffness k (no rest length), or with k (1 - L / l), which
        // is anywhere in [0, k] (zero at l = L, clamped at zero when compressed): there b can
        // come without stiffness.
        let across = DampingProfile::element(k, b);
        let unstiff = (self.rest_length > S::ZERO && b > 0.0).then(DampingProfile::unpaired);
        DampingProfile::merge(axial, DampingProfile::merge(across, unstiff))
    }
}

/// `const` constructors for the float scalars (see [`constant!`](crate::constant)).
macro_rules! spring_const {
    ($($t:ty),*) => {$(
        impl Spring<$t> {
            /// [`new`](Self::new) with rest length `rest_length` and damping `damping`, as a
            /// `const fn`: in a `const` item or through [`constant!`](crate::constant), an
            /// invalid parameter is a compile error.
            ///
            /// # Errors
            ///
            /// As [`new`](Self::new), [`with_rest_length`](Self::with_rest_length) and
            /// [`with_damping`](Self::with_damping).
            ///
            /// # Examples
            ///
            /// ```
            #[doc = concat!("const S: motes::Spring<", stringify!($t), "> = motes::constant!(motes::Spring::<", stringify!($t), ">::new_const(0, 1, 40.0, 0.1, 0.5));")]
            /// assert_eq!((S.particles(), S.rest_length(), S.damping()), ((0, 1), 0.1, 0.5));
            /// ```
            pub const fn new_const(a: usize, b: usize, k: $t, rest_length: $t, damping: $t) -> Result<Self, ConfigError> {
                if a == b {
                    return Err(ConfigError::SelfSpring { particle: a });
                }
                let checks = [(k, Parameter::Stiffness), (rest_length, Parameter::RestLength), (damping, Parameter::Damping)];
                let mut i = 0;
                while i < checks.len() {
                    let (value, parameter) = checks[i];
                    if !(value.is_finite() && value >= 0.0) {
                        return Err(ConfigError::InvalidParameter { parameter, index: None });
                    }
                    i += 1;
                }
                Ok(Self { a, b, stiffness: k, rest_length, damping, axial_damping: 0.0 })
            }
        }
    )*};
}
spring_const!(f32, f64);
