//! Finite elements: patch tests, rotations, Jacobian products against finite differences,
//! momentum and damping, rest-shape errors.

use crate::common::s;
use fixed::types::{I8F24, I16F16};
use motes::{
    BackwardEuler, ConfigError, DynSystem, FiniteElements, Force, JacobianProduct, Material, Model, Particle, Scalar,
    Simplex, SolverSettings, State, StiffnessCache,
};

/// The seed repository's triangle sheet: `n x n` cells of size `dx`, node `(i, j)` = id
/// `i (n + 1) + j` at `(i dx, j dx)`, each cell split into `(i,j), (i+1,j), (i+1,j+1)` and
/// `(i,j), (i+1,j+1), (i,j+1)`.
fn sheet(n: u32, dx: f64) -> (Vec<[f64; 2]>, Vec<[u32; 3]>) {
    strip(n, n, dx)
}

/// [`sheet`] with `nx x ny` cells: node `(i, j)` = id `i (ny + 1) + j`.
fn strip(nx: u32, ny: u32, dx: f64) -> (Vec<[f64; 2]>, Vec<[u32; 3]>) {
    let id = |i: u32, j: u32| i * (ny + 1) + j;
    let rest = (0..=nx).flat_map(|i| (0..=ny).map(move |j| [f64::from(i) * dx, f64::from(j) * dx])).collect();
    let mut tris = Vec::new();
    for i in 0..nx {
        for j in 0..ny {
            tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    (rest, tris)
}

/// A triangle membrane at rest under gravity `g` (downwards): `material` on the mesh, masses
/// lumped from `density` (computed in f64), the nodes `pinned` says pinned.
fn hanging_membrane<S: Scalar>(
    (rest, tris): (&[[f64; 2]], &[[u32; 3]]),
    material: Material<S>,
    density: f64,
    pinned: impl Fn(&[f64; 2]) -> bool,
    g: f64,
) -> DynSystem<S, (FiniteElements<S, 2, Vec<Simplex<S, 2>>>, motes::Gravity<S, 2>), 2> {
    let fem = FiniteElements::new(material, elements::<S, 2, 3>(rest, tris)).unwrap();
    let mut masses = vec![0.0; rest.len()];
    FiniteElements::new(Material::new(Model::Linear, 1.0, 1.0).unwrap(), elements::<f64, 2, 3>(rest, tris))
        .unwrap()
        .lumped_masses(density, &mut masses)
        .unwrap();
    let particles: Vec<Particle<S, 2>> = rest
        .iter()
        .zip(&masses)
        .map(|(p, &m)| {
            let fixed = pinned(p);
            let p = p.map(s::<S>);
            if fixed { Particle::pinned(p, [S::ZERO; 2]) } else { Particle::free(p, [S::ZERO; 2], s(m)) }.unwrap()
        })
        .collect();
    let gravity = motes::Gravity::new([S::ZERO, s(-g)]).unwrap();
    DynSystem::new(&particles, (fem, gravity)).unwrap()
}

/// The seed repository's split of the unit cube (corner `cabc` at `(a, b, c)`) into 6 tetrahedra
/// around the diagonal c000-c111; corner id `4a + 2b + c`.
fn cube() -> (Vec<[f64; 3]>, Vec<[u32; 4]>) {
    let rest = (0..8u32).map(|i| [f64::from(i >> 2), f64::from((i >> 1) & 1), f64::from(i & 1)]).collect();
    let (c000, c001, c010, c011, c100, c101, c110, c111) = (0, 1, 2, 3, 4, 5, 6, 7);
    let tets = vec![
        [c000, c100, c110, c111],
        [c000, c100, c111, c101],
        [c000, c101, c111, c001],
        [c000, c111, c011, c001],
        [c000, c111, c010, c011],
        [c000, c110, c010, c111],
    ];
    (rest, tets)
}

fn elements<S: Scalar, const D: usize, const V: usize>(rest: &[[f64; D]], cells: &[[u32; V]]) -> Vec<Simplex<S, D>> {
    let rest: Vec<[S; D]> = rest.iter().map(|p| p.map(s::<S>)).collect();
    cells.iter().map(|c| Simplex::new(c, &rest).unwrap()).collect()
}

/// `psi(A)` in f64, written from the formulas: linear `mu e:e + lambda tr(e)^2 / 2` with
/// `e = sym(A) - I`; St. Venant-Kirchhoff the same of `E = (A^T A - I) / 2`.
fn psi<const D: usize>(model: Model, mu: f64, lambda: f64, a: [[f64; D]; D]) -> f64 {
    if model == Model::NeoHookean {
        let ln_j: f64 = singular_values(a).iter().product::<f64>().ln();
        let ff: f64 = a.iter().flatten().map(|x| x * x).sum();
        return 0.5 * mu * (ff - D as f64) - mu * ln_j + 0.5 * lambda * ln_j * ln_j;
    }
    if model == Model::Corotated {
        let stretch: Vec<f64> = singular_values(a).iter().map(|s| s - 1.0).collect();
        let sum: f64 = stretch.iter().sum();
        return mu * stretch.iter().map(|e| e * e).sum::<f64>() + 0.5 * lambda * sum * sum;
    }
    let mut e = [[0.0; D]; D];
    for r in 0..D {
        for c in 0..D {
            let id = if r == c { 1.0 } else { 0.0 };
            e[r][c] = match model {
                Model::Linear => 0.5 * (a[r][c] + a[c][r]) - id,
                _ => 0.5 * ((0..D).map(|k| a[k][r] * a[k][c]).sum::<f64>() - id),
            };
        }
    }
    let tr: f64 = (0..D).map(|i| e[i][i]).sum();
    mu * e.iter().flatten().map(|x| x * x).sum::<f64>() + 0.5 * lambda * tr * tr
}

/// The singular values of `a` (positive determinant) from the eigenvalues of `a^T a` in
/// closed form: the quadratic formula in 2D, the trigonometric solution of the cubic in 3D.
fn singular_values<const D: usize>(a: [[f64; D]; D]) -> Vec<f64> {
    let c: Vec<Vec<f64>> = (0..D).map(|r| (0..D).map(|k| (0..D).map(|i| a[i][r] * a[i][k]).sum()).collect()).collect();
    let eig = if D == 2 {
        let (m, d) = ((c[0][0] + c[1][1]) / 2.0, ((c[0][0] - c[1][1]) / 2.0).hypot(c[0][1]));
        vec![m + d, m - d]
    } else {
        let q = (c[0][0] + c[1][1] + c[2][2]) / 3.0;
        let p1 = c[0][1].powi(2) + c[0][2].powi(2) + c[1][2].powi(2);
        let p2 = (0..3).map(|i| (c[i][i] - q).powi(2)).sum::<f64>() + 2.0 * p1;
        let p = (p2 / 6.0).sqrt();
        let b: Vec<Vec<f64>> =
            (0..3).map(|i| (0..3).map(|j| (c[i][j] - if i == j { q } else { 0.0 }) / p).collect()).collect();
        let det = b[0][0] * (b[1][1] * b[2][2] - b[1][2] * b[2][1]) - b[0][1] * (b[1][0] * b[2][2] - b[1][2] * b[2][0])
            + b[0][2] * (b[1][0] * b[2][1] - b[1][1] * b[2][0]);
        let phi = (det / 2.0).clamp(-1.0, 1.0).acos() / 3.0;
        let (e1, e3) = (q + 2.0 * p * phi.cos(), q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos());
        vec![e1, 3.0 * q - e1 - e3, e3]
    };
    eig.iter().map(|e| e.sqrt()).collect()
}

fn apply<const D: usize>(a: [[f64; D]; D], p: [f64; D], t: [f64; D]) -> [f64; D] {
    core::array::from_fn(|r| (0..D).map(|c| a[r][c] * p[c]).sum::<f64>() + t[r])
}

/// Forces and energy at positions `x` (f64 in, f64 out), zero velocity.
fn evaluate<S: Scalar, const D: usize>(fem: &impl Force<S, D>, x: &[[f64; D]]) -> (Vec<[f64; D]>, f64) {
    let x: Vec<[S; D]> = x.iter().map(|p| p.map(s::<S>)).collect();
    let (v, m) = (vec![[S::ZERO; D]; x.len()], vec![S::ONE; x.len()]);
    let state = State { position: &x, velocity: &v, mass: &m };
    let mut f = vec![[S::ZERO; D]; x.len()];
    fem.accumulate(&state, &mut f).unwrap();
    (f.iter().map(|p| p.map(Scalar::to_f64)).collect(), fem.potential_energy(&state).unwrap().to_f64())
}

/// Patch test: an affine deformation `x = A X + t` gives zero net force on the interior nodes
/// of a 4 x 4 sheet and the energy `W_total psi(A)`, for both models; likewise one cube of 6
/// tetrahedra has energy `psi(A)` and forces summing to zero. The error comes from rounding:
/// the rest data once (`Dm^-1`, `W Dm^-T`), then every product of `F`, `P` and `P G`; an
/// interior node sums 6 triangles' forces of about 4 rounded products each. Measured: interior
/// forces within 10 LSB in both fixed-point formats (1.5e-4 in Q16.16), energy within 4 LSB;
/// f32 1e-6, f64 2e-15. Tolerances: 16 LSB, 4e-6, 1e-14.
fn patch_test<S: Scalar>(tol: f64) {
    let (mu, lambda) = (1.0, 4.0);
    let a2 = [[1.1, 0.2], [-0.05, 0.95]];
    let (rest, tris) = sheet(4, 0.25);
    let els = elements::<S, 2, 3>(&rest, &tris);
    let x: Vec<[f64; 2]> = rest.iter().map(|p| apply(a2, *p, [0.5, -0.25])).collect();
    for model in [Model::Linear, Model::StVenantKirchhoff, Model::Corotated, Model::NeoHookean] {
        let fem = FiniteElements::new(Material::new(model, s::<S>(mu), s(lambda)).unwrap(), &els[..]).unwrap();
        let (f, energy) = evaluate::<S, 2>(&fem, &x);
        let want = 1.0 * psi(model, mu, lambda, a2);
        assert!((energy - want).abs() <= tol * (1.0 + want), "{} {model:?}: energy {energy} vs {want}", S::NAME);
        let worst =
            (1..4).flat_map(|i| (1..4).map(move |j| i * 5 + j)).flat_map(|n| f[n]).fold(0.0_f64, |a, c| a.max(c.abs()));
        println!(
            "{} {model:?} 2D: energy error {:e}, largest interior force {worst:e}",
            S::NAME,
            (energy - want).abs()
        );
        for i in 1..4 {
            for j in 1..4 {
                let node = f[i * 5 + j];
                assert!(node.iter().all(|c| c.abs() <= tol), "{} {model:?}: node ({i},{j}) {node:?}", S::NAME);
            }
        }
        // boundary nodes feel the traction, which is not zero
        assert!(f[2].iter().any(|c| c.abs() > 100.0 * tol));
    }
    let a3 = [[1.05, 0.1, 0.0], [0.0, 0.9, -0.1], [0.05, 0.0, 1.1]];
    let (rest, tets) = cube();
    let els = elements::<S, 3, 4>(&rest, &tets);
    let x: Vec<[f64; 3]> = rest.iter().map(|p| apply(a3, *p, [0.0; 3])).collect();
    for model in [Model::Linear, Model::StVenantKirchhoff, Model::Corotated, Model::NeoHookean] {
        let fem = FiniteElements::new(Material::new(model, s::<S>(mu), s(lambda)).unwrap(), &els[..]).unwrap();
        let (f, energy) = evaluate::<S, 3>(&fem, &x);
        let want = psi(model, mu, lambda, a3);
        assert!((energy - want).abs() <= tol * (1.0 + want), "{} {model:?}: energy {energy} vs {want}", S::NAME);
        println!("{} {model:?} 3D: energy error {:e}", S::NAME, (energy - want).abs());
        for d in 0..3 {
            let total: f64 = f.iter().map(|p| p[d]).sum();
            assert!(total.abs() <= tol, "{} {model:?}: net force {total}", S::NAME);
        }
    }
}
per_scalar!(patch_test {
    f64: f64 => 1e-14,
    f32: f32 => 4e-6,
    q16_16: I16F16 => 16.0 / 65536.0,
    q8_24: I8F24 => 16.0 / 16_777_216.0,
});

/// A rigid rotation by 30 degrees: St. Venant-Kirchhoff and corotated give no force and no
/// energy; the
/// linear model gives the energy of its strain `e = (cos t - 1) I`, `W (2 mu + 2 lambda)
/// (cos t - 1)^2` in 2D, and forces. Tolerances as in the patch test.
fn rigid_rotation<S: Scalar>(tol: f64) {
    let (mu, lambda) = (1.0, 4.0);
    let t = 30f64.to_radians();
    let r = [[t.cos(), -t.sin()], [t.sin(), t.cos()]];
    let (rest, tris) = sheet(3, 0.25);
    let els = elements::<S, 2, 3>(&rest, &tris);
    let x: Vec<[f64; 2]> = rest.iter().map(|p| apply(r, *p, [0.1, 0.2])).collect();
    for model in [Model::StVenantKirchhoff, Model::Corotated, Model::NeoHookean] {
        let fem = FiniteElements::new(Material::new(model, s::<S>(mu), s(lambda)).unwrap(), &els[..]);
        let (f, energy) = evaluate::<S, 2>(&fem.unwrap(), &x);
        let worst = f.iter().flatten().fold(0.0_f64, |a, c| a.max(c.abs()));
        println!("{} {model:?} rotated: energy {energy:e}, largest force {worst:e}", S::NAME);
        assert!(energy.abs() <= tol && worst <= tol, "{} {model:?}: {energy} {f:?}", S::NAME);
    }
    let linear = FiniteElements::new(Material::new(Model::Linear, s::<S>(mu), s(lambda)).unwrap(), &els[..]);
    let (f, energy) = evaluate::<S, 2>(&linear.unwrap(), &x);
    let area = 0.75 * 0.75;
    let want = area * (2.0 * mu + 2.0 * lambda) * (t.cos() - 1.0).powi(2);
    assert!((energy - want).abs() <= tol, "{}: linear energy {energy} vs {want}", S::NAME);
    assert!(f.iter().flatten().any(|c| c.abs() > 1e-3), "{}: the linear model's rotation error", S::NAME);
}
per_scalar!(rigid_rotation {
    f64: f64 => 1e-14,
    f32: f32 => 4e-6,
    q16_16: I16F16 => 16.0 / 65536.0,
    q8_24: I8F24 => 16.0 / 16_777_216.0,
});

/// A random deformation of the sheet and of the cube (f64, fixed linear congruential numbers).
fn jiggle<const D: usize>(rest: &[[f64; D]], amount: f64, seed: &mut u64) -> Vec<[f64; D]> {
    let mut next = || {
        *seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    rest.iter().map(|p| p.map(|c| c + amount * next())).collect()
}

/// The Jacobian product against central differences of the force, in f64: `df/dx w` for both
/// models in 2D and 3D, and `df/dv w = -gamma K w` (exact: the force is linear in `v`).
/// Relative to the product's largest component, within 1e-6 (the differences' truncation
/// error, `h^2` times third derivatives, with h = 1e-5, is far below it).
#[test]
fn jacobian_products_are_the_force_derivatives() {
    fn check<const D: usize, const V: usize>(rest: &[[f64; D]], cells: &[[u32; V]], seed: u64) {
        let mut seed = seed;
        let els = elements::<f64, D, V>(rest, cells);
        let x = jiggle(rest, 0.1, &mut seed);
        let v = jiggle(&vec![[0.0; D]; rest.len()], 1.0, &mut seed);
        let w = jiggle(&vec![[0.0; D]; rest.len()], 1.0, &mut seed);
        let m = vec![1.0; rest.len()];
        // stretched by 1.3 and jiggled, lambda = 4 (neo-Hookean: 1, as its volumetric term
        // turns concave in expansion): every clamp of the definite differential inactive, so
        // the products are exact
        let x: Vec<[f64; D]> = x.iter().map(|p| p.map(|c| 1.3 * c)).collect();
        for model in [Model::Linear, Model::StVenantKirchhoff, Model::Corotated, Model::NeoHookean] {
            let lambda = if model == Model::NeoHookean { 1.0 } else { 4.0 };
            let material = Material::new(model, 1.0, lambda).unwrap().with_rayleigh(0.25).unwrap();
            let fem = FiniteElements::new(material, &els[..]).unwrap();
            let force = |x: &[[f64; D]], v: &[[f64; D]]| {
                let mut f = vec![[0.0; D]; x.len()];
                fem.accumulate(&State { position: x, velocity: v, mass: &m }, &mut f).unwrap();
                f
            };
            let h = 1e-5;
            let shift = |a: &[[f64; D]], by: f64| -> Vec<[f64; D]> {
                a.iter().zip(&w).map(|(p, q)| core::array::from_fn(|d| p[d] + by * q[d])).collect()
            };
            for (cx, cv) in [(1.0, 0.0), (0.0, 1.0)] {
                let (plus, minus) = if cx == 1.0 {
                    // the damping force's own position derivative is not in the product: difference
                    // the elastic force alone
                    let zero = vec![[0.0; D]; x.len()];
                    (force(&shift(&x, h), &zero), force(&shift(&x, -h), &zero))
                } else {
                    (force(&x, &shift(&v, h)), force(&x, &shift(&v, -h)))
                };
                let mut out = vec![[0.0; D]; x.len()];
                let state = State { position: &x, velocity: &v, mass: &m };
                fem.jacobian_product(&state, JacobianProduct { cx, cv, w: &w, out: &mut out }).unwrap();
                let scale = out.iter().flatten().fold(0.0_f64, |a, c| a.max(c.abs()));
                assert!(scale > 1e-3);
                for (i, o) in out.iter().enumerate() {
                    for d in 0..D {
                        let fd = (plus[i][d] - minus[i][d]) / (2.0 * h);
                        assert!(
                            (o[d] - fd).abs() <= 1e-6 * scale,
                            "{model:?} {D}D ({cx}, {cv}) node {i}: {} vs {fd}",
                            o[d]
                        );
                    }
                }
            }
        }
    }
    let (rest, tris) = sheet(3, 0.25);
    check::<2, 3>(&rest, &tris, 5);
    let (rest, tets) = cube();
    check::<3, 4>(&rest, &tets, 9);
}

/// The stiffness of the nonlinear models stays positive semi-definite where the exact one is
/// not: compressed to 0.6 and jiggled (some elements inverted; neo-Hookean, which rejects
/// those and is indefinite in expansion, expanded to 1.6 with a smaller jiggle and lambda =
/// 20), `w . (df/dx) w <= 0` for two pure shears `w` of the mesh and 50 random ones, while
/// the exact derivative (central differences of the force) has `w . (df/dx) w > 0` for some
/// of them.
#[test]
fn stiffness_is_positive_semi_definite() {
    fn check<const D: usize, const V: usize>(rest: &[[f64; D]], cells: &[[u32; V]], seed: u64) {
        let mut seed = seed;
        let els = elements::<f64, D, V>(rest, cells);
        let m = vec![1.0; rest.len()];
        let v = vec![[0.0; D]; rest.len()];
        let cases = [
            (Model::StVenantKirchhoff, 0.6, 0.3, 4.0),
            (Model::Corotated, 0.6, 0.3, 4.0),
            (Model::NeoHookean, 1.6, 0.1, 20.0),
        ];
        for (model, by, amount, lambda) in cases {
            let x: Vec<[f64; D]> = jiggle(rest, amount, &mut seed).iter().map(|p| p.map(|c| by * c)).collect();
            let fem = FiniteElements::new(Material::new(model, 1.0, lambda).unwrap(), &els[..]).unwrap();
            let force = |x: &[[f64; D]]| {
                let mut f = vec![[0.0; D]; x.len()];
                fem.accumulate(&State { position: x, velocity: &v, mass: &m }, &mut f).unwrap();
                f
            };
            let dot = |a: &[[f64; D]], b: &[[f64; D]]| -> f64 {
                a.iter().zip(b).map(|(a, b)| (0..D).map(|d| a[d] * b[d]).sum::<f64>()).sum()
            };
            let mut exact_worst = f64::MIN;
            // two pure shears of the whole mesh (in expansion, the neo-Hookean energy is
            // concave along them), then random directions
            let shears: [Vec<[f64; D]>; 2] = [
                x.iter().map(|p| core::array::from_fn(|d| [p[0], -p[1], 0.0][d])).collect(),
                x.iter().map(|p| core::array::from_fn(|d| p[(d + 1) % D])).collect(),
            ];
            for k in 0..52 {
                let w = match shears.get(k) {
                    Some(w) => w.clone(),
                    None => jiggle(&vec![[0.0; D]; rest.len()], 1.0, &mut seed),
                };
                let mut out = vec![[0.0; D]; rest.len()];
                let state = State { position: &x, velocity: &v, mass: &m };
                fem.jacobian_product(&state, JacobianProduct { cx: 1.0, cv: 0.0, w: &w, out: &mut out }).unwrap();
                let quadratic = dot(&w, &out);
                assert!(quadratic <= 1e-12, "{model:?} {D}D at {by}: w.(df/dx)w = {quadratic}");
                let h = 1e-6;
                let shift = |by: f64| -> Vec<[f64; D]> {
                    x.iter().zip(&w).map(|(p, q)| core::array::from_fn(|d| p[d] + by * q[d])).collect()
                };
                let (plus, minus) = (force(&shift(h)), force(&shift(-h)));
                let fd: Vec<[f64; D]> =
                    plus.iter().zip(&minus).map(|(a, b)| core::array::from_fn(|d| (a[d] - b[d]) / (2.0 * h))).collect();
                exact_worst = exact_worst.max(dot(&w, &fd));
            }
            assert!(exact_worst > 1e-3, "{model:?} {D}D at {by}: the exact stiffness is definite here ({exact_worst})");
        }
    }
    let (rest, tris) = sheet(3, 0.25);
    check::<2, 3>(&rest, &tris, 15);
    let (rest, tets) = cube();
    check::<3, 4>(&rest, &tets, 19);
}

/// The element forces sum to zero (momentum), to rounding of the largest force, and Rayleigh
/// damping makes backward Euler lose energy every step on a deformed, released sheet; the
/// advisor's bounds and damping profile see the elements.
#[test]
fn momentum_and_damping() {
    let (rest, tris) = sheet(6, 0.25);
    let els = elements::<f64, 2, 3>(&rest, &tris);
    let mut seed = 3;
    let x = jiggle(&rest, 0.05, &mut seed);
    let material = Material::new(Model::StVenantKirchhoff, 1.0, 4.0).unwrap().with_rayleigh(0.1).unwrap();
    let fem = FiniteElements::new(material, els.clone()).unwrap();
    let mut masses = vec![0.0; rest.len()];
    fem.lumped_masses(100.0, &mut masses).unwrap();
    // interior nodes: density dx^2, 6 triangles of dx^2 / 2 each a third
    assert!((masses[7 * 3 + 3] - 100.0 * 0.0625).abs() < 1e-12);
    assert!((masses.iter().sum::<f64>() - 100.0 * 1.5 * 1.5).abs() < 1e-9);
    let (f, _) = evaluate::<f64, 2>(&fem, &x);
    let largest = f.iter().flatten().fold(0.0_f64, |a, c| a.max(c.abs()));
    for d in 0..2 {
        assert!(f.iter().map(|p| p[d]).sum::<f64>().abs() <= 1e-14 * largest * f.len() as f64);
    }
    let particles: Vec<Particle<f64, 2>> =
        x.iter().zip(&masses).map(|(p, &m)| Particle::free(*p, [0.0; 2], m).unwrap()).collect();
    let mut sys = DynSystem::new(&particles, fem).unwrap();
    let profile = Force::<f64, 2>::damping_profile(sys.forces()).unwrap();
    assert_eq!((profile.min_ratio, profile.max_ratio, profile.unpaired), (0.1, 0.1, false));
    let limit = sys.stable_dt::<motes::ForwardEuler>().unwrap();
    assert!(limit > 0.0 && limit < 1.0, "{limit}");
    let mut energy = sys.diagnostics().unwrap().total;
    let start = energy;
    let mut solver = BackwardEuler::new(SolverSettings::default());
    for _ in 0..50 {
        sys.step(&mut solver, 0.05).unwrap();
        let now = sys.diagnostics().unwrap().total;
        assert!(now <= energy * (1.0 + 1e-12), "{now} after {energy}");
        energy = now;
    }
    assert!(energy < 0.5 * start, "{start} -> {energy}");
}

#[test]
fn rest_shape_errors() {
    let rest = [[0.0_f32, 0.0], [1.0, 0.0], [0.0, 1.0], [2.0, 0.0]];
    let invalid = Err(ConfigError::InvalidElement { element: None });
    assert_eq!(Simplex::new(&[0, 2, 1], &rest), invalid, "clockwise");
    assert_eq!(Simplex::new(&[0, 1, 3], &rest), invalid, "collinear");
    assert_eq!(Simplex::new(&[0, 1, 1], &rest), invalid, "repeated node");
    assert_eq!(Simplex::new(&[0, 1], &rest), invalid, "too few nodes");
    assert_eq!(Simplex::new(&[0, 1, 7], &rest), Err(ConfigError::ParticleOutOfRange { particle: 7, len: 4 }));
    let tri = Simplex::new(&[0, 1, 2], &rest).unwrap();
    let fem = FiniteElements::new(Material::new(Model::Linear, 1.0, 1.0).unwrap(), [tri]).unwrap();
    assert_eq!(Force::<f32, 2>::validate(&fem, 2), Err(ConfigError::ParticleOutOfRange { particle: 2, len: 2 }));
    assert!(Material::new(Model::Linear, -1.0_f32, 1.0).is_err());
    assert!(Material::new(Model::Linear, 1.0_f32, 1.0).unwrap().with_rayleigh(f32::NAN).is_err());
    let mut m = [0.0_f32; 2];
    assert!(fem.lumped_masses(1.0, &mut m).is_err());
    assert_eq!(m, [0.0; 2], "nothing added");
    // neo-Hookean: an inverted element is a typed error naming it
    let rest = [[0.0_f64, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]];
    let tris = [Simplex::new(&[0, 1, 2], &rest).unwrap(), Simplex::new(&[1, 3, 2], &rest).unwrap()];
    let fem = FiniteElements::new(Material::new(Model::NeoHookean, 1.0, 1.0).unwrap(), tris).unwrap();
    let x = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [-1.0, -1.0]];
    let (v, m) = ([[0.0; 2]; 4], [1.0; 4]);
    let mut f = [[0.0; 2]; 4];
    let state = State { position: &x, velocity: &v, mass: &m };
    assert_eq!(fem.accumulate(&state, &mut f), Err(motes::StepError::InvertedElement { element: 1 }));
    assert_eq!(fem.potential_energy(&state), Err(motes::StepError::InvertedElement { element: 1 }));
}

/// One case of `tests/data/fem_vectors.txt`: model, D, mu, lambda, Rayleigh, the nodes' rest
/// positions, positions and velocities, the elements, and the reference forces and energy.
struct Reference {
    model: Model,
    d: usize,
    mu: f64,
    lambda: f64,
    rayleigh: f64,
    nodes: Vec<Vec<f64>>,
    elements: Vec<Vec<u32>>,
    forces: Vec<Vec<f64>>,
    energy: f64,
}

fn references() -> Vec<Reference> {
    let mut out: Vec<Reference> = Vec::new();
    for line in include_str!("../data/fem_vectors.txt").lines().filter(|l| !l.starts_with('#')) {
        let mut words = line.split_whitespace();
        let kind = words.next().unwrap();
        let rest: Vec<&str> = words.collect();
        let numbers = || rest.iter().map(|w| w.parse::<f64>().unwrap()).collect::<Vec<_>>();
        match kind {
            "case" => {
                let model = match rest[0] {
                    "linear" => Model::Linear,
                    "stvk" => Model::StVenantKirchhoff,
                    "corotated" => Model::Corotated,
                    _ => Model::NeoHookean,
                };
                let p: Vec<f64> = rest[1..].iter().map(|w| w.parse().unwrap()).collect();
                out.push(Reference {
                    model,
                    d: p[0] as usize,
                    mu: p[1],
                    lambda: p[2],
                    rayleigh: p[3],
                    nodes: Vec::new(),
                    elements: Vec::new(),
                    forces: Vec::new(),
                    energy: 0.0,
                });
            }
            "node" => out.last_mut().unwrap().nodes.push(numbers()),
            "element" => out.last_mut().unwrap().elements.push(rest.iter().map(|w| w.parse().unwrap()).collect()),
            "force" => out.last_mut().unwrap().forces.push(numbers()),
            _ => out.last_mut().unwrap().energy = numbers()[0],
        }
    }
    out
}

/// One case in `S`: the largest absolute force error, the largest reference force, the
/// absolute energy error, and the energy's sensitivity to relative rounding of the positions,
/// `E + sum_i |f_i|_1 |x_i|_inf` (the first-order change of `E` when every coordinate moves by
/// its own magnitude, bounding how far rounding to one unit of `S` moves it, plus the energy
/// itself for the rounding of its sum).
fn reference_errors<S: Scalar, const D: usize>(r: &Reference) -> [f64; 4] {
    let part =
        |k: usize| -> Vec<[S; D]> { r.nodes.iter().map(|n| core::array::from_fn(|d| s::<S>(n[k * D + d]))).collect() };
    let (rest, x, v) = (part(0), part(1), part(2));
    let elements: Vec<Simplex<S, D>> = r.elements.iter().map(|e| Simplex::new(e, &rest).unwrap()).collect();
    let material = Material::new(r.model, s(r.mu), s(r.lambda)).unwrap().with_rayleigh(s(r.rayleigh)).unwrap();
    let fem = FiniteElements::new(material, elements).unwrap();
    let m = vec![S::ONE; x.len()];
    let state = State { position: &x, velocity: &v, mass: &m };
    let mut f = vec![[S::ZERO; D]; x.len()];
    fem.accumulate(&state, &mut f).unwrap();
    let scale = r.forces.iter().flatten().fold(0.0_f64, |a, c| a.max(c.abs()));
    let pairs = f.iter().zip(&r.forces).flat_map(|(a, b)| a.iter().zip(b).map(|(a, b)| (a.to_f64() - b).abs()));
    let energy = fem.potential_energy(&state).unwrap().to_f64();
    let sensitivity = r.energy.abs()
        + r.forces
            .iter()
            .zip(&r.nodes)
            .map(|(f, n)| {
                f.iter().map(|c| c.abs()).sum::<f64>() * n[D..2 * D].iter().fold(0.0_f64, |a, c| a.max(c.abs()))
            })
            .sum::<f64>();
    [pairs.fold(0.0, f64::max), scale, (energy - r.energy).abs(), sensitivity]
}

/// The forces and energies of every model, with and without Rayleigh damping, in 2D and 3D
/// (forces up to 3.1, energies 0.002 to 2.7; four damped cases where the definite differential
/// clamps its diagonal block), against the independent numpy implementation
/// (`tests/data/gen_fem_vectors.py`): f64 within 1e-10 relative. f32 and Q16.16 within their
/// rounding of inputs, rest data and every product: measured f32 2.2e-6 of the largest force,
/// and in energy 1.2e-8 times its sensitivity to the positions' rounding (tolerance: one
/// f32 epsilon, the energy's change when every coordinate rounds by a unit);
/// Q16.16 12 LSB (2^-16) in a force
/// (corotated 3D with damping: the SVD's rotations round) and 6 LSB in an energy. Tolerances
/// about twice those.
#[test]
fn forces_match_an_independent_implementation() {
    let cases = references();
    assert_eq!(cases.len(), 20);
    let lsb = 1.0 / 65536.0;
    let (mut f32_worst, mut q16_worst) = ((0.0_f64, 0.0_f64), (0.0_f64, 0.0_f64));
    for r in &cases {
        let [wide, single, q16] = if r.d == 2 {
            [reference_errors::<f64, 2>(r), reference_errors::<f32, 2>(r), reference_errors::<I16F16, 2>(r)]
        } else {
            [reference_errors::<f64, 3>(r), reference_errors::<f32, 3>(r), reference_errors::<I16F16, 3>(r)]
        };
        let case = format!("{:?} {}D rayleigh {}", r.model, r.d, r.rayleigh);
        assert!(wide[0] <= 1e-10 * wide[1] && wide[2] <= 1e-10 * r.energy.abs(), "{case}: {wide:?}");
        f32_worst = (f32_worst.0.max(single[0] / single[1]), f32_worst.1.max(single[2] / single[3]));
        q16_worst = (q16_worst.0.max(q16[0] / lsb), q16_worst.1.max(q16[2] / lsb));
    }
    println!("worst: f32 {f32_worst:?} (force relative, energy), q16.16 {q16_worst:?} LSB");
    assert!(f32_worst.0 <= 5e-6 && f32_worst.1 <= f64::from(f32::EPSILON), "f32 {f32_worst:?}");
    assert!(q16_worst.0 <= 24.0 && q16_worst.1 <= 12.0, "q16.16 {q16_worst:?}");
}

/// A block of `n^3` cube cells of side `dx`, node `(i, j, k)` = id `(i (n + 1) + j) (n + 1) + k`,
/// each cell split as [`cube`] splits the unit cube.
fn block(n: u32, dx: f64) -> (Vec<[f64; 3]>, Vec<[u32; 4]>) {
    let m = n + 1;
    let id = |i: u32, j: u32, k: u32| (i * m + j) * m + k;
    let rest = (0..m)
        .flat_map(|i| (0..m).flat_map(move |j| (0..m).map(move |k| [i, j, k].map(|c| f64::from(c) * dx))))
        .collect();
    let (_, cell) = cube();
    let mut tets = Vec::new();
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                // corner `4a + 2b + c` of the unit cube is node (i + a, j + b, k + c)
                let corner = |c: u32| id(i + (c >> 2), j + ((c >> 1) & 1), k + (c & 1));
                tets.extend(cell.iter().map(|t| t.map(corner)));
            }
        }
    }
    (rest, tets)
}

/// The free fall of an elastic block under backward Euler: the elements' forces (and their
/// Rayleigh damping) sum to zero, so the centre of mass falls exactly as one particle does,
/// `z(n) = z(0) - g h^2 n (n + 1) / 2`, with density 0.1 (corner nodes of 8e-6 among elements
/// of stiffness mu = 5). Tolerance on the drop: 1e-3 of it in f32, made of the accepted Newton
/// residual (at most 2.4e-5 in velocity a step, or the force's own rounding floor) summed over
/// the steps; 1e-9 in f64. (The tool's test of the shipped Demo3D ball covers the case whose
/// solve failed before the rounding floor was accepted.)
fn light_block_falls_freely<S: Scalar>(tol: f64) {
    let (rest, tets) = block(3, 0.1);
    // placed where the seed's Demo3D ball is, around (1, 1, 1): f32 rounds positions there to
    // 6e-8 (near 0, far finer)
    let rest: Vec<[f64; 3]> = rest.iter().map(|p| p.map(|c| c + 1.0)).collect();
    let els = elements::<S, 3, 4>(&rest, &tets);
    let material = Material::new(Model::Corotated, s::<S>(5.0), s::<S>(4.0)).unwrap().with_rayleigh(s(0.05)).unwrap();
    let fem = FiniteElements::new(material, els).unwrap();
    let mut masses = vec![0.0; rest.len()];
    FiniteElements::new(Material::new(Model::Corotated, 5.0, 4.0).unwrap(), elements::<f64, 3, 4>(&rest, &tets))
        .unwrap()
        .lumped_masses(0.1, &mut masses)
        .unwrap();
    let particles: Vec<Particle<S, 3>> =
        rest.iter().zip(&masses).map(|(p, &m)| Particle::free(p.map(s::<S>), [S::ZERO; 3], s(m)).unwrap()).collect();
    let gravity = motes::Gravity::new([S::ZERO, S::ZERO, s(-9.81)]).unwrap();
    let mut sys = DynSystem::new(&particles, (fem, gravity)).unwrap();
    let total: f64 = masses.iter().sum();
    let centre = |sys: &DynSystem<S, _, 3>| {
        sys.positions().iter().zip(&masses).map(|(p, m)| p[2].to_f64() * m).sum::<f64>() / total
    };
    let (z0, h) = (centre(&sys), 0.04);
    let mut solver = BackwardEuler::new(SolverSettings::default());
    for n in 1..=10 {
        sys.step(&mut solver, s(h)).unwrap_or_else(|e| panic!("{}: step {n}: {e}", S::NAME));
        let want = 9.81 * h * h * f64::from(n * (n + 1)) / 2.0;
        let drop = z0 - centre(&sys);
        assert!((drop - want).abs() <= tol * want, "{}: step {n}: fell {drop}, not {want}", S::NAME);
    }
}

#[test]
fn light_blocks_fall_freely() {
    light_block_falls_freely::<f64>(1e-9);
    light_block_falls_freely::<f32>(1e-3);
}

/// Backward Euler on a stiff membrane (mu = lambda = 1e4) at 100 times the explicit limit the
/// advisor gives (symplectic Euler's, `2 / omega_max`): every step succeeds, the total energy
/// never rises beyond rounding (backward Euler dissipates on a convex energy: linear, and
/// corotated near rest), it falls to under a tenth, and the
/// nodes stay within the jiggle of their rest place.
#[test]
fn stiff_membranes_step_far_beyond_the_explicit_limit() {
    fn check<S: Scalar>(model: Model) {
        let (rest, tris) = sheet(6, 0.25);
        let els = elements::<S, 2, 3>(&rest, &tris);
        let fem = FiniteElements::new(Material::new(model, s::<S>(1e4), s::<S>(1e4)).unwrap(), els).unwrap();
        let mut masses = vec![0.0; rest.len()];
        FiniteElements::new(Material::new(model, 1.0, 1.0).unwrap(), elements::<f64, 2, 3>(&rest, &tris))
            .unwrap()
            .lumped_masses(100.0, &mut masses)
            .unwrap();
        let mut seed = 11;
        let x = jiggle(&rest, 0.05, &mut seed);
        let particles: Vec<Particle<S, 2>> =
            x.iter().zip(&masses).map(|(p, &m)| Particle::free(p.map(s::<S>), [S::ZERO; 2], s(m)).unwrap()).collect();
        let mut sys = DynSystem::new(&particles, fem).unwrap();
        // the explicit limit of the undamped membrane: symplectic Euler's 2 / omega_max
        let limit = sys.stable_dt::<motes::SymplecticEuler>().unwrap();
        assert!(limit.is_finite() && limit < 0.1, "{limit}");
        let dt = s::<S>(100.0 * limit);
        let mut solver = BackwardEuler::new(SolverSettings::default());
        let start = sys.diagnostics().unwrap().total.to_f64();
        let mut energy = start;
        for n in 0..50 {
            sys.step(&mut solver, dt).unwrap_or_else(|e| panic!("{} {model:?}: step {n}: {e}", S::NAME));
            let now = sys.diagnostics().unwrap().total.to_f64();
            // rising by at most the rounding of energies summed at the start's magnitude
            assert!(
                now <= energy + 16.0 * S::EPSILON.to_f64() * start,
                "{} {model:?}: step {n}: {energy} -> {now}",
                S::NAME
            );
            energy = now;
        }
        assert!(energy < 0.1 * start, "{} {model:?}: {start} -> {energy}", S::NAME);
        for (p, r) in sys.positions().iter().zip(&rest) {
            assert!(p.iter().zip(r).all(|(p, r)| (p.to_f64() - r).abs() < 0.1), "{} {model:?}", S::NAME);
        }
    }
    for model in [Model::Linear, Model::Corotated] {
        check::<f64>(model);
        check::<f32>(model);
    }
}

/// The stiffness cache changes no bit: backward-Euler steps of a jiggled, damped sheet and
/// cube with and without [`StiffnessCache`] slots end at identical states, and Jacobian
/// products at two states asked for in turn (so that every slot is refilled each time) equal
/// the uncached ones; for every model in the floats and the fixed-point models in Q16.16.
#[test]
fn the_stiffness_cache_changes_no_bit() {
    fn check<S: Scalar, const D: usize, const V: usize>(rest: &[[f64; D]], cells: &[[u32; V]], model: Model) {
        let els = elements::<S, D, V>(rest, cells);
        let material = Material::new(model, s::<S>(2.0), s::<S>(3.0)).unwrap().with_rayleigh(s::<S>(0.1)).unwrap();
        let plain = FiniteElements::new(material, els.clone()).unwrap();
        let cache = vec![StiffnessCache::<S, D>::new(); els.len()];
        let cached = FiniteElements::new(material, els).unwrap().with_cache(cache);
        let mut seed = 21;
        let states: Vec<Vec<[S; D]>> =
            (0..2).map(|_| jiggle(rest, 0.08, &mut seed).iter().map(|p| p.map(s::<S>)).collect()).collect();
        let w: Vec<[S; D]> =
            jiggle(&vec![[0.0; D]; rest.len()], 1.0, &mut seed).iter().map(|p| p.map(s::<S>)).collect();
        let m = vec![S::ONE; rest.len()];
        for x in states.iter().chain(&states).chain(states.iter().rev()) {
            let state = State { position: x, velocity: &w, mass: &m };
            let product = |fem: &dyn Force<S, D>| {
                let mut out = vec![[S::ZERO; D]; x.len()];
                fem.jacobian_product(&state, JacobianProduct { cx: S::ONE, cv: S::ONE, w: &w, out: &mut out }).unwrap();
                let mut f = vec![[S::ZERO; D]; x.len()];
                fem.accumulate(&state, &mut f).unwrap();
                (out, f)
            };
            assert!(product(&plain) == product(&cached), "{} {model:?} {D}D", S::NAME);
        }
        let run = |fem: &dyn Force<S, D>| {
            let particles: Vec<Particle<S, D>> =
                states[0]
                    .iter()
                    .enumerate()
                    .map(|(i, p)| {
                        if i == 0 {
                            Particle::pinned(*p, [S::ZERO; D])
                        } else {
                            Particle::free(*p, [S::ZERO; D], S::ONE)
                        }
                    })
                    .map(Result::unwrap)
                    .collect();
            let mut sys = DynSystem::new(&particles, fem).unwrap();
            let mut solver = BackwardEuler::new(SolverSettings::default());
            for _ in 0..5 {
                sys.step(&mut solver, s::<S>(0.05)).unwrap();
            }
            sys.positions().to_vec()
        };
        assert!(run(&plain) == run(&cached), "{} {model:?} {D}D: the runs differ", S::NAME);
    }
    let (rest, tris) = sheet(3, 0.25);
    let (cube_rest, tets) = cube();
    for model in [Model::Linear, Model::StVenantKirchhoff, Model::Corotated, Model::NeoHookean] {
        check::<f64, 2, 3>(&rest, &tris, model);
        check::<f32, 2, 3>(&rest, &tris, model);
        check::<f32, 3, 4>(&cube_rest, &tets, model);
        if model != Model::NeoHookean {
            check::<I16F16, 2, 3>(&rest, &tris, model);
            check::<I16F16, 3, 4>(&cube_rest, &tets, model);
        }
    }
}

/// A light clamped membrane sagging under gravity with backward Euler, in `S` and in f64, for
/// `T = 1/2` at `dt = 2^-e`: the largest position difference over the run. Corotated, mu 100,
/// lambda 200, Rayleigh 0.02, density 10 on a 6 x 6 sheet of 1/20 cells (node masses 4e-3 to
/// 2.5e-2, so that `h^2 k / m` reaches about 30 at `dt = 2^-6`), left column pinned.
fn light_membrane_deviation<S: Scalar>(e: i32) -> f64 {
    fn run<T: Scalar>(e: i32) -> Vec<Vec<[f64; 2]>> {
        let (rest, tris) = sheet(6, 0.05);
        let material = Material::new(Model::Corotated, s::<T>(100.0), s::<T>(200.0)).unwrap().with_rayleigh(s(0.02));
        let mut sys = hanging_membrane((&rest, &tris), material.unwrap(), 10.0, |p| p[0] == 0.0, 9.81);
        let mut solver = BackwardEuler::new(SolverSettings::default());
        let mut frames = Vec::new();
        for n in 0..1 << (e - 1) {
            sys.step(&mut solver, s(2f64.powi(-e)))
                .unwrap_or_else(|err| panic!("{} dt 2^-{e}: step {n}: {err}", T::NAME));
            frames.push(sys.positions().iter().map(|p| p.map(|c| c.to_f64())).collect());
        }
        frames
    }
    let (wide, narrow) = (run::<f64>(e), run::<S>(e));
    let pairs = wide.iter().zip(&narrow).flat_map(|(a, b)| a.iter().zip(b));
    pairs.flat_map(|(a, b)| a.iter().zip(b).map(|(a, b)| (a - b).abs())).fold(0.0, f64::max)
}

/// Fixed point keeps to f64 on a light membrane whatever `dt`: no bias that grows as `dt`
/// shrinks. Measured: Q16.16 2.3e-5 to 6.7e-5 (1.5 to 4.4 units of 2^-16) at every `dt`, f32
/// 2.6e-7 to 9.8e-7. The bounds, 16 units of each format's resolution at the sheet's size (2^-12 in
/// Q16.16, 1e-6 in f32), leave 4 times that for each step's rounding of the
/// positions (half a unit) and of the forces (a few units per node times `h / m`) carried by
/// the slowly damped sag. (A Newton residual in momentum units, whose `m (v' - v)` rounds to
/// `eps / m` in velocity, gave Q16.16 3.7e-5 at 2^-6, 6.7e-4 at 2^-7 and 1.2e-2 at 2^-8.)
/// Q8.24 cannot hold `lambda = 200`.
#[test]
fn light_membranes_keep_to_f64_at_every_dt() {
    for e in 6..=9 {
        let q = light_membrane_deviation::<I16F16>(e);
        let f = light_membrane_deviation::<f32>(e);
        println!("dt 2^-{e}: Q16.16 {q:.3e}, f32 {f:.3e}");
        assert!(q < 2f64.powi(-12), "Q16.16 dt 2^-{e}: {q:.3e} from f64");
        assert!(f < 1e-6, "f32 dt 2^-{e}: {f:.3e} from f64");
    }
}

/// A cantilever of 80 triangles (20 x 2 cells of 1/2, the left column pinned, mu = lambda =
/// 1000, density 1, interior node masses 1/4) under gravity `g`, 100 backward-Euler steps of
/// 1/20 in `S`: every frame's positions, in f64.
fn cantilever_frames<S: Scalar>(model: Model, g: f64) -> Vec<Vec<[f64; 2]>> {
    cantilever_run::<S>(model, g, 0.05, 100)
        .unwrap_or_else(|(n, err)| panic!("{} {model:?} g {g}: step {n}: {err}", S::NAME))
}

/// [`cantilever_frames`] with steps of `dt`: the frames, or the failed step and its error.
fn cantilever_run<S: Scalar>(
    model: Model,
    g: f64,
    dt: f64,
    steps: usize,
) -> Result<Vec<Vec<[f64; 2]>>, (usize, motes::StepError)> {
    let (rest, tris) = strip(20, 2, 0.5);
    let material = Material::new(model, s::<S>(1000.0), s::<S>(1000.0)).unwrap();
    let mut sys = hanging_membrane((&rest, &tris), material, 1.0, |p| p[0] == 0.0, g);
    let mut solver = BackwardEuler::default();
    (0..steps)
        .map(|n| {
            sys.step(&mut solver, s(dt)).map_err(|err| (n, err))?;
            Ok(sys.positions().iter().map(|p| p.map(|c| c.to_f64())).collect())
        })
        .collect()
}

/// The largest displacement from the cantilever's rest shape over `frames`.
fn cantilever_reach(frames: &[Vec<[f64; 2]>]) -> f64 {
    let (rest, _) = strip(20, 2, 0.5);
    cantilever_deviation(frames, &vec![rest; frames.len()])
}

/// The largest distance between a node in `a` and the same node in the same frame of `b`.
fn cantilever_deviation(a: &[Vec<[f64; 2]>], b: &[Vec<[f64; 2]>]) -> f64 {
    let pairs = a.iter().zip(b).flat_map(|(a, b)| a.iter().zip(b));
    pairs.map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1])).fold(0.0, f64::max)
}

/// Where Q16.16 backward Euler stops on that cantilever (g = 1): its linear system, scaled to
/// a largest node mass of 1, has `h^2 mu / m` of 250 at `dt = 1/4`, where it runs (within
/// 1.5e-4 of the f64 displacement over 5 s), and 1000 at `dt = 1/2`, where CG's inner products
/// leave the format and the first step fails with `NotConverged`.
#[test]
fn fixed_point_cantilevers_stop_at_the_formats_range() {
    let wide = cantilever_run::<f64>(Model::Linear, 1.0, 0.25, 20).unwrap();
    let narrow = cantilever_run::<I16F16>(Model::Linear, 1.0, 0.25, 20).unwrap();
    let (worst, reach) = (cantilever_deviation(&wide, &narrow), cantilever_reach(&wide));
    println!("Q16.16 dt 1/4: {:.3e} of the displacement {reach:.3}", worst / reach);
    assert!(worst <= 1e-3 * reach, "{worst:.3e} from f64 (displacement {reach:.3})");
    let result = cantilever_run::<I16F16>(Model::Linear, 1.0, 0.5, 1);
    assert!(matches!(result, Err((0, motes::StepError::NotConverged { .. }))), "{:?}", result.err());
}

/// Q16.16 backward Euler converges on stiff cantilevers, where a unit of position (2^-16)
/// moves a node's `h f / m` by about 2e-2, against the load's `h g` of 5e-2 and 5e-3 here:
/// the residual is corrected for the positions' rounding, what rounding the corotated
/// rotation leaves is below the load, and the solve ends when its corrections move no node by
/// more than two units. Measured (largest deviation from f64 over the 100 frames, relative to
/// the largest f64 displacement, 0.60 with g = 0.1 and 5.5 to 6.0 with g = 1): Q16.16 linear
/// 6.6e-5 (g 1) and 6.4e-4 (g 0.1), corotated 1.2e-4 and 8.3e-4; f32 3.9e-7 to 7.4e-4. Without
/// the correction for rounding Q16.16 reached 3.9e-3 (linear, g 0.1), and before the solver
/// ended on corrections at the positions' resolution it failed at the first step. Bound: the
/// 1e-3 of the displacement that the fixed-point promise asks for.
#[test]
fn fixed_point_stiff_cantilevers_keep_to_f64() {
    for model in [Model::Linear, Model::Corotated] {
        for g in [1.0, 0.1] {
            let wide = cantilever_frames::<f64>(model, g);
            let reach = cantilever_reach(&wide);
            for (name, narrow) in
                [("f32", cantilever_frames::<f32>(model, g)), ("Q16.16", cantilever_frames::<I16F16>(model, g))]
            {
                let worst = cantilever_deviation(&wide, &narrow);
                println!("{name} {model:?} g {g}: {:.3e} of the displacement {reach:.3}", worst / reach);
                assert!(
                    worst <= 1e-3 * reach,
                    "{name} {model:?} g {g}: {worst:.3e} from f64 (displacement {reach:.3})"
                );
            }
        }
    }
}

/// A 40 x 4 sheet of linear triangles (spacing 1/4, mu = lambda = 1000, density 1, sides
/// pinned) under a gravity of 0.02, one backward-Euler step of 1/4: in f32 the forces round by
/// more than the load (positions up to 10 at 2^-20 resolution through elements of stiffness
/// 1000: about 2e-2 in velocity units, against the load's `h g` = 5e-3), so no Newton iterate
/// improves on the old velocity. That step must fail with `Unresolvable`, the state unchanged,
/// never return the unmoved sheet (nor in Q16.16); in f64 the middle node sags (-9.0e-4 after
/// the step).
fn sagging_strip<S: Scalar>() -> (Result<(), motes::StepError>, bool, f64) {
    let (rest, tris) = strip(40, 4, 0.25);
    let material = Material::new(Model::Linear, s::<S>(1000.0), s::<S>(1000.0)).unwrap();
    let mut sys = hanging_membrane((&rest, &tris), material, 1.0, |p| p[0] == 0.0 || p[0] == 10.0, 0.02);
    let before: Vec<[S; 2]> = sys.positions().to_vec();
    let result = sys.step(&mut BackwardEuler::default(), s(0.25));
    let unchanged = sys.positions() == &before[..];
    (result, unchanged, sys.positions()[20 * 5][1].to_f64())
}

#[test]
fn a_load_below_the_forces_rounding_is_an_error_not_a_still_answer() {
    let (result, unchanged, _) = sagging_strip::<f32>();
    assert!(matches!(result, Err(motes::StepError::Unresolvable { .. })), "{result:?}");
    assert!(unchanged);
    let (result, _, sag) = sagging_strip::<f64>();
    result.unwrap();
    // Q16.16: the step's linear system, scaled to a largest mass of 1, has `h^2 k / m` in the
    // thousands, and its inner products leave the format at the second CG iteration; the
    // tiny correction of that broken-down solve once passed for convergence (Ok, no sag)
    let (result, unchanged, _) = sagging_strip::<I16F16>();
    assert!(matches!(result, Err(motes::StepError::NotConverged { .. })), "{result:?}");
    assert!(unchanged);
    assert!(sag < -8e-4 && sag > -1e-3, "f64 sag {sag}");
}
