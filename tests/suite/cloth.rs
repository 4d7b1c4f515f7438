//! The cloth builder: spring counts, rest lengths from the layout (a cloth starts at rest),
//! pinning, and in-place construction, for every scalar.

use crate::common::s;
use fixed::types::{I8F24, I16F16};
use motes::{Cloth, ConfigError, Force, ForwardEuler, Links, Pin, Scalar, Spring, State, System};

/// Counts by hand: a 4 x 3 cloth has 4*2 + 3*3 = 17 structural, 2*3*2 = 12 shear and
/// 4*1 + 3*2 = 10 bend springs; every written spring joins two distinct nodes whose distance
/// is its rest length (to the scalar's rounding), so the springs exert no force at rest.
fn cloth_starts_at_rest<S: Scalar>(tolerance: f64) {
    for (links, want) in [(Links::STRUCTURAL, 17), (Links::STRUCTURAL_SHEAR, 29), (Links::ALL, 39)] {
        assert_eq!(Cloth::<S>::spring_count(4, 3, links), want);
        let cloth = Cloth::new(4, 3, s::<S>(0.25), s(0.5)).unwrap().with_springs(s(10.0), s(0.5), links).unwrap();
        let mut springs = [Spring::placeholder(); 39];
        assert_eq!(cloth.write_springs(&mut springs).unwrap(), want);
        let particles: Vec<_> = (0..12).map(|i| cloth.particle(i).unwrap()).collect();
        let x: Vec<[S; 3]> = particles.iter().map(|p| p.position()).collect();
        let (v, m) = (vec![[S::ZERO; 3]; 12], vec![S::ONE; 12]);
        let mut f = vec![[S::ZERO; 3]; 12];
        springs[..want].accumulate(&State { position: &x, velocity: &v, mass: &m }, &mut f).unwrap();
        let largest = f.iter().flatten().map(|c| c.to_f64().abs()).fold(0.0, f64::max);
        assert!(largest <= tolerance, "{links:?}: force {largest} at rest");
        for spring in &springs[..want] {
            let (a, b) = spring.particles();
            let d: f64 = (0..3).map(|k| (x[a][k].to_f64() - x[b][k].to_f64()).powi(2)).sum::<f64>().sqrt();
            let rounding = S::EPSILON.to_f64().max(1e-6);
            assert!((d - spring.rest_length().to_f64()).abs() <= rounding, "{a}-{b}");
        }
        assert_eq!(
            cloth.write_springs(&mut springs[..want - 1]),
            Err(ConfigError::ParticleOutOfRange { particle: want, len: want - 1 })
        );
    }
    let cloth = Cloth::new(4, 3, s::<S>(0.25), s(0.5)).unwrap();
    let pinned =
        |pin| -> Vec<usize> { (0..12).filter(|&i| cloth.with_pinned(pin).particle(i).unwrap().is_pinned()).collect() };
    assert_eq!(pinned(Pin::None), Vec::<usize>::new());
    assert_eq!(pinned(Pin::TopRow), [0, 1, 2]);
    assert_eq!(pinned(Pin::TopCorners), [0, 2]);
    assert_eq!(pinned(Pin::Boundary), [0, 1, 2, 3, 5, 6, 8, 9, 10, 11]);
    assert_eq!(cloth.particle(12), Err(ConfigError::ParticleOutOfRange { particle: 12, len: 12 }));
    assert_eq!(cloth.particle(4).unwrap().position().map(S::to_f64), [0.25, -0.25, 0.0]);
}

#[test]
fn cloth_starts_at_rest_f64() {
    cloth_starts_at_rest::<f64>(1e-12);
}
#[test]
fn cloth_starts_at_rest_f32() {
    cloth_starts_at_rest::<f32>(1e-4);
}
#[test]
fn cloth_starts_at_rest_q16_16() {
    // the diagonal rest length h sqrt 2 rounds to 2^-16: a force of k * 2^-16 per spring
    cloth_starts_at_rest::<I16F16>(4.0 * 10.0 / 65_536.0);
}
#[test]
fn cloth_starts_at_rest_q8_24() {
    cloth_starts_at_rest::<I8F24>(4.0 * 10.0 / 16_777_216.0);
}

/// Built in place equals built by value, bit for bit, and steps the same.
#[test]
fn in_place_is_new() {
    type Forces = [Spring<I16F16>; 29];
    let cloth = Cloth::new(4, 3, I16F16::lit("0.25"), I16F16::lit("0.5"))
        .unwrap()
        .with_springs(I16F16::lit("10"), I16F16::lit("0.5"), Links::STRUCTURAL_SHEAR)
        .unwrap()
        .with_pinned(Pin::TopRow);
    let mut springs = [Spring::placeholder(); 29];
    cloth.write_springs(&mut springs).unwrap();
    let particles: [_; 12] = core::array::from_fn(|i| cloth.particle(i).unwrap());
    let mut by_value: System<I16F16, Forces, 12, 3> = System::new(particles, springs).unwrap();
    let mut in_place: Box<System<I16F16, Forces, 12, 3>> = Box::new(System::empty([Spring::placeholder(); 29]));
    assert_eq!(in_place.fill(|i| cloth.particle(i)), Err(ConfigError::SelfSpring { particle: 0 }));
    cloth.write_springs(in_place.forces_mut()).unwrap();
    in_place.fill(|i| cloth.particle(i)).unwrap();
    for _ in 0..50 {
        by_value.step(&mut ForwardEuler, I16F16::lit("0.01")).unwrap();
        in_place.step(&mut ForwardEuler, I16F16::lit("0.01")).unwrap();
    }
    assert_eq!(by_value.positions(), in_place.positions());
    assert_eq!(by_value.velocities(), in_place.velocities());
    // a failing fill (a particle's error) changes nothing
    let before = in_place.positions().to_vec();
    let bad = in_place.fill(|i| if i == 7 { Err(ConfigError::SelfSpring { particle: 7 }) } else { cloth.particle(i) });
    assert_eq!(bad, Err(ConfigError::SelfSpring { particle: 7 }));
    assert_eq!(in_place.positions(), &before[..]);
}
