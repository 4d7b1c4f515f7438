//! Numerics: every scalar against the exact answer and against `f64`, with tolerances made of
//! the error model the README states (what each step rounds, and how it adds up), so that a
//! bias or a spurious failure fails a test, not only a panic.
//!
//! - Free fall: the exact velocity `g t` at several `dt`, for every explicit integrator; the
//!   error must stay inside the rounding model (a few units in the last place per step plus
//!   the stored inverse mass's relative error times `g t`), so it cannot grow as `dt` shrinks
//!   beyond that floor.
//! - A damped oscillator's period and decay rate over many periods, at several `dt`.
//! - Random nonlinear networks (seeds below): each scalar against `f64`, every integrator.
//! - The implicit solvers on the same networks: no fixed-point overflow where `f64` stays far
//!   inside the range.
//! - RK4 in Q8.24 under an acceleration near the top of its range.

use crate::common::s;
use fixed::types::{I8F24, I16F16};
use motes::{
    AnchorSpring, BackwardEuler, Drag, DynSystem, ForwardEuler, Gravity, Heun, ImplicitMidpoint, Integrator, Midpoint,
    Particle, Rk4, Scalar, SolverSettings, Spring, StepError, SymplecticEuler, VelocityVerlet,
};
use motes_testkit::rng::Xorshift;

/// The resolution of `S` at magnitude `x`: one unit in the last place.
fn ulp<S: Scalar>(x: f64) -> f64 {
    if S::IS_FIXED {
        S::EPSILON.to_f64()
    } else {
        // the spacing of the binade that holds x
        let e = x.abs().max(f64::MIN_POSITIVE).log2().floor();
        S::EPSILON.to_f64() * 2f64.powf(e)
    }
}

/// Free fall from rest for `T = 1` under `m g` (m = `mass`), `n = 1 / dt` steps: velocity in
/// `f64`, or the step error.
fn free_fall<S: Scalar, I: Integrator<S, 1> + Default>(mass: f64, g: f64, dt: f64) -> Result<f64, StepError> {
    let particles = [Particle::free([S::ZERO], [S::ZERO], s(mass)).unwrap()];
    let mut sys = DynSystem::new(&particles, Gravity::new([s::<S>(-g)]).unwrap()).unwrap();
    let mut integrator = I::default();
    let steps = (1.0 / dt).round() as usize;
    for _ in 0..steps {
        sys.step(&mut integrator, s(dt))?;
    }
    Ok(sys.velocity(0).unwrap()[0].to_f64())
}

/// The rounding model of the free fall's velocity after `steps` steps, for scalar `S`:
/// - the stored inverse mass `w` has relative error `|w m - 1|`, and the force `m g` (computed
///   by the gravity force, rounded once) its own: the acceleration `w (m g)` is off by their
///   sum plus one rounding, a relative error that acts on `g t` whatever `dt` is;
/// - every step rounds the velocity increment once (half a unit; RK4: four increments summed
///   and divided by six, at most one unit) and, in floats, the sum `v + increment` once more
///   (half a unit of `v`, `|v| <= g`): one unit in the last place per step bounds them all.
fn free_fall_bound<S: Scalar>(mass: f64, g: f64, steps: usize) -> f64 {
    let w = S::ONE.checked_div(s::<S>(mass)).unwrap().to_f64();
    let f = s::<S>(mass).checked_mul(s::<S>(g)).unwrap().to_f64();
    let acceleration = (w * mass - 1.0).abs() + (f - mass * g).abs() / (mass * g) + ulp::<S>(g) / g;
    g * acceleration + steps as f64 * ulp::<S>(g)
}

fn free_fall_has_no_bias<S: Scalar>((): ()) {
    fn each<S: Scalar, I: Integrator<S, 1> + Default>(name: &str) {
        for (mass, g) in [(3.0, 9.8125), (3.0, 9.81), (0.7, 1.7), (1.0, 9.81)] {
            let mut report = Vec::new();
            for e in [6, 8, 10] {
                let dt = 2f64.powi(-e);
                let v = free_fall::<S, I>(mass, g, dt).unwrap_or_else(|err| panic!("{name} {}: {err}", S::NAME));
                // every scheme here is exact on constant acceleration: all the error is rounding
                let error = (v + g).abs();
                let bound = free_fall_bound::<S>(mass, g, 1 << e);
                report.push(format!("dt 2^-{e}: error {error:.2e} (bound {bound:.2e})"));
                assert!(error <= bound, "{name} {} m {mass} g {g}: {report:?}", S::NAME);
                if (mass, g) == (3.0, 9.8125) && (e == 8 || e == 10) {
                    // the requirement: within 2e-3 relative
                    assert!(error / g < 2e-3, "{name} {}: {report:?}", S::NAME);
                }
            }
        }
    }
    each::<S, ForwardEuler>("forward-euler");
    each::<S, SymplecticEuler>("symplectic-euler");
    each::<S, Midpoint>("midpoint");
    each::<S, Heun>("heun");
    each::<S, VelocityVerlet>("velocity-verlet");
    each::<S, Rk4>("rk4");
}
per_scalar!(free_fall_has_no_bias { f32: f32 => (), f64: f64 => (), q16_16: I16F16 => (), q8_24: I8F24 => () });

/// The old coefficient `dt / m` rounded to Q16.16 is what the bound above rules out: its
/// relative error at `dt = 2^-10, m = 3` is 1.6 %, about 10 times the bound.
#[test]
fn the_bound_rules_out_a_rounded_step_coefficient() {
    let dt = 2f64.powi(-10);
    let coefficient = I16F16::from_f64(dt / 3.0).unwrap().to_f64();
    let biased = (coefficient * 3.0 - dt).abs() / dt * 9.8125;
    assert!(biased > 5.0 * free_fall_bound::<I16F16>(3.0, 9.8125, 1024), "{biased}");
}

/// RK4 runs wherever the state, its derivatives and the state's change fit: in Q8.24 (range
/// +-128) under accelerations of -21.5, -60 and -100 (its old sums of six derivatives
/// overflowed above 21.3), thrown up so that position and velocity stay inside +-100; and in
/// Q16.16 under -5000. Exact on constant acceleration: the error is rounding, at most one unit
/// in the last place per step (four rounded increments summed, then one rounded division).
#[test]
fn rk4_runs_near_the_top_of_the_range() {
    fn throw<S: Scalar>(g: f64, v0: f64, dt: f64, steps: usize) -> Result<(f64, f64), StepError> {
        let particles = [Particle::free([S::ZERO], [s(v0)], S::ONE).unwrap()];
        let mut sys = DynSystem::new(&particles, Gravity::new([s::<S>(g)]).unwrap()).unwrap();
        for _ in 0..steps {
            sys.step(&mut Rk4, s(dt))?;
        }
        Ok((sys.position(0).unwrap()[0].to_f64(), sys.velocity(0).unwrap()[0].to_f64()))
    }
    fn check<S: Scalar>(g: f64, v0: f64, dt: f64) {
        let steps = (2.0 * v0 / -g / dt) as usize;
        let (x, v) = throw::<S>(g, v0, dt, steps).unwrap_or_else(|e| panic!("{} g {g}: {e}", S::NAME));
        let t = steps as f64 * dt;
        let (exact_x, exact_v) = (v0 * t + g * t * t / 2.0, v0 + g * t);
        let bound = steps as f64 * S::EPSILON.to_f64();
        assert!((v - exact_v).abs() <= bound, "{} g {g}: v {v} vs {exact_v}", S::NAME);
        assert!((x - exact_x).abs() <= bound, "{} g {g}: x {x} vs {exact_x}", S::NAME);
    }
    check::<I8F24>(-21.5, 60.0, 1.0 / 64.0);
    check::<I8F24>(-60.0, 100.0, 1.0 / 64.0);
    check::<I8F24>(-100.0, 100.0, 1.0 / 256.0);
    check::<I16F16>(-5000.0, 10000.0, 1.0 / 1024.0);
}

/// A random nonlinear network: springs with rest lengths (stretched and compressed), isotropic
/// and axial damping, anchors, one or two pinned particles, masses 0.5-3, gravity and drag, in
/// 2D, from a seed. Built in `f64` and converted to each scalar, so that every scalar runs the
/// same network (the parameters are multiples of 2^-10, exact in every format here).
#[derive(Clone, Debug)]
struct Network {
    x: Vec<[f64; 2]>,
    v: Vec<[f64; 2]>,
    /// Mass, or 0 for pinned.
    m: Vec<f64>,
    /// (a, b, k, rest length, damping, axial damping)
    springs: Vec<(usize, usize, f64, f64, f64, f64)>,
    /// (particle, anchor point, k, b)
    anchors: Vec<(usize, [f64; 2], f64, f64)>,
    gravity: [f64; 2],
    drag: f64,
}

/// The tests' generator, on [0, 1) rounded to multiples of 2^-10.
struct Rng(Xorshift);

impl Rng {
    fn unit(&mut self) -> f64 {
        self.0.unit_1024()
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    fn index(&mut self, n: usize) -> usize {
        ((self.unit() * n as f64) as usize).min(n - 1)
    }
}

/// The committed seeds of the random networks.
const SEEDS: [u64; 6] = [0x9e37_79b9, 0x2545_f491, 0x6c8e_9cf5, 0x1b87_3593, 0xcc9e_2d51, 0x85eb_ca6b];

impl Network {
    fn random(seed: u64) -> Self {
        let mut rng = Rng(Xorshift(seed.wrapping_mul(0x2545_f491_4f6c_dd1d) | 1));
        for _ in 0..8 {
            rng.unit();
        }
        let n = 6 + rng.index(11); // 6..=16 particles
        let x: Vec<[f64; 2]> = (0..n).map(|_| [rng.range(-2.0, 2.0), rng.range(-2.0, 2.0)]).collect();
        let pinned = 1 + rng.index(2);
        // pinned particles at rest (a pinned particle keeps its velocity, and a constant
        // velocity makes every step round `x + dt v` the same way: see
        // `constant_velocity_drift_is_bounded`)
        let v: Vec<[f64; 2]> =
            (0..n).map(|i| if i < pinned { [0.0; 2] } else { [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)] }).collect();
        let m: Vec<f64> = (0..n).map(|i| if i < pinned { 0.0 } else { rng.range(0.5, 3.0) }).collect();
        let mut springs = Vec::new();
        for a in 0..n {
            // a chain through every particle plus one random extra spring each
            for b in [(a + 1) % n, rng.index(n)] {
                if a == b || springs.iter().any(|s: &(usize, usize, f64, f64, f64, f64)| (s.0, s.1) == (b, a)) {
                    continue;
                }
                let d = ((x[a][0] - x[b][0]).powi(2) + (x[a][1] - x[b][1]).powi(2)).sqrt();
                let rest = ((d * rng.range(0.7, 1.3)) * 1024.0).round() / 1024.0;
                springs.push((a, b, rng.range(5.0, 40.0), rest, rng.range(0.0, 0.5), rng.range(0.0, 1.0)));
            }
        }
        let anchors = (0..3)
            .map(|_| {
                let i = pinned + rng.index(n - pinned);
                (i, [rng.range(-2.0, 2.0), rng.range(-2.0, 2.0)], rng.range(1.0, 10.0), rng.range(0.0, 0.5))
            })
            .collect();
        Self { x, v, m, springs, anchors, gravity: [0.0, -9.8125], drag: rng.range(0.05, 0.2) }
    }

    /// The same network with every length scaled by `2^-e` (positions, velocities, rest
    /// lengths, anchor points, gravity; forces scale with them, times and masses do not): the
    /// same motion, scaled, for formats of a smaller range.
    fn scaled(&self, e: i32) -> Self {
        let c = 2f64.powi(-e);
        let mut out = self.clone();
        out.x.iter_mut().chain(out.v.iter_mut()).flatten().for_each(|q| *q *= c);
        out.springs.iter_mut().for_each(|sp| sp.3 *= c);
        out.anchors.iter_mut().for_each(|a| a.1 = a.1.map(|q| q * c));
        out.gravity = out.gravity.map(|g| g * c);
        out
    }
}

/// The forces of a network in scalar `S`.
type NetworkForces<S> = (Vec<Spring<S>>, Vec<AnchorSpring<S, 2>>, Gravity<S, 2>, Drag<S>);

fn build<S: Scalar>(net: &Network) -> DynSystem<S, NetworkForces<S>, 2> {
    let particles: Vec<Particle<S, 2>> = (0..net.x.len())
        .map(|i| {
            let (x, v) = (net.x[i].map(s::<S>), net.v[i].map(s::<S>));
            if net.m[i] == 0.0 { Particle::pinned(x, v) } else { Particle::free(x, v, s(net.m[i])) }.unwrap()
        })
        .collect();
    let springs = net
        .springs
        .iter()
        .map(|&(a, b, k, l, c, axial)| {
            Spring::new(a, b, s(k))
                .and_then(|sp| sp.with_rest_length(s(l)))
                .and_then(|sp| sp.with_damping(s(c)))
                .and_then(|sp| sp.with_axial_damping(s(axial)))
                .unwrap()
        })
        .collect();
    let anchors = net.anchors.iter().map(|&(i, p, k, b)| AnchorSpring::new(i, p.map(s), s(k), s(b)).unwrap()).collect();
    let forces = (springs, anchors, Gravity::new(net.gravity.map(s)).unwrap(), Drag::new(s(net.drag)).unwrap());
    DynSystem::new(&particles, forces).unwrap()
}

/// Runs a network for `T = 1` in steps of `dt`: positions in `f64`, the largest |x| and |v| seen,
/// or the error.
fn run_network<S: Scalar, I: Integrator<S, 2>>(
    net: &Network,
    integrator: &mut I,
    dt: f64,
) -> Result<(Vec<[f64; 2]>, f64), StepError> {
    let mut sys = build::<S>(net);
    let mut largest = 0.0_f64;
    for _ in 0..(1.0 / dt).round() as usize {
        sys.step(integrator, s(dt))?;
        for (x, v) in sys.positions().iter().zip(sys.velocities()) {
            for c in x.iter().chain(v) {
                largest = largest.max(c.to_f64().abs());
            }
        }
    }
    Ok((sys.positions().iter().map(|p| p.map(Scalar::to_f64)).collect(), largest))
}

/// Largest position difference between two runs.
fn deviation(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    a.iter().zip(b).flat_map(|(p, q)| p.iter().zip(q).map(|(x, y)| (x - y).abs())).fold(0.0, f64::max)
}

/// An integrator in every scalar (the implicit ones carry their scalar's settings).
trait Scheme {
    const NAME: &'static str;
    type For<S: Scalar>: Integrator<S, 2> + Resolved;
}

/// The scheme solved to its scalar's resolution: the implicit ones with `tolerance` zero (this
/// suite measures rounding; the default, stated tolerance of floats is checked against f64 in
/// cli/tests/cli.rs), the explicit ones as they are.
trait Resolved {
    fn resolved() -> Self;
}

macro_rules! resolved {
    (explicit: $($t:ty),+; implicit: $($i:ident),+) => {
        $(impl Resolved for $t {
            fn resolved() -> Self {
                Self::default()
            }
        })+
        $(impl<S: Scalar> Resolved for $i<S> {
            fn resolved() -> Self {
                $i::new(SolverSettings { tolerance: S::ZERO, ..SolverSettings::default() })
            }
        })+
    };
}
resolved!(explicit: ForwardEuler, SymplecticEuler, VelocityVerlet, Midpoint, Heun, Rk4; implicit: BackwardEuler, ImplicitMidpoint);

macro_rules! scheme {
    ($($marker:ident => $name:literal, $t:ty;)+) => {
        $(
            struct $marker;
            impl Scheme for $marker {
                const NAME: &'static str = $name;
                type For<S: Scalar> = $t;
            }
        )+
    };
}
scheme! {
    Fe => "forward-euler", ForwardEuler;
    Se => "symplectic-euler", SymplecticEuler;
    Vv => "velocity-verlet", VelocityVerlet;
    Mp => "midpoint", Midpoint;
    He => "heun", Heun;
    R4 => "rk4", Rk4;
    Be => "backward-euler", BackwardEuler<S>;
    Im => "implicit-midpoint", ImplicitMidpoint<S>;
}

/// The tolerance of scalar `S` against `f64` on the networks, made of the Q16.16 figure scaled
/// by the format's resolution at the networks' size:
/// - Q16.16: 3e-3. Each step rounds every increment to half a unit (2^-17) and the implicit
///   schemes stop Newton at the residual's rounding floor; over `T = 1` and up to 512 steps
///   these add up, partly cancelling, and the network's sensitivity amplifies them (measured
///   at most 1.5e-3, implicit midpoint; Forward Euler 3.0e-4);
/// - Q8.24 runs the network scaled by 2^-5 (its range is 128): 8 bits finer and 5 bits
///   smaller, the Q16.16 tolerance times 2^-8 (measured at most 4.6e-6);
/// - f32: 24 significant bits at |x| < 16, at most 2^-20 a unit, 16 times finer than Q16.16
///   (measured at most 6.4e-6).
fn tolerance<S: Scalar>() -> f64 {
    match S::NAME {
        "q16.16" => 3e-3,
        "q8.24" => 3e-3 / 256.0,
        "f32" => 3e-3 / 16.0,
        other => panic!("no tolerance for {other}"),
    }
}

/// Each scalar against `f64` on the committed random networks, every integrator, at
/// `dt = 2^-7, 2^-8, 2^-9`: the `f64` run stays within a hundredth of the fixed-point range
/// (checked), the scalar's run must succeed (no overflow, no failure to converge) and stay
/// within its tolerance. The implicit solvers' old overflows (25 of 54 Q16.16 runs of backward
/// Euler and implicit midpoint) are among these cases.
fn networks_agree_with_f64<S: Scalar>((): ()) {
    fn each<S: Scalar, I: Scheme>(worst: &mut Vec<String>) {
        let mut largest_dev = 0.0_f64;
        for &seed in &SEEDS {
            let net = Network::random(seed);
            let net = if S::NAME == "q8.24" { net.scaled(5) } else { net };
            for e in [7, 8, 9] {
                let dt = 2f64.powi(-e);
                let case = format!("{} {} seed {seed:#x} dt 2^-{e}", I::NAME, S::NAME);
                let (want, largest) = run_network::<f64, I::For<f64>>(&net, &mut Resolved::resolved(), dt)
                    .unwrap_or_else(|err| panic!("{case}: f64: {err}"));
                if S::IS_FIXED {
                    let range = S::from_f64(1e9).map_or(if S::NAME == "q8.24" { 128.0 } else { 32768.0 }, |_| f64::MAX);
                    assert!(largest < range / 100.0, "{case}: the f64 run reaches {largest}");
                }
                let (got, _) = run_network::<S, I::For<S>>(&net, &mut Resolved::resolved(), dt)
                    .unwrap_or_else(|err| panic!("{case}: {err}"));
                let dev = deviation(&got, &want);
                largest_dev = largest_dev.max(dev);
                assert!(dev <= tolerance::<S>(), "{case}: deviation {dev:.2e}");
            }
        }
        worst.push(format!("{} {}: {largest_dev:.2e}", I::NAME, S::NAME));
    }
    let mut worst = Vec::new();
    each::<S, Fe>(&mut worst);
    each::<S, Se>(&mut worst);
    each::<S, Vv>(&mut worst);
    each::<S, Mp>(&mut worst);
    each::<S, He>(&mut worst);
    each::<S, R4>(&mut worst);
    each::<S, Be>(&mut worst);
    each::<S, Im>(&mut worst);
    eprintln!("largest deviations from f64: {worst:#?}");
}
per_scalar!(networks_agree_with_f64 { f32: f32 => (), q16_16: I16F16 => (), q8_24: I8F24 => () });

/// The period and decay rate of a damped oscillator (m = 3, k = 12, b = 0.3: w0 = 2, 20
/// periods) measured from a run: mean period between the first and last upward zero crossings
/// (linear interpolation), decay rate from the log ratio of the first and last positive peaks
/// (the largest sample of each period).
fn period_and_decay<S: Scalar, I: Integrator<S, 1> + Default>(dt: f64) -> (f64, f64) {
    let (m, k, b) = (3.0, 12.0, 0.3);
    let particles = [Particle::free([s::<S>(1.0)], [S::ZERO], s(m)).unwrap()];
    let mut sys = DynSystem::new(&particles, [AnchorSpring::new(0, [S::ZERO], s(k), s(b)).unwrap()]).unwrap();
    let mut integrator = I::default();
    let steps = (20.0 * std::f64::consts::TAU / 2.0 / dt) as usize;
    let (mut crossings, mut peaks) = (Vec::new(), Vec::new());
    let (mut prev, mut best) = (1.0_f64, (0.0_f64, 0.0_f64));
    for i in 1..=steps {
        sys.step(&mut integrator, s(dt)).unwrap();
        let x = sys.position(0).unwrap()[0].to_f64();
        let t = i as f64 * dt;
        if prev < 0.0 && x >= 0.0 {
            crossings.push(t - dt * x / (x - prev));
            if best.1 > 0.0 {
                peaks.push(best);
            }
            best = (0.0, 0.0);
        }
        if x > best.1 {
            best = (t, x);
        }
        prev = x;
    }
    let period = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    let ((t0, a0), (t1, a1)) = (peaks[0], peaks[peaks.len() - 1]);
    (period, (a0 / a1).ln() / (t1 - t0))
}

/// The oscillator's period and decay rate over 20 periods, against the exact `2 pi / w_d` and
/// `b / 2m`, at `dt = 2^-6` and `2^-8`: for the second- and fourth-order schemes the errors must
/// not grow as `dt` shrinks beyond the rounding floor, and in every scalar both stay within
/// 2e-3 (the old Q16.16 bias shifted the effective time step by up to 1.6 %). The floor, from
/// the error model: after `n` steps a position carries about `sqrt(n) / 2` units of rounding;
/// on the last peak (amplitude `e^-3` of the first, 59 s later) that is a relative decay-rate
/// error of `sqrt(n) / 2 * unit / (0.05 * 59 * 0.05)`, about `7 sqrt(n) / 2` units.
fn oscillator_period_and_decay_have_no_bias<S: Scalar>((): ()) {
    fn each<S: Scalar, I: Integrator<S, 1> + Default>() {
        let (m, k, b) = (3.0_f64, 12.0_f64, 0.3_f64);
        let wd = (k / m - (b / (2.0 * m)).powi(2)).sqrt();
        let (period, decay) = (std::f64::consts::TAU / wd, b / (2.0 * m));
        let steps = 20.0 * std::f64::consts::TAU / 2.0 * 256.0;
        let floor = 7.0 * steps.sqrt() / 2.0 * S::EPSILON.to_f64();
        let errors: Vec<(f64, f64)> = [6, 8]
            .iter()
            .map(|&e| {
                let (p, d) = period_and_decay::<S, I>(2f64.powi(-e));
                (((p - period) / period).abs(), ((d - decay) / decay).abs())
            })
            .collect();
        for &(ep, ed) in &errors {
            assert!(ep < 2e-3 && ed < 2e-3, "{} {}: {errors:?}", I::NAME, S::NAME);
        }
        assert!(errors[1].0 <= errors[0].0 + floor, "{} {} period: {errors:?}", I::NAME, S::NAME);
        assert!(errors[1].1 <= errors[0].1 + floor, "{} {} decay: {errors:?}", I::NAME, S::NAME);
    }
    each::<S, Midpoint>();
    each::<S, Heun>();
    each::<S, Rk4>();
    each::<S, VelocityVerlet>();
}
per_scalar!(oscillator_period_and_decay_have_no_bias { f32: f32 => (), f64: f64 => (), q16_16: I16F16 => (), q8_24: I8F24 => () });
/// The symplectic schemes keep an undamped oscillator's energy over 20 periods (m = 3, k = 12)
/// in every scalar at `dt = 2^-6, 2^-8, 2^-10`, within 5e-3: symplectic Euler's bounded
/// oscillation is about `w dt / 2` (1.6e-2 at 2^-6, measured 2.8e-3), velocity Verlet's about
/// `(w dt)^2`, and Q16.16 rounding adds about 1e-3. (Velocity Verlet's `dt^2 / 2 a` term, when
/// rounded on its own, fell below one unit of Q16.16 at small `dt` and the energy drifted by
/// 13 %.)
fn symplectic_schemes_keep_energy<S: Scalar>((): ()) {
    fn energy<S: Scalar, I: Integrator<S, 1> + Default>(dt: f64) -> f64 {
        let particles = [Particle::free([s::<S>(1.0)], [S::ZERO], s(3.0)).unwrap()];
        let mut sys = DynSystem::new(&particles, [AnchorSpring::new(0, [S::ZERO], s(12.0), S::ZERO).unwrap()]).unwrap();
        let e0 = sys.diagnostics().unwrap().total.to_f64();
        let mut integrator = I::default();
        for _ in 0..(20.0 * std::f64::consts::PI / dt) as usize {
            sys.step(&mut integrator, s(dt)).unwrap();
        }
        sys.diagnostics().unwrap().total.to_f64() / e0
    }
    for e in [6, 10, 8] {
        let dt = 2f64.powi(-e);
        for (name, ratio) in [
            ("symplectic-euler", energy::<S, SymplecticEuler>(dt)),
            ("velocity-verlet", energy::<S, VelocityVerlet>(dt)),
        ] {
            assert!((ratio - 1.0).abs() < 5e-3, "{name} {} dt 2^-{e}: energy x{ratio}", S::NAME);
        }
    }
}
per_scalar!(symplectic_schemes_keep_energy { f32: f32 => (), f64: f64 => (), q16_16: I16F16 => (), q8_24: I8F24 => () });

/// Implicit midpoint in f64 converges at order 2 down to `dt = 2^-14` (relative error about
/// 1e-10 there): Newton iterates to the residual's rounding floor, so the solve adds no floor
/// of its own (stopping at a tolerance of 3.7e-11 per step, it was measured to flatten near
/// 1e-9). Error ratios over
/// each quartering of `dt` must stay above 12 (16 for an exact order 2).
#[test]
fn implicit_midpoint_has_no_accuracy_floor() {
    let (m, k, b) = (1.0, 4.0, 0.4);
    let exact = motes::DampedOscillator::new(m, k, b).unwrap().state_at(1.0, 0.0, 1.0).position;
    let errors: Vec<f64> = [8, 10, 12, 14]
        .iter()
        .map(|&e| {
            let dt = 2f64.powi(-e);
            let particles = [Particle::free([1.0], [0.0], m).unwrap()];
            let mut sys = DynSystem::new(&particles, [AnchorSpring::new(0, [0.0], k, b).unwrap()]).unwrap();
            let mut im = ImplicitMidpoint::default();
            for _ in 0..1 << e {
                sys.step(&mut im, dt).unwrap();
            }
            ((sys.position(0).unwrap()[0] - exact) / exact).abs()
        })
        .collect();
    for w in errors.windows(2) {
        assert!(w[0] / w[1] > 12.0, "{errors:?}");
    }
}
