//! Criterion benchmarks of issue 7: one sub-step of the seed's lattice (41^2, 201^2, 1001^2
//! nodes) with `GridSprings` and with a spring list, beside the naive Rust baseline; 10^4
//! anchored oscillators; every integrator on 41^2; f64 and Q16.16 beside f32.
//!
//! ```text
//! cargo bench --features std --bench lattice            # all
//! cargo bench --features std --bench lattice -- 41x41   # a filter
//! ```
//!
//! Throughput is set to the particle count, so criterion's `thrpt` is particles per second;
//! at the end the run prints ns per particle-sub-step of every benchmark and its ratio to the
//! naive baseline of the same size (read from criterion's own estimates).

use criterion::{BatchSize, BenchmarkId, Criterion, Throughput};
use fixed::types::I16F16;
use motes::{
    AnchorSpring, BackwardEuler, DynSystem, Force, ForwardEuler, GridSprings, Heun, ImplicitMidpoint, Integrator,
    Midpoint, Particle, Rk4, Scalar, SymplecticEuler, VelocityVerlet,
};
use motes_testkit::lattice::{B, DT, K, Naive, lattice_particles, lattice_springs, s};
use std::hint::black_box;
use std::time::Duration;

fn grid<S: Scalar>(c: usize) -> GridSprings<S> {
    GridSprings::new(c + 1, c + 1, s(K)).and_then(|g| g.with_damping(s(B))).unwrap()
}

/// Benchmarks one `integrator` sub-step of a system under `forces`.
fn bench_step<S: Scalar, F: Force<S, 3> + Clone, I: Integrator<S, 3>>(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    id: BenchmarkId,
    particles: &[Particle<S, 3>],
    forces: F,
    mut integrator: I,
    dt: f64,
) {
    let mut sys = DynSystem::new(particles, forces).unwrap();
    let dt = s::<S>(dt);
    // Every measured step starts from the same state, 50 steps into the motion: a system left
    // to run for the millions of steps criterion takes would settle and its velocities decay
    // into subnormal floats, which are much slower on x86 (and not what is measured here).
    for _ in 0..50 {
        sys.step(&mut integrator, dt).unwrap();
    }
    group.bench_function(id, |b| {
        b.iter_batched_ref(
            || sys.clone(),
            |sys| sys.step(&mut integrator, black_box(dt)).unwrap(),
            BatchSize::LargeInput,
        );
    });
}

/// The naive Rust baseline, from the same state as `bench_step`'s.
fn naive_baseline(group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>, cells: usize) {
    let mut naive = Naive::new(cells);
    for _ in 0..50 {
        naive.step();
    }
    group.bench_function(BenchmarkId::from_parameter("naive baseline"), |b| {
        b.iter_batched_ref(|| naive.clone(), Naive::step, BatchSize::LargeInput);
    });
}

fn sizes(c: &mut Criterion) {
    for cells in [40, 200, 1000] {
        let n = (cells + 1) * (cells + 1);
        let name = format!("lattice {0}x{0} forward-euler f32", cells + 1);
        let mut group = c.benchmark_group(&name);
        group.throughput(Throughput::Elements(n as u64));
        if cells >= 1000 {
            group.sample_size(10).measurement_time(Duration::from_secs(4));
        }
        let particles = lattice_particles::<f32>(cells);
        bench_step(
            &mut group,
            BenchmarkId::from_parameter("motes grid"),
            &particles,
            grid::<f32>(cells),
            ForwardEuler,
            DT,
        );
        let springs = lattice_springs::<f32>(cells);
        bench_step(&mut group, BenchmarkId::from_parameter("motes spring list"), &particles, springs, ForwardEuler, DT);
        naive_baseline(&mut group, cells);
        group.finish();
    }
}

fn oscillators(c: &mut Criterion) {
    let n = 10_000;
    let mut group = c.benchmark_group("oscillators 10000 forward-euler f32");
    group.throughput(Throughput::Elements(n as u64));
    let particles: Vec<_> = (0..n)
        .map(|i| Particle::free([1.0 + i as f32 * 1e-4, 0.5, -0.25], [0.0; 3], 1.0 + (i % 7) as f32).unwrap())
        .collect();
    let anchors: Vec<_> = (0..n).map(|i| AnchorSpring::new(i, [0.0; 3], 4.0, 0.4).unwrap()).collect();
    bench_step(&mut group, BenchmarkId::from_parameter("motes"), &particles, anchors, ForwardEuler, DT);
    // Baseline: the same update written naively.
    let x: Vec<[f32; 3]> = particles.iter().map(|p| p.position()).collect();
    let m: Vec<f32> = particles.iter().map(|p| p.mass().unwrap()).collect();
    let start = (x, vec![[0.0_f32; 3]; n], vec![[0.0_f32; 3]; n]);
    group.bench_function(BenchmarkId::from_parameter("naive baseline"), |b| {
        b.iter_batched_ref(
            || start.clone(),
            |(x, v, f)| {
                for i in 0..n {
                    for d in 0..3 {
                        f[i][d] = -4.0 * x[i][d] - 0.4 * v[i][d];
                    }
                }
                for i in 0..n {
                    for d in 0..3 {
                        x[i][d] += 0.01 * v[i][d];
                        v[i][d] += 0.01 / m[i] * f[i][d];
                    }
                }
            },
            BatchSize::LargeInput,
        );
    });
    group.finish();
}

fn integrators(c: &mut Criterion) {
    let cells = 40;
    let n = (cells + 1) * (cells + 1);
    let mut group = c.benchmark_group("lattice 41x41 integrators f32");
    group.throughput(Throughput::Elements(n as u64));
    let p = lattice_particles::<f32>(cells);
    let id = BenchmarkId::from_parameter;
    bench_step(&mut group, id("forward-euler"), &p, grid::<f32>(cells), ForwardEuler, DT);
    bench_step(&mut group, id("symplectic-euler"), &p, grid::<f32>(cells), SymplecticEuler, DT);
    bench_step(&mut group, id("velocity-verlet"), &p, grid::<f32>(cells), VelocityVerlet, DT);
    bench_step(&mut group, id("midpoint"), &p, grid::<f32>(cells), Midpoint, DT);
    bench_step(&mut group, id("heun"), &p, grid::<f32>(cells), Heun, DT);
    bench_step(&mut group, id("rk4"), &p, grid::<f32>(cells), Rk4, DT);
    bench_step(&mut group, id("backward-euler"), &p, grid::<f32>(cells), BackwardEuler::default(), DT);
    bench_step(&mut group, id("implicit-midpoint"), &p, grid::<f32>(cells), ImplicitMidpoint::default(), DT);
    naive_baseline(&mut group, cells);
    group.finish();
}

fn scalars(c: &mut Criterion) {
    let cells = 40;
    let n = (cells + 1) * (cells + 1);
    let mut group = c.benchmark_group("lattice 41x41 forward-euler scalars");
    group.throughput(Throughput::Elements(n as u64));
    let id = BenchmarkId::from_parameter;
    bench_step(&mut group, id("f32 grid"), &lattice_particles::<f32>(cells), grid::<f32>(cells), ForwardEuler, DT);
    bench_step(&mut group, id("f64 grid"), &lattice_particles::<f64>(cells), grid::<f64>(cells), ForwardEuler, DT);
    let q = lattice_particles::<I16F16>(cells);
    bench_step(&mut group, id("q16.16 grid"), &q, grid::<I16F16>(cells), ForwardEuler, DT);
    bench_step(
        &mut group,
        id("f32 spring list"),
        &lattice_particles::<f32>(cells),
        lattice_springs::<f32>(cells),
        ForwardEuler,
        DT,
    );
    bench_step(&mut group, id("q16.16 spring list"), &q, lattice_springs::<I16F16>(cells), ForwardEuler, DT);
    naive_baseline(&mut group, cells);
    group.finish();
}

/// Prints ns per particle-sub-step of every benchmark run and its ratio to the naive baseline
/// of its group, from criterion's `new/benchmark.json` and `new/estimates.json` files.
fn summary() {
    let root = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("../criterion");
    let read = |path: std::path::PathBuf| -> Option<serde_json::Value> {
        serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
    };
    // (group, benchmark, median ns per sub-step, particles)
    let mut rows: Vec<(String, String, f64, f64)> = Vec::new();
    for group in std::fs::read_dir(&root).into_iter().flatten().flatten() {
        for bench in std::fs::read_dir(group.path()).into_iter().flatten().flatten() {
            let (Some(meta), Some(est)) =
                (read(bench.path().join("new/benchmark.json")), read(bench.path().join("new/estimates.json")))
            else {
                continue;
            };
            let (Some(g), Some(ns)) = (meta["group_id"].as_str(), est["median"]["point_estimate"].as_f64()) else {
                continue;
            };
            let name = meta["value_str"].as_str().or(meta["function_id"].as_str()).unwrap_or("?");
            let n = meta["throughput"]["Elements"].as_f64().unwrap_or(1.0);
            rows.push((g.to_owned(), name.to_owned(), ns, n));
        }
    }
    rows.sort_by(|a, b| a.0.cmp(&b.0).then(a.2.total_cmp(&b.2)));
    println!("\n{:<40} {:<20} {:>14} {:>8}", "group", "benchmark", "ns/particle", "/naive");
    for (group, name, ns, n) in &rows {
        let baseline = rows.iter().find(|r| &r.0 == group && r.1 == "naive baseline").map(|r| r.2);
        let ratio = baseline.map_or_else(|| "-".to_owned(), |b| format!("{:.2}", ns / b));
        println!("{group:<40} {name:<20} {:>14.3} {ratio:>8}", ns / n);
    }
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    sizes(&mut c);
    oscillators(&mut c);
    integrators(&mut c);
    scalars(&mut c);
    c.final_summary();
    summary();
}
