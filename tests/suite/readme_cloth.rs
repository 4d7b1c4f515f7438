//! The README's embedded example (`firmware/src/bin/readme_cloth.rs`): the README holds it
//! verbatim; on the host its Q16.16 run prints the line committed in
//! `firmware/readme_cloth.txt` (which CI requires of every board), and agrees with the same
//! cloth in f64.

use motes::prelude::*;
use motes::{Cloth, Links, Pin};

const ROWS: usize = 6;
const COLS: usize = 6;
const N: usize = ROWS * COLS;
const M: usize = Cloth::<I16F16>::spring_count(ROWS, COLS, Links::STRUCTURAL_SHEAR);
type Sim<S> = System<S, ([Spring<S>; M], Gravity<S, 3>, Drag<S>), N, 3>;

/// The firmware's `run` for scalar `S` with step `dt` (the advisor's half when `None`):
/// the step used and the bottom-right corner after 1000 steps.
fn run<S: Scalar>(dt: Option<S>) -> (S, [S; 3]) {
    let v = |x: f64| S::from_f64(x).unwrap();
    let empty = ([Spring::placeholder(); M], Gravity::zero(), Drag::zero());
    let mut sim: Box<Sim<S>> = Box::new(System::empty(empty));
    let cloth = Cloth::new(ROWS, COLS, v(0.1), v(0.05))
        .unwrap()
        .with_springs(v(40.0), v(0.1), Links::STRUCTURAL_SHEAR)
        .unwrap();
    let cloth = cloth.with_pinned(Pin::TopRow);
    let forces = sim.forces_mut();
    cloth.write_springs(&mut forces.0).unwrap();
    forces.1 = Gravity::new([S::ZERO, v(-9.81), S::ZERO]).unwrap();
    forces.2 = Drag::new(v(0.02)).unwrap();
    sim.fill(|i| cloth.particle(i)).unwrap();
    let dt = dt.unwrap_or_else(|| {
        let limit = sim.stable_dt_as_scalar::<SymplecticEuler>().unwrap().unwrap();
        limit.checked_div(v(2.0)).unwrap()
    });
    for _ in 0..1000 {
        sim.step(&mut SymplecticEuler, dt).unwrap();
    }
    (dt, sim.position(N - 1).unwrap())
}

#[test]
fn readme_holds_the_example_verbatim() {
    let readme = include_str!("../../README.md");
    let example = include_str!("../../firmware/src/bin/readme_cloth.rs");
    assert!(readme.contains(example.trim_end()), "README.md must hold firmware/src/bin/readme_cloth.rs verbatim");
}

#[test]
fn host_prints_the_committed_line_and_agrees_with_f64() {
    let (dt, corner) = run::<I16F16>(None);
    let line = format!("dt {} corner {} {} {}", dt, corner[0], corner[1], corner[2]);
    assert_eq!(line, include_str!("../../firmware/readme_cloth.txt").trim_end());
    // The same steps in f64 (dt exactly as Q16.16 has it): Q16.16 rounds each of 1000 steps'
    // increments to 2^-16 (1.5e-5); the corner agrees to 100 such units.
    let (_, exact) = run::<f64>(Some(dt.to_f64()));
    for (q, e) in corner.iter().zip(exact) {
        assert!((q.to_f64() - e).abs() < 100.0 / 65_536.0, "{} vs {e}", q.to_f64());
    }
    // and the cloth hangs: the corner has dropped below its start at y = -0.5
    assert!(exact[1] < -0.55, "{exact:?}");
}
