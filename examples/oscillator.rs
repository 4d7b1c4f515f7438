//! The seed's damped spring, integrated with Forward Euler next to the exact solution.
//!
//! Run: `cargo run --release --example oscillator`

use motes::{AnchorSpring, DampedOscillator, ForwardEuler, Particle, System};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (m, k, b) = (1.0_f64, 4.0, 0.4);
    let (x0, v0) = (1.0, 0.0);
    let (frame, substeps, frames) = (0.1, 10, 50);
    let spring = AnchorSpring::new(0, [0.0], k, b)?;
    let mut sys = System::new([Particle::free([x0], [v0], m)?], [spring])?;
    let exact = DampedOscillator::new(m, k, b)?;
    println!(
        "m x'' = -k x - b x'  (m = {m}, k = {k}, b = {b}, {:?}), Forward Euler dt = {}",
        exact.regime(),
        frame / f64::from(substeps)
    );
    println!("{:>6} {:>12} {:>12} {:>12} {:>12} {:>10}", "t", "x euler", "x exact", "v euler", "v exact", "|dx|");
    for f in 0..=frames {
        let t = f64::from(f) * frame;
        let (x, v) = (sys.position(0).ok_or("no particle")?[0], sys.velocity(0).ok_or("no particle")?[0]);
        let e = exact.state_at(x0, v0, t);
        println!(
            "{t:>6.2} {x:>12.6} {:>12.6} {v:>12.6} {:>12.6} {:>10.2e}",
            e.position,
            e.velocity,
            (x - e.position).abs()
        );
        sys.advance(&mut ForwardEuler, frame, substeps)?;
    }
    Ok(())
}
