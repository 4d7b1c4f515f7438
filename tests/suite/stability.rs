//! The stability advisor, the stiff lattice, and the guard.

use crate::common::{s, seed_lattice};
use motes::{
    AnchorSpring, BackwardEuler, DynSystem, ForwardEuler, Guarded, Heun, Integrator, Midpoint, Particle, Rk4,
    StabilityBounds, StepError, SymplecticEuler, System, VelocityVerlet,
};
use motes_testkit::rng::Xorshift;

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
        let sys = oscillator(m, k, b);
        let limit = sys.stable_dt::<I>().unwrap();
        assert_eq!(limit, StabilityBounds::oscillator(m, k, b).stable_dt::<I>());
        if b == 0.0 && matches!(I::NAME, "forward-euler" | "midpoint" | "heun") {
            // These amplify every undamped oscillation (|G| = sqrt(1 + (w dt)^2), resp.
            // sqrt(1 + (w dt)^4 / 4)): only dt with growth below 1e-12 per step count as stable.
            assert!(limit < 2e-3, "{}: undamped limit {limit}", I::NAME);
            continue;
        }
        if let (Some(bk), (1.0, 4.0, 0.4)) = (expected, (m, k, b)) {
            // never above, and below by the advisor's stated margin only (at most 1.01e-7)
            assert!(limit <= bk && limit > bk * (1.0 - 1.1e-7), "{}: {limit} vs closed form {bk}", I::NAME);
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
        println!("{}: lattice limit {limit:.5}, energy {e0:.4} -> {e:.4}", I::NAME);
        assert!(e < e0, "{}: energy {e0} -> {e}", I::NAME);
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
    let bk = 2.0 / 1e4; // b / k for the relative damping, less the advisor's margin
    assert!(fe_limit <= bk && fe_limit > bk * (1.0 - 1.1e-7), "{fe_limit}");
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

/// The matrix of one step of the integrator itself (its generic kernel, in f64) on the unit-mass
/// oscillator `x'' = -w2 x - beta x'`, from its columns.
fn step_matrix<I: Integrator<f64, 1> + Default>(h: f64, w2: f64, beta: f64) -> [[f64; 2]; 2] {
    let column = |x: f64, v: f64| {
        let mut sys =
            System::new([Particle::free([x], [v], 1.0).unwrap()], [AnchorSpring::new(0, [0.0], w2, beta).unwrap()])
                .unwrap()
                .with_scratch::<6>();
        sys.step(&mut I::default(), h).unwrap();
        (sys.positions()[0][0], sys.velocities()[0][0])
    };
    let ((a, c), (b, d)) = (column(1.0, 0.0), column(0.0, 1.0));
    [[a, b], [c, d]]
}

/// Every scheme's amplification matrix (what the advisor uses) is the step its kernel takes,
/// on random modes (fixed seed).
#[test]
fn amplification_matrices_are_the_kernels_steps() {
    fn check<I: Integrator<f64, 1> + Default>() {
        let mut rng = Xorshift(0x1234_5678);
        for _ in 0..200 {
            let (h, w2, beta) = (rng.unit() * 0.5, rng.unit() * 40.0, rng.unit() * 4.0);
            let want = step_matrix::<I>(h, w2, beta);
            let got = I::amplification(h, w2, beta).unwrap();
            for (g, w) in got.iter().flatten().zip(want.iter().flatten()) {
                assert!((g - w).abs() < 1e-12 * (1.0 + w.abs()), "{}: {got:?} vs {want:?}", I::NAME);
            }
        }
    }
    check::<ForwardEuler>();
    check::<SymplecticEuler>();
    check::<VelocityVerlet>();
    check::<Midpoint>();
    check::<Heun>();
    check::<Rk4>();
}

/// The exact limit of a scheme on one mode, independently of the advisor: for the Runge-Kutta
/// schemes the largest `h` with `|R(h lambda)| <= 1` at both eigenvalues `lambda` of the mode
/// (complex arithmetic on the stability polynomial); for symplectic Euler the Jury conditions
/// on its characteristic polynomial, `h <= 2 / beta` and `h^2 w2 + 2 h beta <= 4`; for velocity
/// Verlet the Jury conditions on its kernel's own step matrix. Bisection to 1e-12.
fn exact_limit(name: &str, w2: f64, beta: f64) -> f64 {
    let poly: &[f64] = match name {
        "forward-euler" => &[1.0, 1.0],
        "midpoint" | "heun" => &[1.0, 1.0, 0.5],
        "rk4" => &[1.0, 1.0, 0.5, 1.0 / 6.0, 1.0 / 24.0],
        _ => &[],
    };
    let stable = |h: f64| -> bool {
        if !poly.is_empty() {
            // eigenvalues of [[0, 1], [-w2, -beta]]
            let disc = beta * beta - 4.0 * w2;
            let (re, im) = if disc >= 0.0 { (0.0, 0.0) } else { (-beta / 2.0, (-disc).sqrt() / 2.0) };
            let lambdas: Vec<(f64, f64)> = if disc >= 0.0 {
                vec![((-beta + disc.sqrt()) / 2.0, 0.0), ((-beta - disc.sqrt()) / 2.0, 0.0)]
            } else {
                vec![(re, im)]
            };
            lambdas.iter().all(|&(lr, li)| {
                let (zr, zi) = (h * lr, h * li);
                let (mut pr, mut pi, mut sr, mut si) = (1.0, 0.0, 0.0, 0.0);
                for &c in poly {
                    sr += c * pr;
                    si += c * pi;
                    (pr, pi) = (pr * zr - pi * zi, pr * zi + pi * zr);
                }
                (sr * sr + si * si).sqrt() <= 1.0 + 1e-12
            })
        } else {
            let [[a, b], [c, d]] = if name == "symplectic-euler" {
                [[1.0 - h * h * w2, h * (1.0 - h * beta)], [-h * w2, 1.0 - h * beta]]
            } else {
                step_matrix::<VelocityVerlet>(h, w2, beta)
            };
            let (tr, det) = (a + d, a * d - b * c);
            (-1.0..=1.0 + 1e-12).contains(&det) && tr.abs() <= 1.0 + det + 1e-12
        }
    };
    let (mut lo, mut hi) = (0.0, 1e-6);
    while stable(hi) {
        lo = hi;
        hi *= 2.0;
        if hi > 1e6 {
            return f64::INFINITY;
        }
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if stable(mid) { lo = mid } else { hi = mid }
    }
    lo
}

/// The advisor is exact (within 1 %, and never above) for every single damped mode, every
/// explicit integrator: an anchor spring, drag alone (m = 1, c = 0.5: Forward Euler 2 m / c =
/// 4, RK4 5.57), a spring with rest length and axial damping to a pinned particle (k = 1e4,
/// b = 1, c = 50: Forward Euler (b + c) / k = 5.1e-3), in 1D; and in Q16.16 the advice as a
/// time step of the scalar is the limit rounded down, not 0.
#[test]
fn single_damped_modes_are_exact() {
    use fixed::types::I16F16;
    use motes::{Drag, Scheme, Spring};
    fn each<I: Integrator<f64, 1> + Integrator<I16F16, 1> + Scheme>() {
        let drag = System::new([Particle::free([0.0], [1.0], 1.0).unwrap()], Drag::new(0.5).unwrap()).unwrap();
        let anchor = oscillator(2.0, 50.0, 1.0);
        let spring = Spring::new(0, 1, 1e4).unwrap().with_rest_length(1.0).unwrap().with_damping(1.0).unwrap();
        let spring = spring.with_axial_damping(50.0).unwrap();
        let particles = [Particle::free([1.2], [0.0], 1.0).unwrap(), Particle::pinned([0.0], [0.0]).unwrap()];
        let axial = System::new(particles, [spring]).unwrap();
        let cases = [
            ("drag", drag.stable_dt::<I>().unwrap(), exact_limit(I::NAME, 0.0, 0.5)),
            ("anchor", anchor.stable_dt::<I>().unwrap(), exact_limit(I::NAME, 25.0, 0.5)),
            ("axial", axial.stable_dt::<I>().unwrap(), exact_limit(I::NAME, 1e4, 51.0)),
        ];
        for (case, advised, exact) in cases {
            assert!(advised <= exact && advised >= 0.99 * exact, "{} {case}: advised {advised} exact {exact}", I::NAME);
        }
        if I::NAME == "forward-euler" {
            assert!((cases[0].2 - 4.0).abs() < 1e-9 && (cases[2].2 - 5.1e-3).abs() < 1e-12, "{cases:?}");
        }
        if I::NAME == "rk4" {
            assert!((cases[0].2 - 5.5705).abs() < 1e-3, "{cases:?}");
        }
        // the same drag system in Q16.16: the advice as a Q16.16 time step
        let q = System::new(
            [Particle::free([I16F16::ZERO], [I16F16::ONE], I16F16::ONE).unwrap()],
            Drag::new(I16F16::from_num(0.5)).unwrap(),
        )
        .unwrap();
        let limit = q.stable_dt::<I>().unwrap();
        let dt = q.stable_dt_as_scalar::<I>().unwrap().unwrap();
        assert!(
            dt.to_num::<f64>() <= limit && dt.to_num::<f64>() > limit - 2.0 * f64::from(I16F16::DELTA),
            "{dt} vs {limit}"
        );
    }
    each::<ForwardEuler>();
    each::<SymplecticEuler>();
    each::<VelocityVerlet>();
    each::<Midpoint>();
    each::<Heun>();
    each::<Rk4>();
}

/// A scalar time step is never rounded up, never zero when a positive value is stable, and
/// absent without a limit.
#[test]
fn advice_as_a_scalar_rounds_down() {
    use fixed::types::I16F16;
    let stiff = System::new(
        [Particle::free([I16F16::ONE], [I16F16::ZERO], I16F16::ONE).unwrap()],
        [AnchorSpring::new(0, [I16F16::ZERO], I16F16::from_num(30000), I16F16::from_num(0.25)).unwrap()],
    )
    .unwrap();
    let limit = stiff.stable_dt::<ForwardEuler>().unwrap(); // b / k = 8.3e-6, below one unit
    assert!(limit < f64::from(I16F16::DELTA));
    assert_eq!(stiff.stable_dt_as_scalar::<ForwardEuler>().unwrap(), None);
    let fine = oscillator(1.0, 4.0, 0.4);
    let (limit, dt) =
        (fine.stable_dt::<ForwardEuler>().unwrap(), fine.stable_dt_as_scalar::<ForwardEuler>().unwrap().unwrap());
    assert!(limit <= 0.1 && limit > 0.1 * (1.0 - 1e-8), "{limit}"); // b / k, less the stated margin
    assert!(dt <= limit && dt > limit * (1.0 - 1e-15), "{dt}");
    let big = System::new([Particle::free([0.0_f32], [1.0], 1.0).unwrap()], motes::Drag::new(1e-30).unwrap()).unwrap();
    let (limit, dt) =
        (big.stable_dt::<ForwardEuler>().unwrap(), big.stable_dt_as_scalar::<ForwardEuler>().unwrap().unwrap());
    assert!(
        (limit - 2e30).abs() < 1e24
            && f64::from(dt) <= limit
            && f64::from(dt) > limit * (1.0 - 2.0 * f64::from(f32::EPSILON))
    );
    assert_eq!(fine.stable_dt_as_scalar::<BackwardEuler<f64>>().unwrap(), None);
}

/// The forces of a linear network.
type LinearForces = (Vec<motes::Spring<f64>>, Vec<AnchorSpring<f64, 1>>, motes::Drag<f64>);

/// One network of `tests/data/stability_limits.txt` and its true limits by scheme.
struct LinearNetwork {
    limits: Vec<(String, f64)>,
    system: DynSystem<f64, LinearForces, 1>,
}

fn linear_networks() -> Vec<LinearNetwork> {
    let text = include_str!("../data/stability_limits.txt");
    let mut out = Vec::new();
    let (mut limits, mut particles, mut springs, mut anchors) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for line in text.lines().filter(|l| !l.starts_with('#')) {
        let mut words = line.split_whitespace();
        let kind = words.next().unwrap();
        let nums: Vec<&str> = words.collect();
        let f = |i: usize| nums[i].parse::<f64>().unwrap();
        match kind {
            "network" => {
                limits = nums
                    .iter()
                    .map(|kv| {
                        let (k, v) = kv.split_once('=').unwrap();
                        (k.to_owned(), v.parse().unwrap())
                    })
                    .collect();
            }
            "particle" => particles.push(if f(2) == 0.0 {
                Particle::pinned([f(0)], [f(1)]).unwrap()
            } else {
                Particle::free([f(0)], [f(1)], f(2)).unwrap()
            }),
            "spring" => springs.push(
                motes::Spring::new(nums[0].parse().unwrap(), nums[1].parse().unwrap(), f(2))
                    .unwrap()
                    .with_damping(f(3))
                    .unwrap(),
            ),
            "anchor" => anchors.push(AnchorSpring::new(nums[0].parse().unwrap(), [f(1)], f(2), f(3)).unwrap()),
            "drag" => {
                let forces =
                    (std::mem::take(&mut springs), std::mem::take(&mut anchors), motes::Drag::new(f(0)).unwrap());
                let system = DynSystem::new(&std::mem::take(&mut particles), forces).unwrap();
                out.push(LinearNetwork { limits: std::mem::take(&mut limits), system });
            }
            _ => {}
        }
    }
    out
}

/// On linear networks with non-proportional damping (random stiffness, spring, anchor and drag
/// damping, pinned particles, masses 0.5-3; true limits from eigenvalues by
/// `tests/data/gen_stability_limits.py`, committed): the exact host-side limit
/// (`stable_dt_exact`) is within 1e-6 of the true one and never above it (beyond the 1e-10
/// the reference's own bisection resolves), for every explicit scheme; the cheap bound
/// (`stable_dt`) is never above it either (its ratio to the truth is printed).
#[test]
fn limits_on_linear_networks() {
    fn each<I: Integrator<f64, 1> + Default>(networks: &[LinearNetwork]) {
        let (mut lowest, mut highest) = (f64::INFINITY, 0.0_f64);
        for (n, net) in networks.iter().enumerate() {
            let truth = net.limits.iter().find(|(k, _)| k == I::NAME).unwrap().1;
            let exact = net.system.stable_dt_exact::<I>().unwrap();
            assert!(
                exact <= truth * (1.0 + 1e-10) && exact >= truth * (1.0 - 1e-6),
                "{} network {n}: {exact} vs {truth}",
                I::NAME
            );
            let cheap = net.system.stable_dt::<I>().unwrap();
            assert!(cheap <= truth * (1.0 + 1e-10), "{} network {n}: cheap bound {cheap} above {truth}", I::NAME);
            lowest = lowest.min(cheap / truth);
            highest = highest.max(cheap / truth);
        }
        println!("{}: cheap bound {lowest:.3}x to {highest:.3}x of the true limit", I::NAME);
    }
    let networks = linear_networks();
    assert_eq!(networks.len(), 12);
    each::<ForwardEuler>(&networks);
    each::<SymplecticEuler>(&networks);
    each::<VelocityVerlet>(&networks);
    each::<Midpoint>(&networks);
    each::<Heun>(&networks);
    each::<Rk4>(&networks);
}
