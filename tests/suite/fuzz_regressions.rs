//! Stable regression tests for the fuzz targets: every input the fuzzers ever failed on
//! (`tests/fuzz_regressions/`, named `TARGET-what`) replayed through the same harness code
//! (`motes_testkit::fuzz::step`, which the fuzz targets run), plus the same invariants as proptest properties over
//! arbitrary bytes, so that `cargo test` checks them on every run.

use motes_testkit::by_dimension;
use motes_testkit::fuzz::{contact, step};

use fixed::types::{I8F24, I16F16};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use step::{differential, energy, grid_steps, run, steps};

fn replay(target: &str, data: &[u8]) {
    match target {
        "step_f32" => run(data, |u| by_dimension!(u, steps::<f32>)),
        "step_fixed" => {
            run(
                data,
                |u| if u.arbitrary()? { by_dimension!(u, steps::<I16F16>) } else { by_dimension!(u, steps::<I8F24>) },
            )
        }
        "step_grid" => run(data, |u| {
            if u.arbitrary()? { by_dimension!(u, grid_steps::<I16F16>) } else { by_dimension!(u, grid_steps::<f32>) }
        }),
        "energy" => run(data, |u| match u.int_in_range(1..=3u8)? {
            1 => energy::<1>(u),
            2 => energy::<2>(u),
            _ => energy::<3>(u),
        }),
        "differential" => run(data, |u| match u.int_in_range(1..=3u8)? {
            1 => differential::<1>(u),
            2 => differential::<2>(u),
            _ => differential::<3>(u),
        }),
        "contact" => run(data, |u| match (u.int_in_range(2..=3u8)?, u.arbitrary::<bool>()?) {
            (2, false) => contact::contact_steps::<f32, 2>(u),
            (2, true) => contact::contact_steps::<I16F16, 2>(u),
            (_, false) => contact::contact_steps::<f32, 3>(u),
            (_, true) => contact::contact_steps::<I16F16, 3>(u),
        }),
        "scenario" => {} // replayed by cli/tests/fuzz_scenario.rs (needs the host tool)
        other => panic!("unknown fuzz target {other}"),
    }
}

#[test]
fn every_recorded_fuzz_input_passes() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz_regressions");
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_str().unwrap().to_owned();
        let target = name.split('-').next().unwrap();
        replay(target, &std::fs::read(&path).unwrap());
        count += 1;
    }
    assert!(count >= 2, "regression inputs missing from {}", dir.display());
}

fn config() -> Config {
    Config { cases: 128, rng_seed: RngSeed::Fixed(0x6675_7a7a), failure_persistence: None, ..Config::default() }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn step_f32_invariants(data in prop::collection::vec(any::<u8>(), 0..1024)) {
        replay("step_f32", &data);
    }

    #[test]
    fn step_fixed_invariants(data in prop::collection::vec(any::<u8>(), 0..1024)) {
        replay("step_fixed", &data);
    }

    #[test]
    fn step_grid_invariants(data in prop::collection::vec(any::<u8>(), 0..2048)) {
        replay("step_grid", &data);
    }

    #[test]
    fn energy_invariants(data in prop::collection::vec(any::<u8>(), 0..1024)) {
        replay("energy", &data);
    }

    #[test]
    fn contact_invariants(data in prop::collection::vec(any::<u8>(), 0..2048)) {
        replay("contact", &data);
    }

    #[test]
    fn differential_invariants(data in prop::collection::vec(any::<u8>(), 0..1024)) {
        replay("differential", &data);
    }
}
