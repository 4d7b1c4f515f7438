//! Collider shapes (planes, spheres, axis-aligned boxes) and where a particle touches them.

use crate::vector::{add, add_scaled, direction, divide, dot, scale, sub};
use crate::{ConfigError, Parameter, Scalar, StepError};

/// Which side of a closed shape particles are kept on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Side {
    /// The shape is a container: particles stay inside it.
    Inside,
    /// The shape is an obstacle: particles stay outside it.
    Outside,
}

#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
enum Shape<S, const D: usize> {
    Plane { point: [S; D], normal: [S; D] },
    Sphere { centre: [S; D], radius: S, keep: Side },
    Box { min: [S; D], max: [S; D], keep: Side },
}

/// A static obstacle or container that particles collide with: a half-space (a plane and its
/// outward normal), a sphere (a circle in 2D) or an axis-aligned box (a rectangle in 2D), the
/// last two keeping particles inside or outside. The caller may move it between steps
/// ([`translate`](Self::translate)); a step treats it as at rest.
///
/// A collider only answers where a particle touches it ([`contact`](Self::contact)); the
/// contact methods act on that: [`PenaltyContact`](crate::PenaltyContact), a force, and
/// [`ProjectionContact`](crate::ProjectionContact), a response after each step.
///
/// # Numeric behaviour
///
/// A plane's normal is normalised when the collider is built (in `f64`, then rounded to the
/// scalar). Planes with a coordinate-axis normal and boxes need no rounding: their surface
/// points are exact. A sphere's normal is `(x - c) / |x - c|`, its length computed by scaled
/// hypotenuses, so that fixed-point squares neither overflow nor lose the precision of small
/// distances. In fixed point a difference of coordinates that leaves the format's range is
/// [`StepError::Overflow`].
///
/// # Examples
///
/// ```
/// use motes::{Collider, Side};
/// let ground = Collider::plane([0.0_f32, -0.3], [0.0, 2.0])?; // the normal is normalised
/// let contact = ground.contact([0.5, -0.5])?.unwrap();
/// assert_eq!((contact.point, contact.normal), ([0.5, -0.3], [0.0, 1.0]));
/// assert!((contact.depth - 0.2).abs() < 1e-6);
/// assert_eq!(ground.contact([0.5, 0.0])?, None); // above the ground: no contact
///
/// let bowl = Collider::sphere([0.0_f32, 0.0], 1.0, Side::Inside)?;
/// assert_eq!(bowl.contact([0.0, -2.0])?.map(|c| (c.point, c.normal, c.depth)), Some(([0.0, -1.0], [0.0, 1.0], 1.0)));
/// # Ok::<(), motes::Error>(())
/// ```
///
/// In Q16.16:
///
/// ```
/// use motes::{Collider, Side};
/// use motes::fixed::types::I16F16;
/// let q = I16F16::lit;
/// let room = Collider::aabb([q("-1"), q("0")], [q("1"), q("2")], Side::Inside)?;
/// let c = room.contact([q("1.25"), q("0.5")])?.unwrap();
/// assert_eq!((c.point, c.normal, c.depth), ([q("1"), q("0.5")], [q("-1"), q("0")], q("0.25")));
/// # Ok::<(), motes::Error>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Collider<S, const D: usize> {
    shape: Shape<S, D>,
}

/// Where a particle penetrates a [`Collider`]: the nearest point of the surface, the unit
/// normal there pointing out of the forbidden region, and the depth (`> 0`) of the particle
/// below the surface, so that `point = x + depth * normal` up to rounding.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Contact<S, const D: usize> {
    /// The nearest point of the collider's surface.
    pub point: [S; D],
    /// The unit normal at `point`, pointing into the region where particles belong.
    pub normal: [S; D],
    /// How far the particle is inside the forbidden region, always positive.
    pub depth: S,
}

impl<S: Scalar, const D: usize> Collider<S, D> {
    /// The half-space on the side of `normal` from the plane through `point`: particles are
    /// kept where `(x - point) . normal >= 0`. `normal` need not be a unit vector.
    ///
    /// # Errors
    ///
    /// [`ConfigError::InvalidParameter`] ([`Parameter::ColliderPoint`], [`Parameter::Normal`])
    /// for a non-finite coordinate or a zero normal; [`ConfigError::Unrepresentable`] if the
    /// unit normal cannot be held by the scalar.
    pub fn plane(point: [S; D], normal: [S; D]) -> Result<Self, ConfigError> {
        finite(&point)?;
        let invalid = ConfigError::InvalidParameter { parameter: Parameter::Normal, index: None };
        if !normal.iter().all(|c| c.is_finite()) {
            return Err(invalid);
        }
        let length = libm::sqrt(normal.iter().map(|c| c.to_f64() * c.to_f64()).sum::<f64>());
        if !(length > 0.0 && length.is_finite()) {
            return Err(invalid);
        }
        let mut unit = [S::ZERO; D];
        for (u, c) in unit.iter_mut().zip(normal) {
            *u = S::from_f64(c.to_f64() / length)
                .ok_or(ConfigError::Unrepresentable { parameter: Parameter::Normal })?;
        }
        if unit.iter().all(|c| *c == S::ZERO) {
            return Err(ConfigError::Unrepresentable { parameter: Parameter::Normal });
        }
        Ok(Self { shape: Shape::Plane { point, normal: unit } })
    }

    /// A sphere (a circle in 2D) of centre `centre` and radius `radius`, keeping particles on
    /// the side `keep`.
    ///
    /// # Errors
    ///
    /// [`ConfigError::InvalidParameter`] ([`Parameter::ColliderPoint`], [`Parameter::Radius`])
    /// for a non-finite coordinate or a negative or non-finite radius.
    pub fn sphere(centre: [S; D], radius: S, keep: Side) -> Result<Self, ConfigError> {
        finite(&centre)?;
        let radius = crate::vector::non_negative(radius, Parameter::Radius, None)?;
        Ok(Self { shape: Shape::Sphere { centre, radius, keep } })
    }

    /// The axis-aligned box (a rectangle in 2D) between the corners `min` and `max`, keeping
    /// particles on the side `keep`.
    ///
    /// # Errors
    ///
    /// [`ConfigError::InvalidParameter`] ([`Parameter::ColliderPoint`] for a non-finite
    /// coordinate, [`Parameter::BoxCorners`] when a coordinate of `min` exceeds `max`'s).
    pub fn aabb(min: [S; D], max: [S; D], keep: Side) -> Result<Self, ConfigError> {
        finite(&min)?;
        finite(&max)?;
        if min.iter().zip(&max).any(|(a, b)| a > b) {
            return Err(ConfigError::InvalidParameter { parameter: Parameter::BoxCorners, index: None });
        }
        Ok(Self { shape: Shape::Box { min, max, keep } })
    }

    /// Moves the collider by `offset` (between steps: a step treats a collider as at rest).
    ///
    /// # Errors
    ///
    /// [`ConfigError::InvalidParameter`] ([`Parameter::ColliderPoint`]) for a non-finite
    /// offset, [`ConfigError::Overflow`] if a moved point leaves the fixed-point range; the
    /// collider is unchanged then.
    ///
    /// # Examples
    ///
    /// ```
    /// use motes::{Collider, Side};
    /// let mut ball = Collider::sphere([0.0_f64, 0.0], 0.5, Side::Outside)?;
    /// ball.translate([1.0, 0.0])?;
    /// assert_eq!(ball.contact([1.25, 0.0])?.map(|c| c.point), Some([1.5, 0.0]));
    /// # Ok::<(), motes::Error>(())
    /// ```
    pub fn translate(&mut self, offset: [S; D]) -> Result<(), ConfigError> {
        finite(&offset)?;
        let overflow = ConfigError::Overflow { parameter: Parameter::ColliderPoint, index: None };
        let moved = |p: [S; D]| crate::vector::add(p, offset).ok_or(overflow);
        self.shape = match self.shape {
            Shape::Plane { point, normal } => Shape::Plane { point: moved(point)?, normal },
            Shape::Sphere { centre, radius, keep } => Shape::Sphere { centre: moved(centre)?, radius, keep },
            Shape::Box { min, max, keep } => Shape::Box { min: moved(min)?, max: moved(max)?, keep },
        };
        Ok(())
    }

    /// Where a particle at `x` penetrates the collider, or `None` when it is where it belongs
    /// (a particle exactly on the surface does not penetrate).
    ///
    /// The point is the nearest one of the surface. A particle at a sphere's centre is pushed
    /// along the first coordinate axis; one inside an obstacle box, through the nearest face
    /// (the first axis, then the lower face, on a tie).
    ///
    /// # Errors
    ///
    /// [`StepError::Overflow`] (with no particle) on fixed-point overflow.
    pub fn contact(&self, x: [S; D]) -> Result<Option<Contact<S, D>>, StepError> {
        geometry(self.shape, x).ok_or(StepError::Overflow { particle: None })
    }
}

/// Checks that every coordinate of a collider point is finite.
fn finite<S: Scalar, const D: usize>(p: &[S; D]) -> Result<(), ConfigError> {
    if p.iter().all(|c| c.is_finite()) {
        Ok(())
    } else {
        Err(ConfigError::InvalidParameter { parameter: Parameter::ColliderPoint, index: None })
    }
}

/// The contact of `x` with `shape`: `None` on overflow (so that checked arithmetic can use
/// `?`), `Some(None)` without contact.
#[allow(clippy::option_option)]
fn geometry<S: Scalar, const D: usize>(shape: Shape<S, D>, x: [S; D]) -> Option<Option<Contact<S, D>>> {
    match shape {
        Shape::Plane { point, normal } => {
            let offset = sub(x, point)?;
            let distance = dot(offset, normal)?;
            if distance >= S::ZERO {
                return Some(None);
            }
            let depth = distance.checked_neg()?;
            // The plane's point plus the offset's tangential part: exact along an axis normal,
            // and rounded to the offset's scale, not to that of `x` far from the origin.
            let tangent = add_scaled(offset, depth, normal)?;
            // Far below the plane that sum cancels and keeps a normal part of the depth's
            // rounding (in floats `eps` times the depth, in fixed point the normal's rounding
            // times it), which can exceed the tangential part itself. A second pass removes
            // what is left below the plane, so that the point is on the surface to the
            // rounding of its own scale; near the plane the remainder is zero or a last bit.
            let below = dot(tangent, normal)?;
            let tangent = if below < S::ZERO { add_scaled(tangent, below.checked_neg()?, normal)? } else { tangent };
            Some(Some(Contact { point: add(point, tangent)?, normal, depth }))
        }
        Shape::Sphere { centre, radius, keep } => {
            let offset = sub(x, centre)?;
            let distance = crate::matrix::norm(&offset)?;
            let depth = match keep {
                Side::Inside => distance.checked_sub(radius)?,
                Side::Outside => radius.checked_sub(distance)?,
            };
            if depth <= S::ZERO {
                return Some(None);
            }
            // The unit vector from the centre towards the particle (along the first axis for
            // a particle at the centre, which only an obstacle can have).
            let outward = direction(offset, distance)?;
            let point = add_scaled(centre, radius, outward)?;
            let normal = match keep {
                Side::Inside => scale(S::ZERO.checked_sub(S::ONE)?, outward)?,
                Side::Outside => outward,
            };
            Some(Some(Contact { point, normal, depth }))
        }
        Shape::Box { min, max, keep: Side::Inside } => {
            let mut point = x;
            for ((p, lo), hi) in point.iter_mut().zip(min).zip(max) {
                if *p < lo {
                    *p = lo;
                } else if *p > hi {
                    *p = hi;
                }
            }
            if point == x {
                return Some(None);
            }
            let gap = sub(point, x)?;
            let depth = crate::matrix::norm(&gap)?;
            if depth == S::ZERO {
                return Some(None);
            }
            Some(Some(Contact { point, normal: divide(gap, depth)?, depth }))
        }
        Shape::Box { min, max, keep: Side::Outside } => {
            // Inside the box (strictly) on every axis, else no contact.
            let mut nearest: Option<(usize, bool, S)> = None;
            for (i, ((c, lo), hi)) in x.iter().zip(min).zip(max).enumerate() {
                if !(*c > lo && *c < hi) {
                    return Some(None);
                }
                let (below, above) = (c.checked_sub(lo)?, hi.checked_sub(*c)?);
                let (upper, gap) = if above < below { (true, above) } else { (false, below) };
                if nearest.is_none_or(|(_, _, best)| gap < best) {
                    nearest = Some((i, upper, gap));
                }
            }
            let Some((axis, upper, depth)) = nearest else { return Some(None) };
            let mut point = x;
            let mut normal = [S::ZERO; D];
            let (face, direction) = if upper { (max, S::ONE) } else { (min, S::ZERO.checked_sub(S::ONE)?) };
            *point.get_mut(axis)? = *face.get(axis)?;
            *normal.get_mut(axis)? = direction;
            Some(Some(Contact { point, normal, depth }))
        }
    }
}

/// Which particles a contact acts on: every particle ([`AllParticles`]) or those of a list of
/// indices (any `AsRef<[u32]>`: an array, a slice, a `heapless::Vec`, a `Vec`). Indices are
/// checked against the system when it is built (penalty contact) or at each step (projection).
///
/// # Examples
///
/// ```
/// use motes::{AllParticles, ParticleSet};
/// assert_eq!(AllParticles.indices(), None);
/// assert_eq!([3_u32, 5].indices(), Some(&[3, 5][..]));
/// ```
pub trait ParticleSet {
    /// The listed particles, or `None` for all of them.
    fn indices(&self) -> Option<&[u32]>;
}

/// Every particle of the system: the [`ParticleSet`] contacts use unless told otherwise.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct AllParticles;

impl ParticleSet for AllParticles {
    fn indices(&self) -> Option<&[u32]> {
        None
    }
}

impl<T: AsRef<[u32]>> ParticleSet for T {
    fn indices(&self) -> Option<&[u32]> {
        Some(self.as_ref())
    }
}

/// Calls `visit` with every particle of `set` in a system of `n` particles, in order.
///
/// # Errors
///
/// [`StepError::ParticleOutOfRange`] for a listed index not below `n`, or `visit`'s error.
pub(crate) fn for_each<P: ParticleSet + ?Sized>(
    set: &P,
    n: usize,
    mut visit: impl FnMut(usize) -> Result<(), StepError>,
) -> Result<(), StepError> {
    match set.indices() {
        None => (0..n).try_for_each(visit),
        Some(list) => list.iter().try_for_each(|&i| {
            let i = usize::try_from(i).unwrap_or(usize::MAX);
            if i >= n {
                return Err(StepError::ParticleOutOfRange { particle: i });
            }
            visit(i)
        }),
    }
}

/// Checks a particle set against a system of `n` particles.
///
/// # Errors
///
/// [`ConfigError::ParticleOutOfRange`] for the first listed index not below `n`.
pub(crate) fn validate<P: ParticleSet + ?Sized>(set: &P, n: usize) -> Result<(), ConfigError> {
    let list = set.indices().unwrap_or(&[]);
    match list.iter().map(|&i| usize::try_from(i).unwrap_or(usize::MAX)).find(|&i| i >= n) {
        Some(particle) => Err(ConfigError::ParticleOutOfRange { particle, len: n }),
        None => Ok(()),
    }
}
