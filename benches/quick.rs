mod common;
use common::*;
use mote::{DynSystem, ForwardEuler};
use std::time::Instant;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mode = args.get(1).cloned().unwrap_or("all".into());
    let c: usize = args.get(2).map_or(40, |a| a.parse().unwrap());
    let steps: usize = args.get(3).map_or(4000, |a| a.parse().unwrap());
    let n = (c + 1) * (c + 1);
    let report = |name: &str, t: Instant, sum: f64| {
        let ns = t.elapsed().as_nanos() as f64 / steps as f64;
        println!("{name} checksum {sum:.6} ns_per_particle_substep {:.3}", ns / n as f64);
    };
    let grid = mote::GridSprings::new(c + 1, c + 1, 1.0f32).unwrap().with_damping(0.2).unwrap();
    if mode == "all" || mode == "list" {
        let mut sys = DynSystem::new(&lattice_particles::<f32>(c), lattice_springs::<f32>(c)).unwrap();
        let t = Instant::now();
        for _ in 0..steps { sys.step(&mut ForwardEuler, 0.01).unwrap(); }
        report("mote-list", t, checksum((0..n).map(|i| sys.position(i).unwrap().map(f64::from))));
    }
    if mode == "all" || mode == "grid" {
        let mut sys = DynSystem::new(&lattice_particles::<f32>(c), grid).unwrap();
        let t = Instant::now();
        for _ in 0..steps { sys.step(&mut ForwardEuler, 0.01).unwrap(); }
        report("mote-grid", t, checksum((0..n).map(|i| sys.position(i).unwrap().map(f64::from))));
    }
    if mode == "all" || mode == "acc" {
        use mote::{Force, State};
        let ps = lattice_particles::<f32>(c);
        let x: Vec<[f32; 3]> = ps.iter().map(|p| p.position()).collect();
        let v: Vec<[f32; 3]> = ps.iter().map(|p| p.velocity()).collect();
        let m: Vec<f32> = vec![1.0; n];
        let mut f = vec![[0.0f32; 3]; n];
        let t = Instant::now();
        for _ in 0..steps { grid.accumulate(&State { position: &x, velocity: &v, mass: &m }, std::hint::black_box(&mut f)).unwrap(); }
        report("grid-accumulate", t, 0.0);
    }
    if mode == "long" {
        use mote::{Force, State};
        let (rows, cols) = (4usize, n / 4);
        let g = mote::GridSprings::new(rows, cols, 1.0f32).unwrap().with_damping(0.2).unwrap();
        let x: Vec<[f32; 3]> = (0..rows*cols).map(|i| [i as f32 * 0.01, 0.5, 0.0]).collect();
        let v = vec![[0.1f32; 3]; rows*cols];
        let m: Vec<f32> = vec![1.0; rows*cols];
        let mut f = vec![[0.0f32; 3]; rows*cols];
        let t = Instant::now();
        for _ in 0..steps { g.accumulate(&State { position: &x, velocity: &v, mass: &m }, std::hint::black_box(&mut f)).unwrap(); }
        report("long-accumulate", t, 0.0);
    }
    if mode == "all" || mode == "naive" {
        let mut nv = Naive::new(c);
        let t = Instant::now();
        for _ in 0..steps { nv.step(); }
        report("naive", t, checksum(nv.x.iter().map(|p| p.map(f64::from))));
    }
}
