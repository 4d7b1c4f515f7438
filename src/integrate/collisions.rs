//! Particle-particle collisions: a spatial hash finds the pairs closer than two radii, and a
//! projection separates them with restitution and friction.

use super::contact::Response;
use crate::vector::{add_scaled, dot, scale, sub};
use crate::{ConfigError, Parameter, Scalar, StepError};

/// Collisions between particles of radius `r`, resolved by projection after each step (a
/// [`Response`], for [`Collide`](crate::Collide)). Pairs closer than `2 r` are found by a
/// spatial hash in buffers the caller gives, and resolved one after the other, in order of the
/// first particle's index, then of the second's:
///
/// ```text
/// n = (x_j - x_i) / |x_j - x_i|,  overlap s = 2 r - |x_j - x_i|,  w = 1 / m
/// positions:  x_i -= s w_i / (w_i + w_j) n,   x_j += s w_j / (w_i + w_j) n
/// if approaching (u_n = (v_j - v_i) . n < 0), the normal impulse  J = -(1 + e) u_n / (w_i + w_j)
/// and a tangential one  T = min(mu J, |u_t| / (w_i + w_j))  against the relative tangential
/// velocity u_t:   v_i -= w_i (J n - T t),  v_j += w_j (J n - T t),  t = u_t / |u_t|
/// ```
///
/// Momentum is conserved up to rounding, the relative normal speed of a pair is reversed and
/// scaled by `e`, and friction never reverses the relative sliding. A pinned particle
/// (`w = 0`) acts as a fixed obstacle; two pinned particles are left alone. Particles at the
/// same point are separated along the first axis.
///
/// One pass over the pairs can leave small overlaps in dense piles (resolving one pair may
/// push into another); [`Repeat`](crate::Repeat) applies it, with the walls, more times.
///
/// # Broad phase
///
/// Space is divided into cubic cells of side `2 r`; each particle's cell is hashed into one of
/// the `buckets` (`u32`s; any number from 1, and a power of two at least the number of
/// particles keeps particles of other cells out of a bucket), and a counting sort lists the
/// particles of each bucket in `order` (`u64`s: a particle's index and its cell's hash), which
/// must hold at least as many entries as the system has particles: `8 n + 4 buckets` bytes in
/// all. There is no capacity per cell: any number of particles may share one. The pairs of a
/// pass are those of the positions it starts from; the bucket count changes only the speed,
/// not one bit of the result. A
/// particle's candidates are those of the buckets of its `3^D` neighbouring cells, so that at
/// uniform density the cost grows linearly with the number of particles. Cells are counted
/// in `i32`: beyond `2^31` cells from the origin coordinates share the last cell, which stays
/// correct but makes those particles candidates of each other.
///
/// # Errors
///
/// A step fails with [`StepError::CapacityExceeded`] when `order` is shorter than the
/// system, and [`StepError::Overflow`] on fixed-point overflow, the state unchanged
/// ([`Collide`](crate::Collide) works on a copy).
///
/// # Examples
///
/// ```
/// use motes::{Collide, Drag, Particle, ParticleCollisions, SymplecticEuler, System};
/// let collisions = ParticleCollisions::new(0.1_f64, 1.0, 0.0, [0_u64; 2], [0_u32; 8])?;
/// let pair = [Particle::free([-0.5, 0.0], [1.0, 0.0], 1.0)?, Particle::free([0.5, 0.0], [-1.0, 0.0], 1.0)?];
/// let mut sys = System::new(pair, Drag::new(0.0)?)?.with_scratch::<3>();
/// let mut integrator = Collide::new(SymplecticEuler, collisions);
/// for _ in 0..100 {
///     sys.step(&mut integrator, 0.01)?;
/// }
/// // they met at t = 0.4 and bounced back (e = 1)
/// assert_eq!(sys.velocity(0), Some([-1.0, 0.0]));
/// assert_eq!(sys.velocity(1), Some([1.0, 0.0]));
/// # Ok::<(), motes::Error>(())
/// ```
///
/// In Q16.16, with buffers for 64 particles:
///
/// ```
/// use motes::{ParticleCollisions, Response};
/// use motes::fixed::types::I16F16;
/// let q = I16F16::lit;
/// let mut collisions = ParticleCollisions::new(q("0.25"), q("0"), q("0"), [0_u64; 64], [0_u32; 64])?;
/// let mut x = [[q("0"), q("0")], [q("0.25"), q("0")]];
/// let mut v = [[q("1"), q("0")], [q("0"), q("0")]];
/// collisions.respond(&x.clone(), &mut x, &mut v, &[q("1"); 2])?;
/// assert_eq!(x, [[q("-0.125"), q("0")], [q("0.375"), q("0")]]); // 2 r apart
/// assert_eq!(v, [[q("0.5"), q("0")], [q("0.5"), q("0")]]); // e = 0: they move on together
/// # Ok::<(), motes::Error>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct ParticleCollisions<S, O, B> {
    radius: S,
    restitution: S,
    friction: S,
    order: O,
    buckets: B,
}

impl<S: Scalar, O: AsMut<[u64]>, B: AsMut<[u32]>> ParticleCollisions<S, O, B> {
    /// Collisions of particles of radius `r` with restitution `e` and friction `mu`, the
    /// broad phase in `order` (one entry per particle) and `buckets`.
    ///
    /// # Errors
    ///
    /// [`ConfigError::InvalidParameter`]: [`Parameter::ParticleRadius`] unless `r > 0` and
    /// finite (and `2 r` representable), [`Parameter::Restitution`] unless `e` is in
    /// `[0, 1]`, [`Parameter::Friction`] if `mu` is negative or not finite,
    /// [`Parameter::Buckets`] if `buckets` is empty.
    pub fn new(radius: S, restitution: S, friction: S, order: O, mut buckets: B) -> Result<Self, ConfigError> {
        let bad_radius = ConfigError::InvalidParameter { parameter: Parameter::ParticleRadius, index: None };
        if !(radius.is_finite() && radius > S::ZERO) || radius.checked_add(radius).is_none() {
            return Err(bad_radius);
        }
        let (restitution, friction) = super::contact::coefficients(restitution, friction)?;
        if buckets.as_mut().is_empty() {
            return Err(ConfigError::InvalidParameter { parameter: Parameter::Buckets, index: None });
        }
        Ok(Self { radius, restitution, friction, order, buckets })
    }

    /// Particle radius `r`.
    #[must_use]
    pub fn radius(&self) -> S {
        self.radius
    }

    /// Restitution `e`.
    #[must_use]
    pub fn restitution(&self) -> S {
        self.restitution
    }

    /// Friction coefficient `mu`.
    #[must_use]
    pub fn friction(&self) -> S {
        self.friction
    }

    /// Lists the particles by bucket: afterwards the entries of bucket `b` are
    /// `order[buckets[b]..end]`, `end` being the next bucket's start (or `n`), in increasing
    /// particle index; each entry holds the particle's index (low 32 bits) and the hash of its
    /// cell (high 32 bits).
    fn sort<const D: usize>(&mut self, position: &[[S; D]], inverse: f64) -> Result<(), StepError> {
        let n = position.len();
        let (order, buckets) = (self.order.as_mut(), self.buckets.as_mut());
        if order.len() < n || u32::try_from(n).is_err() {
            return Err(StepError::CapacityExceeded { needed: n, capacity: order.len() });
        }
        let len = buckets.len();
        buckets.fill(0);
        for x in position {
            if let Some(count) = buckets.get_mut(bucket(hash(cell(x, inverse)), len)) {
                *count += 1;
            }
        }
        let mut sum = 0_u32;
        for count in buckets.iter_mut() {
            sum = sum.saturating_add(*count);
            *count = sum;
        }
        for (i, x) in position.iter().enumerate().rev() {
            let h = hash(cell(x, inverse));
            if let Some(end) = buckets.get_mut(bucket(h, len)) {
                *end = end.saturating_sub(1);
                if let Some(slot) = order.get_mut(*end as usize) {
                    *slot = u64::from(h) << 32 | i as u64;
                }
            }
        }
        Ok(())
    }

    /// One pass over the pairs: for each particle `i`, the cells around its own in the order
    /// of their offsets, and in each the particles `j > i` that were in it when the pass
    /// sorted them, in increasing index.
    fn pass<const D: usize>(
        &mut self,
        position: &mut [[S; D]],
        velocity: &mut [[S; D]],
        inv_mass: &[S],
        inverse: f64,
    ) -> Result<(), StepError> {
        let n = position.len();
        self.sort(position, inverse)?;
        let reach = self.radius.checked_add(self.radius).ok_or(StepError::Overflow { particle: None })?;
        let rule = Rule { reach, restitution: self.restitution, friction: self.friction };
        let (order, buckets) = (self.order.as_mut(), self.buckets.as_mut());
        for i in 0..n {
            let home = cell(position.get(i).ok_or(StepError::ParticleOutOfRange { particle: i })?, inverse);
            let mut offset = [-1_i32; D];
            loop {
                let neighbour: [i32; D] = core::array::from_fn(|k| home[k].saturating_add(offset[k]));
                let h = hash(neighbour);
                let b = bucket(h, buckets.len());
                let start = buckets.get(b).map_or(0, |s| *s as usize);
                let end = buckets.get(b + 1).map_or(n, |s| *s as usize);
                for &entry in order.get(start..end).unwrap_or(&[]) {
                    let j = usize::try_from(entry & u64::from(u32::MAX)).unwrap_or(usize::MAX);
                    // Other cells of the same bucket are skipped: each pair is visited once.
                    if j > i && (entry >> 32) as u32 == h {
                        rule.resolve((i, j), position, velocity, inv_mass)?;
                    }
                }
                if !next_offset(&mut offset) {
                    break;
                }
            }
        }
        Ok(())
    }
}

impl<S: Scalar, const D: usize, O: AsMut<[u64]>, B: AsMut<[u32]>> Response<S, D> for ParticleCollisions<S, O, B> {
    fn respond(
        &mut self,
        _previous: &[[S; D]],
        position: &mut [[S; D]],
        velocity: &mut [[S; D]],
        inv_mass: &[S],
    ) -> Result<(), StepError> {
        let n = position.len();
        if velocity.len() != n || inv_mass.len() != n {
            return Err(StepError::ParticleOutOfRange { particle: n.min(velocity.len()).min(inv_mass.len()) });
        }
        let inverse = 1.0 / (2.0 * self.radius.to_f64());
        self.pass(position, velocity, inv_mass, inverse)
    }
}

/// The next offset in `{-1, 0, 1}^D` (an odometer); `false` after the last.
fn next_offset<const D: usize>(offset: &mut [i32; D]) -> bool {
    for o in offset.iter_mut() {
        if *o < 1 {
            *o += 1;
            return true;
        }
        *o = -1;
    }
    false
}

/// The cell of side `1 / inverse` holding `x` (saturating at the `i32` range; NaN in cell 0).
fn cell<S: Scalar, const D: usize>(x: &[S; D], inverse: f64) -> [i32; D] {
    x.map(|c| {
        // floor, then saturated to i32 (NaN to 0), without a call to `libm::floor`: the
        // truncation rounds towards zero, so a negative non-integer is one above its floor.
        let scaled = c.to_f64() * inverse;
        #[allow(clippy::cast_possible_truncation)]
        let toward_zero = scaled as i32;
        if f64::from(toward_zero) > scaled { toward_zero.saturating_sub(1) } else { toward_zero }
    })
}

/// The hash of a cell's coordinates (Teschner et al. 2003).
fn hash<const D: usize>(cell: [i32; D]) -> u32 {
    const PRIMES: [u32; 3] = [73_856_093, 19_349_663, 83_492_791];
    let mut hash = 0_u32;
    for (k, c) in cell.iter().enumerate() {
        #[allow(clippy::cast_sign_loss)]
        let c = *c as u32;
        hash ^= c.wrapping_mul(PRIMES.get(k % 3).copied().unwrap_or(1));
    }
    hash
}

/// The bucket of a hash among `len` buckets.
fn bucket(hash: u32, len: usize) -> usize {
    // A mask for a power of two (no division, which Cortex-M0 does in software).
    if len.is_power_of_two() { hash as usize & (len - 1) } else { (hash as usize).checked_rem(len).unwrap_or(0) }
}

/// How a pair is resolved: contact distance `2 r`, restitution, friction.
#[derive(Clone, Copy)]
struct Rule<S> {
    reach: S,
    restitution: S,
    friction: S,
}

impl<S: Scalar> Rule<S> {
    /// Resolves the candidate pair `i < j` if they are closer than `2 r`.
    fn resolve<const D: usize>(
        self,
        (i, j): (usize, usize),
        position: &mut [[S; D]],
        velocity: &mut [[S; D]],
        inv_mass: &[S],
    ) -> Result<(), StepError> {
        let missing = StepError::ParticleOutOfRange { particle: j };
        let (Some(&xi), Some(&xj)) = (position.get(i), position.get(j)) else { return Err(missing) };
        // A difference beyond the fixed-point range is far beyond `2 r`.
        let Some(d) = sub(xj, xi) else { return Ok(()) };
        if d.iter().any(|c| c.checked_abs().is_none_or(|a| a >= self.reach)) {
            return Ok(());
        }
        let e = StepError::Overflow { particle: Some(i) };
        let distance = crate::matrix::norm(&d).ok_or(e)?;
        if distance >= self.reach {
            return Ok(());
        }
        let (Some(&wi), Some(&wj)) = (inv_mass.get(i), inv_mass.get(j)) else { return Err(missing) };
        let total = wi.checked_add(wj).ok_or(e)?;
        if total == S::ZERO {
            return Ok(());
        }
        let n = crate::vector::direction(d, distance).ok_or(e)?;
        let overlap = self.reach.checked_sub(distance).ok_or(e)?;
        let push_i = overlap.checked_mul(wi.checked_div(total).ok_or(e)?).ok_or(e)?;
        let push_j = overlap.checked_mul(wj.checked_div(total).ok_or(e)?).ok_or(e)?;
        let (vi, vj) = (*velocity.get(i).ok_or(missing)?, *velocity.get(j).ok_or(missing)?);
        let u = sub(vj, vi).ok_or(e)?;
        let along = dot(u, n).ok_or(e)?;
        let impulse = if along < S::ZERO { self.impulse(u, along, n, total).ok_or(e)? } else { [S::ZERO; D] };
        let new_xi = add_scaled(xi, push_i.checked_neg().ok_or(e)?, n).ok_or(e)?;
        let new_xj = add_scaled(xj, push_j, n).ok_or(e)?;
        let new_vi = sub(vi, scale(wi, impulse).ok_or(e)?).ok_or(e)?;
        let new_vj = add_scaled(vj, wj, impulse).ok_or(e)?;
        let (Some(pi), Some(vi)) = (position.get_mut(i), velocity.get_mut(i)) else { return Err(missing) };
        (*pi, *vi) = (new_xi, new_vi);
        let (Some(pj), Some(vj)) = (position.get_mut(j), velocity.get_mut(j)) else { return Err(missing) };
        (*pj, *vj) = (new_xj, new_vj);
        Ok(())
    }

    /// The impulse on `j` (`-` on `i`) of a pair approaching at relative velocity `u`
    /// (`along = u . n < 0`), total inverse mass `total`: `J n - T t`.
    fn impulse<const D: usize>(self, u: [S; D], along: S, n: [S; D], total: S) -> Option<[S; D]> {
        let change = along.checked_add(self.restitution.checked_mul(along)?)?.checked_neg()?;
        let normal = change.checked_div(total)?;
        let tangential = sub(u, scale(along, n)?)?;
        let speed = crate::matrix::norm(&tangential)?;
        let mut out = scale(normal, n)?;
        if speed > S::ZERO && self.friction > S::ZERO {
            let stop = speed.checked_div(total)?;
            let grip = self.friction.checked_mul(normal)?;
            let t = if grip < stop { grip } else { stop };
            for (o, c) in out.iter_mut().zip(tangential) {
                *o = o.checked_sub(t.checked_mul(c.checked_div(speed)?)?)?;
            }
        }
        Some(out)
    }
}
