//! Stable regression tests for the `scenario` fuzz target: every recorded input replayed through
//! the same harness (`motes_testkit::fuzz::scenario`), and the harness's invariants as proptest
//! properties (never a panic; every rejection names a field or a line).

use motes_testkit::fuzz::scenario;

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

#[test]
fn every_recorded_scenario_input_passes() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut inputs: Vec<std::path::PathBuf> = std::fs::read_dir(root.join("tests/fuzz_regressions"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().unwrap().to_str().unwrap().starts_with("scenario-"))
        .collect();
    // the committed seed corpus too
    inputs.extend(std::fs::read_dir(root.join("fuzz/corpus/scenario")).unwrap().map(|e| e.unwrap().path()));
    assert!(inputs.len() >= 9);
    for path in inputs {
        scenario::scenario(&std::fs::read(&path).unwrap());
    }
}

#[test]
fn shipped_scenarios_pass_the_harness_with_overrides() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let text = std::fs::read_to_string(path).unwrap();
        scenario::check_text(&text, &[]);
        scenario::check_text(&text, &["simulation.dt=-1".to_owned(), "simulation.scalar=\"q8.24\"".to_owned()]);
    }
}

fn config() -> Config {
    Config { cases: 256, rng_seed: RngSeed::Fixed(0x746f_6d6c), failure_persistence: None, ..Config::default() }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn arbitrary_bytes_never_panic(data in prop::collection::vec(any::<u8>(), 0..512)) {
        scenario::scenario(&data);
    }

    #[test]
    fn structured_toml_never_panics(data in prop::collection::vec(any::<u8>(), 0..1024)) {
        let mut bytes = vec![0u8];
        bytes.extend(data);
        scenario::scenario(&bytes);
    }
}
