//! The firmware's scenarios (`motes_testkit::scenarios`) run on the host give
//! digests bit-identical to the committed ones, which `.ci/run` also requires of every emulated
//! board (Cortex-M4F with hardware f32, Cortex-M3 and Cortex-M0 with soft float): Rust does not
//! fuse multiply-adds on its own and libm is the same code everywhere, so f32 is expected to be
//! as identical as Q16.16, and it is.

use motes_testkit::scenarios;

#[test]
fn host_digests_equal_the_boards() {
    let expected = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/firmware/digests.txt")).unwrap();
    let mut got = String::new();
    scenarios::all::<true>(&mut |name, result| {
        let d = result.unwrap_or_else(|e| panic!("{name}: {e}"));
        got.push_str(&format!("{name} {d:08x}\n"));
    });
    assert_eq!(got, expected);
}

/// The firmware's Q16.16 corotated membrane (backward Euler, 10 steps of 0.1) against the same
/// scenario in f64: every coordinate within 2e-4, about 13 LSB (measured 3.4e-5, 2.2 LSB): the
/// rounding of the rest data, the SVD's rotations and each Newton residual (solved to its
/// rounding floor, a few LSB in velocity, times h = 0.1 per step) over 10 steps.
#[test]
fn membrane_follows_f64() {
    use motes::fixed::types::I16F16;
    let x: Vec<[f64; 2]> = scenarios::membrane(|x: &[[f64; 2]], _: &[[f64; 2]]| x.to_vec()).unwrap();
    let xq: Vec<[I16F16; 2]> = scenarios::membrane(|x: &[[I16F16; 2]], _: &[[I16F16; 2]]| x.to_vec()).unwrap();
    let worst =
        x.iter().flatten().zip(xq.iter().flatten()).map(|(a, b)| (a - b.to_num::<f64>()).abs()).fold(0.0, f64::max);
    let moved = x.iter().flatten().zip(scenarios_rest()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    println!("membrane: Q16.16 within {worst:.2e} of f64; nodes moved up to {moved:.3}");
    assert!(worst < 2e-4, "{worst}");
    assert!(moved > 0.01, "the membrane relaxes: {moved}");
}

/// The membrane's starting positions in f64.
fn scenarios_rest() -> Vec<f64> {
    use scenarios::MEMBRANE_NODES;
    let particle = motes::Particle::pinned([0.0_f64; 2], [0.0; 2]).unwrap();
    let element = motes::Simplex::new(&[0, 1, 2], &[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]).unwrap();
    let (mut elements, mut particles) = ([element; scenarios::MEMBRANE_TRIANGLES], [particle; MEMBRANE_NODES]);
    scenarios::membrane_parts(&mut elements, &mut particles).unwrap();
    particles.iter().flat_map(|p| p.position()).collect()
}
