//! Penalty contact: a spring from each penetrating particle to the collider's surface.

use super::{DampingProfile, Derivative, Force, JacobianProduct, State, add_row, non_negative, overflow, read, slot};
use crate::collider::{AllParticles, Collider, Contact, ParticleSet, for_each, validate};
use crate::vector::{add_scaled, dot};
use crate::{ConfigError, Parameter, Scalar, StepError};

/// Contact with a [`Collider`] by a penalty force, as in the seed's ground-collision demos: a
/// particle below the surface is pulled to its nearest surface point `p` by a spring of zero
/// rest length and stiffness `k`, damped along the normal `n` by `b`:
///
/// ```text
/// f = -k (x - p) - b (v . n) n = k depth n - b (v . n) n      (penetrating particles only)
/// ```
///
/// A resting particle of mass `m` under gravity `g` therefore sinks by `m g / k`. The force is
/// a [`Force`] like any other, so every integrator handles it; its potential is
/// `k depth^2 / 2`. Its Jacobian products use the normal stiffness `-k n n^T` and damping
/// `-b n n^T`: exact for planes and box faces; at a box corner, and outside a sphere container,
/// the (non-negative) tangential stiffness is left out, as springs clamp theirs, so that the
/// implicit integrators' systems stay definite; their Newton residual uses the exact force.
/// For the stability advisor every listed free particle counts with `k` and `b`, in contact or
/// not, since it may be in contact the next step.
///
/// # Numeric behaviour
///
/// As [`Collider::contact`], then two products per component; in fixed point an overflow is
/// [`StepError::Overflow`] naming the particle.
///
/// # Examples
///
/// ```
/// use motes::{Collider, Force, PenaltyContact, State};
/// let ground = PenaltyContact::new(Collider::plane([0.0_f64, -0.3], [0.0, 1.0])?, 20.0)?.with_damping(0.5)?;
/// let (x, v, m) = ([[0.0, -0.35], [1.0, 0.2]], [[1.0, -2.0], [0.0, -2.0]], [1.0, 1.0]);
/// let mut f = [[0.0; 2]; 2];
/// ground.accumulate(&State { position: &x, velocity: &v, mass: &m }, &mut f)?;
/// // depth 0.05: 20 * 0.05 up, plus 0.5 * 2 of damping; the second particle is above the ground
/// assert!((f[0][1] - 2.0).abs() < 1e-12 && f[0][0] == 0.0);
/// assert_eq!(f[1], [0.0, 0.0]);
/// # Ok::<(), motes::Error>(())
/// ```
///
/// In Q16.16, on listed particles only:
///
/// ```
/// use motes::{Collider, Force, PenaltyContact, State};
/// use motes::fixed::types::I16F16;
/// let q = I16F16::lit;
/// let ground = PenaltyContact::new(Collider::plane([q("0"), q("0")], [q("0"), q("1")])?, q("20"))?.only([1_u32]);
/// let (x, v, m) = ([[q("0"), q("-0.25")]; 2], [[q("0"); 2]; 2], [q("1"); 2]);
/// let mut f = [[q("0"); 2]; 2];
/// ground.accumulate(&State { position: &x, velocity: &v, mass: &m }, &mut f)?;
/// assert_eq!(f, [[q("0"), q("0")], [q("0"), q("5")]]);
/// # Ok::<(), motes::Error>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct PenaltyContact<S, const D: usize, P = AllParticles> {
    collider: Collider<S, D>,
    stiffness: S,
    damping: S,
    particles: P,
}

impl<S: Scalar, const D: usize> PenaltyContact<S, D> {
    /// Contact of every particle with `collider`, stiffness `k`, no damping.
    ///
    /// # Errors
    ///
    /// [`ConfigError::InvalidParameter`] ([`Parameter::Stiffness`]) if `k` is negative or not
    /// finite.
    pub fn new(collider: Collider<S, D>, stiffness: S) -> Result<Self, ConfigError> {
        let stiffness = non_negative(stiffness, Parameter::Stiffness, None)?;
        Ok(Self { collider, stiffness, damping: S::ZERO, particles: AllParticles })
    }
}

impl<S: Scalar, const D: usize, P: ParticleSet> PenaltyContact<S, D, P> {
    /// Sets the damping `b` along the normal.
    ///
    /// # Errors
    ///
    /// [`ConfigError::InvalidParameter`] ([`Parameter::Damping`]) if `b` is negative or not
    /// finite.
    pub fn with_damping(mut self, damping: S) -> Result<Self, ConfigError> {
        self.damping = non_negative(damping, Parameter::Damping, None)?;
        Ok(self)
    }

    /// The same contact for the listed particles only (checked when the system is built).
    #[must_use]
    pub fn only<L: ParticleSet>(self, particles: L) -> PenaltyContact<S, D, L> {
        PenaltyContact { collider: self.collider, stiffness: self.stiffness, damping: self.damping, particles }
    }

    /// The collider.
    #[must_use]
    pub const fn collider(&self) -> &Collider<S, D> {
        &self.collider
    }

    /// The collider, mutably: to move it between steps.
    pub fn collider_mut(&mut self) -> &mut Collider<S, D> {
        &mut self.collider
    }

    /// Stiffness `k`.
    #[must_use]
    pub const fn stiffness(&self) -> S {
        self.stiffness
    }

    /// Damping `b` along the normal.
    #[must_use]
    pub const fn damping(&self) -> S {
        self.damping
    }

    /// The particles in contact: their contacts, one by one.
    fn contacts(
        &self,
        position: &[[S; D]],
        mut visit: impl FnMut(usize, Contact<S, D>) -> Result<(), StepError>,
    ) -> Result<(), StepError> {
        for_each(&self.particles, position.len(), |i| {
            let x = read(position, i)?;
            match self.collider.contact(x).map_err(|_| overflow(i))? {
                Some(contact) => visit(i, contact),
                None => Ok(()),
            }
        })
    }
}

impl<S: Scalar, const D: usize, P: ParticleSet> Force<S, D> for PenaltyContact<S, D, P> {
    fn validate(&self, particles: usize) -> Result<(), ConfigError> {
        validate(&self.particles, particles)
    }

    fn accumulate(&self, state: &State<'_, S, D>, force: &mut [[S; D]]) -> Result<(), StepError> {
        self.contacts(state.position, |i, c| {
            let e = overflow(i);
            let along = dot(read(state.velocity, i)?, c.normal).ok_or(e)?;
            let push = self
                .stiffness
                .checked_mul(c.depth)
                .ok_or(e)?
                .checked_sub(self.damping.checked_mul(along).ok_or(e)?)
                .ok_or(e)?;
            let f = slot(force, i)?;
            *f = add_scaled(*f, push, c.normal).ok_or(e)?;
            Ok(())
        })
    }

    fn potential_energy(&self, state: &State<'_, S, D>) -> Result<S, StepError> {
        let mut energy = S::ZERO;
        self.contacts(state.position, |i, c| {
            let e = overflow(i);
            let half_k = crate::vector::half(self.stiffness).ok_or(e)?;
            let term = half_k.checked_mul(c.depth).ok_or(e)?.checked_mul(c.depth).ok_or(e)?;
            energy = energy.checked_add(term).ok_or(e)?;
            Ok(())
        })?;
        Ok(energy)
    }

    fn jacobian_product(&self, state: &State<'_, S, D>, product: JacobianProduct<'_, S, D>) -> Result<(), StepError> {
        let JacobianProduct { cx, cv, w, out } = product;
        self.contacts(state.position, |i, c| {
            let e = overflow(i);
            let along = dot(read(w, i)?, c.normal).ok_or(e)?;
            let stiff = cx.checked_mul(self.stiffness.checked_mul(along).ok_or(e)?).ok_or(e)?;
            let damp = cv.checked_mul(self.damping.checked_mul(along).ok_or(e)?).ok_or(e)?;
            let term = stiff.checked_add(damp).ok_or(e)?.checked_neg().ok_or(e)?;
            let o = slot(out, i)?;
            *o = add_scaled(*o, term, c.normal).ok_or(e)?;
            Ok(())
        })
    }

    fn row_bounds(&self, state: &State<'_, S, D>, derivative: Derivative, rows: &mut [S]) -> Result<(), StepError> {
        let value = match derivative {
            Derivative::Position => self.stiffness,
            Derivative::Velocity => self.damping,
        };
        for_each(&self.particles, state.position.len(), |i| add_row(rows, state.mass, i, value))
    }

    fn damping_profile(&self) -> Option<DampingProfile> {
        DampingProfile::element(self.stiffness.to_f64(), self.damping.to_f64())
    }
}

/// Lists of penalty contacts (arrays, slices, `heapless::Vec`, `Vec`) are forces too: several
/// colliders, or one per particle group.
impl<S: Scalar, const D: usize, P: ParticleSet> super::Element<S, D> for PenaltyContact<S, D, P> {
    fn validate(&self, particles: usize) -> Result<(), ConfigError> {
        Force::validate(self, particles)
    }

    fn accumulate(&self, state: &State<'_, S, D>, force: &mut [[S; D]]) -> Result<(), StepError> {
        Force::accumulate(self, state, force)
    }

    fn potential_energy(&self, state: &State<'_, S, D>) -> Result<S, StepError> {
        Force::potential_energy(self, state)
    }

    fn jacobian_product(&self, state: &State<'_, S, D>, product: JacobianProduct<'_, S, D>) -> Result<(), StepError> {
        Force::jacobian_product(self, state, product)
    }

    fn row_bounds(&self, state: &State<'_, S, D>, derivative: Derivative, rows: &mut [S]) -> Result<(), StepError> {
        Force::row_bounds(self, state, derivative, rows)
    }

    fn damping_profile(&self) -> Option<DampingProfile> {
        Force::damping_profile(self)
    }
}
