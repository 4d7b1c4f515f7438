//! Contact by projection: after each step, penetrating particles are moved to the surface and
//! their velocities answer with restitution and friction.

use super::{Integrator, NextState, Scheme, Workspace, check_finite, commit};
use crate::collider::{AllParticles, Collider, Contact, ParticleSet, for_each};
use crate::vector::{add_scaled, divide, dot, scale, sub};
use crate::{ConfigError, Force, Parameter, Scalar, StepError};

/// What happens to the state after a step: contacts resolved by projection. Implemented by
/// [`ProjectionContact`], [`ParticleCollisions`](crate::ParticleCollisions), [`Repeat`], by
/// lists of responses (arrays, slices, `heapless::Vec`, `Vec`, and tuples of up to four,
/// applied in order) and by `Option`s of them (`None` does nothing); [`Collide`] applies one
/// after every step of an integrator.
///
/// # Examples
///
/// ```
/// use motes::{Collider, ProjectionContact, Response};
/// let mut floor = ProjectionContact::new(Collider::plane([0.0_f32], [1.0])?, 0.5, 0.0)?;
/// let (mut x, mut v) = ([[-0.25_f32]], [[-2.0]]);
/// floor.respond(&[[0.25]], &mut x, &mut v, &[1.0])?; // from 0.25 at the start of the step
/// assert_eq!((x, v), ([[0.125]], [[1.0]])); // reflected with e = 0.5, and so is the depth
/// # Ok::<(), motes::Error>(())
/// ```
pub trait Response<S: Scalar, const D: usize> {
    /// Resolves the contacts of the state (`position`, `velocity`, both advanced in place);
    /// particles of zero inverse mass (pinned) are left alone.
    ///
    /// # Errors
    ///
    /// [`StepError::Overflow`] on fixed-point overflow, [`StepError::ParticleOutOfRange`] for a
    /// listed particle the state does not have. The state may then be partly resolved:
    /// [`Collide`] works on a copy, so that a failed step changes nothing.
    fn respond(
        &mut self,
        previous: &[[S; D]],
        position: &mut [[S; D]],
        velocity: &mut [[S; D]],
        inv_mass: &[S],
    ) -> Result<(), StepError>;
}

/// Contact with a [`Collider`] by projection, after the step. A particle found inside the
/// collider, at depth `d` below the surface point `p` of normal `n`, that approaches the
/// surface (`v_n = v . n < 0`; `v = v_n n + v_t`) leaves the step with
///
/// ```text
/// dv = -(1 + e) v_n                          the normal speed change
/// v' = -e v_n n + v_t'
/// sliding  (|v_t| > mu dv):  v_t' = v_t - mu dv v_t / |v_t|,   x' = p + e d n
/// sticking (|v_t| <= mu dv): v_t' = 0,   x' = x0 + ((p - x0) . n + e d) n
/// ```
///
/// with the restitution `e` in `[0, 1]`, the friction coefficient `mu >= 0` and `x0` the
/// position at the start of the step. The normal speed is reflected and scaled by `e`, and so
/// is the penetration (`e = 0` puts the particle on the surface, `e = 1` mirrors it, so that
/// a bounce neither gains nor loses height). Coulomb friction takes `mu dv` off the tangential
/// speed; when that would stop it, the particle sticks, and the step's tangential motion is
/// undone too (`x0` moved along `n` to the surface), so that a particle held by static
/// friction does not creep down a slope. A particle that is inside but already leaving is
/// moved to `p` and keeps its velocity. If the new position is inside the collider again (a
/// curved surface, a corner, or rounding when the step came from far away), it becomes that
/// position's surface point, found again from there up to three times, so that the particle
/// ends outside to the rounding of its own coordinates. This is the one rule;
/// it is applied to each listed particle independently, and the collider is at rest during
/// the step.
///
/// On a surface under gravity `g` with `e = 0`, each step the particle falls `g dt` into the
/// surface and is put back, so the friction slows it by `mu g dt` per step: Coulomb's law.
/// With `e > 0` a resting particle hops by `e g dt` each step; on average the normal impulse
/// is still `m g`.
///
/// # Numeric behaviour
///
/// After the projection the particle is on the surface up to the rounding of `p` (exactly, in
/// every scalar, for axis-aligned planes and boxes). In fixed point the tangential change is
/// `mu dv` times the unit tangent, not a rescaling of `v_t`, so that its rounding does not
/// grow with the speed. An overflow is [`StepError::Overflow`] naming the particle.
///
/// # Examples
///
/// ```
/// use motes::{Collide, Collider, Gravity, Particle, ProjectionContact, SymplecticEuler, System};
/// let floor = ProjectionContact::new(Collider::plane([0.0_f64, 0.0], [0.0, 1.0])?, 0.0, 0.5)?;
/// let ball = Particle::free([0.0, 0.0], [1.0, 0.0], 1.0)?;
/// let mut sys = System::new([ball], Gravity::new([0.0, -10.0])?)?.with_scratch::<3>();
/// let mut integrator = Collide::new(SymplecticEuler, floor);
/// sys.step(&mut integrator, 0.01)?;
/// // fell 0.001 into the floor, put back; friction took 0.5 * 10 * 0.01 off the sliding speed
/// assert_eq!(sys.position(0).map(|x| x[1]), Some(0.0));
/// assert!((sys.velocity(0).unwrap()[0] - 0.95).abs() < 1e-12);
/// # Ok::<(), motes::Error>(())
/// ```
///
/// In Q16.16, a box that keeps two listed particles inside:
///
/// ```
/// use motes::{Collider, ProjectionContact, Response, Side};
/// use motes::fixed::types::I16F16;
/// let q = I16F16::lit;
/// let room = Collider::aabb([q("0"), q("0")], [q("1"), q("1")], Side::Inside)?;
/// let mut walls = ProjectionContact::new(room, q("1"), q("0"))?.only([0_u32, 1]);
/// let mut x = [[q("1.5"), q("0.5")], [q("0.5"), q("0.5")], [q("-2"), q("0")]];
/// let mut v = [[q("2"), q("1")], [q("0"), q("0")], [q("-1"), q("0")]];
/// let before = x;
/// walls.respond(&before, &mut x, &mut v, &[q("1"); 3])?;
/// assert_eq!((x[0], v[0]), ([q("0.5"), q("0.5")], [q("-2"), q("1")])); // e = 1: mirrored
/// assert_eq!((x[2], v[2]), ([q("-2"), q("0")], [q("-1"), q("0")])); // not listed
/// # Ok::<(), motes::Error>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ProjectionContact<S, const D: usize, P = AllParticles> {
    collider: Collider<S, D>,
    restitution: S,
    friction: S,
    particles: P,
}

impl<S: Scalar, const D: usize> ProjectionContact<S, D> {
    /// Contact of every particle with `collider`, restitution `e` and friction `mu`.
    ///
    /// # Errors
    ///
    /// [`ConfigError::InvalidParameter`]: [`Parameter::Restitution`] if `e` is not in
    /// `[0, 1]`, [`Parameter::Friction`] if `mu` is negative or not finite.
    pub fn new(collider: Collider<S, D>, restitution: S, friction: S) -> Result<Self, ConfigError> {
        let (restitution, friction) = coefficients(restitution, friction)?;
        Ok(Self { collider, restitution, friction, particles: AllParticles })
    }
}

/// Checks a restitution (in `[0, 1]`) and a friction coefficient (finite, not negative).
pub(super) fn coefficients<S: Scalar>(restitution: S, friction: S) -> Result<(S, S), ConfigError> {
    let restitution = crate::vector::non_negative(restitution, Parameter::Restitution, None)?;
    if restitution > S::ONE {
        return Err(ConfigError::InvalidParameter { parameter: Parameter::Restitution, index: None });
    }
    Ok((restitution, crate::vector::non_negative(friction, Parameter::Friction, None)?))
}

impl<S: Scalar, const D: usize, P: ParticleSet> ProjectionContact<S, D, P> {
    /// The same contact for the listed particles only.
    #[must_use]
    pub fn only<L: ParticleSet>(self, particles: L) -> ProjectionContact<S, D, L> {
        let Self { collider, restitution, friction, .. } = self;
        ProjectionContact { collider, restitution, friction, particles }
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

    /// Restitution `e`.
    #[must_use]
    pub const fn restitution(&self) -> S {
        self.restitution
    }

    /// Friction coefficient `mu`.
    #[must_use]
    pub const fn friction(&self) -> S {
        self.friction
    }

    /// `x`, or its surface point when it is inside, found again from there (at most three
    /// times): on a curved surface or in a corner a moved point may be inside again, and a
    /// surface point found from a position far away is rounded to that position's scale; each
    /// pass from nearer rounds to the nearer scale, down to that of the point itself.
    fn outside(&self, mut x: [S; D]) -> Option<[S; D]> {
        for _ in 0..3 {
            match self.collider.contact(x).ok()? {
                Some(again) => x = again.point,
                None => break,
            }
        }
        Some(x)
    }

    /// The position and velocity after contact of a particle that was at `before` at the start
    /// of the step and is now inside the collider (`contact`), moving at `v`.
    fn resolve(&self, before: [S; D], v: [S; D], contact: &Contact<S, D>) -> Option<([S; D], [S; D])> {
        let Contact { point, normal: n, depth } = *contact;
        let along = dot(v, n)?;
        if along >= S::ZERO {
            return Some((self.outside(point)?, v));
        }
        let tangential = sub(v, scale(along, n)?)?;
        // dv = -(1 + e) v_n >= 0, and the tangential speed it can take away.
        let change = along.checked_add(self.restitution.checked_mul(along)?)?.checked_neg()?;
        let grip = self.friction.checked_mul(change)?;
        let speed = crate::matrix::norm(&tangential)?;
        let rebound = self.restitution.checked_mul(depth)?;
        let (kept, moved) = if speed <= grip {
            // Static: no tangential motion over the step either.
            let back = dot(sub(point, before)?, n)?.checked_add(rebound)?;
            ([S::ZERO; D], add_scaled(before, back, n)?)
        } else {
            let unit = divide(tangential, speed)?;
            (add_scaled(tangential, grip.checked_neg()?, unit)?, add_scaled(point, rebound, n)?)
        };
        let moved = self.outside(moved)?;
        let normal_speed = self.restitution.checked_mul(along)?.checked_neg()?;
        Some((moved, add_scaled(kept, normal_speed, n)?))
    }
}

impl<S: Scalar, const D: usize, P: ParticleSet> Response<S, D> for ProjectionContact<S, D, P> {
    fn respond(
        &mut self,
        previous: &[[S; D]],
        position: &mut [[S; D]],
        velocity: &mut [[S; D]],
        inv_mass: &[S],
    ) -> Result<(), StepError> {
        let n = position.len().min(velocity.len()).min(inv_mass.len()).min(previous.len());
        for_each(&self.particles, n, |i| {
            let missing = StepError::ParticleOutOfRange { particle: i };
            let (Some(x), Some(v), Some(w), Some(before)) =
                (position.get_mut(i), velocity.get_mut(i), inv_mass.get(i), previous.get(i))
            else {
                return Err(missing);
            };
            if *w == S::ZERO {
                return Ok(());
            }
            let e = StepError::Overflow { particle: Some(i) };
            if let Some(contact) = self.collider.contact(*x).map_err(|_| e)? {
                (*x, *v) = self.resolve(*before, *v, &contact).ok_or(e)?;
            }
            Ok(())
        })
    }
}

impl<S: Scalar, const D: usize> Response<S, D> for () {
    fn respond(&mut self, _: &[[S; D]], _: &mut [[S; D]], _: &mut [[S; D]], _: &[S]) -> Result<(), StepError> {
        Ok(())
    }
}

impl<S: Scalar, const D: usize, R: Response<S, D> + ?Sized> Response<S, D> for &mut R {
    fn respond(
        &mut self,
        previous: &[[S; D]],
        position: &mut [[S; D]],
        velocity: &mut [[S; D]],
        inv_mass: &[S],
    ) -> Result<(), StepError> {
        (**self).respond(previous, position, velocity, inv_mass)
    }
}

impl<S: Scalar, const D: usize, R: Response<S, D>> Response<S, D> for [R] {
    fn respond(
        &mut self,
        previous: &[[S; D]],
        position: &mut [[S; D]],
        velocity: &mut [[S; D]],
        inv_mass: &[S],
    ) -> Result<(), StepError> {
        self.iter_mut().try_for_each(|r| r.respond(previous, position, velocity, inv_mass))
    }
}

impl<S: Scalar, const D: usize, R: Response<S, D>, const M: usize> Response<S, D> for [R; M] {
    fn respond(
        &mut self,
        previous: &[[S; D]],
        position: &mut [[S; D]],
        velocity: &mut [[S; D]],
        inv_mass: &[S],
    ) -> Result<(), StepError> {
        self[..].respond(previous, position, velocity, inv_mass)
    }
}

impl<S: Scalar, const D: usize, R: Response<S, D>, const M: usize> Response<S, D> for heapless::Vec<R, M> {
    fn respond(
        &mut self,
        previous: &[[S; D]],
        position: &mut [[S; D]],
        velocity: &mut [[S; D]],
        inv_mass: &[S],
    ) -> Result<(), StepError> {
        self[..].respond(previous, position, velocity, inv_mass)
    }
}

#[cfg(feature = "alloc")]
impl<S: Scalar, const D: usize, R: Response<S, D>> Response<S, D> for alloc::vec::Vec<R> {
    fn respond(
        &mut self,
        previous: &[[S; D]],
        position: &mut [[S; D]],
        velocity: &mut [[S; D]],
        inv_mass: &[S],
    ) -> Result<(), StepError> {
        self[..].respond(previous, position, velocity, inv_mass)
    }
}

/// No response when `None`.
impl<S: Scalar, const D: usize, R: Response<S, D>> Response<S, D> for Option<R> {
    fn respond(
        &mut self,
        previous: &[[S; D]],
        position: &mut [[S; D]],
        velocity: &mut [[S; D]],
        inv_mass: &[S],
    ) -> Result<(), StepError> {
        self.as_mut().map_or(Ok(()), |r| r.respond(previous, position, velocity, inv_mass))
    }
}

impl<S: Scalar, const D: usize, A: Response<S, D>, B: Response<S, D>> Response<S, D> for (A, B) {
    fn respond(
        &mut self,
        previous: &[[S; D]],
        position: &mut [[S; D]],
        velocity: &mut [[S; D]],
        inv_mass: &[S],
    ) -> Result<(), StepError> {
        self.0.respond(previous, position, velocity, inv_mass)?;
        self.1.respond(previous, position, velocity, inv_mass)
    }
}

impl<S: Scalar, const D: usize, A: Response<S, D>, B: Response<S, D>, C: Response<S, D>> Response<S, D> for (A, B, C) {
    fn respond(
        &mut self,
        previous: &[[S; D]],
        position: &mut [[S; D]],
        velocity: &mut [[S; D]],
        inv_mass: &[S],
    ) -> Result<(), StepError> {
        (&mut self.0, &mut self.1).respond(previous, position, velocity, inv_mass)?;
        self.2.respond(previous, position, velocity, inv_mass)
    }
}

impl<S: Scalar, const D: usize, A: Response<S, D>, B: Response<S, D>, C: Response<S, D>, E: Response<S, D>>
    Response<S, D> for (A, B, C, E)
{
    fn respond(
        &mut self,
        previous: &[[S; D]],
        position: &mut [[S; D]],
        velocity: &mut [[S; D]],
        inv_mass: &[S],
    ) -> Result<(), StepError> {
        (&mut self.0, &mut self.1, &mut self.2).respond(previous, position, velocity, inv_mass)?;
        self.3.respond(previous, position, velocity, inv_mass)
    }
}

/// A [`Response`] applied `times` times a step: resolving one contact can create another (a
/// pair pushed into a wall, a pile's layers pushed into each other), and each pass resolves
/// what the one before left, as in Gauss-Seidel iteration.
///
/// # Examples
///
/// Two particles of radius 0.5, one pushed into a wall at 0 by the other: passes of (wall,
/// pairs) converge to the wall and one diameter from it, the error halving each pass; the wall
/// once more has the last word.
///
/// ```
/// use motes::{Collider, ParticleCollisions, ProjectionContact, Repeat, Response};
/// let wall = ProjectionContact::new(Collider::plane([0.0_f32], [1.0])?, 0.0, 0.0)?;
/// let pairs = ParticleCollisions::new(0.5, 0.0, 0.0, [0_u64; 2], [0_u32; 2])?;
/// let mut response = (Repeat::new((wall, pairs), 8), wall);
/// let (mut x, mut v) = ([[-0.125_f32], [0.5]], [[0.0], [0.0]]);
/// response.respond(&x.clone(), &mut x, &mut v, &[1.0, 1.0])?;
/// assert_eq!(x[0], [0.0]);
/// assert!((x[1][0] - 1.0).abs() < 0.01);
/// # Ok::<(), motes::Error>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Repeat<R> {
    response: R,
    times: u32,
}

impl<R> Repeat<R> {
    /// `response`, applied `times` times a step (0 applies it never).
    #[must_use]
    pub const fn new(response: R, times: u32) -> Self {
        Self { response, times }
    }

    /// The response repeated.
    #[must_use]
    pub const fn response(&self) -> &R {
        &self.response
    }

    /// How many times a step it is applied.
    #[must_use]
    pub const fn times(&self) -> u32 {
        self.times
    }
}

impl<S: Scalar, const D: usize, R: Response<S, D>> Response<S, D> for Repeat<R> {
    fn respond(
        &mut self,
        previous: &[[S; D]],
        position: &mut [[S; D]],
        velocity: &mut [[S; D]],
        inv_mass: &[S],
    ) -> Result<(), StepError> {
        for _ in 0..self.times {
            self.response.respond(previous, position, velocity, inv_mass)?;
        }
        Ok(())
    }
}

/// An integrator followed, every step, by a [`Response`] (contacts by projection): usable with
/// every integrator, explicit or implicit, and with [`System::advance`](crate::System::advance).
///
/// A step runs the integrator on a copy of the state, resolves the contacts on the copy, and
/// adopts it only if both succeed, so that a failed step changes nothing. That copy takes two
/// scratch buffers beyond the integrator's ([`Integrator::SCRATCH`] is the integrator's plus
/// 2); systems that keep two copies of their state (`DynSystem`) step into the second and need
/// no more.
///
/// # Examples
///
/// ```
/// use motes::{Collide, Collider, Gravity, Particle, ProjectionContact, StepError, SymplecticEuler, System};
/// let floor = ProjectionContact::new(Collider::plane([0.0_f32], [1.0])?, 0.5, 0.0)?;
/// let mut sys = System::new([Particle::free([1.0], [0.0], 1.0)?], Gravity::new([-9.75])?)?.with_scratch::<3>();
/// let mut integrator = Collide::new(SymplecticEuler, floor);
/// for _ in 0..1000 {
///     sys.step(&mut integrator, 1.0 / 1024.0)?;
///     assert!(sys.position(0).unwrap()[0] >= 0.0); // never below the floor
/// }
/// assert!(matches!(sys.step(&mut integrator, -1.0), Err(StepError::InvalidTimeStep)));
/// # Ok::<(), motes::Error>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Collide<I, R> {
    /// The wrapped integrator.
    pub integrator: I,
    /// What is done after each of its steps.
    pub response: R,
}

impl<I, R> Collide<I, R> {
    /// `integrator`, each of its steps followed by `response`.
    #[must_use]
    pub const fn new(integrator: I, response: R) -> Self {
        Self { integrator, response }
    }
}

impl<I: Scheme, R> Scheme for Collide<I, R> {
    const NAME: &'static str = I::NAME;
    const UNCONDITIONALLY_STABLE: bool = I::UNCONDITIONALLY_STABLE;

    fn amplification(h: f64, w2: f64, beta: f64) -> Option<[[f64; 2]; 2]> {
        I::amplification(h, w2, beta)
    }
}

impl<S: Scalar, const D: usize, I: Integrator<S, D>, R: Response<S, D>> Integrator<S, D> for Collide<I, R> {
    const SCRATCH: usize = I::SCRATCH + 2;

    fn step<F: Force<S, D> + ?Sized>(&mut self, ws: Workspace<'_, S, D>, forces: &F, dt: S) -> Result<(), StepError> {
        let Workspace { position, velocity, mass, inv_mass, scratch } = ws;
        let n = position.len();
        let available = scratch.len().checked_div(n).unwrap_or(Self::SCRATCH);
        let short = StepError::ScratchTooSmall { needed: Self::SCRATCH, available };
        let (copy, rest) = scratch.split_at_mut_checked(n.saturating_mul(2)).ok_or(short)?;
        if velocity.len() != n {
            return Err(StepError::ParticleOutOfRange { particle: n.min(velocity.len()) });
        }
        let (x, v) = copy.split_at_mut(n);
        x.copy_from_slice(position);
        v.copy_from_slice(velocity);
        let inner = Workspace { position: x, velocity: v, mass, inv_mass, scratch: rest };
        self.integrator.step(inner, forces, dt).map_err(|error| match error {
            StepError::ScratchTooSmall { .. } => short,
            other => other,
        })?;
        self.response.respond(position, x, v, inv_mass)?;
        commit(position, velocity, x, v)
    }

    const WRITES_NEXT: bool = I::WRITES_NEXT;

    fn step_into<F: Force<S, D> + ?Sized>(
        &mut self,
        next: NextState<'_, S, D>,
        forces: &F,
        dt: S,
    ) -> Result<(), StepError> {
        let NextState {
            position,
            velocity,
            mass,
            inv_mass,
            inv_mass_components,
            gravity_force,
            next_position,
            next_velocity,
            scratch,
        } = next;
        let n = position.len();
        let inner = NextState {
            position,
            velocity,
            mass,
            inv_mass,
            inv_mass_components,
            gravity_force,
            next_position: &mut *next_position,
            next_velocity: &mut *next_velocity,
            scratch,
        };
        self.integrator.step_into(inner, forces, dt)?;
        let [x, v] = super::next_buffers(n, next_position, next_velocity)?;
        self.response.respond(position, x, v, inv_mass)?;
        check_finite(x, v)
    }
    fn solve_stats(&self) -> Option<crate::integrate::SolveStats> {
        self.integrator.solve_stats()
    }
}
