//! Criterion benchmarks of particle-particle collisions (issue 18): one response (broad phase
//! and resolution) of a uniform random cloud of 10^3 and 10^4 particles at the same density,
//! in 2D and 3D, f32 and Q16.16. Near-linear cost shows as the same time per particle at both
//! sizes.
//!
//! ```text
//! cargo bench --bench contact
//! cargo bench --bench contact -- 3D   # a filter
//! ```
//!
//! Throughput is set to the particle count: criterion's `thrpt` is particles per second.

use criterion::{BatchSize, Criterion, Throughput};
use fixed::types::I16F16;
use motes::{ParticleCollisions, Response, Scalar};
use std::hint::black_box;

/// `n` particles uniformly in a cube (square) holding `density` particles per unit volume
/// (area), random velocities in [-1, 1), unit masses; a fixed generator.
fn cloud<S: Scalar, const D: usize>(n: usize, density: f64) -> (Vec<[S; D]>, Vec<[S; D]>, Vec<S>) {
    let side = (n as f64 / density).powf(1.0 / D as f64);
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let mut next = move || {
        state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let s = |x: f64| S::from_f64(x).unwrap();
    let x = (0..n).map(|_| core::array::from_fn(|_| s(side * next()))).collect();
    let v = (0..n).map(|_| core::array::from_fn(|_| s(2.0 * next() - 1.0))).collect();
    (x, v, vec![S::ONE; n])
}

fn bench<S: Scalar, const D: usize>(c: &mut Criterion) {
    // Radius 0.02; a particle has about 1.5 others within reach (2 r) in 2D, 1 in 3D.
    let radius = 0.02;
    let density = if D == 2 { 1200.0 } else { 30_000.0 };
    let mut group = c.benchmark_group(format!("collisions {D}D {}", S::NAME));
    for n in [1_000, 10_000] {
        let (x, v, w) = cloud::<S, D>(n, density);
        let buckets = n.next_power_of_two();
        let mut collisions = ParticleCollisions::new(
            S::from_f64(radius).unwrap(),
            S::from_f64(0.5).unwrap(),
            S::ZERO,
            vec![0; n],
            vec![0; buckets],
        )
        .unwrap();
        group.throughput(Throughput::Elements(n as u64));
        group.bench_function(format!("{n}"), |b| {
            b.iter_batched_ref(
                || (x.clone(), v.clone()),
                |(xs, vs)| collisions.respond(black_box(&x), xs, vs, &w).unwrap(),
                BatchSize::LargeInput,
            );
        });
    }
    group.finish();
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    bench::<f32, 2>(&mut c);
    bench::<I16F16, 2>(&mut c);
    bench::<f32, 3>(&mut c);
    bench::<I16F16, 3>(&mut c);
    c.final_summary();
}
