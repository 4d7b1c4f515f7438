//! The `[lattice]` generator: the seed's sheet of nodes with neighbour springs, a displaced
//! centre block, Gauss-Seidel relaxation, and the prescribed half-cylinder bend.

use crate::scenario::{Faces, LatticeSpec, Motion, ParticleSpec, Pinned, SpringSpec};

/// A generated lattice: nodes (id `i * nj + j`), springs, faces, and which nodes are held during
/// the initial relaxation.
#[derive(Clone, Debug)]
pub struct Lattice {
    /// Node counts along the two axes.
    pub nodes: [usize; 2],
    /// The nodes as particles.
    pub particles: Vec<ParticleSpec>,
    /// Zero-rest-length springs to the 4 neighbours (if enabled).
    pub springs: Vec<SpringSpec>,
    /// Face vertex counts and indices for USD.
    pub faces: Vec<Vec<usize>>,
    /// Nodes of the displaced block.
    pub block: Vec<bool>,
}

impl Lattice {
    /// Builds the lattice in `dims` (2 or 3) dimensions.
    pub fn new(spec: &LatticeSpec, dims: usize) -> Self {
        let [ni, nj] = [spec.cells[0] + 1, spec.cells[1] + 1];
        let id = |i: usize, j: usize| i * nj + j;
        let (bside, offset) = spec.block.clone().unwrap_or((0, vec![0.0; dims]));
        let (bi, bj) = ((ni.saturating_sub(bside)) / 2, (nj.saturating_sub(bside)) / 2);
        let mut particles = Vec::with_capacity(ni * nj);
        let mut block = Vec::with_capacity(ni * nj);
        for i in 0..ni {
            for j in 0..nj {
                let in_block = spec.block.is_some() && (bi..bi + bside).contains(&i) && (bj..bj + bside).contains(&j);
                let mut position = vec![0.0; dims];
                position[0] = i as f64 * spec.spacing;
                position[1] = j as f64 * spec.spacing;
                if in_block {
                    for (p, o) in position.iter_mut().zip(&offset) {
                        *p += o;
                    }
                }
                let boundary = i == 0 || j == 0 || i == ni - 1 || j == nj - 1;
                let pinned = match spec.pinned {
                    Pinned::None => false,
                    Pinned::Boundary => boundary,
                    Pinned::All => true,
                };
                let mut rest = vec![0.0; dims];
                rest[0] = i as f64 * spec.spacing;
                rest[1] = j as f64 * spec.spacing;
                particles.push(ParticleSpec {
                    position,
                    velocity: vec![0.0; dims],
                    mass: (!pinned).then_some(spec.mass),
                    rest_position: Some(rest),
                });
                block.push(in_block);
            }
        }
        let mut springs = Vec::new();
        if spec.springs {
            let spring = |a, b| SpringSpec {
                a,
                b,
                stiffness: spec.stiffness,
                rest_length: 0.0,
                damping: spec.damping,
                axial_damping: 0.0,
            };
            for i in 0..ni {
                for j in 0..nj {
                    if i + 1 < ni {
                        springs.push(spring(id(i, j), id(i + 1, j)));
                    }
                    if j + 1 < nj {
                        springs.push(spring(id(i, j), id(i, j + 1)));
                    }
                }
            }
        }
        let mut faces = Vec::new();
        for i in 0..ni - 1 {
            for j in 0..nj - 1 {
                let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
                match spec.faces {
                    Faces::Quads => faces.push(vec![a, b, c, d]),
                    Faces::Triangles => {
                        faces.push(vec![a, b, c]);
                        faces.push(vec![a, c, d]);
                    }
                }
            }
        }
        Self { nodes: [ni, nj], particles, springs, faces, block }
    }

    /// `sweeps` Gauss-Seidel sweeps: every free interior node not `held` moves to the mean of
    /// its 4 neighbours (the quasi-static equilibrium of zero-rest-length springs); boundary
    /// nodes stay.
    pub fn relax(&self, positions: &mut [Vec<f64>], free: &[bool], held: &[bool], sweeps: usize) {
        let [ni, nj] = self.nodes;
        for _ in 0..sweeps {
            // the boundary stays where it is, pinned or not (as the seed's sweeps run)
            for i in 1..ni.saturating_sub(1) {
                for j in 1..nj.saturating_sub(1) {
                    let id = i * nj + j;
                    if !free[id] || held[id] {
                        continue;
                    }
                    let mut sum = vec![0.0; positions[id].len()];
                    let mut count = 0.0;
                    let neighbours = [(i.wrapping_sub(1), j), (i + 1, j), (i, j.wrapping_sub(1)), (i, j + 1)];
                    for (a, b) in neighbours {
                        if a < ni && b < nj {
                            for (s, p) in sum.iter_mut().zip(&positions[a * nj + b]) {
                                *s += p;
                            }
                            count += 1.0;
                        }
                    }
                    for (p, s) in positions[id].iter_mut().zip(sum) {
                        *p = s / count;
                    }
                }
            }
        }
    }

    /// Where the prescribed motion puts node `id` at `frame` (3D only): the seed's half-cylinder
    /// bend, angle = pi min(frame, frames) / frames, radius = length / angle.
    pub fn bent(&self, spec: &LatticeSpec, id: usize, frame: usize) -> Option<[f64; 3]> {
        if spec.motion != Motion::Bend {
            return None;
        }
        let [ni, nj] = self.nodes;
        let (i, j) = (id / nj, id % nj);
        let dx = spec.spacing;
        let angle = std::f64::consts::PI * frame.min(spec.motion_frames) as f64 / spec.motion_frames as f64;
        if angle == 0.0 {
            return Some([i as f64 * dx, j as f64 * dx, 0.0]);
        }
        let length = (ni - 1) as f64 * dx;
        let radius = length / angle;
        let u = i as f64 / (ni - 1) as f64;
        Some([radius * (u * angle).sin(), j as f64 * dx, radius * (1.0 - (u * angle).cos())])
    }
}
