//! The `contact` fuzz harness: arbitrary systems stepped through `Collide` with a projection
//! collider (plane, sphere or box, inside or outside) and particle-particle collisions.

use arbitrary::{Result, Unstructured};
use motes::{
    BackwardEuler, Collide, Collider, ForwardEuler, Integrator, ParticleCollisions, ProjectionContact, Rk4, Scalar,
    Side, StepError, SymplecticEuler,
};

use super::step::{Sys, arbitrary_system, bits, value};

fn vector<S: Scalar, const D: usize>(u: &mut Unstructured<'_>) -> Result<[S; D]> {
    let mut out = [S::ZERO; D];
    for c in &mut out {
        *c = value(u)?;
    }
    Ok(out)
}

/// An arbitrary collider, `None` when the library rejects its parameters.
fn collider<S: Scalar, const D: usize>(u: &mut Unstructured<'_>) -> Result<Option<Collider<S, D>>> {
    let side = if u.arbitrary()? { Side::Inside } else { Side::Outside };
    Ok(match u.int_in_range(0..=2u8)? {
        0 => Collider::plane(vector(u)?, vector(u)?).ok(),
        1 => Collider::sphere(vector(u)?, value(u)?, side).ok(),
        _ => Collider::aabb(vector(u)?, vector(u)?, side).ok(),
    })
}

/// The invariants: no panic; a failed step is a typed error (never `NonFinite` in fixed point)
/// and leaves the state bitwise unchanged; after a successful one the state is finite and no
/// free particle is inside the collider by more than the rounding of its projection and of the
/// check's own distance: each is a nested scaled hypotenuse (a sphere's `|x - c|`), which rounds
/// to about `4 D` units of `eps` times the largest coordinate, so `8 D eps` times it in all.
pub fn contact_steps<S: Scalar, const D: usize>(u: &mut Unstructured<'_>) -> Result<()> {
    let Some(mut sys) = arbitrary_system::<S, D>(u)? else { return Ok(()) };
    let Some(shape) = collider::<S, D>(u)? else { return Ok(()) };
    let Ok(walls) = ProjectionContact::new(shape, value(u)?, value(u)?) else { return Ok(()) };
    let n = sys.len();
    let capacity = n.saturating_sub(usize::from(u.ratio(1, 8)?));
    let pairs = ParticleCollisions::new(value(u)?, value(u)?, value(u)?, vec![0_u64; capacity], vec![0_u32; 1 + n % 5]);
    let collisions = pairs.ok().filter(|_| u.ratio(1, 2).unwrap_or(false));
    for _ in 0..u.int_in_range(1..=16)? {
        let dt: S = value(u)?;
        let before = bits(&sys);
        let result = match u.int_in_range(0..=3u8)? {
            0 => step(&mut sys, SymplecticEuler, (collisions.clone(), walls), dt),
            1 => step(&mut sys, ForwardEuler, (collisions.clone(), walls), dt),
            2 => step(&mut sys, Rk4, (collisions.clone(), walls), dt),
            _ => step(&mut sys, BackwardEuler::default(), (collisions.clone(), walls), dt),
        };
        match result {
            Ok(()) => check_outside(&sys, &shape),
            Err(e) => {
                assert_eq!(before, bits(&sys), "state changed by a failed step: {e:?}");
                match e {
                    StepError::InvalidTimeStep
                    | StepError::Overflow { .. }
                    | StepError::NotConverged { .. }
                    | StepError::Unresolvable { .. }
                    | StepError::CapacityExceeded { .. } => {}
                    StepError::NonFinite { particle } => {
                        assert!(!S::IS_FIXED, "fixed point reported NonFinite");
                        assert!(particle < n);
                    }
                    other => panic!("unexpected step error {other:?}"),
                }
            }
        }
    }
    Ok(())
}

type Pairs<S> = ParticleCollisions<S, Vec<u64>, Vec<u32>>;

fn step<S: Scalar, const D: usize, I: Integrator<S, D>>(
    sys: &mut Sys<S, D>,
    integrator: I,
    (collisions, walls): (Option<Pairs<S>>, ProjectionContact<S, D>),
    dt: S,
) -> core::result::Result<(), StepError> {
    sys.step(&mut Collide::new(integrator, (collisions, walls)), dt)
}

fn check_outside<S: Scalar, const D: usize>(sys: &Sys<S, D>, shape: &Collider<S, D>) {
    let state = sys.positions().iter().chain(sys.velocities()).flatten();
    assert!(state.clone().all(|c| c.is_finite()), "non-finite state after Ok");
    for (i, x) in sys.positions().iter().enumerate() {
        if sys.is_pinned(i) {
            continue;
        }
        if let Ok(Some(c)) = shape.contact(*x) {
            let scale = x.iter().chain(&c.point).map(|v| v.to_f64().abs()).fold(1.0, f64::max);
            let tolerance = 8.0 * D as f64 * S::EPSILON.to_f64() * scale;
            assert!(c.depth.to_f64() <= tolerance, "particle {i} at {x:?} inside {shape:?} by {}", c.depth);
        }
    }
}
