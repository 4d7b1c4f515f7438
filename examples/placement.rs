//! How much the native 41 x 41 f32 lattice step depends on where the allocator puts the
//! system's arrays: for each padding size, a block of that many bytes is allocated first (and
//! kept), then the system; prints the positions' and velocities' offsets within a 64-byte
//! cache line and the best of 5 timings of 2000 steps, in ns per particle-sub-step.
//!
//! ```text
//! RUSTFLAGS="-C target-cpu=native" cargo run --release --features std --example placement
//! ```

use motes::{DynSystem, ForwardEuler, GridSprings};
use motes_testkit::lattice::lattice_particles;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let c = 40;
    let n = (c + 1) * (c + 1);
    println!("{:>6} {:>6} {:>6} {:>8}", "pad", "x%64", "v%64", "ns");
    for pad in [0_usize, 16, 32, 48, 64, 128, 256, 512, 1024, 2048, 3072] {
        let padding = vec![1_u8; pad];
        let grid = GridSprings::new(c + 1, c + 1, 1.0_f32)?.with_damping(0.2)?;
        let mut sys = DynSystem::new(&lattice_particles::<f32>(c), grid)?;
        sys.step(&mut ForwardEuler, 0.01)?;
        let mut best = f64::MAX;
        for _ in 0..5 {
            let t0 = Instant::now();
            for _ in 0..2000 {
                sys.step(&mut ForwardEuler, 0.01)?;
            }
            best = best.min(t0.elapsed().as_nanos() as f64 / 2000.0 / n as f64);
        }
        let (x, v) = (sys.positions().as_ptr() as usize, sys.velocities().as_ptr() as usize);
        println!("{pad:>6} {:>6} {:>6} {best:>8.3}", x % 64, v % 64);
        drop(padding);
    }
    Ok(())
}
