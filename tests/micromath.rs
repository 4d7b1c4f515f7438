//! The `micromath` feature's f32 square root, at its own tolerance.
#![cfg(feature = "micromath")]

mod common;

use motes::{ForwardEuler, Particle, Scalar, Spring, System};

/// Largest relative error of micromath's square root over a sweep of 10^5 values spanning
/// 2^-20 .. 2^20: the bit-halving approximation is exact at even powers of two and worst
/// in between (documented bound: 6.1 %; measured 6.066 %).
#[test]
fn sqrt_error_is_within_the_documented_bound() {
    let mut worst = 0.0_f64;
    for i in 0..100_000 {
        let x = 2f64.powf(-20.0 + 40.0 * f64::from(i) / 100_000.0) as f32;
        let approx = f64::from(x.checked_sqrt().unwrap());
        let exact = f64::from(x).sqrt();
        worst = worst.max((approx - exact).abs() / exact);
    }
    println!("micromath sqrt: worst relative error {worst:.5}");
    assert!(worst < 0.061, "{worst}");
    assert!(worst > 0.01, "{worst}: not the approximation?");
    assert_eq!(4.0_f32.checked_sqrt(), Some(2.0));
    assert_eq!((-1.0_f32).checked_sqrt(), None);
}

/// A spring with rest length (the only square root in the kernels) settles where the
/// approximate length equals the rest length: within the sqrt error (6.1 %) of the true rest
/// length, and exactly at the approximation's own equilibrium.
#[test]
fn rest_length_spring_settles_within_the_sqrt_error() {
    let spring = Spring::new(0, 1, 10.0_f32).unwrap().with_rest_length(1.5).unwrap().with_damping(0.5).unwrap();
    let particles =
        [Particle::free([0.0, 0.0], [0.0; 2], 1.0).unwrap(), Particle::free([2.5, 0.5], [0.0; 2], 1.0).unwrap()];
    let mut sys = System::new(particles, [spring]).unwrap();
    for _ in 0..20_000 {
        sys.step(&mut ForwardEuler, 0.001).unwrap();
    }
    let [a, b] = [sys.position(0).unwrap(), sys.position(1).unwrap()];
    let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
    let length = f64::from(dx.hypot(dy));
    assert!((length - 1.5).abs() < 1.5 * 0.061, "{length}");
    let approx = (dx * dx + dy * dy).checked_sqrt().unwrap();
    assert!((approx - 1.5).abs() < 1e-4, "{approx}");
    println!("settled length {length} (micromath length {approx})");
}
