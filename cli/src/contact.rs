//! A scenario's contacts: `[[collider]]`s (penalty forces, or projections after each step) and
//! `[collisions]` between particles, in the run's scalar.

use motes::{Collider, ParticleCollisions, ParticleSet, PenaltyContact, ProjectionContact, Repeat, Scalar, Side};

use crate::build::{library, scalar, vector};
use crate::scenario::{ColliderSpec, ContactMethod, Scenario, ScenarioError, ShapeSpec};

/// The particles a collider acts on: all, or a scenario's list.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Members {
    /// Every particle.
    All,
    /// The listed ones.
    Listed(Vec<u32>),
}

impl ParticleSet for Members {
    fn indices(&self) -> Option<&[u32]> {
        match self {
            Self::All => None,
            Self::Listed(list) => Some(list),
        }
    }
}

/// The penalty colliders, a force of the system.
pub type Penalties<S, const D: usize> = Vec<PenaltyContact<S, D, Members>>;

/// The particle-particle collisions, their broad phase in vectors sized for the system.
pub type Collisions<S> = ParticleCollisions<S, Vec<u64>, Vec<u32>>;

/// What a run does after each step: `passes` times the projection colliders (in the
/// scenario's order) then one pass of particle-particle collisions, and the colliders once
/// more, so that walls have the last word and a pile's bottom layer is pushed up by the floor
/// before it pushes the layers above. Without `[collisions]`, the colliders once.
pub type Contacts<S, const D: usize> = (Repeat<(Walls<S, D>, Option<Collisions<S>>)>, Walls<S, D>);

/// The `method = "projection"` colliders.
pub type Walls<S, const D: usize> = Vec<ProjectionContact<S, D, Members>>;

/// The collider of a spec, in `S`.
fn collider<S: Scalar, const D: usize>(spec: &ColliderSpec, field: &str) -> Result<Collider<S, D>, ScenarioError> {
    let side = |inside: bool| if inside { Side::Inside } else { Side::Outside };
    let f = |name: &str| format!("{field}.{name}");
    match &spec.shape {
        ShapeSpec::Plane { point, normal } => {
            Collider::plane(vector(point, &f("point"))?, vector(normal, &f("normal"))?)
                .map_err(|e| library(&f("normal"), e))
        }
        ShapeSpec::Sphere { centre, radius, inside } => {
            Collider::sphere(vector(centre, &f("point"))?, scalar(*radius, &f("radius"))?, side(*inside))
                .map_err(|e| library(&f("radius"), e))
        }
        ShapeSpec::Box { min, max, inside } => {
            Collider::aabb(vector(min, &f("point"))?, vector(max, &f("max"))?, side(*inside))
                .map_err(|e| library(&f("max"), e))
        }
    }
}

/// The members of a spec.
fn members(spec: &ColliderSpec) -> Members {
    match &spec.particles {
        None => Members::All,
        Some(list) => Members::Listed(list.iter().map(|&i| u32::try_from(i).unwrap_or(u32::MAX)).collect()),
    }
}

/// The scenario's penalty colliders.
///
/// # Errors
///
/// A [`ScenarioError`] naming the collider's field when a value does not fit the scalar.
pub fn penalties<S: Scalar, const D: usize>(scenario: &Scenario) -> Result<Penalties<S, D>, ScenarioError> {
    let mut out = Vec::new();
    for (i, spec) in scenario.colliders.iter().enumerate() {
        let field = format!("collider[{i}]");
        if let ContactMethod::Penalty { stiffness, damping } = spec.method {
            let (k, b) =
                (scalar(stiffness, &format!("{field}.stiffness"))?, scalar(damping, &format!("{field}.damping"))?);
            let contact = PenaltyContact::new(collider(spec, &field)?, k)
                .and_then(|c| c.with_damping(b))
                .map_err(|e| library(&format!("{field}.stiffness"), e))?;
            out.push(contact.only(members(spec)));
        }
    }
    Ok(out)
}

/// The scenario's projection colliders and particle collisions, for `particles` particles.
///
/// # Errors
///
/// A [`ScenarioError`] naming the field when a value does not fit the scalar.
pub fn contacts<S: Scalar, const D: usize>(
    scenario: &Scenario,
    particles: usize,
) -> Result<Contacts<S, D>, ScenarioError> {
    let mut colliders = Vec::new();
    for (i, spec) in scenario.colliders.iter().enumerate() {
        let field = format!("collider[{i}]");
        if let ContactMethod::Projection { restitution, friction } = spec.method {
            let e = scalar(restitution, &format!("{field}.restitution"))?;
            let mu = scalar(friction, &format!("{field}.friction"))?;
            let contact = ProjectionContact::new(collider(spec, &field)?, e, mu)
                .map_err(|err| library(&format!("{field}.restitution"), err))?;
            colliders.push(contact.only(members(spec)));
        }
    }
    let collisions = match &scenario.collisions {
        Some(c) => {
            let buckets = particles.max(1).next_power_of_two();
            let r = scalar(c.radius, "collisions.radius")?;
            let e = scalar(c.restitution, "collisions.restitution")?;
            let mu = scalar(c.friction, "collisions.friction")?;
            let collisions = ParticleCollisions::new(r, e, mu, vec![0; particles], vec![0; buckets])
                .map_err(|err| library("collisions.radius", err))?;
            Some(collisions)
        }
        None => None,
    };
    let passes = scenario.collisions.as_ref().map_or(0, |c| c.passes);
    Ok((Repeat::new((colliders.clone(), collisions), passes), colliders))
}
