//! Tetrahedral blocks and the boundary surface of a tetrahedral mesh, in the seed repository's
//! orders (`../shared/seed/FE-DEMOS.md`, "3D lattice"), so that ids, elements and faces match
//! its demos one for one.

use std::collections::HashMap;

/// A block of cube cells, each split into 6 tetrahedra around its diagonal.
#[derive(Clone, Debug, PartialEq)]
pub struct TetBlock {
    /// Node positions, in first-encounter order.
    pub positions: Vec<[f64; 3]>,
    /// The tetrahedra (positive volume), 6 per active cell, cell by cell.
    pub tets: Vec<[usize; 4]>,
}

/// The 6 tetrahedra of a cell as corner offsets `(a, b, c)` (corner `(i + a, j + b, k + c)`),
/// all around the diagonal from `(0, 0, 0)` to `(1, 1, 1)`, in the seed's order.
const CELL_TETS: [[[usize; 3]; 4]; 6] = [
    [[0, 0, 0], [1, 0, 0], [1, 1, 0], [1, 1, 1]],
    [[0, 0, 0], [1, 0, 0], [1, 1, 1], [1, 0, 1]],
    [[0, 0, 0], [1, 0, 1], [1, 1, 1], [0, 0, 1]],
    [[0, 0, 0], [1, 1, 1], [0, 1, 1], [0, 0, 1]],
    [[0, 0, 0], [1, 1, 1], [0, 1, 0], [0, 1, 1]],
    [[0, 0, 0], [1, 1, 0], [0, 1, 0], [1, 1, 1]],
];

impl TetBlock {
    /// The cells `(i, j, k)` of a `cells[0] x cells[1] x cells[2]` block of side `spacing`
    /// that are active (all of them, or with `ball = Some(r)` those whose corner index lies
    /// within `r` cells of `cells / 2`, the seed's Demo3D rule), walked with `i` outermost.
    /// Each cell's 8 corners become nodes in first-encounter order (`di` outermost), at
    /// `spacing (i, j, k)`.
    pub fn new(cells: [usize; 3], spacing: f64, ball: Option<f64>) -> Self {
        let centre = cells.map(|c| (c / 2) as f64);
        let active = |i: usize, j: usize, k: usize| {
            ball.is_none_or(|r| {
                let d = [i, j, k].iter().zip(centre).map(|(&a, c)| (a as f64 - c).powi(2)).sum::<f64>();
                d <= r * r
            })
        };
        let mut ids: HashMap<[usize; 3], usize> = HashMap::new();
        let mut positions = Vec::new();
        let mut tets = Vec::new();
        for i in 0..cells[0] {
            for j in 0..cells[1] {
                for k in 0..cells[2] {
                    if !active(i, j, k) {
                        continue;
                    }
                    let mut corner = [[[0usize; 2]; 2]; 2];
                    for (di, plane) in corner.iter_mut().enumerate() {
                        for (dj, row) in plane.iter_mut().enumerate() {
                            for (dk, id) in row.iter_mut().enumerate() {
                                let at = [i + di, j + dj, k + dk];
                                *id = *ids.entry(at).or_insert_with(|| {
                                    positions.push(at.map(|n| n as f64 * spacing));
                                    positions.len() - 1
                                });
                            }
                        }
                    }
                    tets.extend(CELL_TETS.iter().map(|t| t.map(|[a, b, c]| corner[a][b][c])));
                }
            }
        }
        Self { positions, tets }
    }
}

/// The boundary triangles of a tetrahedral mesh: each tetrahedron `(n0, n1, n2, n3)` proposes
/// its faces `(n0, n2, n1)`, `(n0, n1, n3)`, `(n0, n3, n2)`, `(n1, n2, n3)` (outward for a
/// positive volume), and the faces whose vertex set occurs exactly once are kept, in proposal
/// order with the tetrahedron's winding.
///
/// Elements other than tetrahedra (not 4 nodes) propose no faces.
///
/// # Errors
///
/// The first face shared by more than two tetrahedra (the mesh is not a manifold), as its
/// sorted vertices.
pub fn boundary<T: AsRef<[usize]>>(tets: &[T]) -> Result<Vec<[usize; 3]>, [usize; 3]> {
    let faces = |t: &T| match *t.as_ref() {
        [a, b, c, d] => vec![[a, c, b], [a, b, d], [a, d, c], [b, c, d]],
        _ => Vec::new(),
    };
    let key = |mut f: [usize; 3]| {
        f.sort_unstable();
        f
    };
    let mut seen: HashMap<[usize; 3], u32> = HashMap::new();
    for t in tets {
        for f in faces(t) {
            let n = seen.entry(key(f)).or_insert(0);
            *n += 1;
            if *n > 2 {
                return Err(key(f));
            }
        }
    }
    Ok(tets.iter().flat_map(faces).filter(|&f| seen.get(&key(f)) == Some(&1)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Signed volume times 6.
    fn volume6(p: &[[f64; 3]], [a, b, c, d]: [usize; 4]) -> f64 {
        let e = |n: usize| [0, 1, 2].map(|k| p[n][k] - p[a][k]);
        let (u, v, w) = (e(b), e(c), e(d));
        u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0]) + u[2] * (v[0] * w[1] - v[1] * w[0])
    }

    /// The seed's Demo3D figures, as FE-DEMOS.md reports them from running the C++ demo: 2109
    /// cells, 2752 particles, 12654 tets, 2364 boundary triangles on 1184 nodes, box
    /// [0.2, 1.9]^3.
    #[test]
    fn the_ball_is_the_seeds_demo3d() {
        let block = TetBlock::new([20, 20, 20], 0.1, Some(8.0));
        assert_eq!(block.tets.len(), 6 * 2109);
        assert_eq!(block.positions.len(), 2752);
        let faces = boundary(&block.tets).unwrap();
        assert_eq!(faces.len(), 2364);
        let mut used: Vec<usize> = faces.iter().flatten().copied().collect();
        used.sort_unstable();
        used.dedup();
        assert_eq!(used.len(), 1184);
        for k in 0..3 {
            let (lo, hi) = block.positions.iter().fold((f64::MAX, f64::MIN), |(l, h), p| (l.min(p[k]), h.max(p[k])));
            assert!((lo - 0.2).abs() < 1e-12 && (hi - 1.9).abs() < 1e-12, "axis {k}: [{lo}, {hi}]");
        }
        assert!(block.tets.iter().all(|&t| volume6(&block.positions, t) > 0.0));
    }

    /// GroundCollision3D's cube: 1331 particles, 6000 tets, 1200 boundary triangles on 602
    /// nodes; every cell's tets fill it (volumes sum to the cell's).
    #[test]
    fn the_full_cube_is_the_seeds_ground_collision_block() {
        let block = TetBlock::new([10, 10, 10], 0.1, None);
        assert_eq!((block.positions.len(), block.tets.len()), (1331, 6000));
        let faces = boundary(&block.tets).unwrap();
        assert_eq!(faces.len(), 1200);
        let mut used: Vec<usize> = faces.iter().flatten().copied().collect();
        used.sort_unstable();
        used.dedup();
        assert_eq!(used.len(), 602);
        let total: f64 = block.tets.iter().map(|&t| volume6(&block.positions, t) / 6.0).sum();
        assert!((total - 1.0).abs() < 1e-12, "{total}");
        // the first cell's corners in first-encounter order, di outermost
        assert_eq!(block.positions[1], [0.0, 0.0, 0.1]);
        assert_eq!(block.positions[4], [0.1, 0.0, 0.0]);
        // every boundary face points outward: its normal has a positive dot with (face - centre)
        for f in &faces {
            let p = f.map(|n| block.positions[n]);
            let (u, v) = ([0, 1, 2].map(|k| p[1][k] - p[0][k]), [0, 1, 2].map(|k| p[2][k] - p[0][k]));
            let n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
            let out: f64 = (0..3).map(|k| n[k] * ((p[0][k] + p[1][k] + p[2][k]) / 3.0 - 0.5)).sum();
            assert!(out > 0.0, "{f:?}");
        }
    }

    #[test]
    fn a_face_shared_three_times_is_named() {
        let tets = [[0, 1, 2, 3], [0, 2, 1, 4], [0, 1, 2, 5]];
        assert_eq!(boundary(&tets), Err([0, 1, 2]));
    }
}
