//! The seed's lattice demo, latticeMeshElasticityTest2.

use crate::common::seed_lattice;
use fixed::types::I16F16;
use motes::{DynSystem, ForwardEuler, Particle, Scalar, Spring, System};

const N: usize = 41;
const DX: f64 = 0.025;
const LIFT: f64 = DX * 0.25 * 80.0;

/// 41 x 41 nodes, k = 1, b = 0.2, m = 1, frame 0.1 in 10 sub-steps, 400 frames: no error,
/// finite, boundary fixed, and the total energy falls towards that of the flat sheet.
///
/// Zero-rest-length springs store `k dx^2 / 2` each even in the flat sheet (the equilibrium,
/// `E_flat`, 2 * 40 * 41 springs); the 12 springs leaving the lifted block hold `k LIFT^2 / 2`
/// more. Forward Euler starts from rest, where it adds `dt^2 k^2 x^2 / 2` per step before
/// damping takes over, so the energy first rises slightly (measured: 0.09 % in frame 0) and
/// then decays; the test bounds the rise and requires the excess over `E_flat` to fall below
/// `final_excess` of its initial value (measured: floats 0.8 %, Q16.16 5.6 %). `energy_tol` is the scalar's rounding of the initial
/// energy: f32 sums 3280 terms (measured 1.0e-4), Q16.16 rounds each 3.1e-4 term to 2^-16
/// (measured 2.4e-2 low).
fn seed_demo_runs_and_loses_energy<S: Scalar>((energy_tol, final_excess): (f64, f64)) {
    let (particles, springs) = seed_lattice::<S>(N, DX, 1.0, 0.2, LIFT);
    let mut sys = DynSystem::new(&particles, springs).unwrap();
    let e0 = sys.diagnostics().unwrap().total.to_f64();
    let flat = 2.0 * 40.0 * 41.0 * 0.5 * DX * DX;
    let expected = flat + 12.0 * 0.5 * LIFT * LIFT;
    assert!((e0 - expected).abs() < energy_tol, "{}: {e0} vs {expected}", S::NAME);
    let mut peak = e0;
    for _ in 0..400 {
        sys.advance(&mut ForwardEuler, S::from_f64(0.1).unwrap(), 10).unwrap();
        assert!(sys.positions().iter().chain(sys.velocities()).flatten().all(|c| c.is_finite()));
        peak = peak.max(sys.diagnostics().unwrap().total.to_f64());
    }
    let last = sys.diagnostics().unwrap().total.to_f64();
    assert!(peak < e0 * 1.002, "{}: energy rose to {peak} from {e0}", S::NAME);
    let excess = (last - flat) / (e0 - flat);
    assert!(excess < final_excess, "{}: excess energy fell only to {excess} ({e0} -> {last})", S::NAME);
    println!("{}: E0 {e0} peak {peak} final {last} excess fraction {excess}", S::NAME);
    for (i, p) in particles.iter().enumerate().filter(|(_, p)| p.is_pinned()) {
        assert_eq!(sys.position(i), Some(p.position()));
    }
}
per_scalar!(seed_demo_runs_and_loses_energy {
    f32: f32 => (2e-4, 0.02),
    f64: f64 => (1e-12, 0.02),
    q16_16: I16F16 => (5e-2, 0.1),
});

/// The fixed-size System and the Vec-backed DynSystem run the same kernels: identical bits.
#[test]
fn fixed_and_dynamic_containers_agree_bitwise() {
    const M: usize = 9;
    let (particles, springs) = seed_lattice::<f32>(M, DX, 1.0, 0.2, LIFT);
    let array: [Particle<f32, 3>; M * M] = particles.clone().try_into().unwrap();
    let list: heapless::Vec<Spring<f32>, 160> = springs.iter().copied().collect();
    let mut fixed = System::new(array, list).unwrap();
    let mut dynamic = DynSystem::new(&particles, springs).unwrap();
    for _ in 0..500 {
        fixed.step(&mut ForwardEuler, 0.01).unwrap();
        dynamic.step(&mut ForwardEuler, 0.01).unwrap();
    }
    let bits = |v: &[[f32; 3]]| v.iter().flatten().map(|c| c.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(fixed.positions()), bits(dynamic.positions()));
    assert_eq!(bits(fixed.velocities()), bits(dynamic.velocities()));
    assert!(fixed.positions().iter().any(|p| p[2] != 0.0 && p[2] != LIFT as f32));
}
