//! Criterion benchmarks of the finite elements (issue 17): one force evaluation of every
//! triangle of a 40 x 40 cell sheet (3200 elements) for each model, in f32 and Q16.16, on the
//! deformed sheet of `../shared/bench/fem_eigen.cpp` (the same triangles, rest spacing, map
//! and material), whose checksum it prints beside its own.
//!
//! ```text
//! cargo bench --bench fem                 # all
//! cargo bench --bench fem -- corotated    # a filter
//! ```
//!
//! Throughput is set to the element count: criterion's `thrpt` is elements per second.

use criterion::{Criterion, Throughput};
use fixed::types::I16F16;
use motes::{FiniteElements, Force, Material, Model, Scalar, Simplex, State};
use std::hint::black_box;

/// fem_eigen.cpp's sheet in `S`: rest positions, deformed positions and the triangles.
fn sheet<S: Scalar>(c: u32) -> (Vec<[S; 2]>, Vec<Simplex<S, 2>>) {
    let (dx, r) = (0.025_f32, c + 1);
    let id = |i: u32, j: u32| i * r + j;
    let s = |x: f32| S::from_f64(f64::from(x)).unwrap();
    let mut rest = Vec::new();
    let mut x = Vec::new();
    for i in 0..r {
        for j in 0..r {
            let p = [dx * i as f32, dx * j as f32];
            rest.push(p.map(s));
            x.push([1.1 * p[0] + 0.05 * p[1], 0.02 * p[0] + 0.95 * p[1] + 0.01 * (20.0 * p[0]).sin()].map(s));
        }
    }
    let mut elements = Vec::new();
    for i in 0..c {
        for j in 0..c {
            for nodes in [[id(i, j), id(i + 1, j), id(i + 1, j + 1)], [id(i, j), id(i + 1, j + 1), id(i, j + 1)]] {
                elements.push(Simplex::new(&nodes, &rest).unwrap());
            }
        }
    }
    (x, elements)
}

/// fem_eigen.cpp's checksum of a force buffer.
fn checksum<S: Scalar>(f: &[[S; 2]]) -> f64 {
    f.iter().enumerate().map(|(p, f)| (p % 7 + 1) as f64 * (f[0].to_f64() + 2.0 * f[1].to_f64())).sum()
}

fn bench<S: Scalar>(c: &mut Criterion) {
    let (x, elements) = sheet::<S>(40);
    let (v, m) = (vec![[S::ZERO; 2]; x.len()], vec![S::ONE; x.len()]);
    let mut group = c.benchmark_group(format!("fem 40x40 {}", S::NAME));
    group.throughput(Throughput::Elements(elements.len() as u64));
    for (name, model) in
        [("linear", Model::Linear), ("stvk", Model::StVenantKirchhoff), ("corotated", Model::Corotated)]
    {
        let material = Material::new(model, S::ONE, S::from_f64(4.0).unwrap()).unwrap();
        let fem = FiniteElements::new(material, &elements[..]).unwrap();
        let state = State { position: &x, velocity: &v, mass: &m };
        let mut f = vec![[S::ZERO; 2]; x.len()];
        fem.accumulate(&state, &mut f).unwrap();
        println!("{} {name}: checksum {:.9}", S::NAME, checksum(&f));
        group.bench_function(name, |b| {
            b.iter(|| {
                f.fill([S::ZERO; 2]);
                fem.accumulate(black_box(&state), &mut f).unwrap();
                black_box(&f);
            });
        });
    }
    group.finish();
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    bench::<f32>(&mut c);
    bench::<I16F16>(&mut c);
    c.final_summary();
}
