//! Every integrator against the analytic oscillator: observed order, energy behaviour, stiffness.

use crate::common::{REGIMES, observed_orders, s};
use fixed::types::I16F16;
use motes::{
    AnchorSpring, BackwardEuler, DampedOscillator, ForwardEuler, Heun, ImplicitMidpoint, Integrator, Midpoint,
    Particle, Rk4, Scalar, SymplecticEuler, System, VelocityVerlet,
};

const X0: f64 = 1.0;
const V0: f64 = 0.5;

type Osc<S> = System<S, [AnchorSpring<S, 1>; 1], 1, 1, 6>;

fn oscillator<S: Scalar>((m, k, b): (f64, f64, f64), x0: f64, v0: f64) -> Osc<S> {
    System::new(
        [Particle::free([s(x0)], [s(v0)], s(m)).unwrap()],
        [AnchorSpring::new(0, [S::ZERO], s(k), s(b)).unwrap()],
    )
    .unwrap()
    .with_scratch::<6>()
}

/// Error (max of position and velocity) at `t` for `steps` steps.
fn error<S: Scalar, I: Integrator<S, 1>>(integrator: &mut I, params: (f64, f64, f64), t: f64, steps: usize) -> f64 {
    let mut sys = oscillator::<S>(params, X0, V0);
    let dt = s::<S>(t / steps as f64);
    for _ in 0..steps {
        sys.step(integrator, dt).unwrap();
    }
    let exact = DampedOscillator::new(params.0, params.1, params.2).unwrap().state_at(X0, V0, t);
    let (x, v) = (sys.position(0).unwrap()[0].to_f64(), sys.velocity(0).unwrap()[0].to_f64());
    (x - exact.position).abs().max((v - exact.velocity).abs())
}

/// Observed order over three halvings of dt (T = 1, from 2^p steps), each within +- 0.15, in
/// the first `regimes` of `REGIMES`.
fn check_order<S: Scalar, I: Integrator<S, 1>>(mut integrator: I, expected: f64, first_p: i32, regimes: usize) {
    for (name, params) in REGIMES.into_iter().take(regimes) {
        let errors: Vec<f64> =
            (first_p..first_p + 4).map(|p| error::<S, I>(&mut integrator, params, 1.0, 1 << p)).collect();
        for order in observed_orders(&errors) {
            assert!(
                (order - expected).abs() < 0.15,
                "{} {} {name}: order {order} (expected {expected}), errors {errors:?}",
                I::NAME,
                S::NAME
            );
        }
    }
}

/// The step counts are where each method's error is in its asymptotic regime (the overdamped
/// case has a fast mode, mu = -9.6, that needs small steps) and still far above f64 rounding.
#[test]
fn orders_f64() {
    check_order::<f64, _>(ForwardEuler, 1.0, 8, 3);
    check_order::<f64, _>(SymplecticEuler, 1.0, 8, 3);
    check_order::<f64, _>(VelocityVerlet, 2.0, 7, 3);
    check_order::<f64, _>(Midpoint, 2.0, 7, 3);
    check_order::<f64, _>(Heun, 2.0, 7, 3);
    check_order::<f64, _>(Rk4, 4.0, 6, 3);
    check_order::<f64, _>(BackwardEuler::default(), 1.0, 8, 3);
    check_order::<f64, _>(ImplicitMidpoint::default(), 2.0, 6, 3);
}

/// f32 "where precision allows": first-order methods in every regime; second-order methods in
/// the underdamped regime only (in the other two the asymptotic regime begins where f32
/// rounding, ~1e-6 after a few hundred steps, already rivals the truncation error); RK4's
/// fourth order would need errors below f32's resolution, so it is not measured in f32.
#[test]
fn orders_f32() {
    check_order::<f32, _>(ForwardEuler, 1.0, 6, 3);
    check_order::<f32, _>(SymplecticEuler, 1.0, 6, 3);
    check_order::<f32, _>(BackwardEuler::default(), 1.0, 6, 3);
    check_order::<f32, _>(VelocityVerlet, 2.0, 4, 1);
    check_order::<f32, _>(Midpoint, 2.0, 4, 1);
    check_order::<f32, _>(Heun, 2.0, 4, 1);
    check_order::<f32, _>(ImplicitMidpoint::default(), 2.0, 4, 1);
}

fn energy<S: Scalar>(sys: &Osc<S>) -> f64 {
    sys.diagnostics().unwrap().total.to_f64()
}

/// Undamped oscillator (k = m = 1) over 10^5 steps of 0.01: Forward Euler's energy grows,
/// symplectic Euler's and velocity Verlet's stay within a few percent, backward Euler's decays,
/// implicit midpoint's is conserved.
#[test]
fn undamped_energy_over_a_hundred_thousand_steps() {
    fn run<I: Integrator<f64, 1>>(mut integrator: I) -> (f64, f64, f64) {
        let mut sys = oscillator::<f64>((1.0, 1.0, 0.0), 1.0, 0.0);
        let e0 = energy(&sys);
        let (mut lo, mut hi) = (e0, e0);
        for _ in 0..100_000 {
            sys.step(&mut integrator, 0.01).unwrap();
            let e = energy(&sys);
            (lo, hi) = (lo.min(e), hi.max(e));
        }
        (energy(&sys) / e0, lo / e0, hi / e0)
    }
    let (fe, _, _) = run(ForwardEuler);
    assert!(fe > 1e4, "forward Euler: {fe}"); // (1 + dt^2)^1e5 = e^10
    assert!((fe / (1.0f64 + 1e-4).powi(100_000) - 1.0).abs() < 1e-9);
    for (name, (_, lo, hi)) in [("symplectic-euler", run(SymplecticEuler)), ("velocity-verlet", run(VelocityVerlet))] {
        assert!(lo > 0.97 && hi < 1.03, "{name}: energy within [{lo}, {hi}] of its start");
    }
    let (be, _, be_hi) = run(BackwardEuler::default());
    assert!(be < 0.01 && be_hi <= 1.0, "backward Euler: {be}"); // (1 + dt^2)^-1e5 = e^-10
    let (im, lo, hi) = run(ImplicitMidpoint::default());
    assert!((im - 1.0).abs() < 1e-6 && lo > 1.0 - 1e-6 && hi < 1.0 + 1e-6, "implicit midpoint: [{lo}, {hi}]");
}

/// RK4 on the underdamped oscillator reaches a relative error below 1e-8 at t = 10 in f64.
#[test]
fn rk4_is_accurate_to_1e_8_at_t_10() {
    let (m, k, b) = REGIMES[0].1;
    let mut sys = oscillator::<f64>((m, k, b), X0, V0);
    sys.advance(&mut Rk4, 10.0, 2000).unwrap();
    let exact = DampedOscillator::new(m, k, b).unwrap().state_at(X0, V0, 10.0);
    let scale = exact.position.abs().max(exact.velocity.abs());
    let x = sys.position(0).unwrap()[0];
    let v = sys.velocity(0).unwrap()[0];
    let rel = (x - exact.position).abs().max((v - exact.velocity).abs()) / scale;
    assert!(rel < 1e-8, "relative error {rel}");
}

/// Every integrator in Q16.16 (and f32) stays within a stated tolerance of the analytic
/// solution at T = 1 with dt = 2^-7: its truncation error plus the format's rounding
/// (largest deviation from the f64 run measured: f32 3.5e-6; Q16.16 1.4e-4 for the explicit
/// schemes, 6.2e-4 for implicit midpoint, whose Newton tolerance is 16 ulp per step).
fn all_integrators_track_the_solution<S: Scalar>(tolerance: f64) {
    fn one<S: Scalar, I: Integrator<S, 1>>(mut i: I, tolerance: f64) {
        for (name, params) in REGIMES {
            let err = error::<S, I>(&mut i, params, 1.0, 128);
            assert!(err < tolerance, "{} {} {name}: {err}", I::NAME, S::NAME);
        }
    }
    // First-order schemes: truncation up to 2.6e-2 at this dt.
    one::<S, _>(ForwardEuler, 2.6e-2 + tolerance);
    one::<S, _>(SymplecticEuler, 2.6e-2 + tolerance);
    one::<S, _>(BackwardEuler::default(), 2.6e-2 + tolerance);
    // Second order: up to 2e-4; fourth: 1e-8.
    one::<S, _>(VelocityVerlet, 2e-4 + tolerance);
    one::<S, _>(Midpoint, 2e-4 + tolerance);
    one::<S, _>(Heun, 2e-4 + tolerance);
    one::<S, _>(ImplicitMidpoint::default(), 2e-4 + tolerance);
    one::<S, _>(Rk4, 1e-8 + tolerance);
}
per_scalar!(all_integrators_track_the_solution { f64: f64 => 1e-12, f32: f32 => 1e-5, q16_16: I16F16 => 1e-3 });

fn bits<S: Scalar>(sys: &Osc<S>) -> (u64, u64) {
    (sys.positions()[0][0].to_f64().to_bits(), sys.velocities()[0][0].to_f64().to_bits())
}

/// Every integrator reports divergence (floats) or overflow (fixed point) as a typed error and
/// leaves the state as it was before the failing step.
fn failures_leave_the_state_unchanged<S: Scalar>(_: ()) {
    fn one<S: Scalar, I: Integrator<S, 1>>(mut integrator: I) {
        // k = 1e3 at dt = 1: explicit schemes explode. Implicit ones stay stable, so they are
        // given a spring force k x beyond the format's range instead.
        let mut sys = oscillator::<S>((1.0, 1e3, 0.0), 1.0, 0.0);
        if I::UNCONDITIONALLY_STABLE {
            let (k, x) = [(1e300, 1e10), (1e37, 1e3), (1e3, 100.0)]
                .into_iter()
                .find(|(k, _)| S::from_f64(*k).is_some())
                .unwrap();
            sys = oscillator::<S>((1.0, k, 0.0), x, 0.0);
        }
        for step in 0..10_000 {
            let before = bits(&sys);
            match sys.step(&mut integrator, S::ONE) {
                Ok(()) => {}
                Err(e) => {
                    assert_eq!(before, bits(&sys), "{} {}: state changed by failed step {step}", I::NAME, S::NAME);
                    let expected = if S::IS_FIXED { "Overflow" } else { "NonFinite" };
                    assert!(format!("{e:?}").starts_with(expected), "{} {}: {e:?}", I::NAME, S::NAME);
                    return;
                }
            }
        }
        panic!("{} {}: never failed", I::NAME, S::NAME);
    }
    one::<S, _>(ForwardEuler);
    one::<S, _>(SymplecticEuler);
    one::<S, _>(VelocityVerlet);
    one::<S, _>(Midpoint);
    one::<S, _>(Heun);
    one::<S, _>(Rk4);
    one::<S, _>(BackwardEuler::default());
    one::<S, _>(ImplicitMidpoint::default());
}
per_scalar!(failures_leave_the_state_unchanged { f64: f64 => (), f32: f32 => (), q16_16: I16F16 => () });

/// A Newton solve that cannot converge within its caps is an error, not a silent result; with
/// the default caps the same step converges and its result satisfies the implicit equation.
#[test]
fn non_convergence_is_an_error() {
    use motes::{Force, SolverSettings, Spring, State, StepError};
    // A stiff, strongly nonlinear triangle of springs with rest length, moving fast.
    let particles: [Particle<f64, 2>; 4] = [
        Particle::free([0.0, 0.0], [0.0; 2], 1.0).unwrap(),
        Particle::free([1.0, 0.2], [0.0, 40.0], 1.0).unwrap(),
        Particle::free([0.3, 1.1], [-40.0, 0.0], 2.0).unwrap(),
        Particle::pinned([2.0, 2.0], [0.0; 2]).unwrap(),
    ];
    let spring = |a, b| Spring::new(a, b, 1e4).unwrap().with_rest_length(1.0).unwrap();
    let springs = [spring(0, 1).with_axial_damping(1.0).unwrap(), spring(1, 2), spring(0, 2), spring(2, 3)];
    let mut sys = System::new(particles, springs).unwrap().with_scratch::<6>();
    let settings = SolverSettings { newton_iterations: 1, ..SolverSettings::default() };
    let before = (sys.positions().to_vec(), sys.velocities().to_vec());
    let err = sys.step(&mut BackwardEuler::new(settings), 0.1).unwrap_err();
    assert_eq!(err, StepError::NotConverged { iterations: 1 });
    assert_eq!((sys.positions().to_vec(), sys.velocities().to_vec()), before);
    assert_eq!(err.to_string(), "implicit solve did not converge in 1 Newton iterations");

    let mut be = BackwardEuler::default();
    sys.step(&mut be, 0.1).unwrap();
    assert!(be.last_iterations > 3, "{}", be.last_iterations); // measured: 85
    // Pinned particles are exact: not moved, velocity kept.
    assert_eq!((sys.position(3), sys.velocity(3)), (Some([2.0, 2.0]), Some([0.0, 0.0])));
    // v' = v + dt f(x', v') / m and x' = x + dt v'.
    let mut f = [[0.0; 2]; 4];
    let mass = [1.0, 1.0, 2.0, 0.0];
    sys.forces()
        .accumulate(&State { position: sys.positions(), velocity: sys.velocities(), mass: &mass }, &mut f)
        .unwrap();
    for i in 0..3 {
        for d in 0..2 {
            let dv = sys.velocities()[i][d] - before.1[i][d];
            assert!(
                (dv - 0.1 * f[i][d] / mass[i]).abs() < 1e-8 * (1.0 + dv.abs()),
                "particle {i}: {dv} vs {}",
                0.1 * f[i][d]
            );
            assert!((sys.positions()[i][d] - before.0[i][d] - 0.1 * sys.velocities()[i][d]).abs() < 1e-12);
        }
    }
}
