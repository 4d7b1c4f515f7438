//! Contact with colliders: bounces, friction, resting contact and the penalty ground, against
//! their closed forms.

use crate::common::{s, to_f64};
use motes::fixed::types::{I8F24, I16F16};
use motes::{
    Collide, Collider, Gravity, Particle, PenaltyContact, ProjectionContact, Response, Scalar, Side, SymplecticEuler,
    System,
};

const G: f64 = 9.81;

/// A particle dropped from `h` onto the ground `y = 0` with restitution `e`, stepped with
/// symplectic Euler at `dt`: the heights of the apexes after each of the first `bounces`
/// bounces.
fn apexes<S: Scalar>(h: f64, e: f64, dt: f64, bounces: usize) -> Vec<f64> {
    let floor =
        ProjectionContact::new(Collider::plane([S::ZERO, S::ZERO], [S::ZERO, S::ONE]).unwrap(), s(e), S::ZERO).unwrap();
    let ball = Particle::free([S::ZERO, s(h)], [S::ZERO; 2], S::ONE).unwrap();
    let mut sys = System::new([ball], Gravity::new([S::ZERO, s(-G)]).unwrap()).unwrap().with_scratch::<3>();
    let mut integrator = Collide::new(SymplecticEuler, floor);
    let (mut out, mut rising, mut top) = (Vec::new(), false, 0.0);
    for _ in 0..2_000_000 {
        sys.step(&mut integrator, s(dt)).unwrap();
        let [_, y] = to_f64(sys.position(0).unwrap());
        let [_, vy] = to_f64(sys.velocity(0).unwrap());
        assert!(y >= 0.0, "below the floor: {y}");
        if vy > 0.0 {
            rising = true;
            top = y;
        } else if rising {
            rising = false;
            out.push(top.max(y));
            if out.len() == bounces {
                break;
            }
        }
    }
    out
}

/// The rebound apex after a drop from `h` with restitution `e` is `e^2 h`. The tolerance, 1 %,
/// is the issue's; what it covers: at the impact the particle is up to `v dt` inside the floor
/// (0.43 % of `h` at dt 2^-10 from h = 1) and symplectic Euler's energy error over the fall is
/// of order `g dt / v` (0.2 %).
fn drop_rebounds_to_e_squared_h<S: Scalar>(dt: f64) {
    for e in [0.5, 0.8] {
        let apex = apexes::<S>(1.0, e, dt, 1)[0];
        let expected = e * e;
        assert!((apex - expected).abs() <= 0.01 * expected, "{}: e {e}: apex {apex}, expected {expected}", S::NAME);
    }
}

per_scalar!(drop_rebounds_to_e_squared_h {
    f64: f64 => 1.0 / 1024.0,
    f32: f32 => 1.0 / 1024.0,
    q16_16: I16F16 => 1.0 / 1024.0,
    q8_24: I8F24 => 1.0 / 1024.0,
});

/// With `e = 1` the apex stays at `h` bounce after bounce: the penetration is mirrored, so the
/// only error is the integrator's (symplectic Euler keeps a modified energy within `g dt v`,
/// about 0.5 % of `h` here), not one that grows with the bounces. Ten bounces.
fn elastic_bounces_keep_their_height<S: Scalar>(tolerance: f64) {
    let tops = apexes::<S>(1.0, 1.0, 1.0 / 1024.0, 10);
    assert_eq!(tops.len(), 10);
    for (i, top) in tops.iter().enumerate() {
        assert!((top - 1.0).abs() <= tolerance, "{}: bounce {i}: apex {top}", S::NAME);
    }
}

per_scalar!(elastic_bounces_keep_their_height {
    f64: f64 => 5e-3,
    f32: f32 => 5e-3,
    q16_16: I16F16 => 5e-3,
    q8_24: I8F24 => 5e-3,
});

/// With `e = 0` the particle stops on the surface at the first contact: exactly on it and at
/// rest at the end of every later step, in every scalar (the ground is axis-aligned).
fn inelastic_drop_comes_to_rest<S: Scalar>((): ()) {
    let floor =
        ProjectionContact::new(Collider::plane([S::ZERO, s(-0.3)], [S::ZERO, S::ONE]).unwrap(), S::ZERO, s(0.5))
            .unwrap();
    let ball = Particle::free([S::ZERO, S::ONE], [S::ZERO; 2], S::ONE).unwrap();
    let mut sys = System::new([ball], Gravity::new([S::ZERO, s(-G)]).unwrap()).unwrap().with_scratch::<3>();
    let mut integrator = Collide::new(SymplecticEuler, floor);
    let ground = s::<S>(-0.3);
    let mut landed = None;
    for step in 0..4000 {
        sys.step(&mut integrator, s(1.0 / 1024.0)).unwrap();
        let [_, y] = sys.position(0).unwrap();
        assert!(y >= ground);
        if y == ground && landed.is_none() {
            landed = Some(step);
        }
        if landed.is_some() {
            assert_eq!((y, sys.velocity(0).unwrap()), (ground, [S::ZERO; 2]), "{}: step {step}", S::NAME);
        }
    }
    assert!(landed.is_some_and(|step| step < 1000), "{}: never landed", S::NAME);
}

per_scalar!(inelastic_drop_comes_to_rest { f64: f64 => (), f32: f32 => (), q16_16: I16F16 => (), q8_24: I8F24 => () });

/// Slides a particle from `v0` on the ground under gravity with friction `mu`; returns the
/// distance at which it stops and the steps it took.
fn slide<S: Scalar>(v0: f64, mu: f64, dt: f64, extra_steps: usize) -> (f64, usize) {
    let floor = ProjectionContact::new(Collider::plane([S::ZERO, S::ZERO], [S::ZERO, S::ONE]).unwrap(), S::ZERO, s(mu))
        .unwrap();
    let block = Particle::free([S::ZERO; 2], [s(v0), S::ZERO], S::ONE).unwrap();
    let mut sys = System::new([block], Gravity::new([S::ZERO, s(-G)]).unwrap()).unwrap().with_scratch::<3>();
    let mut integrator = Collide::new(SymplecticEuler, floor);
    let mut steps = 0;
    while sys.velocity(0).unwrap()[0] != S::ZERO {
        sys.step(&mut integrator, s(dt)).unwrap();
        steps += 1;
        assert!(steps < 1_000_000, "{}: never stopped", S::NAME);
    }
    let stop = sys.position(0).unwrap();
    for _ in 0..extra_steps {
        sys.step(&mut integrator, s(dt)).unwrap();
        assert_eq!(sys.position(0).unwrap(), stop, "{}: creeps after stopping", S::NAME);
        assert_eq!(sys.velocity(0).unwrap(), [S::ZERO; 2]);
    }
    (stop[0].to_f64(), steps)
}

/// Sliding from `v0` with friction `mu` stops at `v0^2 / (2 mu g)` within 2 % (the issue's
/// tolerance; the discrete sum of `v dt` exceeds the integral by `v0 dt / 2`, 0.1 % here) and
/// then stays: 10^4 more steps without moving by a bit.
fn sliding_stops_at_the_coulomb_distance<S: Scalar>(dt: f64) {
    for (v0, mu) in [(2.0, 0.4), (1.0, 0.1)] {
        let (distance, _) = slide::<S>(v0, mu, dt, 10_000);
        let expected = v0 * v0 / (2.0 * mu * G);
        assert!(
            (distance - expected).abs() <= 0.02 * expected,
            "{}: v0 {v0} mu {mu}: stopped at {distance}, expected {expected}",
            S::NAME
        );
    }
}

per_scalar!(sliding_stops_at_the_coulomb_distance {
    f64: f64 => 1.0 / 1024.0,
    f32: f32 => 1.0 / 1024.0,
    q16_16: I16F16 => 1.0 / 1024.0,
    q8_24: I8F24 => 1.0 / 1024.0,
});

/// A particle resting on a slope held by static friction (tan 26.6 degrees = 0.5 < mu = 0.6)
/// neither sinks nor creeps over 10^4 steps: the depth below the plane stays within the
/// rounding of one projection (a few units in the last place of the coordinates, `tolerance`),
/// and the particle stays where it landed to the same rounding.
fn resting_contact_holds_on_a_slope<S: Scalar>(tolerance: f64) {
    let normal = [s::<S>(-1.0), s(2.0)];
    let slope = Collider::plane([S::ZERO, s(-0.3)], normal).unwrap();
    let floor = ProjectionContact::new(slope, S::ZERO, s(0.6)).unwrap();
    let start = [s::<S>(0.25), s(-0.3 + 0.125)]; // on the plane: -0.3 + 0.25 / 2
    let mut sys =
        System::new([Particle::free(start, [S::ZERO; 2], S::ONE).unwrap()], Gravity::new([S::ZERO, s(-G)]).unwrap())
            .unwrap()
            .with_scratch::<3>();
    let mut integrator = Collide::new(SymplecticEuler, floor);
    let unit = [-1.0 / 5f64.sqrt(), 2.0 / 5f64.sqrt()];
    let height = |x: [f64; 2]| (x[0] - 0.0) * unit[0] + (x[1] + 0.3) * unit[1];
    let mut worst = (0.0_f64, 0.0_f64);
    for _ in 0..10_000 {
        sys.step(&mut integrator, s(1.0 / 1024.0)).unwrap();
        let x = to_f64(sys.position(0).unwrap());
        worst.0 = worst.0.max(-height(x));
        worst.1 = worst.1.max((x[0] - 0.25).abs().max((x[1] + 0.175).abs()));
    }
    assert!(worst.0 <= tolerance, "{}: sank {}", S::NAME, worst.0);
    assert!(worst.1 <= tolerance, "{}: crept {}", S::NAME, worst.1);
}

per_scalar!(resting_contact_holds_on_a_slope {
    f64: f64 => 1e-15,
    f32: f32 => 4.0 * f32::EPSILON as f64,
    q16_16: I16F16 => 4.0 / 65536.0,
    q8_24: I8F24 => 4.0 / 16_777_216.0,
});

/// On a flat ground a resting particle does not sink at all, in f32 and Q16.16.
fn resting_contact_does_not_sink<S: Scalar>((): ()) {
    let floor = ProjectionContact::new(Collider::plane([S::ZERO, s(-0.3)], [S::ZERO, S::ONE]).unwrap(), s(0.5), s(0.3))
        .unwrap();
    let ground = s::<S>(-0.3);
    let start = [S::ZERO, ground];
    let mut sys =
        System::new([Particle::free(start, [S::ZERO; 2], S::ONE).unwrap()], Gravity::new([S::ZERO, s(-G)]).unwrap())
            .unwrap()
            .with_scratch::<3>();
    let mut integrator = Collide::new(SymplecticEuler, floor);
    let mut highest = ground;
    for _ in 0..10_000 {
        sys.step(&mut integrator, s(1.0 / 1024.0)).unwrap();
        let [x, y] = sys.position(0).unwrap();
        assert!(y >= ground, "{}: sank to {y}", S::NAME);
        assert_eq!(x, S::ZERO);
        highest = if y > highest { y } else { highest };
    }
    // e = 0.5: each step it falls at most (1 + e) g dt^2 into the ground and rebounds by e of
    // that; the hops stay below 2 g dt^2 (measured: 1.5 g dt^2).
    let hop = highest.to_f64() - ground.to_f64();
    assert!(hop <= 2.0 * G / 1024.0 / 1024.0, "{}: hops {hop}", S::NAME);
}

per_scalar!(resting_contact_does_not_sink { f64: f64 => (), f32: f32 => (), q16_16: I16F16 => (), q8_24: I8F24 => () });

/// A penalty ground of stiffness k holds a resting particle of mass m at the depth `m g / k`
/// (the static balance; damping settles it). Symplectic Euler's fixed point is exact; the
/// tolerance is made of the rounding of `m g / k` (a few units `u` in the last place) and the
/// velocity dead band of a rounding scalar: a force below `u m / (2 dt)` changes no velocity,
/// which leaves the depth up to `u m / (2 dt k)` from the balance.
fn penalty_ground_settles_at_m_g_over_k<S: Scalar>((): ()) {
    let (m, k, b, dt) = (0.5, 20.0, 2.0, 1.0 / 256.0);
    let u = S::EPSILON.to_f64();
    let tolerance = 4.0 * u + u * m / (2.0 * dt * k);
    let ground = PenaltyContact::new(Collider::plane([S::ZERO, s(-0.3)], [S::ZERO, S::ONE]).unwrap(), s(k))
        .unwrap()
        .with_damping(s(b))
        .unwrap();
    let particle = Particle::free([S::ZERO, s(-0.3)], [S::ZERO; 2], s(m)).unwrap();
    let mut sys = System::new([particle], (ground, Gravity::new([S::ZERO, s(-G)]).unwrap())).unwrap();
    for _ in 0..20_000 {
        sys.step(&mut SymplecticEuler, s(dt)).unwrap();
    }
    let depth = -0.3 - sys.position(0).unwrap()[1].to_f64();
    let expected = m * G / k;
    assert!((depth - expected).abs() <= tolerance, "{}: depth {depth}, expected {expected}", S::NAME);
}

per_scalar!(penalty_ground_settles_at_m_g_over_k { f64: f64 => (), f32: f32 => (), q16_16: I16F16 => (), q8_24: I8F24 => () });

/// Every shape, in and out: after a response no listed particle is inside, in 2D and 3D, from
/// random positions and velocities (a deterministic generator; also the fuzz target's check).
#[test]
fn no_particle_ends_inside_a_collider() {
    fn check<const D: usize>(colliders: &[Collider<f64, D>], seed: u64) {
        let mut state = seed;
        let mut next = move || {
            state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) * 4.0 - 2.0
        };
        for collider in colliders {
            for e in [0.0, 0.5, 1.0] {
                for mu in [0.0, 0.3, 2.0] {
                    let mut response = ProjectionContact::new(*collider, e, mu).unwrap();
                    for _ in 0..200 {
                        let before: [[f64; D]; 8] = core::array::from_fn(|_| core::array::from_fn(|_| next()));
                        let mut x: [[f64; D]; 8] = core::array::from_fn(|_| core::array::from_fn(|_| next()));
                        let mut v: [[f64; D]; 8] = core::array::from_fn(|_| core::array::from_fn(|_| 3.0 * next()));
                        response.respond(&before, &mut x, &mut v, &[1.0; 8]).unwrap();
                        for p in x {
                            if let Some(c) = collider.contact(p).unwrap() {
                                assert!(c.depth <= 1e-15, "{collider:?} e {e} mu {mu}: {p:?} at depth {}", c.depth);
                            }
                        }
                    }
                }
            }
        }
    }
    let shapes2 = [
        Collider::plane([0.1, -0.2], [0.3, 1.0]).unwrap(),
        Collider::sphere([0.2, 0.1], 1.0, Side::Inside).unwrap(),
        Collider::sphere([0.2, 0.1], 0.7, Side::Outside).unwrap(),
        Collider::aabb([-1.0, -0.5], [1.0, 1.5], Side::Inside).unwrap(),
        Collider::aabb([-0.5, -0.5], [0.8, 0.3], Side::Outside).unwrap(),
        Collider::aabb([-0.5, -0.01], [0.8, 0.01], Side::Inside).unwrap(),
    ];
    check(&shapes2, 1);
    let shapes3 = [
        Collider::plane([0.0, 0.0, -0.3], [0.2, -0.1, 1.0]).unwrap(),
        Collider::sphere([0.0, 0.1, -0.1], 1.2, Side::Inside).unwrap(),
        Collider::sphere([0.0, 0.1, -0.1], 0.9, Side::Outside).unwrap(),
        Collider::aabb([-1.0, -1.0, -1.0], [1.0, 0.5, 1.0], Side::Inside).unwrap(),
        Collider::aabb([-0.4, -0.6, -0.2], [0.9, 0.5, 0.7], Side::Outside).unwrap(),
    ];
    check(&shapes3, 2);
}

/// A particle that arrives at a plane from far away (the fuzz target's find: f32, a plane
/// through `[2.56, 2.67]` of normal `[1, 0]`, a particle 2.4e8 beyond it after the step) is
/// put back onto the plane to the rounding of where it lands, not of where it was: along an
/// axis normal the surface point is exact, and whichever way it leaves, it is not inside.
#[test]
fn a_particle_from_far_away_lands_on_the_plane() {
    let plane = Collider::plane([2.56_f32, 2.67], [1.0, 0.0]).unwrap();
    let c = plane.contact([-2.4e8, 92_199.375]).unwrap().unwrap();
    assert_eq!(c.point, [2.56, 92_199.375]);
    for vx in [1.3e9_f32, -2.7e7] {
        let mut response = ProjectionContact::new(plane, 0.06, 0.85).unwrap();
        let (mut x, mut v) = ([[-2.4e8_f32, 92_199.375]], [[vx, -499_483.1]]);
        response.respond(&[[8_413_628.0, -3849.07]], &mut x, &mut v, &[1.0 / 2.46]).unwrap();
        assert!(x[0][0] >= 2.56, "left at {:?} (v_x {vx})", x[0]);
        assert!(plane.contact(x[0]).unwrap().is_none(), "inside at {:?} (v_x {vx})", x[0]);
    }
}

/// A 5 x 5 sheet of springs dropped flat onto a penalty ground (k = 20, the seed's
/// GroundCollision demos) and settled by backward Euler: every node rests at `m g / k` below
/// the ground. Flat, the springs carry no vertical load, so the balance is per node; the
/// tolerance, 1e-6 of the depth, is Newton's and CG's (tolerance 1e-10 of the residual), and
/// the sheet must have come to rest (speed below 1e-8).
#[test]
fn penalty_sheet_settles_at_m_g_over_k_per_node() {
    use motes::{BackwardEuler, Spring};
    let (n, dx, m, k) = (5, 0.1, 0.02, 20.0);
    let particles: Vec<Particle<f64, 3>> = (0..n * n)
        .map(|id| Particle::free([(id % n) as f64 * dx, (id / n) as f64 * dx, 0.1], [0.0; 3], m).unwrap())
        .collect();
    let mut springs = Vec::new();
    for id in 0..n * n {
        for other in [id + 1, id + n] {
            if other < n * n && (other == id + n || other % n != 0) {
                springs.push(
                    Spring::new(id, other, 50.0).unwrap().with_rest_length(dx).unwrap().with_damping(0.2).unwrap(),
                );
            }
        }
    }
    let ground = PenaltyContact::new(Collider::plane([0.0, 0.0, -0.3], [0.0, 0.0, 1.0]).unwrap(), k)
        .unwrap()
        .with_damping(0.05)
        .unwrap();
    let forces = (springs, ground, Gravity::new([0.0, 0.0, -G]).unwrap());
    let mut sys = motes::DynSystem::new(&particles, forces).unwrap();
    let mut integrator = BackwardEuler::default();
    for _ in 0..4000 {
        sys.step(&mut integrator, 1.0 / 100.0).unwrap();
    }
    let expected = m * G / k;
    for (i, (x, v)) in sys.positions().iter().zip(sys.velocities()).enumerate() {
        let depth = -0.3 - x[2];
        assert!((depth - expected).abs() <= 1e-6 * expected, "node {i}: depth {depth}, expected {expected}");
        assert!(v.iter().all(|c| c.abs() < 1e-8), "node {i} still moves: {v:?}");
    }
}

/// The wrapper works with every integrator, on both storages, with identical bits: a ball
/// thrown into a box that keeps it inside, stepped by each scheme through `System` (steps in
/// place on a copy) and `DynSystem` (steps into its second state).
#[test]
fn collide_gives_the_same_bits_on_both_storages() {
    use motes::{BackwardEuler, ForwardEuler, Heun, Integrator, Midpoint, Rk4, VelocityVerlet};
    fn run<I: Integrator<f64, 2> + Copy>(scheme: I) {
        let room = Collider::aabb([-1.0, 0.0], [1.0, 1.0], Side::Inside).unwrap();
        let walls = ProjectionContact::new(room, 0.7, 0.2).unwrap();
        let balls = [
            Particle::free([0.0, 0.5], [3.0, 1.0], 1.0).unwrap(),
            Particle::free([0.5, 0.2], [-2.0, 4.0], 2.0).unwrap(),
        ];
        let gravity = Gravity::new([0.0, -G]).unwrap();
        let mut fixed = System::new(balls, gravity).unwrap().with_scratch::<8>();
        let mut dynamic = motes::DynSystem::new(&balls, gravity).unwrap();
        let (mut a, mut b) = (Collide::new(scheme, walls), Collide::new(scheme, walls));
        for _ in 0..2000 {
            fixed.step(&mut a, 1.0 / 512.0).unwrap();
            dynamic.step(&mut b, 1.0 / 512.0).unwrap();
            assert_eq!(fixed.positions(), dynamic.positions(), "{}", I::NAME);
            assert_eq!(fixed.velocities(), dynamic.velocities(), "{}", I::NAME);
            for x in fixed.positions() {
                assert!(room.contact(*x).unwrap().is_none(), "{}: {x:?} outside the room", I::NAME);
            }
        }
    }
    run(ForwardEuler);
    run(SymplecticEuler);
    run(Heun);
    run(Midpoint);
    run(Rk4);
    run(VelocityVerlet);
    run(BackwardEuler::default());
}

/// A response that fails (a listed particle the system does not have) fails the step and
/// leaves the state as it was, on both storages.
#[test]
fn a_failed_contact_step_changes_nothing() {
    let floor = ProjectionContact::new(Collider::plane([0.0], [1.0]).unwrap(), 0.5, 0.0).unwrap().only([0_u32, 7]);
    let balls = [Particle::free([-0.5], [-1.0], 1.0).unwrap()];
    let mut fixed = System::new(balls, Gravity::new([-G]).unwrap()).unwrap().with_scratch::<3>();
    let mut dynamic = motes::DynSystem::new(&balls, Gravity::new([-G]).unwrap()).unwrap();
    let mut integrator = Collide::new(SymplecticEuler, floor);
    let error = motes::StepError::ParticleOutOfRange { particle: 7 };
    assert_eq!(fixed.step(&mut integrator, 0.01), Err(error));
    assert_eq!(dynamic.step(&mut integrator, 0.01), Err(error));
    assert_eq!((fixed.positions(), fixed.velocities()), (&[[-0.5]][..], &[[-1.0]][..]));
    assert_eq!((dynamic.positions(), dynamic.velocities()), (&[[-0.5]][..], &[[-1.0]][..]));
}

/// Bad contact parameters are typed errors with a message.
#[test]
fn bad_contact_parameters_are_rejected() {
    use motes::{ConfigError, Parameter};
    let invalid = |parameter| ConfigError::InvalidParameter { parameter, index: None };
    assert_eq!(Collider::plane([0.0, 0.0], [0.0, 0.0]), Err(invalid(Parameter::Normal)));
    assert_eq!(Collider::plane([f64::NAN, 0.0], [0.0, 1.0]), Err(invalid(Parameter::ColliderPoint)));
    assert_eq!(Collider::sphere([0.0; 3], -1.0, Side::Inside), Err(invalid(Parameter::Radius)));
    assert_eq!(Collider::aabb([0.0, 1.0], [1.0, 0.0], Side::Inside), Err(invalid(Parameter::BoxCorners)));
    let floor = Collider::plane([0.0_f32], [1.0]).unwrap();
    assert_eq!(ProjectionContact::new(floor, 1.5, 0.0), Err(invalid(Parameter::Restitution)));
    assert_eq!(ProjectionContact::new(floor, 0.5, -1.0), Err(invalid(Parameter::Friction)));
    assert_eq!(PenaltyContact::new(floor, -1.0), Err(invalid(Parameter::Stiffness)));
    let listed = PenaltyContact::new(floor, 1.0).unwrap().only([0_u32, 9]);
    let balls = [Particle::free([0.0], [0.0], 1.0).unwrap(); 2];
    let err = System::new(balls, listed).unwrap_err();
    assert_eq!(err, ConfigError::ParticleOutOfRange { particle: 9, len: 2 });
    assert_eq!(invalid(Parameter::Restitution).to_string(), "restitution must be between 0 and 1");
    assert_eq!(
        invalid(Parameter::BoxCorners).to_string(),
        "box corners must be finite, the minimum at most the maximum in every coordinate"
    );
    // A normal of one unit in the last place is normalised in f64: still a valid plane.
    let tiny = motes::fixed::types::I16F16::from_bits(1);
    assert!(Collider::plane([tiny; 2], [tiny, tiny]).is_ok());
}

/// Two particles colliding head on: momentum is conserved (exactly in fixed point for equal
/// masses, whose impulses are equal and opposite bit for bit; to a few units in the last place
/// in floats and for unequal masses) and the relative speed is reversed and scaled by `e`
/// (within the rounding of `(1 + e) u / (w_i + w_j)`).
fn head_on_collisions_conserve_momentum<S: Scalar>(ulps: f64) {
    use motes::ParticleCollisions;
    let u = S::EPSILON.to_f64();
    for (e, (ma, mb)) in [(0.0, (1.0, 1.0)), (0.5, (1.0, 1.0)), (1.0, (1.0, 1.0)), (0.5, (1.0, 4.0)), (0.8, (2.0, 0.5))]
    {
        let collisions = ParticleCollisions::new(s::<S>(0.125), s(e), S::ZERO, [0_u64; 2], [0_u32; 16]).unwrap();
        let pair = [
            Particle::free([s(-0.5), S::ZERO], [s(1.5), S::ZERO], s(ma)).unwrap(),
            Particle::free([s(0.5), S::ZERO], [s(-1.0), S::ZERO], s(mb)).unwrap(),
        ];
        let mut sys = System::new(pair, ()).unwrap().with_scratch::<3>();
        let before = to_f64(sys.momentum().unwrap());
        let mut integrator = Collide::new(SymplecticEuler, collisions);
        for _ in 0..256 {
            sys.step(&mut integrator, s(1.0 / 256.0)).unwrap();
        }
        let after = to_f64(sys.momentum().unwrap());
        let [va, vb] = [to_f64(sys.velocity(0).unwrap()), to_f64(sys.velocity(1).unwrap())];
        let tolerance = if S::IS_FIXED && ma == mb { 0.0 } else { ulps * u * 4.0 };
        assert!((after[0] - before[0]).abs() <= tolerance, "{}: e {e}: momentum {before:?} -> {after:?}", S::NAME);
        assert_eq!(after[1], 0.0);
        let relative = vb[0] - va[0];
        assert!((relative - e * 2.5).abs() <= ulps * u * 4.0, "{}: e {e}: relative speed after {relative}", S::NAME);
        let gap = to_f64(sys.position(1).unwrap())[0] - to_f64(sys.position(0).unwrap())[0];
        assert!(gap >= 0.25 - ulps * u, "{}: e {e}: they overlap ({gap})", S::NAME);
    }
}

per_scalar!(head_on_collisions_conserve_momentum {
    f64: f64 => 4.0,
    f32: f32 => 4.0,
    q16_16: I16F16 => 4.0,
    q8_24: I8F24 => 4.0,
});

/// Random dense states in 2D and 3D.
fn cloud<const D: usize>(n: usize, side: f64, seed: u64) -> (Vec<[f64; D]>, Vec<[f64; D]>, Vec<f64>) {
    let mut state = seed;
    let mut next = move || {
        state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let x = (0..n).map(|_| core::array::from_fn(|_| side * (next() - 0.5))).collect();
    let v = (0..n).map(|_| core::array::from_fn(|_| 2.0 * next() - 1.0)).collect();
    let w = (0..n).map(|i| if i % 17 == 0 { 0.0 } else { 0.5 + next() }).collect();
    (x, v, w)
}

/// The broad phase only finds candidates: the pairs resolved, and their order, do not depend
/// on the hash table. One bucket (every particle a candidate of every other), a prime number
/// of them and many: the same bits, for a dense cloud (many chains of overlaps) in 2D and 3D.
#[test]
fn collisions_do_not_depend_on_the_bucket_count() {
    use motes::ParticleCollisions;
    fn check<const D: usize>(side: f64) {
        let (x0, v0, w) = cloud::<D>(600, side, 7);
        let mut results = Vec::new();
        for buckets in [1, 7, 4096] {
            let mut collisions =
                ParticleCollisions::new(0.05, 0.4, 0.3, vec![0_u64; 600], vec![0_u32; buckets]).unwrap();
            let (mut x, mut v) = (x0.clone(), v0.clone());
            collisions.respond(&x0, &mut x, &mut v, &w).unwrap();
            results.push((x, v));
        }
        assert_ne!(results[0].0, x0, "nothing collided");
        assert_eq!(results[0], results[1]);
        assert_eq!(results[0], results[2]);
    }
    check::<2>(1.5);
    check::<3>(0.6);
}

/// Pairs far from any other (a sparse cloud) all end exactly `2 r` apart or more, each found
/// by the broad phase: compared with every pair by brute force.
#[test]
fn isolated_overlapping_pairs_are_all_separated() {
    use motes::ParticleCollisions;
    let (x0, v0, w) = cloud::<3>(2000, 10.0, 11);
    let r = 0.1;
    let distance =
        |a: &[f64; 3], b: &[f64; 3]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
    let near = |i: usize, reach: f64| (0..x0.len()).filter(|&k| k != i && distance(&x0[i], &x0[k]) < reach).count();
    let mut overlapping = Vec::new();
    for i in 0..x0.len() {
        for j in i + 1..x0.len() {
            let close = distance(&x0[i], &x0[j]) < 2.0 * r && w[i] + w[j] > 0.0;
            if close && near(i, 6.0 * r) == 1 && near(j, 6.0 * r) == 1 {
                overlapping.push((i, j));
            }
        }
    }
    let mut collisions = ParticleCollisions::new(r, 0.5, 0.0, vec![0_u64; 2000], vec![0_u32; 2048]).unwrap();
    let (mut x, mut v) = (x0.clone(), v0.clone());
    collisions.respond(&x0, &mut x, &mut v, &w).unwrap();
    assert!(overlapping.len() >= 10, "only {} pairs", overlapping.len());
    let moved = (0..x0.len()).filter(|&i| x[i] != x0[i]).count();
    assert!(moved >= overlapping.len(), "{moved} particles moved for {} pairs", overlapping.len());
    for (i, j) in overlapping {
        assert!(distance(&x[i], &x[j]) >= 2.0 * r - 1e-12, "pair ({i}, {j}) still overlaps");
    }
}

/// A broad phase too small for the system is a typed error, and the step changes nothing.
#[test]
fn a_short_broad_phase_is_a_typed_error() {
    use motes::{ParticleCollisions, StepError};
    let collisions = ParticleCollisions::new(0.1_f32, 0.5, 0.0, [0_u64; 2], [0_u32; 4]).unwrap();
    let balls = [Particle::free([0.0], [1.0], 1.0).unwrap(); 3];
    let mut sys = System::new(balls, ()).unwrap().with_scratch::<3>();
    let mut integrator = Collide::new(SymplecticEuler, collisions);
    let error = StepError::CapacityExceeded { needed: 3, capacity: 2 };
    assert_eq!(sys.step(&mut integrator, 0.1), Err(error));
    assert_eq!(sys.positions(), &[[0.0]; 3]);
    assert_eq!(error.to_string(), "a buffer of 2 entries must hold 3 (give the broad phase a longer one)");
    assert!(ParticleCollisions::new(0.1_f32, 0.5, 0.0, [0_u64; 2], [0_u32; 0]).is_err());
    assert!(ParticleCollisions::new(0.0_f32, 0.5, 0.0, [0_u64; 2], [0_u32; 1]).is_err());
}
