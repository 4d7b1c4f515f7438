//! Forces: values against hand-computed vectors, composition, momentum and energy.

use crate::common::{s, to_f64};
use fixed::types::{I8F24, I16F16};
use motes::{
    AnchorSpring, Derivative, Drag, Force, ForwardEuler, Gravity, JacobianProduct, Particle, Scalar, Spring, State,
    System, ZeroLengthSpring,
};

/// Evaluates `force` at a two-particle 2D state, in `S`, returning f64 forces.
fn eval2<S: Scalar, F: Force<S, 2>>(force: &F, x: [[f64; 2]; 2], v: [[f64; 2]; 2], m: [f64; 2]) -> [[f64; 2]; 2] {
    let (x, v, m) = (x.map(|p| p.map(s::<S>)), v.map(|p| p.map(s::<S>)), m.map(s::<S>));
    let mut f = [[S::ZERO; 2]; 2];
    force.accumulate(&State { position: &x, velocity: &v, mass: &m }, &mut f).unwrap();
    f.map(to_f64)
}

/// Table of spring forces: (L, b, c, x_a, x_b, v_a, v_b, expected f_a), computed by hand.
fn spring_vectors<S: Scalar>(tol: f64) {
    type Row = (f64, f64, f64, [f64; 2], [f64; 2], [f64; 2], [f64; 2], [f64; 2]);
    let table: [Row; 6] = [
        // zero rest length: f_a = -k d
        (0.0, 0.0, 0.0, [1.0, 2.0], [0.0, 0.0], [0.0; 2], [0.0; 2], [-2.0, -4.0]),
        // rest length 1 along x, stretched to 3: -k (3 - 1) = -4
        (1.0, 0.0, 0.0, [3.0, 0.0], [0.0, 0.0], [0.0; 2], [0.0; 2], [-4.0, 0.0]),
        // 3-4-5 triangle, L = 2: -k (5 - 2) (3, 4) / 5 = (-3.6, -4.8)
        (2.0, 0.0, 0.0, [3.0, 4.0], [0.0, 0.0], [0.0; 2], [0.0; 2], [-3.6, -4.8]),
        // compressed: L = 4 at length 2 pushes apart: -k (2 - 4) (1, 0) = (4, 0)
        (4.0, 0.0, 0.0, [2.0, 0.0], [0.0, 0.0], [0.0; 2], [0.0; 2], [4.0, 0.0]),
        // isotropic damping only (d = 0 adds nothing for L = 0): -b (v_a - v_b)
        (0.0, 0.5, 0.0, [0.0, 0.0], [0.0, 0.0], [1.0, -2.0], [3.0, 0.0], [1.0, 1.0]),
        // axial damping, axis x, relative velocity (1, 1): only the x part, -c * 1
        (1.0, 0.0, 3.0, [1.0, 0.0], [0.0, 0.0], [1.0, 1.0], [0.0, 0.0], [-3.0, 0.0]),
    ];
    for (i, (l, b, c, xa, xb, va, vb, fa)) in table.into_iter().enumerate() {
        let spring = Spring::new(0, 1, s::<S>(2.0)).unwrap().with_rest_length(s(l)).unwrap();
        let spring = spring.with_damping(s(b)).unwrap().with_axial_damping(s(c)).unwrap();
        let f = eval2(&[spring], [xa, xb], [va, vb], [1.0, 1.0]);
        for d in 0..2 {
            assert!((f[0][d] - fa[d]).abs() <= tol, "{} case {i}: {:?} vs {fa:?}", S::NAME, f[0]);
            assert_eq!(f[1][d], -f[0][d], "{} case {i}: reaction", S::NAME);
        }
    }
}
// Q16.16 truncates 3.6 and 4.8 (via /5) to 2^-16; the sqrt is exact for 25.
per_scalar!(spring_vectors { f64: f64 => 1e-15, f32: f32 => 1e-6, q16_16: I16F16 => 2.0 / 65536.0, q8_24: I8F24 => 2.0 / 16_777_216.0 });

#[test]
fn coincident_particles_give_no_direction_dependent_force() {
    let spring = Spring::new(0, 1, 2.0).unwrap().with_rest_length(1.0).unwrap().with_axial_damping(1.0).unwrap();
    let f = eval2::<f64, _>(&[spring], [[1.0, 1.0], [1.0, 1.0]], [[1.0, 0.0], [0.0, 0.0]], [1.0, 1.0]);
    assert_eq!(f, [[0.0, 0.0], [0.0, 0.0]]);
}

#[test]
fn forces_compose_by_tuple() {
    let anchors = [AnchorSpring::new(1, [0.0, 1.0], 3.0, 0.5).unwrap()];
    let forces = (anchors, Gravity::new([0.0, -10.0]).unwrap(), Drag::new(0.25).unwrap(), ());
    let f = eval2::<f64, _>(&forces, [[0.0, 0.0], [2.0, 1.0]], [[4.0, 0.0], [0.0, 2.0]], [2.0, 0.0]);
    // particle 0: m g + drag; particle 1 (pinned, mass 0): anchor -3 (2, 0) - 0.5 (0, 2), drag
    assert_eq!(f, [[-1.0, -20.0], [-6.0, -1.0 - 0.5]]);
    let state = State { position: &[[0.0, 3.0], [2.0, 1.0]], velocity: &[[0.0; 2]; 2], mass: &[2.0, 0.0] };
    // gravity -m g . x = 60, anchor 3 * 4 / 2 = 6
    assert_eq!(forces.potential_energy(&state), Ok(66.0));
}

/// A free spring pair conserves momentum to rounding, and with damping loses energy.
fn spring_pair_momentum_and_energy<S: Scalar>(momentum_tol: f64) {
    let spring =
        Spring::new(0, 1, s::<S>(3.0)).unwrap().with_rest_length(s(0.5)).unwrap().with_damping(s(0.3)).unwrap();
    let particles = [
        Particle::free([s(0.0), s(0.0), s(0.0)], [s(0.5), s(-0.25), s(0.125)], s(2.0)).unwrap(),
        Particle::free([s(1.0), s(0.5), s(-0.25)], [s(-0.25), s(0.5), s(0.0)], s(1.0)).unwrap(),
    ];
    let mut sys = System::new(particles, [spring]).unwrap();
    let p0 = to_f64(sys.momentum().unwrap());
    let mut drift = 0.0_f64;
    let mut e = sys.diagnostics().unwrap().total.to_f64();
    let e0 = e;
    for _ in 0..2000 {
        sys.step(&mut ForwardEuler, s(1.0 / 512.0)).unwrap();
        let p = to_f64(sys.momentum().unwrap());
        for d in 0..3 {
            drift = drift.max((p[d] - p0[d]).abs());
            assert!((p[d] - p0[d]).abs() <= momentum_tol, "{} momentum {p:?} vs {p0:?}", S::NAME);
        }
        let now = sys.diagnostics().unwrap().total.to_f64();
        e = e.min(now);
    }
    let last = sys.diagnostics().unwrap().total.to_f64();
    assert!(last < 0.5 * e0, "{}: energy {e0} -> {last}", S::NAME);
    assert!(last <= e * 1.0001, "{}: energy rose at the end", S::NAME);
    println!("{} momentum drift {drift:e}", S::NAME);
}
// The forces are equal and opposite to the bit, but with unequal masses each velocity update
// rounds on its own, so momentum random-walks by rounding. Tolerances are ~4x the largest drift
// measured over the run: f64 3.3e-15, f32 2.4e-6, Q16.16 1.24e-3, Q8.24 3.9e-6.
per_scalar!(spring_pair_momentum_and_energy {
    f64: f64 => 1.5e-14,
    f32: f32 => 1e-5,
    q16_16: I16F16 => 5e-3,
    q8_24: I8F24 => 1.6e-5,
});

/// With equal masses, fixed-point momentum is conserved exactly: the spring's forces are exact
/// negatives and the round-half-even product is symmetric, so the velocity changes cancel.
fn equal_masses_conserve_fixed_point_momentum_exactly<S: Scalar>(steps: usize) {
    let spring =
        Spring::new(0, 1, s::<S>(3.0)).unwrap().with_rest_length(s(0.5)).unwrap().with_damping(s(0.3)).unwrap();
    let particles = [
        Particle::free([s(0.0), s(0.0)], [s(0.5), s(-0.25)], S::ONE).unwrap(),
        Particle::free([s(1.0), s(0.5)], [s(-0.25), s(0.5)], S::ONE).unwrap(),
    ];
    let mut sys = System::new(particles, [spring]).unwrap();
    let p0 = sys.momentum().unwrap();
    for _ in 0..steps {
        sys.step(&mut ForwardEuler, s(1.0 / 512.0)).unwrap();
        assert_eq!(sys.momentum().unwrap(), p0, "{}", S::NAME);
    }
}
per_scalar!(equal_masses_conserve_fixed_point_momentum_exactly { q16_16: I16F16 => 2000, q8_24: I8F24 => 2000 });

#[test]
fn pinned_particles_stay_and_can_be_moved() {
    let springs = [Spring::new(0, 1, 1.0).unwrap()];
    let particles = [Particle::pinned([0.0], [0.0]).unwrap(), Particle::free([1.0], [0.0], 1.0).unwrap()];
    let mut sys = System::new(particles, (springs, Gravity::new([-1.0]).unwrap())).unwrap();
    let mut held = 0.0;
    for i in 0..100 {
        sys.step(&mut ForwardEuler, 0.01).unwrap();
        assert_eq!(sys.position(0), Some([held]));
        assert_eq!(sys.velocity(0), Some([0.0]));
        // prescribed motion between steps, as the seed's demos do with their boundary
        if i == 50 {
            held = 0.5;
            sys.set_position(0, [held]).unwrap();
        }
    }
    assert_eq!(sys.position(0), Some([0.5]));
    assert!(sys.is_pinned(0) && !sys.is_pinned(1) && sys.mass(0).is_none() && sys.mass(1) == Some(1.0));
    // A pinned particle given a velocity moves kinematically.
    sys.set_velocity(0, [1.0]).unwrap();
    sys.step(&mut ForwardEuler, 0.25).unwrap();
    assert_eq!((sys.position(0), sys.velocity(0)), (Some([0.75]), Some([1.0])));
}

#[test]
fn anchors_move_for_prescribed_motion() {
    let mut sys =
        System::new([Particle::free([0.0_f64], [0.0], 1.0).unwrap()], [AnchorSpring::new(0, [0.0], 1.0, 0.0).unwrap()])
            .unwrap();
    sys.forces_mut()[0].set_anchor([2.0]).unwrap();
    sys.step(&mut ForwardEuler, 0.5).unwrap();
    assert_eq!(sys.velocity(0), Some([1.0]));
    assert!(sys.forces_mut()[0].set_anchor([f64::NAN]).is_err());
    assert_eq!(sys.forces()[0].anchor(), [2.0]);
}

#[test]
fn energy_split_by_force() {
    let springs = [Spring::new(0, 1, 2.0).unwrap()];
    let gravity = Gravity::new([0.0, -10.0]).unwrap();
    let particles =
        [Particle::free([0.0, 1.0], [1.0, 0.0], 1.0).unwrap(), Particle::free([0.0, 3.0], [0.0, 0.0], 3.0).unwrap()];
    let sys = System::new(particles, (springs, gravity)).unwrap();
    assert_eq!(sys.potential_energy_of(&sys.forces().0), Ok(4.0));
    assert_eq!(sys.potential_energy_of(&sys.forces().1), Ok(10.0 + 90.0));
    let d = sys.diagnostics().unwrap();
    assert_eq!((d.kinetic, d.potential, d.total, d.momentum), (0.5, 104.0, 104.5, [1.0, 0.0]));
}

/// A zero gravity and a zero drag add nothing: the forces keep their bits (a `-0` component
/// stays `-0`; the sum `-0 + m 0` would be `+0`), and a non-zero one adds `m g` and `-c v`.
fn zero_gravity_and_drag_leave_the_forces<S: Scalar + core::fmt::Debug>(_: ()) {
    let (x, v, m) = ([[s::<S>(1.0), s(2.0)]], [[s::<S>(0.5), s(-1.0)]], [s::<S>(2.0)]);
    let state = State { position: &x, velocity: &v, mass: &m };
    let start = [[s::<S>(-0.0), s(1.5)]];
    let mut f = start;
    (Gravity::new([S::ZERO; 2]).unwrap(), Drag::new(S::ZERO).unwrap()).accumulate(&state, &mut f).unwrap();
    assert_eq!(f.map(|p| p.map(|c| c.to_f64().to_bits())), start.map(|p| p.map(|c| c.to_f64().to_bits())));
    (Gravity::new([S::ZERO, s(-1.0)]).unwrap(), Drag::new(s(0.5)).unwrap()).accumulate(&state, &mut f).unwrap();
    assert_eq!(f.map(to_f64), [[-0.25, 1.5 - 2.0 + 0.5]]);
}
per_scalar!(zero_gravity_and_drag_leave_the_forces { f64: f64 => (), f32: f32 => (), q16_16: I16F16 => (), q8_24: I8F24 => () });

/// A random network's bits in `S`: 12 particles in 3D (two pinned), 30 springs between random
/// pairs with k in [0, 4) and b in [0, 1), positions and velocities in [-1, 1), from a fixed
/// linear congruential sequence.
fn random_network<S: Scalar>() -> (Vec<Particle<S, 3>>, Vec<Spring<S>>, Vec<ZeroLengthSpring<S>>) {
    let mut seed = 0x2545_f491_4f6c_dd1d_u64;
    let mut next = move || {
        seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let particles = (0..12)
        .map(|i| {
            let x = [(); 3].map(|()| s::<S>(2.0 * next() - 1.0));
            let v = [(); 3].map(|()| s::<S>(2.0 * next() - 1.0));
            if i < 2 { Particle::pinned(x, v) } else { Particle::free(x, v, s(0.5 + next())) }.unwrap()
        })
        .collect();
    let (mut springs, mut compact) = (Vec::new(), Vec::new());
    while springs.len() < 30 {
        let (a, b) = ((next() * 12.0) as u32, (next() * 12.0) as u32);
        if a == b {
            continue;
        }
        let (k, damping) = (s::<S>(4.0 * next()), s::<S>(next()));
        springs.push(Spring::new(a as usize, b as usize, k).unwrap().with_damping(damping).unwrap());
        compact.push(ZeroLengthSpring::new(a, b, k).unwrap().with_damping(damping).unwrap());
    }
    (particles, springs, compact)
}

/// A `ZeroLengthSpring` gives, bit for bit, what the equivalent `Spring` gives: forces,
/// energy, Jacobian products, advisor bounds and damping profile, and 200 Euler steps.
fn zero_length_springs_match_springs<S: Scalar + core::fmt::Debug>(_: ()) {
    let (particles, springs, compact) = random_network::<S>();
    let bits = |f: &[[S; 3]]| f.iter().map(|p| p.map(|c| c.to_f64().to_bits())).collect::<Vec<_>>();
    let mut general = motes::DynSystem::new(&particles, springs.clone()).unwrap();
    let mut zero = motes::DynSystem::new(&particles, compact.clone()).unwrap();
    let (x, v) = (general.positions().to_vec(), general.velocities().to_vec());
    let m: Vec<S> = (0..12).map(|i| general.mass(i).unwrap_or(S::ZERO)).collect();
    let state = State { position: &x, velocity: &v, mass: &m };
    let (mut f1, mut f2) = (vec![[S::ZERO; 3]; 12], vec![[S::ZERO; 3]; 12]);
    springs.accumulate(&state, &mut f1).unwrap();
    compact.accumulate(&state, &mut f2).unwrap();
    assert_eq!(bits(&f1), bits(&f2), "{} forces", S::NAME);
    assert!(f1.iter().flatten().any(|c| *c != S::ZERO));
    let energy = |e: S| e.to_f64().to_bits();
    assert_eq!(energy(springs.potential_energy(&state).unwrap()), energy(compact.potential_energy(&state).unwrap()));
    let (cx, cv) = (s::<S>(0.25), s::<S>(-0.5));
    let (mut j1, mut j2) = (vec![[S::ZERO; 3]; 12], vec![[S::ZERO; 3]; 12]);
    springs.jacobian_product(&state, JacobianProduct { cx, cv, w: &v, out: &mut j1 }).unwrap();
    compact.jacobian_product(&state, JacobianProduct { cx, cv, w: &v, out: &mut j2 }).unwrap();
    assert_eq!(bits(&j1), bits(&j2), "{} Jacobian products", S::NAME);
    for derivative in [Derivative::Position, Derivative::Velocity] {
        let (mut r1, mut r2) = (vec![S::ZERO; 12], vec![S::ZERO; 12]);
        springs.row_bounds(&state, derivative, &mut r1).unwrap();
        compact.row_bounds(&state, derivative, &mut r2).unwrap();
        assert_eq!(r1, r2, "{} {derivative:?} bounds", S::NAME);
    }
    assert_eq!(Force::<S, 3>::damping_profile(&springs), Force::<S, 3>::damping_profile(&compact));
    for _ in 0..200 {
        general.step(&mut ForwardEuler, s(1.0 / 256.0)).unwrap();
        zero.step(&mut ForwardEuler, s(1.0 / 256.0)).unwrap();
    }
    assert_eq!(bits(general.positions()), bits(zero.positions()), "{} positions", S::NAME);
    assert_eq!(bits(general.velocities()), bits(zero.velocities()), "{} velocities", S::NAME);
}
per_scalar!(zero_length_springs_match_springs { f64: f64 => (), f32: f32 => (), q16_16: I16F16 => (), q8_24: I8F24 => () });

#[test]
fn zero_length_springs_report_bad_input() {
    use motes::{ConfigError, Parameter, StepError};
    assert_eq!(ZeroLengthSpring::new(3, 3, 1.0_f32), Err(ConfigError::SelfSpring { particle: 3 }));
    let negative = ConfigError::InvalidParameter { parameter: Parameter::Stiffness, index: None };
    assert_eq!(ZeroLengthSpring::new(0, 1, -1.0_f32), Err(negative));
    assert!(ZeroLengthSpring::new(0, 1, 1.0_f32).unwrap().with_damping(f32::NAN).is_err());
    let particles = [Particle::free([0.0_f32], [0.0], 1.0).unwrap(); 2];
    let far = [ZeroLengthSpring::new(0, 5, 1.0).unwrap()];
    assert_eq!(System::new(particles, far).err(), Some(ConfigError::ParticleOutOfRange { particle: 5, len: 2 }));
    // Directly on buffers shorter than the indices: a typed error, nothing written.
    let (x, v, m) = ([[1.0_f32], [2.0]], [[0.0]; 2], [1.0; 2]);
    let state = State { position: &x, velocity: &v, mass: &m };
    let mut f = [[0.0]];
    let near = [ZeroLengthSpring::new(0, 1, 1.0).unwrap()];
    assert_eq!(near.accumulate(&state, &mut f), Err(StepError::ParticleOutOfRange { particle: 1 }));
    assert_eq!(f, [[0.0]]);
    // Q16.16 overflow of the offset is named by particle a, as a Spring names it.
    let (x, v) = ([[I16F16::MAX], [I16F16::MIN]], [[I16F16::ZERO]; 2]);
    let m = [I16F16::ONE; 2];
    let state = State { position: &x, velocity: &v, mass: &m };
    let mut f = [[I16F16::ZERO]; 2];
    let q = [ZeroLengthSpring::new(1, 0, I16F16::ONE).unwrap()];
    assert_eq!(q.accumulate(&state, &mut f), Err(StepError::Overflow { particle: Some(1) }));
}
