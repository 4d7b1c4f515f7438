//! The benchmarks' lattice exactly as the C++ reference kernels (`../shared/bench/*.cpp`)
//! builds it, and the naive Rust baseline the issue asks for.

use motes::{Particle, Scalar, Spring};

/// Spacing, stiffness, relative damping, mass and time step of the C++ kernels.
pub const DX: f64 = 0.025;
pub const K: f64 = 1.0;
pub const B: f64 = 0.2;
pub const DT: f64 = 0.01;

pub fn s<S: Scalar>(x: f64) -> S {
    S::from_f64(x).expect("benchmark constant fits the scalar")
}

/// Initial position of node `(i, j)` of a lattice of `c` cells: the C++ programs' in-plane
/// pinch of the nine centre nodes (computed in f32 as they do).
pub fn node(c: usize, i: usize, j: usize) -> [f32; 3] {
    let pinch = i.abs_diff(c / 2) <= 1 && j.abs_diff(c / 2) <= 1;
    let sh = if pinch { 0.025_f32 * 0.1 * (2 * c) as f32 } else { 0.0 };
    [0.025_f32 * i as f32 + sh, 0.025_f32 * j as f32 + sh, 0.0]
}

/// `(c + 1)^2` particles, boundary pinned, unit mass.
pub fn lattice_particles<S: Scalar>(c: usize) -> Vec<Particle<S, 3>> {
    let r = c + 1;
    let mut out = Vec::with_capacity(r * r);
    for i in 0..r {
        for j in 0..r {
            let x = node(c, i, j).map(|v| s::<S>(f64::from(v)));
            let boundary = i == 0 || j == 0 || i == c || j == c;
            out.push(if boundary {
                Particle::pinned(x, [S::ZERO; 3]).unwrap()
            } else {
                Particle::free(x, [S::ZERO; 3], S::ONE).unwrap()
            });
        }
    }
    out
}

/// The same lattice's springs as an explicit list (row-major order of their first node).
pub fn lattice_springs<S: Scalar>(c: usize) -> Vec<Spring<S>> {
    let r = c + 1;
    let mut out = Vec::with_capacity(2 * r * c);
    for i in 0..r {
        for j in 0..r {
            let id = i * r + j;
            if i < c {
                out.push(Spring::new(id, id + r, s(K)).unwrap().with_damping(s(B)).unwrap());
            }
            if j < c {
                out.push(Spring::new(id, id + 1, s(K)).unwrap().with_damping(s(B)).unwrap());
            }
        }
    }
    out
}

/// The seed demo's loop written naively in Rust, as `lattice_ref.cpp` writes it: a `Vec` of
/// `[f32; 3]`, a per-node 4-neighbour stencil, then separate force, x and v passes.
#[derive(Clone)]
pub struct Naive {
    pub c: usize,
    pub x: Vec<[f32; 3]>,
    pub v: Vec<[f32; 3]>,
    pub f: Vec<[f32; 3]>,
}

impl Naive {
    pub fn new(c: usize) -> Self {
        let r = c + 1;
        let x = (0..r * r).map(|p| node(c, p / r, p % r)).collect();
        Self { c, x, v: vec![[0.0; 3]; r * r], f: vec![[0.0; 3]; r * r] }
    }

    pub fn step(&mut self) {
        let (c, r) = (self.c, self.c + 1);
        let (k, b, dt, m) = (K as f32, B as f32, DT as f32, 1.0_f32);
        for fi in &mut self.f {
            *fi = [0.0; 3];
        }
        for i in 1..c {
            for j in 1..c {
                let n = i * r + j;
                for q in [n + r, n - r, n + 1, n - 1] {
                    for d in 0..3 {
                        self.f[n][d] -= k * (self.x[n][d] - self.x[q][d]) + b * (self.v[n][d] - self.v[q][d]);
                    }
                }
            }
        }
        for p in 0..r * r {
            for d in 0..3 {
                self.x[p][d] += dt * self.v[p][d];
            }
        }
        for p in 0..r * r {
            for d in 0..3 {
                self.v[p][d] += (dt / m) * self.f[p][d];
            }
        }
    }
}

/// The C++ programs' checksum: `sum x + 2 y + 3 z` over all nodes, in f64.
pub fn checksum(x: impl IntoIterator<Item = [f64; 3]>) -> f64 {
    x.into_iter().map(|p| p[0] + 2.0 * p[1] + 3.0 * p[2]).sum()
}
