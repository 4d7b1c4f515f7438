//! Every error case returns its typed error, and a failed step leaves the state unchanged.

use crate::common::s;
use fixed::types::{I8F24, I16F16};
use motes::{
    AdvanceError, AnchorSpring, ConfigError, Drag, ForwardEuler, Gravity, Parameter, Particle, Scalar, Spring,
    StepError, System,
};

fn bits<S: Scalar, const D: usize>(v: &[[S; D]]) -> Vec<u64> {
    v.iter().flatten().map(|c| c.to_f64().to_bits()).collect()
}

fn invalid(parameter: Parameter, index: Option<usize>) -> ConfigError {
    ConfigError::InvalidParameter { parameter, index }
}

#[test]
fn bad_masses_are_rejected() {
    for m in [0.0, -1.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert_eq!(Particle::free([0.0], [0.0], m), Err(invalid(Parameter::Mass, None)), "{m}");
    }
    assert_eq!(Particle::free([0.0_f32], [0.0], -0.0), Err(invalid(Parameter::Mass, None)));
    assert_eq!(
        Particle::<I16F16, 1>::free([I16F16::ZERO], [I16F16::ZERO], -I16F16::ONE),
        Err(invalid(Parameter::Mass, None))
    );
    // 1 / mass must fit the fixed-point format: 1 / 2^-16 = 65536 > Q16.16's max
    let tiny = Particle::free([I16F16::ZERO], [I16F16::ZERO], I16F16::DELTA).unwrap();
    assert_eq!(
        System::new([tiny], ()).err(),
        Some(ConfigError::Overflow { parameter: Parameter::Mass, index: Some(0) })
    );
    let tiny = Particle::free([I8F24::ZERO], [I8F24::ZERO], I8F24::from_bits(1 << 16)).unwrap();
    assert!(System::new([tiny], ()).is_err());
}

#[test]
fn non_finite_initial_state_is_rejected() {
    assert_eq!(Particle::free([f64::NAN], [0.0], 1.0), Err(invalid(Parameter::Position, None)));
    assert_eq!(Particle::free([0.0, 0.0], [0.0, f32::INFINITY], 1.0), Err(invalid(Parameter::Velocity, None)));
    assert_eq!(Particle::pinned([f64::INFINITY], [0.0]), Err(invalid(Parameter::Position, None)));
}

#[test]
fn bad_force_parameters_are_rejected() {
    assert_eq!(Spring::new(0, 1, -1.0), Err(invalid(Parameter::Stiffness, None)));
    assert_eq!(Spring::new(0, 1, f64::NAN), Err(invalid(Parameter::Stiffness, None)));
    assert_eq!(Spring::new(3, 3, 1.0), Err(ConfigError::SelfSpring { particle: 3 }));
    let spring = Spring::new(0, 1, 1.0).unwrap();
    assert_eq!(spring.with_rest_length(-0.5), Err(invalid(Parameter::RestLength, None)));
    assert_eq!(spring.with_damping(-0.5), Err(invalid(Parameter::Damping, None)));
    assert_eq!(spring.with_axial_damping(f64::INFINITY), Err(invalid(Parameter::AxialDamping, None)));
    assert_eq!(AnchorSpring::new(2, [0.0], -1.0, 0.0), Err(invalid(Parameter::Stiffness, Some(2))));
    assert_eq!(AnchorSpring::new(2, [0.0], 1.0, -1.0), Err(invalid(Parameter::Damping, Some(2))));
    assert_eq!(AnchorSpring::new(2, [f64::NAN], 1.0, 1.0), Err(invalid(Parameter::Anchor, Some(2))));
    assert_eq!(Drag::new(-0.1), Err(invalid(Parameter::Drag, None)));
    assert_eq!(Gravity::new([0.0, f64::NAN]), Err(invalid(Parameter::Gravity, None)));
}

#[test]
fn indices_are_validated_when_the_system_is_built() {
    let two = [Particle::free([0.0], [0.0], 1.0).unwrap(), Particle::free([1.0], [0.0], 1.0).unwrap()];
    let err = System::new(two, [Spring::new(0, 2, 1.0).unwrap()]).err();
    assert_eq!(err, Some(ConfigError::ParticleOutOfRange { particle: 2, len: 2 }));
    let err = System::new(two, (Drag::new(0.1).unwrap(), [AnchorSpring::new(5, [0.0], 1.0, 0.0).unwrap()])).err();
    assert_eq!(err, Some(ConfigError::ParticleOutOfRange { particle: 5, len: 2 }));
    assert_eq!(err.unwrap().to_string(), "particle index 5 out of range for a system of 2 particles");
    // replace_forces validates too and keeps the old forces on error
    let mut sys = System::new(two, [Spring::new(0, 1, 1.0).unwrap()]).unwrap();
    assert!(sys.replace_forces([Spring::new(1, 7, 1.0).unwrap()]).is_err());
    assert_eq!(sys.forces()[0].particles(), (0, 1));
    assert!(sys.set_position(2, [0.0]).is_err() && sys.set_velocity(0, [f64::NAN]).is_err());
    assert_eq!(sys.velocity(0), Some([0.0]));
}

/// A lone oscillator in `S`, for the step-error cases.
fn oscillator<S: Scalar>(x: f64, k: f64) -> System<S, [AnchorSpring<S, 1>; 1], 1, 1> {
    System::new(
        [Particle::free([s(x)], [s(0.25)], S::ONE).unwrap()],
        [AnchorSpring::new(0, [S::ZERO], s(k), S::ZERO).unwrap()],
    )
    .unwrap()
}

fn bad_time_steps_change_nothing<S: Scalar>(_: ()) {
    let mut sys = oscillator::<S>(1.0, 1.0);
    let (x, v) = (bits(sys.positions()), bits(sys.velocities()));
    let mut bad = vec![S::ZERO, s(-0.1)];
    if !S::IS_FIXED {
        // NaN and +infinity
        bad.extend([std::hint::black_box(S::ZERO) / S::ZERO, S::ONE / S::ZERO]);
    }
    for dt in bad {
        assert_eq!(sys.step(&mut ForwardEuler, dt), Err(StepError::InvalidTimeStep), "{dt}");
        assert_eq!(
            sys.advance(&mut ForwardEuler, dt, 3),
            Err(AdvanceError { completed: 0, error: StepError::InvalidTimeStep })
        );
    }
    assert_eq!(
        sys.advance(&mut ForwardEuler, S::ONE, 0),
        Err(AdvanceError { completed: 0, error: StepError::InvalidTimeStep })
    );
    assert_eq!((bits(sys.positions()), bits(sys.velocities())), (x, v));
}
per_scalar!(bad_time_steps_change_nothing { f32: f32 => (), f64: f64 => (), q16_16: I16F16 => () });

/// Steps with dt = 1 until a step fails (at most `limit` steps), checking that the failed step
/// left the state unchanged; returns the successful steps and the error.
fn step_until_error<S: Scalar>(sys: &mut System<S, [AnchorSpring<S, 1>; 1], 1, 1>, limit: usize) -> (usize, StepError) {
    for steps in 0..limit {
        let before = (bits(sys.positions()), bits(sys.velocities()));
        if let Err(e) = sys.step(&mut ForwardEuler, S::ONE) {
            assert_eq!((bits(sys.positions()), bits(sys.velocities())), before);
            return (steps, e);
        }
    }
    panic!("no error within {limit} steps");
}

/// A diverging float system is reported as NonFinite at the step that would produce an infinity,
/// with the state of the step before, not left as NaN.
fn divergence_is_reported_and_state_kept<S: Scalar>(_: ()) {
    // k = 1e3, dt = 1: |x| grows ~1e3 per step until it overflows the format.
    let mut sys = oscillator::<S>(1.0, 1e3);
    let (steps, err) = step_until_error(&mut sys, 1000);
    assert_eq!(err, StepError::NonFinite { particle: 0 });
    assert!(sys.positions()[0][0].is_finite() && sys.velocities()[0][0].is_finite());
    println!("{} diverged after {steps} steps", S::NAME);
}
per_scalar!(divergence_is_reported_and_state_kept { f32: f32 => (), f64: f64 => () });

/// Fixed-point overflow is reported, never wrapped, and the state is kept.
fn overflow_is_reported_and_state_kept<S: Scalar>(_: ()) {
    let mut sys = oscillator::<S>(1.0, 10.0);
    let (steps, err) = step_until_error(&mut sys, 100);
    assert_eq!(err, StepError::Overflow { particle: Some(0) });
    // In f64, the failing step's intermediate values (k x, x + dt v, v - dt k x) leave the
    // format's range, and those of every earlier step fit: overflow was detected where it
    // happened, not early and not late.
    let mut wide = oscillator::<f64>(1.0, 10.0);
    let fits = |x: f64, v: f64| [10.0 * x, x + v, v - 10.0 * x].iter().all(|&c| S::from_f64(c).is_some());
    for _ in 0..steps {
        let (x, v) = (wide.positions()[0][0], wide.velocities()[0][0]);
        assert!(fits(x, v));
        wide.step(&mut ForwardEuler, 1.0).unwrap();
    }
    assert!(!fits(wide.positions()[0][0], wide.velocities()[0][0]), "{}: overflow reported too early", S::NAME);
}
per_scalar!(overflow_is_reported_and_state_kept { q16_16: I16F16 => (), q8_24: I8F24 => () });

#[test]
fn a_force_made_inconsistent_after_building_fails_without_panicking() {
    let particles = [Particle::free([0.0], [1.0], 1.0).unwrap(), Particle::free([1.0], [0.0], 1.0).unwrap()];
    let mut sys = System::new(
        particles,
        heapless::Vec::<Spring<f64>, 4>::from_slice(&[Spring::new(0, 1, 1.0).unwrap()]).unwrap(),
    )
    .unwrap();
    sys.forces_mut().push(Spring::new(1, 9, 1.0).unwrap()).unwrap();
    let before = (bits(sys.positions()), bits(sys.velocities()));
    assert_eq!(sys.step(&mut ForwardEuler, 0.1), Err(StepError::ParticleOutOfRange { particle: 9 }));
    assert_eq!((bits(sys.positions()), bits(sys.velocities())), before);
}

#[test]
fn a_failing_substep_reports_its_index_and_keeps_earlier_progress() {
    let mut sys = oscillator::<I16F16>(1.0, 10.0);
    let err = sys.advance(&mut ForwardEuler, s(20.0), 20).unwrap_err();
    assert_eq!(err.error, StepError::Overflow { particle: Some(0) });
    let mut replay = oscillator::<I16F16>(1.0, 10.0);
    for _ in 0..err.completed {
        replay.step(&mut ForwardEuler, I16F16::ONE).unwrap();
    }
    assert_eq!(replay.positions(), sys.positions());
    assert_eq!(err.to_string(), format!("sub-step {} failed: fixed-point overflow at particle 0", err.completed));
}

#[test]
fn messages_are_clear() {
    let table: [(Box<dyn std::error::Error>, &str); 6] = [
        (Box::new(invalid(Parameter::Stiffness, Some(4))), "stiffness must be finite and not negative (element 4)"),
        (Box::new(invalid(Parameter::Position, None)), "position must be finite"),
        (Box::new(ConfigError::SelfSpring { particle: 2 }), "spring connects particle 2 to itself"),
        (Box::new(StepError::NonFinite { particle: 7 }), "particle 7 diverged: position or velocity not finite"),
        (Box::new(StepError::InvalidTimeStep), "time step must be finite and greater than zero"),
        (
            Box::new(ConfigError::Unrepresentable { parameter: Parameter::Mass }),
            "mass cannot be represented in the chosen scalar type",
        ),
    ];
    for (err, text) in table {
        assert_eq!(err.to_string(), text);
    }
}

/// The `const` constructors of the float scalars accept and reject exactly what the fallible
/// ones do, with the same errors.
#[test]
fn const_constructors_agree_with_new() {
    let values = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -1.0, -0.0, 0.0, 0.5, 1e300];
    for &c in &values {
        assert_eq!(motes::Drag::<f64>::new_const(c), motes::Drag::new(c));
        assert_eq!(motes::Drag::<f32>::new_const(c as f32), motes::Drag::new(c as f32));
        assert_eq!(motes::Gravity::<f64, 2>::new_const([0.0, c]), motes::Gravity::new([0.0, c]));
        for &l in &values {
            for (a, b) in [(0, 1), (2, 2)] {
                let by_new = motes::Spring::new(a, b, c)
                    .and_then(|s| s.with_rest_length(l))
                    .and_then(|s| s.with_damping(0.5 * l.abs()));
                assert_eq!(motes::Spring::<f64>::new_const(a, b, c, l, 0.5 * l.abs()), by_new, "{a} {b} {c} {l}");
            }
        }
    }
}
