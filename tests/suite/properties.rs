//! Property tests (proptest, fixed seed): invariants of every step on random systems.

use motes_testkit::fuzz::step as harness;

use fixed::types::I16F16;
use motes::{AnchorSpring, Drag, DynSystem, ForwardEuler, Gravity, Particle, Scalar, Spring, StepError};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

fn config() -> Config {
    Config { cases: 256, rng_seed: RngSeed::Fixed(0x6d6f_7465), failure_persistence: None, ..Config::default() }
}

/// A random 2D system description in f64: particles (x, v, mass or pinned), springs with
/// arbitrary (possibly invalid) indices and parameters, an anchor, gravity, drag, and dt.
#[derive(Clone, Debug)]
struct Case {
    particles: Vec<([f64; 2], [f64; 2], Option<f64>)>,
    springs: Vec<(usize, usize, f64, f64, f64, f64)>,
    gravity: [f64; 2],
    drag: f64,
    dt: f64,
    steps: usize,
    integrator: usize,
}

fn value() -> impl Strategy<Value = f64> {
    prop_oneof![8 => -10.0..10.0f64, 1 => -1e6..1e6f64, 1 => Just(0.0)]
}

fn case() -> impl Strategy<Value = Case> {
    let particle = ([value(), value()], [value(), value()], prop::option::weighted(0.8, 0.01..10.0f64));
    let spring = (0..10usize, 0..10usize, 0.0..1e3f64, 0.0..2.0f64, 0.0..5.0f64, 0.0..5.0f64);
    (
        prop::collection::vec(particle, 1..9),
        prop::collection::vec(spring, 0..16),
        [value(), value()],
        0.0..2.0f64,
        1e-4..0.5f64,
        1..50usize,
        0..8usize,
    )
        .prop_map(|(particles, springs, gravity, drag, dt, steps, integrator)| Case {
            particles,
            springs,
            gravity,
            drag,
            dt,
            steps,
            integrator,
        })
}

type Forces<S> = (Vec<Spring<S>>, Vec<AnchorSpring<S, 2>>, Gravity<S, 2>, Drag<S>);

/// Builds the case in `S`; `None` when the configuration is rejected (which must be a typed
/// error, never a panic) or not representable.
fn build<S: Scalar>(c: &Case) -> Option<DynSystem<S, Forces<S>, 2>> {
    let v2 = |a: [f64; 2]| Some([S::from_f64(a[0])?, S::from_f64(a[1])?]);
    let mut particles = Vec::new();
    for (x, v, m) in &c.particles {
        let p = match m {
            Some(m) => Particle::free(v2(*x)?, v2(*v)?, S::from_f64(*m)?),
            None => Particle::pinned(v2(*x)?, v2(*v)?),
        };
        particles.push(p.ok()?);
    }
    let mut springs = Vec::new();
    for &(a, b, k, l, damp, axial) in &c.springs {
        // Mostly valid indices (index 9 may be out of range); self-springs are skipped here,
        // their rejection is tested in tests/suite/errors.rs.
        let (a, b) = if a == 9 { (a, b) } else { (a % particles.len(), b % particles.len()) };
        let Ok(s) = Spring::new(a, b, S::from_f64(k)?) else { continue };
        springs.push(
            s.with_rest_length(S::from_f64(l)?)
                .ok()?
                .with_damping(S::from_f64(damp)?)
                .ok()?
                .with_axial_damping(S::from_f64(axial)?)
                .ok()?,
        );
    }
    let anchors = vec![AnchorSpring::new(0, [S::ZERO; 2], S::ONE, S::ZERO).ok()?];
    let forces = (springs, anchors, Gravity::new(v2(c.gravity)?).ok()?, Drag::new(S::from_f64(c.drag)?).ok()?);
    DynSystem::new(&particles, forces).ok()
}

fn bits<S: Scalar>(sys: &DynSystem<S, Forces<S>, 2>) -> Vec<u64> {
    sys.positions().iter().chain(sys.velocities()).flatten().map(|c| c.to_f64().to_bits()).collect()
}

/// One step with integrator number `which` (0..8): the fuzz harness's dispatcher.
fn step_with<S: Scalar>(sys: &mut DynSystem<S, Forces<S>, 2>, which: usize, dt: S) -> Result<(), StepError> {
    #[allow(clippy::cast_possible_truncation)]
    harness::step_with(sys, (which % 8) as u8, dt, motes::SolverSettings::default())
}

/// Steps the case: every Ok leaves a finite state, every error leaves the state unchanged to the
/// bit and is one of the step's typed errors.
fn check_steps<S: Scalar>(c: &Case) -> Result<(), TestCaseError> {
    let Some(mut sys) = build::<S>(c) else { return Ok(()) };
    let Some(dt) = S::from_f64(c.dt) else { return Ok(()) };
    for _ in 0..c.steps {
        let before = bits(&sys);
        match step_with(&mut sys, c.integrator, dt) {
            Ok(()) => prop_assert!(sys.positions().iter().chain(sys.velocities()).flatten().all(|v| v.is_finite())),
            Err(e) => {
                prop_assert!(
                    matches!(
                        e,
                        StepError::NonFinite { .. }
                            | StepError::Overflow { .. }
                            | StepError::NotConverged { .. }
                            | StepError::Unresolvable { .. }
                    ),
                    "{e:?}"
                );
                prop_assert_eq!(before, bits(&sys));
                if S::IS_FIXED {
                    prop_assert!(
                        matches!(
                            e,
                            StepError::Overflow { .. }
                                | StepError::NotConverged { .. }
                                | StepError::Unresolvable { .. }
                        ),
                        "fixed point failed with {:?}",
                        e
                    );
                }
                break;
            }
        }
    }
    Ok(())
}

#[test]
fn most_generated_systems_are_stepped() {
    use proptest::strategy::ValueTree;
    let mut runner = proptest::test_runner::TestRunner::new(config());
    let mut stepped = 0;
    for _ in 0..256 {
        let c = case().new_tree(&mut runner).unwrap().current();
        stepped += usize::from(build::<f64>(&c).is_some());
    }
    // measured: 123 of 256 (index 9 is often out of range on purpose)
    assert!(stepped > 85, "only {stepped} of 256 generated systems were valid");
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn steps_are_finite_or_atomic_errors_f64(c in case()) {
        check_steps::<f64>(&c)?;
    }

    #[test]
    fn steps_are_finite_or_atomic_errors_f32(c in case()) {
        check_steps::<f32>(&c)?;
    }

    #[test]
    fn steps_are_finite_or_atomic_errors_q16_16(c in case()) {
        check_steps::<I16F16>(&c)?;
    }

    /// Springs alone (no anchor, gravity or drag) never change total momentum beyond rounding.
    #[test]
    fn springs_conserve_momentum(
        masses in prop::collection::vec(0.5..2.0f64, 2..6),
        seed in prop::collection::vec((-1.0..1.0f64, -1.0..1.0f64), 6),
        k in 0.1..10.0f64, l in 0.0..1.0f64, b in 0.0..1.0f64,
    ) {
        let n = masses.len();
        let particles: Vec<_> = (0..n).map(|i| Particle::free([seed[i].0 + i as f64, seed[i].1], [seed[i].1, -seed[i].0], masses[i]).unwrap()).collect();
        let springs: Vec<_> = (1..n).map(|i| Spring::new(i - 1, i, k).unwrap().with_rest_length(l).unwrap().with_damping(b).unwrap()).collect();
        let mut sys = DynSystem::new(&particles, springs).unwrap();
        let p0 = sys.momentum().unwrap();
        for _ in 0..200 {
            sys.step(&mut ForwardEuler, 0.001).unwrap();
        }
        let p = sys.momentum().unwrap();
        for d in 0..2 {
            prop_assert!((p[d] - p0[d]).abs() < 1e-12, "{p:?} vs {p0:?}");
        }
    }
}
