//! Forward Euler against the analytic damped oscillator and its own recurrence.

use crate::common::{REGIMES, observed_orders, run_oscillators, s, to_f64};
use fixed::types::{I8F24, I16F16};
use motes::{AnchorSpring, DampedOscillator, ForwardEuler, Particle, Scalar, System};

const X0: f64 = 1.0;
const V0: f64 = 0.5;
const T: f64 = 1.0;

/// Forward Euler error at T for dt = 2^-p (exact in every scalar here).
fn error_at<S: Scalar>((m, k, b): (f64, f64, f64), p: i32) -> f64 {
    let dt = 2f64.powi(-p);
    let steps = (T / dt) as usize;
    let (x, v) = run_oscillators::<S, _, 1, 1>(&mut ForwardEuler, (m, k, b), [[X0]], [[V0]], dt, steps).unwrap();
    let exact = DampedOscillator::new(m, k, b).unwrap().state_at(X0, V0, T);
    (x[0][0] - exact.position).abs().max((v[0][0] - exact.velocity).abs())
}

/// First order in each regime: observed order 1 +- 0.1 over three halvings.
fn first_order<S: Scalar>(first_p: i32) {
    for (name, params) in REGIMES {
        let errors: Vec<f64> = (first_p..first_p + 4).map(|p| error_at::<S>(params, p)).collect();
        for order in observed_orders(&errors) {
            assert!((order - 1.0).abs() < 0.1, "{} {name}: order {order}, errors {errors:?}", S::NAME);
        }
    }
}
// f32 and f64 resolve the truncation error down to dt = 2^-12; Q16.16 rounding (2^-16 per
// operation, ~2^p steps) swamps the order estimate there, so it is checked by tolerance below.
per_scalar!(first_order { f32: f32 => 6, f64: f64 => 8 });

/// Forward Euler's own truncation error at T = 1, dt = 2^-8 in each regime of `REGIMES`,
/// measured in f64 (1.2664e-2, 1.0622e-3, 2.4569e-4) and rounded up.
const TRUNCATION: [f64; 3] = [1.27e-2, 1.07e-3, 2.5e-4];

/// Each scalar within a stated tolerance of the analytic solution at T = 1, dt = 2^-8: the
/// scheme's truncation error plus `rounding`, the scalar's own deviation from the f64 run
/// (measured: f32 4e-7, Q8.24 1.3e-5, Q16.16 1.8e-3).
fn within_tolerance_of_analytic<S: Scalar>(rounding: f64) {
    for ((name, params), truncation) in REGIMES.into_iter().zip(TRUNCATION) {
        let err = error_at::<S>(params, 8);
        assert!(err < truncation + rounding, "{} {name}: error {err}", S::NAME);
        let err64 = error_at::<f64>(params, 8);
        assert!((err - err64).abs() < rounding, "{} {name}: {err} vs f64 {err64}", S::NAME);
    }
}
per_scalar!(within_tolerance_of_analytic {
    f64: f64 => 1e-15,
    f32: f32 => 1e-5,
    q16_16: I16F16 => 3e-3,
    q8_24: I8F24 => 2e-5,
});

/// The trajectory equals the seed's recurrence evaluated step by step.
#[test]
fn trajectory_is_the_recurrence() {
    for (m, bitwise) in [(1.0, true), (2.0, true), (3.0, false)] {
        let (k, b, dt) = (4.0, 0.4, 0.01);
        let anchors = [AnchorSpring::new(0, [0.0], k, b).unwrap()];
        let mut sys = System::new([Particle::free([X0], [V0], m).unwrap()], anchors).unwrap();
        let (mut x, mut v) = (X0, V0);
        for step in 0..2000 {
            let f = -k * x - b * v;
            (x, v) = (x + dt * v, v + (dt / m) * f);
            sys.step(&mut ForwardEuler, dt).unwrap();
            let (gx, gv) = (sys.position(0).unwrap()[0], sys.velocity(0).unwrap()[0]);
            if bitwise {
                // 1/m is exact for m = 1, 2: dt * (1/m) * f is then (dt/m) * f to the bit.
                assert_eq!((gx.to_bits(), gv.to_bits()), (x.to_bits(), v.to_bits()), "m {m} step {step}");
            } else {
                // dt * (1/3) and dt / 3 round differently; the stable recurrence keeps the
                // accumulated difference at a few ulp of the amplitude (~1).
                assert!((gx - x).abs() <= 1e-14, "m {m} step {step}: {gx} vs {x}");
                assert!((gv - v).abs() <= 1e-14, "m {m} step {step}: {gv} vs {v}");
            }
        }
    }
}

fn energy(x: f64, v: f64, m: f64, k: f64) -> f64 {
    0.5 * m * v * v + 0.5 * k * x * x
}

/// Undamped: energy grows by exactly 1 + dt^2 k / m per step.
#[test]
fn undamped_energy_grows_by_the_known_factor() {
    for (m, k, dt) in [(1.0, 4.0, 0.01), (2.0, 3.0, 0.05), (0.5, 10.0, 0.001)] {
        let anchors = [AnchorSpring::new(0, [0.0], k, 0.0).unwrap()];
        let mut sys = System::new([Particle::free([X0], [V0], m).unwrap()], anchors).unwrap();
        let factor = 1.0 + dt * dt * k / m;
        let mut e = sys.diagnostics().unwrap().total;
        assert!((e - energy(X0, V0, m, k)).abs() < 1e-15);
        for _ in 0..1000 {
            sys.step(&mut ForwardEuler, dt).unwrap();
            let next = sys.diagnostics().unwrap().total;
            assert!((next / e - factor).abs() < 1e-13, "ratio {} vs {factor}", next / e);
            e = next;
        }
        assert!(e > energy(X0, V0, m, k) * factor.powi(999));
    }
}

/// Damped, underdamped: stable exactly when dt < b / k. Per step the state's norm in the
/// eigenbasis scales by sqrt(1 - dt b/m + dt^2 k/m), so 0.95 b/k decays and 1.05 b/k grows.
fn stability_bound<S: Scalar>(steps: usize) {
    let (m, k, b) = (1.0, 4.0, 0.4); // b / k = 0.1
    for (ratio, stable) in [(0.95, true), (1.05, false), (0.8, true), (1.2, false)] {
        let dt = ratio * b / k;
        let (x, v) = run_oscillators::<S, _, 1, 1>(&mut ForwardEuler, (m, k, b), [[X0]], [[V0]], dt, steps).unwrap();
        let (e0, e1) = (energy(X0, V0, m, k), energy(x[0][0], v[0][0], m, k));
        if stable {
            assert!(e1 < 0.5 * e0, "{} dt {dt}: energy {e0} -> {e1} should decay", S::NAME);
        } else {
            assert!(e1 > 2.0 * e0, "{} dt {dt}: energy {e0} -> {e1} should grow", S::NAME);
        }
    }
}
per_scalar!(stability_bound { f64: f64 => 2000, f32: f32 => 2000, q16_16: I16F16 => 800 });

/// The same in 1, 2 and 3 dimensions and with many independent particles in one system: every
/// component is, to the bit, a lone 1D oscillator with the same initial state (the anchor is
/// isotropic, so the axes and particles decouple), and within `tolerance` of its analytic
/// solution: Forward Euler's truncation error over these initial states (amplitudes up to 3.7) is
/// at most 3.627e-2 (measured in f64), plus the scalar's rounding (Q16.16: 3e-3).
fn dims_and_many_particles<S: Scalar>(tolerance: f64) {
    fn check<S: Scalar, const N: usize, const D: usize>(tolerance: f64) {
        let (m, k, b) = (1.0, 4.0, 0.4);
        let dt = 2f64.powi(-8);
        let mut x0 = [[0.0; D]; N];
        let mut v0 = [[0.0; D]; N];
        for p in 0..N {
            for d in 0..D {
                x0[p][d] = 1.0 - 0.1 * (p * D + d) as f64;
                v0[p][d] = 0.05 * (p + 2 * d) as f64 - 0.3;
            }
        }
        let (x, v) = run_oscillators::<S, _, N, D>(&mut ForwardEuler, (m, k, b), x0, v0, dt, 256).unwrap();
        let osc = DampedOscillator::new(m, k, b).unwrap();
        for p in 0..N {
            for d in 0..D {
                let (lx, lv) =
                    run_oscillators::<S, _, 1, 1>(&mut ForwardEuler, (m, k, b), [[x0[p][d]]], [[v0[p][d]]], dt, 256)
                        .unwrap();
                assert_eq!((x[p][d].to_bits(), v[p][d].to_bits()), (lx[0][0].to_bits(), lv[0][0].to_bits()));
                let exact = osc.state_at(x0[p][d], v0[p][d], 1.0);
                let err = (x[p][d] - exact.position).abs().max((v[p][d] - exact.velocity).abs());
                assert!(err < tolerance, "{} N={N} D={D} particle {p} axis {d}: {err}", S::NAME);
            }
        }
    }
    check::<S, 1, 1>(tolerance);
    check::<S, 1, 2>(tolerance);
    check::<S, 1, 3>(tolerance);
    check::<S, 16, 1>(tolerance);
    check::<S, 16, 3>(tolerance);
}
per_scalar!(dims_and_many_particles {
    f64: f64 => 3.63e-2,
    f32: f32 => 3.63e-2 + 1e-5,
    q16_16: I16F16 => 3.63e-2 + 3e-3,
    q8_24: I8F24 => 3.63e-2 + 2e-5,
});

/// Sub-stepping: `advance(T, n)` is n steps of T / n.
#[test]
fn advance_is_substeps() {
    let anchors = [AnchorSpring::new(0, [0.0], 4.0, 0.4).unwrap()];
    let mut a = System::new([Particle::free([X0], [V0], 1.0).unwrap()], anchors).unwrap();
    let mut b = a.clone();
    a.advance(&mut ForwardEuler, 0.5, 8).unwrap();
    for _ in 0..8 {
        b.step(&mut ForwardEuler, 0.0625).unwrap();
    }
    assert_eq!(to_f64(a.position(0).unwrap()), to_f64(b.position(0).unwrap()));
    assert_eq!(a.velocity(0), b.velocity(0));
    let q = System::new([Particle::free([s::<I16F16>(X0)], [s(V0)], s(1.0)).unwrap()], ()).unwrap();
    let mut q2 = q.clone();
    q2.advance(&mut ForwardEuler, s(0.5), 8).unwrap();
    assert_eq!(q2.position(0), Some([s::<I16F16>(X0 + 0.5 * V0)]));
}
