//! The stability advisor, the stiff lattice, and the guard.

mod common;

use common::{s, seed_lattice};
use mote::{
    AnchorSpring, BackwardEuler, DynSystem, ForwardEuler, Guarded, Heun, Integrator, Midpoint, Particle, Rk4,
    StabilityBounds, StepError, SymplecticEuler, System, VelocityVerlet,
};

type Osc = System<f64, [AnchorSpring<f64, 1>; 1], 1, 1, 6>;

fn oscillator(m: f64, k: f64, b: f64) -> Osc {
    System::new([Particle::free([1.0], [0.5], m).unwrap()], [AnchorSpring::new(0, [0.0], k, b).unwrap()])
        .unwrap()
        .with_scratch::<6>()
}

/// Energy after `steps` steps relative to the start, or infinity when the step reports divergence
/// (the state then stays finite).
fn energy_ratio<I: Integrator<f64, 1>>(sys: &mut Osc, integrator: &mut I, dt: f64, steps: usize) -> f64 {
    let e0 = sys.diagnostics().unwrap().total;
    for _ in 0..steps {
        match sys.step(integrator, dt) {
            Ok(()) => {}
            Err(StepError::NonFinite { .. }) => {
                assert!(sys.positions()[0][0].is_finite());
                return f64::INFINITY;
            }
            Err(e) => panic!("{e}"),
        }
    }
    sys.diagnostics().unwrap().total / e0
}

/// For a single oscillator the advice is exact: 0.9x stays bounded (decays), 1.1x diverges,
/// for every explicit integrator, damped and undamped.
fn single_oscillator_bound_is_exact<I: Integrator<f64, 1> + Default>(expected: Option<f64>) {
    for (m, k, b) in [(1.0, 4.0, 0.4), (2.0, 50.0, 1.0), (1.0, 4.0, 0.0), (1.0, 1.0, 3.0)] {
        let mut sys = oscillator(m, k, b);
        let limit = sys.stable_dt::<I>().unwrap();
        assert_eq!(limit, StabilityBounds::oscillator(m, k, b).stable_dt::<I>());
        if b == 0.0 && matches!(I::NAME, "forward-euler" | "midpoint" | "heun") {
            // These amplify every undamped oscillation (|G| = sqrt(1 + (w dt)^2), resp.
            // sqrt(1 + (w dt)^4 / 4)): only dt with growth below 1e-12 per step count as stable.
            assert!(limit < 2e-3, "{}: undamped limit {limit}", I::NAME);
            continue;
        }
        if let (Some(bk), (1.0, 4.0, 0.4)) = (expected, (m, k, b)) {
            assert!((limit - bk).abs() < 1e-9 * bk, "{}: {limit} vs closed form {bk}", I::NAME);
        }
        let steps = (2000.0 / (limit * (k / m).sqrt())) as usize;
        let stable = energy_ratio(&mut oscillator(m, k, b), &mut I::default(), 0.9 * limit, steps);
        let unstable = energy_ratio(&mut oscillator(m, k, b), &mut I::default(), 1.1 * limit, steps);
        println!(
            "{} (m {m}, k {k}, b {b}): limit {limit:.6}, energy x{stable:.3e} at 0.9, x{unstable:.3e} at 1.1",
            I::NAME
        );
        if b == 0.0 {
            // Bounded, not decaying: symplectic Euler's energy oscillates by up to
            // 1 / (1 - (w dt / 2)^2) = 5.3 at 0.9 of its limit 2 / w.
            assert!(stable < 6.0, "{} at 0.9x: energy x{stable}", I::NAME);
        } else {
            assert!(stable < 1.0, "{} at 0.9x: energy x{stable}", I::NAME);
        }
        assert!(unstable > 1e3, "{} at 1.1x: energy x{unstable}", I::NAME);
    }
}

#[test]
fn forward_euler_bound() {
    single_oscillator_bound_is_exact::<ForwardEuler>(Some(0.4 / 4.0)); // b / k
}
#[test]
fn symplectic_euler_bound() {
    // min((sqrt(beta^2 + 4 w^2) - beta) / w^2, 2 / beta), beta = 0.4, w^2 = 4
    single_oscillator_bound_is_exact::<SymplecticEuler>(Some(((0.16f64 + 16.0).sqrt() - 0.4) / 4.0));
}
#[test]
fn velocity_verlet_bound() {
    single_oscillator_bound_is_exact::<VelocityVerlet>(None);
}
#[test]
fn midpoint_bound() {
    single_oscillator_bound_is_exact::<Midpoint>(None);
}
#[test]
fn heun_bound() {
    single_oscillator_bound_is_exact::<Heun>(None);
}
#[test]
fn rk4_bound() {
    single_oscillator_bound_is_exact::<Rk4>(None);
}

#[test]
fn midpoint_and_heun_agree_on_linear_systems() {
    let (a, b) = (StabilityBounds::oscillator(1.0, 4.0, 0.4), StabilityBounds::oscillator(3.0, 1.0, 5.0));
    for bounds in [a, b] {
        let (m, h) = (bounds.stable_dt::<Midpoint>(), bounds.stable_dt::<Heun>());
        assert!((m - h).abs() < 1e-9 * m, "{m} vs {h}");
    }
    assert_eq!(a.stable_dt::<BackwardEuler<f64>>(), f64::INFINITY);
}

/// The seed lattice (41 x 41, k = 1, b = 0.2 relative): the advice is conservative, so 0.9x of it
/// stays bounded for every explicit integrator.
#[test]
fn seed_lattice_at_ninety_percent_stays_bounded() {
    fn run<I: Integrator<f64, 3> + Integrator<f64, 1> + Default>() {
        let (particles, springs) = seed_lattice::<f64>(41, 0.025, 1.0, 0.2, 0.5);
        let mut sys = DynSystem::new(&particles, springs).unwrap();
        let bounds = sys.stability_bounds().unwrap();
        assert!((bounds.stiffness - 8.0).abs() < 1e-12 && (bounds.damping - 1.6).abs() < 1e-12);
        let profile = bounds.profile.unwrap();
        assert!(
            (profile.min_ratio - 0.2).abs() < 1e-15 && (profile.max_ratio - 0.2).abs() < 1e-15 && !profile.unpaired
        );
        let limit = bounds.stable_dt::<I>();
        let e0 = sys.diagnostics().unwrap().total;
        for _ in 0..2000 {
            sys.step(&mut I::default(), 0.9 * limit).unwrap();
        }
        let e = sys.diagnostics().unwrap().total;
        println!("{}: lattice limit {limit:.5}, energy {e0:.4} -> {e:.4}", <I as Integrator<f64, 1>>::NAME);
        assert!(e < e0, "{}: energy {e0} -> {e}", <I as Integrator<f64, 1>>::NAME);
    }
    run::<ForwardEuler>();
    run::<SymplecticEuler>();
    run::<VelocityVerlet>();
    run::<Midpoint>();
    run::<Heun>();
    run::<Rk4>();
}

/// Stiff: k = 10^4 lattice. Backward Euler at 100 x Forward Euler's limit stays bounded with
/// energy falling every step; Forward Euler at that dt reports divergence, state left finite.
#[test]
fn stiff_lattice_backward_euler_stable_forward_euler_diverges() {
    let (particles, springs) = seed_lattice::<f64>(11, 0.025, 1e4, 2.0, 0.05);
    let mut be_sys = DynSystem::new(&particles, springs).unwrap();
    let mut fe_sys = be_sys.clone();
    let fe_limit = be_sys.stable_dt::<ForwardEuler>().unwrap();
    assert!((fe_limit - 2.0 / 1e4).abs() < 1e-9 * fe_limit, "{fe_limit}"); // b / k for the relative damping
    let dt = 100.0 * fe_limit;
    let mut be = BackwardEuler::default();
    let mut e = be_sys.diagnostics().unwrap().total;
    let e0 = e;
    for _ in 0..500 {
        be_sys.step(&mut be, dt).unwrap();
        let next = be_sys.diagnostics().unwrap().total;
        assert!(next <= e * (1.0 + 1e-12), "energy rose {e} -> {next}");
        e = next;
    }
    // Zero-rest-length springs keep k dx^2 / 2 each in the flat sheet (the equilibrium); the
    // excess over it must have decayed.
    let flat = 2.0 * 10.0 * 11.0 * 0.5 * 1e4 * 0.025 * 0.025;
    assert!(e - flat < 0.01 * (e0 - flat), "excess energy {e0} -> {e} over {flat}");
    assert!(be_sys.positions().iter().flatten().all(|c| c.abs() < 1.0));
    let mut steps = 0;
    let err = loop {
        let before: Vec<[f64; 3]> = fe_sys.positions().to_vec();
        match fe_sys.step(&mut ForwardEuler, dt) {
            Ok(()) => steps += 1,
            Err(e) => {
                assert_eq!(before, fe_sys.positions());
                break e;
            }
        }
        assert!(steps < 100_000, "forward Euler never diverged");
    };
    assert!(matches!(err, StepError::NonFinite { .. }), "{err:?}");
    assert!(fe_sys.positions().iter().chain(fe_sys.velocities()).flatten().all(|c| c.is_finite()));
    println!("forward Euler diverged after {steps} steps at dt = {dt}: {err}");
}

#[test]
fn the_guard_rejects_steps_above_the_limit() {
    let mut sys = oscillator(1.0, 4.0, 0.4);
    let limit = sys.stable_dt::<Rk4>().unwrap();
    let mut guarded = Guarded::new(Rk4, limit);
    let before = sys.positions().to_vec();
    assert_eq!(sys.step(&mut guarded, 1.01 * limit), Err(StepError::TimeStepTooLarge));
    assert_eq!(sys.positions(), &before[..]);
    sys.step(&mut guarded, limit).unwrap();
    assert_eq!(s::<f64>(limit), guarded.max_dt);
}
