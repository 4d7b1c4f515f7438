//! The `[lattice]` generator: the seed's sheet of nodes with neighbour springs, a displaced
//! centre block, Gauss-Seidel relaxation, and the prescribed half-cylinder bend; or a block of
//! tetrahedra.

use crate::mesh::{TetBlock, boundary};
use crate::scenario::{Faces, LatticeElements, LatticeSpec, Motion, ParticleSpec, SpringSpec};

/// A generated lattice: nodes (on a sheet, id `i * nj + j`), springs, faces, finite elements,
/// and which nodes are held during the initial relaxation.
#[derive(Clone, Debug)]
pub struct Lattice {
    /// A sheet's node counts along its two axes; `None` for a block of tetrahedra.
    pub sheet: Option<[usize; 2]>,
    /// The nodes as particles.
    pub particles: Vec<ParticleSpec>,
    /// Zero-rest-length springs to the 4 neighbours (if enabled).
    pub springs: Vec<SpringSpec>,
    /// Face vertex counts and indices for USD.
    pub faces: Vec<Vec<usize>>,
    /// Nodes of the displaced block.
    pub block: Vec<bool>,
    /// The finite elements' nodes: the sheet's triangles (its faces) or the block's tetrahedra.
    pub elements: Vec<Vec<usize>>,
}

impl Lattice {
    /// Builds the lattice in `dims` (2 or 3; a block of tetrahedra 3) dimensions.
    pub fn new(spec: &LatticeSpec, dims: usize) -> Self {
        if spec.is_block() {
            return Self::tetrahedra(spec);
        }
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
                let pinned = spec.pinned.pins(boundary, i == 0 || i == ni - 1);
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
        let elements = if spec.elements == LatticeElements::Triangles { faces.clone() } else { Vec::new() };
        Self { sheet: Some([ni, nj]), particles, springs, faces, block, elements }
    }

    /// The block of tetrahedra ([`TetBlock`]); its faces are its boundary triangles, and
    /// `pinned = "boundary"` pins their nodes.
    fn tetrahedra(spec: &LatticeSpec) -> Self {
        let block = TetBlock::new(spec.cells, spec.spacing, spec.ball);
        // cube cells split alike give every face to at most two tetrahedra (tested in mesh)
        let faces = boundary(&block.tets).unwrap_or_default();
        let mut on_boundary = vec![false; block.positions.len()];
        for &n in faces.iter().flatten() {
            on_boundary[n] = true;
        }
        let particles = block
            .positions
            .iter()
            .zip(&on_boundary)
            .map(|(p, &boundary)| {
                // a block has no columns (the scenario's checks reject "sides")
                let pinned = spec.pinned.pins(boundary, false);
                ParticleSpec {
                    position: p.to_vec(),
                    velocity: vec![0.0; 3],
                    mass: (!pinned).then_some(spec.mass),
                    rest_position: Some(p.to_vec()),
                }
            })
            .collect();
        Self {
            sheet: None,
            block: vec![false; block.positions.len()],
            particles,
            springs: Vec::new(),
            faces: faces.iter().map(|f| f.to_vec()).collect(),
            elements: block.tets.iter().map(|t| t.to_vec()).collect(),
        }
    }

    /// The node a plot follows by default: a sheet's centre node, or the block's node nearest
    /// its nodes' mean.
    pub fn centre(&self) -> usize {
        if let Some([ni, nj]) = self.sheet {
            return (ni / 2) * nj + nj / 2;
        }
        let n = self.particles.len().max(1) as f64;
        let mean = self.particles.iter().fold([0.0; 3], |mut m, p| {
            for (m, x) in m.iter_mut().zip(&p.position) {
                *m += x / n;
            }
            m
        });
        let distance = |p: &ParticleSpec| p.position.iter().zip(mean).map(|(x, m)| (x - m).powi(2)).sum::<f64>();
        (0..self.particles.len())
            .min_by(|&a, &b| distance(&self.particles[a]).total_cmp(&distance(&self.particles[b])))
            .unwrap_or(0)
    }

    /// `sweeps` Gauss-Seidel sweeps: every free interior node not `held` moves to the mean of
    /// its 4 neighbours (the quasi-static equilibrium of zero-rest-length springs); boundary
    /// nodes stay.
    pub fn relax(&self, positions: &mut [Vec<f64>], free: &[bool], held: &[bool], sweeps: usize) {
        let Some([ni, nj]) = self.sheet else { return };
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

    /// The handles' prescribed state at `frame` (frames `frame_time` apart) for `motion =
    /// "stretch"`: a node of the first or last column at `X + min(frame, frames) frame_time u`
    /// with velocity `u` (that column's `stretch`) until `motion_frames`, then at rest there.
    pub fn stretched(&self, spec: &LatticeSpec, id: usize, frame: usize, frame_time: f64) -> Option<[Vec<f64>; 2]> {
        let [ni, nj] = self.sheet?;
        let i = id / nj;
        if spec.motion != Motion::Stretch || (i != 0 && i != ni - 1) {
            return None;
        }
        let u = &spec.stretch[usize::from(i != 0)];
        let rest = self.particles.get(id)?.rest_position.as_ref()?;
        let t = frame.min(spec.motion_frames) as f64 * frame_time;
        let moving = frame < spec.motion_frames;
        let x = rest.iter().zip(u).map(|(x, u)| x + t * u).collect();
        Some([x, u.iter().map(|&u| if moving { u } else { 0.0 }).collect()])
    }

    /// Where the prescribed motion puts node `id` at `frame` (3D only): the seed's half-cylinder
    /// bend, angle = pi min(frame, frames) / frames, radius = length / angle.
    pub fn bent(&self, spec: &LatticeSpec, id: usize, frame: usize) -> Option<[f64; 3]> {
        if spec.motion != Motion::Bend {
            return None;
        }
        let [ni, nj] = self.sheet?;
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
