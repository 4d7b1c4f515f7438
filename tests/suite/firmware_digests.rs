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
