//! The seed's lattice sub-step timed the way `../shared/bench/lattice_*.cpp` time it, with the
//! same arguments and output, for `benches/compare.sh`:
//!
//! ```text
//! cargo run --release --features std --example lattice_timing -- KIND [C] [STEPS]
//! ```
//!
//! KIND `grid` is a `System`-like `DynSystem` with `GridSprings`, `grid-gd` the grid followed by
//! gravity and drag (one fused pass), `list` the same with a `Vec` of `Spring`s (all f32), `grid-f64` and `grid-q16` the grid in f64 and Q16.16, `naive` the
//! plain Rust baseline of `motes_testkit::lattice`. Prints
//! `checksum X ns_per_substep Y ns_per_particle_substep Z`.

use fixed::types::I16F16;
use motes::{Drag, DynSystem, Force, ForwardEuler, Gravity, GridSprings, Scalar};
use motes_testkit::lattice::{Naive, checksum, lattice_particles, lattice_springs};
use std::process::ExitCode;
use std::time::Instant;

fn run<S: Scalar, F: Force<S, 3>>(c: usize, steps: usize, forces: F) -> Result<(f64, f64), motes::StepError> {
    let mut sys = DynSystem::new(&lattice_particles::<S>(c), forces).map_err(|_| motes::StepError::InvalidTimeStep)?;
    let dt = S::from_f64(0.01).ok_or(motes::StepError::InvalidTimeStep)?;
    // Allocated before the clock starts, as the C++ programs allocate theirs.
    sys.reserve::<ForwardEuler>();
    let t0 = Instant::now();
    for _ in 0..steps {
        sys.step(&mut ForwardEuler, dt)?;
    }
    let ns = t0.elapsed().as_nanos() as f64 / steps as f64;
    Ok((checksum(sys.positions().iter().map(|p| p.map(S::to_f64))), ns))
}

fn grid<S: Scalar>(c: usize) -> Result<GridSprings<S>, motes::StepError> {
    let bad = motes::StepError::InvalidTimeStep;
    let (k, b) = (S::from_f64(1.0).ok_or(bad)?, S::from_f64(0.2).ok_or(bad)?);
    GridSprings::new(c + 1, c + 1, k).and_then(|g| g.with_damping(b)).map_err(|_| bad)
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let kind = args.first().map_or("grid", String::as_str);
    let c: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(40);
    let steps: usize = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(4000);
    if c < 2 || steps == 0 {
        eprintln!("usage: lattice_timing grid|grid-gd|grid-f64|grid-q16|list|naive [C >= 2] [STEPS >= 1]");
        return ExitCode::from(2);
    }
    let n = (c + 1) * (c + 1);
    let result = match kind {
        "grid" => grid::<f32>(c).and_then(|g| run(c, steps, g)),
        "grid-gd" => grid::<f32>(c).and_then(|g| {
            let bad = motes::StepError::InvalidTimeStep;
            let (gravity, drag) = (Gravity::new([0.0, 0.0, -9.81]).map_err(|_| bad)?, Drag::new(0.1).map_err(|_| bad)?);
            run(c, steps, (g, gravity, drag))
        }),
        "grid-f64" => grid::<f64>(c).and_then(|g| run(c, steps, g)),
        "grid-q16" => grid::<I16F16>(c).and_then(|g| run(c, steps, g)),
        "list" => run::<f32, _>(c, steps, lattice_springs::<f32>(c)),
        "naive" => {
            let mut naive = Naive::new(c);
            let t0 = Instant::now();
            for _ in 0..steps {
                naive.step();
            }
            let ns = t0.elapsed().as_nanos() as f64 / steps as f64;
            Ok((checksum(naive.x.iter().map(|p| p.map(f64::from))), ns))
        }
        other => {
            eprintln!("unknown kind {other:?}: grid, grid-f64, grid-q16, list or naive");
            return ExitCode::from(2);
        }
    };
    match result {
        Ok((sum, ns)) => {
            println!("checksum {sum:.6} ns_per_substep {ns:.1} ns_per_particle_substep {:.3}", ns / n as f64);
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("step failed: {e}");
            ExitCode::FAILURE
        }
    }
}
