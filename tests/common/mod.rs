//! Shared helpers of the integration tests.
#![allow(dead_code)]

use motes::{AnchorSpring, Integrator, Particle, Scalar, StepError, System};

/// `value` in scalar `S` (tests may panic on unrepresentable input).
pub fn s<S: Scalar>(value: f64) -> S {
    S::from_f64(value).unwrap_or_else(|| panic!("{value} does not fit {}", S::NAME))
}

/// Converts a vector to `f64`.
pub fn to_f64<S: Scalar, const D: usize>(v: [S; D]) -> [f64; D] {
    v.map(Scalar::to_f64)
}

/// Final positions and velocities of `N` particles in `D` dimensions, in f64.
pub type Trajectory<const N: usize, const D: usize> = ([[f64; D]; N], [[f64; D]; N]);

/// Runs `N` independent anchored oscillators (`m x'' = -k x - b x'` per axis, anchor at the
/// origin) for `steps` steps of `dt`, returning positions and velocities in `f64`.
pub fn run_oscillators<S: Scalar, I: Integrator<S, D>, const N: usize, const D: usize>(
    integrator: &mut I,
    (m, k, b): (f64, f64, f64),
    x0: [[f64; D]; N],
    v0: [[f64; D]; N],
    dt: f64,
    steps: usize,
) -> Result<Trajectory<N, D>, StepError> {
    let mut index = 0;
    let particles = x0.map(|x| {
        let p = Particle::free(x.map(s::<S>), v0[index].map(s::<S>), s(m)).unwrap();
        index += 1;
        p
    });
    let mut i = 0;
    let anchors: [AnchorSpring<S, D>; N] = [(); N].map(|()| {
        let a = AnchorSpring::new(i, [S::ZERO; D], s(k), s(b)).unwrap();
        i += 1;
        a
    });
    let mut sys = System::new(particles, anchors).unwrap();
    for _ in 0..steps {
        sys.step(integrator, s(dt))?;
    }
    let mut xs = [[0.0; D]; N];
    let mut vs = [[0.0; D]; N];
    for p in 0..N {
        xs[p] = to_f64(sys.position(p).unwrap());
        vs[p] = to_f64(sys.velocity(p).unwrap());
    }
    Ok((xs, vs))
}

/// Observed orders `log2(e(h) / e(h/2))` of a sequence of errors at halving steps.
pub fn observed_orders(errors: &[f64]) -> Vec<f64> {
    errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect()
}

/// The regimes used throughout: (name, (m, k, b)).
pub const REGIMES: [(&str, (f64, f64, f64)); 3] =
    [("underdamped", (1.0, 4.0, 0.4)), ("critical", (1.0, 4.0, 4.0)), ("overdamped", (1.0, 4.0, 10.0))];

/// Generates one `#[test]` per scalar type for a generic test body `fn body<S: Scalar>(arg)`.
#[macro_export]
macro_rules! per_scalar {
    ($body:ident { $($case:ident : $S:ty => $arg:expr),+ $(,)? }) => {
        mod $body {
            #[allow(unused_imports)]
            use super::*;
            $(
                #[test]
                fn $case() {
                    super::$body::<$S>($arg);
                }
            )+
        }
    };
}

/// The seed's lattice (latticeMeshElasticityTest2): `n x n` nodes at spacing `dx` in the
/// z = 0 plane, node id `i * n + j`, boundary pinned, zero-rest-length springs of stiffness `k`
/// and relative damping `b` to the 4 neighbours, the 3 x 3 centre block lifted by `lift` in z.
pub fn seed_lattice<S: Scalar>(
    n: usize,
    dx: f64,
    k: f64,
    b: f64,
    lift: f64,
) -> (Vec<Particle<S, 3>>, Vec<motes::Spring<S>>) {
    let mut particles = Vec::with_capacity(n * n);
    let c = n / 2;
    for i in 0..n {
        for j in 0..n {
            let z = if i.abs_diff(c) <= 1 && j.abs_diff(c) <= 1 { lift } else { 0.0 };
            let x = [s(i as f64 * dx), s(j as f64 * dx), s(z)];
            let boundary = i == 0 || j == 0 || i == n - 1 || j == n - 1;
            particles.push(
                if boundary { Particle::pinned(x, [S::ZERO; 3]) } else { Particle::free(x, [S::ZERO; 3], S::ONE) }
                    .unwrap(),
            );
        }
    }
    let mut springs = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let id = i * n + j;
            if i + 1 < n {
                springs.push(motes::Spring::new(id, id + n, s(k)).unwrap().with_damping(s(b)).unwrap());
            }
            if j + 1 < n {
                springs.push(motes::Spring::new(id, id + 1, s(k)).unwrap().with_damping(s(b)).unwrap());
            }
        }
    }
    (particles, springs)
}
