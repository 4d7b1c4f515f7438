//! End-to-end tests of the `motes` binary: every command, every shipped scenario, every error path.

use std::path::{Path, PathBuf};

use assert_cmd::Command;
use fixed::types::I16F16;
use predicates::prelude::*;

fn motes() -> Command {
    Command::cargo_bin("motes").unwrap()
}

fn scenarios() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios")
}

fn scenario(name: &str) -> PathBuf {
    scenarios().join(format!("{name}.toml"))
}

/// Writes `text` as a scenario file in `dir`.
fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

const OSC: &str = "[simulation]\nscalar = \"f64\"\ndimensions = 1\nintegrator = \"forward-euler\"\ndt = 0.01\nsteps = 100\n\n[[particle]]\nposition = [1.0]\nmass = 1.0\n\n[[anchor]]\nparticle = 0\nat = [0.0]\nstiffness = 4.0\ndamping = 0.4\n";

fn csv_rows(path: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(path).unwrap().lines().skip(1).map(|l| l.split(',').map(str::to_owned).collect()).collect()
}

/// Every shipped scenario runs, writing CSV, USD and PNG with the expected shape; without
/// output flags, the USD and the PNG go into `--out`.
#[test]
fn every_shipped_scenario_runs() {
    let dir = tempfile::tempdir().unwrap();
    let mut names: Vec<String> = std::fs::read_dir(scenarios())
        .unwrap()
        .filter_map(|e| {
            let path = e.ok()?.path();
            (path.extension()? == "toml").then(|| path.file_stem()?.to_str().map(str::to_owned))?
        })
        .collect();
    // the implicit finite-element and 3D contact scenarios first: they take most of the time, and
    // started first on the workers, the workers end together
    let slow =
        |name: &str| ["membrane-stretch", "demo3d", "ground-collision", "gmsh-"].iter().any(|p| name.starts_with(p));
    names.sort_by_key(|name| (!slow(name), name.clone()));
    assert!(names.len() >= 9, "{names:?}");
    // each scenario is its own run of the tool: they run on as many workers as there are cores
    let next = std::sync::atomic::AtomicUsize::new(0);
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get()).min(names.len());
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| {
                while let Some(name) = names.get(next.fetch_add(1, std::sync::atomic::Ordering::Relaxed)) {
                    check_shipped_scenario(dir.path(), name);
                }
            });
        }
    });
    let out = dir.path().join("defaults");
    motes().args(["run", "--quiet", "--out"]).arg(&out).arg(scenario("hanging-chain")).assert().success();
    let mut written: Vec<String> =
        std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    written.sort();
    assert_eq!(written, ["hanging-chain.gif", "hanging-chain.png", "hanging-chain.usda"]);
    let gif = std::fs::read(out.join("hanging-chain.gif")).unwrap();
    assert_eq!(&gif[..6], b"GIF89a");
    assert_eq!((u16::from_le_bytes([gif[6], gif[7]]), u16::from_le_bytes([gif[8], gif[9]])), (400, 320));
}

/// One shipped scenario of `every_shipped_scenario_runs`, its outputs written in `dir`.
fn check_shipped_scenario(dir: &Path, name: &str) {
    let file = |ext: &str| dir.join(format!("{name}.{ext}"));
    motes()
        .args(["run", "--quiet", "--csv"])
        .arg(file("csv"))
        .arg("--usd")
        .arg(file("usda"))
        .arg("--plot")
        .arg(file("png"))
        .arg(scenario(name))
        .assert()
        .success();
    let text = std::fs::read_to_string(scenario(name)).unwrap();
    let dims = if text.contains("dimensions = 1") {
        1
    } else if text.contains("dimensions = 2") {
        2
    } else {
        3
    };
    let csv = std::fs::read_to_string(file("csv")).unwrap();
    let header = ["frame,time,particle,x", "frame,time,particle,x,y", "frame,time,particle,x,y,z"][dims - 1];
    assert!(csv.starts_with(&format!("{header},v")), "{name}: {}", csv.lines().next().unwrap());
    assert_eq!(csv.lines().next().unwrap().split(',').count(), 3 + 2 * dims);
    let usd = std::fs::read_to_string(file("usda")).unwrap();
    assert!(usd.starts_with("#usda 1.0"));
    assert!(
        usd.contains(if text.contains("[lattice]") || text.contains("[mesh]") { "def Mesh" } else { "def Points" }),
        "{name}"
    );
    assert!(usd.contains(if dims == 2 { "upAxis = \"Y\"" } else { "upAxis = \"Z\"" }), "{name}");
    let png = std::fs::read(file("png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{name}");
    let size = |at: usize| u32::from_be_bytes([png[at], png[at + 1], png[at + 2], png[at + 3]]);
    assert_eq!((size(16), size(20)), (1280, 900), "{name}");
}

/// The main demo (the seed's pinch, latticeMeshElasticityTest2): 401 frames of 1681 nodes, the
/// boundary fixed, the block released and falling back, energy-like motion decaying.
#[test]
fn the_pinch_demo_matches_the_seed_setup() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("pinch.csv");
    motes()
        .args(["run", "--quiet", "--csv"])
        .arg(&csv)
        .arg(scenario("lattice-mesh-elasticity-test2"))
        .assert()
        .success();
    let rows = csv_rows(&csv);
    assert_eq!(rows.len(), 401 * 1681);
    let z = |frame: usize, node: usize| rows[frame * 1681 + node][5].parse::<f32>().unwrap();
    let centre = 20 * 41 + 20;
    assert_eq!(z(0, centre), 0.5); // lifted by dx * 0.25 * 80
    assert!(z(0, centre - 41 * 3) > 0.0 && z(0, centre - 41 * 3) < 0.5); // relaxed around the held block
    assert!(z(400, centre).abs() < 0.25); // released: fell back
    for frame in [0, 200, 400] {
        assert_eq!(z(frame, 0), 0.0); // boundary pinned
        // time = sub-steps * dt, dt being the f32 value of 0.01
        let time = rows[frame * 1681][1].parse::<f64>().unwrap();
        assert!((time - (frame * 10) as f64 * f64::from(0.01_f32)).abs() < 1e-12, "{time}");
    }
}

/// CSV numbers parse back to exactly the scalar's values.
#[test]
fn csv_numbers_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "osc.toml", OSC);
    for (scalar, check) in [
        ("f64", Box::new(|s: &str| s.parse::<f64>().unwrap().to_string() == s) as Box<dyn Fn(&str) -> bool>),
        ("f32", Box::new(|s: &str| s.parse::<f32>().unwrap().to_string() == s)),
        ("q16.16", Box::new(|s: &str| s.parse::<I16F16>().unwrap().to_string() == s)),
    ] {
        let csv = dir.path().join(format!("{scalar}.csv"));
        motes()
            .args(["run", "--quiet", "--csv"])
            .arg(&csv)
            .arg(&path)
            .arg("--set")
            .arg(format!("simulation.scalar=\"{scalar}\""))
            .assert()
            .success();
        let rows = csv_rows(&csv);
        assert_eq!(rows.len(), 101);
        for row in &rows {
            for value in &row[3..] {
                assert!(check(value), "{scalar}: {value} does not round-trip");
            }
        }
        // frame 1 is one Forward Euler step from (1, 0): x = 1, v = -0.04
        assert_eq!(rows[1][3].parse::<f64>().unwrap(), 1.0);
        assert!((rows[1][4].parse::<f64>().unwrap() + 0.04).abs() < 1e-4);
    }
}

#[test]
fn csv_to_stdout_and_selected_outputs_only() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "osc.toml", OSC);
    let out = motes().args(["run", "--quiet", "--csv", "-"]).arg(&path).current_dir(dir.path()).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(text.lines().count(), 102);
    assert!(text.starts_with("frame,time,particle,x,vx\n0,0,0,1,0\n"));
    assert!(!dir.path().join("out").exists(), "explicit outputs only");
    let usd = dir.path().join("only.usda");
    motes().args(["run", "--quiet", "--usd"]).arg(&usd).arg(&path).current_dir(dir.path()).assert().success();
    assert!(usd.exists() && !dir.path().join("out").exists());
    motes()
        .args(["run", "--no-output"])
        .arg(&path)
        .current_dir(dir.path())
        .assert()
        .success()
        .stderr(predicate::str::contains("100 sub-steps, 101 frames"));
    assert!(!dir.path().join("out").exists());
}

#[test]
fn set_overrides_fields() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "osc.toml", OSC);
    let csv = dir.path().join("o.csv");
    motes()
        .args(["run", "--quiet", "--csv"])
        .arg(&csv)
        .arg(&path)
        .args(["--set", "simulation.dt=0.005", "--set", "simulation.steps=10", "--set", "particle.0.mass=2.0"])
        .assert()
        .success();
    let rows = csv_rows(&csv);
    assert_eq!(rows.len(), 11);
    assert_eq!(rows[10][1], "0.05");
    // v1 = -dt k x0 / m = -0.005 * 4 / 2
    assert_eq!(rows[1][4].parse::<f64>().unwrap(), -0.01);
}

/// `--set` takes bare words as strings and creates missing tables and array entries.
#[test]
fn set_creates_what_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "osc.toml", OSC);
    let check = |args: &[&str], expected: &str| {
        motes().arg("check").arg(&path).args(args).assert().success().stdout(predicate::str::contains(expected));
    };
    check(&["--set", "simulation.scalar=f32", "--set", "simulation.integrator=rk4"], "1D, f32, rk4,");
    check(&["--set", "simulation.scalar=q16.16"], "q16.16");
    check(&["--set", "particle.1.position=[2.0]", "--set", "particle.1.mass=1"], "ok (2 particles,");
    check(&["--set", "drag.coefficient=0.1"], "ok (1 particle,");
    let lattice = [
        "--set",
        "simulation.dimensions=2",
        "--set",
        "particle.0.position=[0.0, 0.0]",
        "--set",
        "anchor.0.at=[0.0, 0.0]",
        "--set",
        "lattice.cells=[2,2]",
        "--set",
        "lattice.spacing=0.1",
        "--set",
        "lattice.pinned=boundary",
    ];
    check(&lattice, "ok (10 particles, 2D");
    motes()
        .arg("check")
        .arg(&path)
        .args(["--set", "lattice.cells=[2,2]"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--set lattice.cells=[2,2]: missing field `spacing`"));
    motes()
        .arg("check")
        .arg(&path)
        .args(["--set", "particle.3.mass=1"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("index 3 out of range (\"particle\" has 1 entries; 1 appends one)"));
}

#[test]
fn check_advise_compare() {
    motes()
        .arg("check")
        .arg(scenario("lattice-mesh-elasticity-test2"))
        .assert()
        .success()
        .stdout(predicate::str::contains("ok (1681 particles, 3D, f32, forward-euler, dt 0.01, 4000 steps)"));
    motes()
        .arg("advise")
        .arg(scenario("oscillator-underdamped"))
        .assert()
        .success()
        .stdout(predicate::str::is_match(r"forward-euler +1\.000000e-1  dt inside").unwrap())
        .stdout(predicate::str::contains("rk4"));
    // drag (0.01 on 0.1 kg masses) no longer makes the advice collapse: the chain's own dt is
    // inside for its integrator
    motes()
        .arg("advise")
        .arg(scenario("hanging-chain"))
        .assert()
        .success()
        .stdout(predicate::str::is_match(r"symplectic-euler +2\.2[0-9]+e-2  dt inside").unwrap());
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "osc.toml", OSC);
    // drag alone, m = 1, c = 0.5: Forward Euler's limit is 2 m / c = 4, RK4's 2.785 m / c
    let drag = write(
        dir.path(),
        "drag.toml",
        "[simulation]\nscalar = \"q16.16\"\ndimensions = 1\nintegrator = \"rk4\"\ndt = 0.5\nsteps = 10\n\n\
         [[particle]]\nposition = [0.0]\nvelocity = [1.0]\nmass = 1.0\n\n[drag]\ncoefficient = 0.5\n",
    );
    motes()
        .arg("advise")
        .arg(&drag)
        .assert()
        .success()
        .stdout(predicate::str::is_match(r"forward-euler +4\.000000e0  dt inside").unwrap())
        .stdout(predicate::str::is_match(r"rk4 +5\.570[0-9]+e0  dt inside").unwrap());
    motes()
        .arg("advise")
        .arg(&path)
        .args(["--set", "simulation.dt=0.2"])
        .assert()
        .success()
        .stdout(predicate::str::is_match(r"forward-euler +1\.000000e-1  dt OUTSIDE").unwrap());
    motes()
        .arg("compare")
        .arg(scenario("oscillator-underdamped"))
        .assert()
        .success()
        .stdout(predicate::str::is_match(r"f64 +0\.000e0 +1001  completed").unwrap())
        .stdout(predicate::str::is_match(r"f32 +[0-9.]+e-[5-9] +1001  completed").unwrap())
        .stdout(predicate::str::is_match(r"q16\.16 +[0-9.]+e-[2-4] +1001  completed").unwrap());
    // compare reports a format that overflows
    motes()
        .arg("compare")
        .arg(&path)
        .args(["--set", "particle.0.position=[30000.0]"])
        .assert()
        .success()
        .stdout(predicate::str::contains("q16.16").and(predicate::str::contains("FAILED at sub-step 0")));
    // a Q16.16 membrane whose stiffness sums leave the format gets the bound of its f64 build
    // (5.2086e-6 for Forward Euler, as `advise` gives the same membrane in f64), not an
    // overflow of the advisor's own arithmetic
    motes()
        .arg("advise")
        .arg(scenario("membrane-stretch1"))
        .args(["--set", "simulation.scalar=\"q16.16\"", "--set", "material.mu=1e4", "--set", "material.lambda=1e4"])
        .assert()
        .success()
        .stdout(predicate::str::is_match(r"forward-euler +5\.2[0-9]+e-6  dt OUTSIDE").unwrap());
}

/// With `--set`, errors still name lines of the original file, or the option itself.
#[test]
fn overrides_keep_original_line_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "osc.toml", &OSC.replace("mass = 1.0", "mass = -1.0"));
    motes()
        .arg("check")
        .arg(&path)
        .args(["--set", "simulation.output_every=2"]) // a new key: shifts lines in the edited text
        .assert()
        .code(2)
        .stderr(predicate::str::contains("line 10: particle[0].mass: must be greater than zero"));
    motes()
        .arg("check")
        .arg(&path)
        .args(["--set", "particle.0.mass=-2.0"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--set particle.0.mass=-2.0: must be greater than zero (got -2)"));
}

/// Every rejection exits 2 with a message naming the field and line, and creates no file.
#[test]
fn bad_scenarios_exit_2_naming_field_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&str, &str, &str, &str); 16] = [
        ("mass = 1.0", "mass = -1.0", "line 10: particle[0].mass: must be greater than zero (got -1)", "negative mass"),
        ("mass = 1.0", "mass = nan", "line 10: particle[0].mass: must be finite", "NaN mass"),
        ("mass = 1.0\n", "", "line 9: particle[0].mass: missing", "missing mass"),
        ("dt = 0.01", "dt = 0.0", "line 5: simulation.dt: must be greater than zero", "zero dt"),
        ("dt = 0.01", "dt = \"x\"", "line 5: simulation.dt: invalid type: string \"x\", expected f64", "dt type"),
        (
            "dimensions = 1",
            "dimensions = 4",
            "line 3: simulation.dimensions: must be between 1 and 3 (got 4)",
            "dimensions",
        ),
        (
            "\"f64\"",
            "\"f16\"",
            "line 2: simulation.scalar: unknown value \"f16\"; expected one of f32, f64, q16.16, q8.24",
            "scalar",
        ),
        (
            "\"forward-euler\"",
            "\"leapfrog\"",
            "line 4: simulation.integrator: unknown value \"leapfrog\"",
            "integrator",
        ),
        ("particle = 0", "particle = 3", "line 13: anchor[0].particle: particle index 3 out of range", "index"),
        (
            "stiffness = 4.0",
            "stiffness = -4.0",
            "line 15: anchor[0].stiffness: must not be negative (got -4)",
            "stiffness",
        ),
        ("stiffness = 4.0", "stiffnes = 4.0", "line 15: anchor[0].stiffnes: unknown field `stiffnes`", "unknown field"),
        (
            "at = [0.0]",
            "at = [0.0, 1.0]",
            "line 14: anchor[0].at: must have 1 numbers, one per dimension (got 2)",
            "vector length",
        ),
        ("steps = 100", "steps = -1", "line 6: simulation.steps: must be between 0", "steps"),
        ("[[anchor]]", "[[anchor]", "line 12:", "syntax"),
        (
            "damping = 0.4",
            "damping = 0.4\n\n[[spring]]\na = 0\nb = 0\nstiffness = 1.0",
            "line 20: spring[0].b: a spring cannot connect particle 0 to itself",
            "self spring",
        ),
        (
            "mass = 1.0",
            "mass = 1.0\n\n[[particle]]\nposition = [2.0]\nmass = 1.0\n\n[[spring]]\na = 0\nb = 1\nstiffness = 1.0\nrest_length = -1.0",
            "rest_length: must not be negative",
            "rest length",
        ),
    ];
    for (from, to, message, what) in cases {
        assert!(OSC.contains(from), "{what}");
        let path = write(dir.path(), "bad.toml", &OSC.replacen(from, to, 1));
        for command in ["check", "run"] {
            let out_dir = dir.path().join("out");
            motes()
                .arg(command)
                .arg(&path)
                .args(if command == "run" { vec!["--out".to_owned(), out_dir.display().to_string()] } else { vec![] })
                .assert()
                .code(2)
                .stderr(predicate::str::contains(message).and(predicate::str::contains("bad.toml")));
            assert!(!out_dir.exists(), "{what}: {command} created outputs");
        }
    }
    // values the scalar cannot hold, and bad --set keys and files
    let path = write(dir.path(), "osc.toml", OSC);
    let fail = |args: &[&str], message: &str| {
        motes().args(args).arg(&path).assert().code(2).stderr(predicate::str::contains(message));
    };
    fail(
        &["check", "--set", "particle.0.position=[40000.0]", "--set", "simulation.scalar=\"q16.16\""],
        "--set particle.0.position=[40000.0]: 40000 cannot be represented in q16.16",
    );
    fail(
        &["check", "--set", "particle.0.mass=0.00001", "--set", "simulation.scalar=\"q16.16\""],
        "--set particle.0.mass=0.00001: fixed-point overflow",
    );
    // values the scalar cannot hold name their line
    let far = write(dir.path(), "far.toml", &OSC.replace("position = [1.0]", "position = [40000.0]"));
    motes().args(["check", "--set", "simulation.scalar=q16.16"]).arg(&far).assert().code(2).stderr(
        predicate::str::contains("far.toml: line 9: particle[0].position: 40000 cannot be represented in q16.16"),
    );
    let stiff = write(dir.path(), "stiff.toml", &OSC.replace("stiffness = 4.0", "stiffness = 1e30"));
    motes()
        .args(["check", "--set", "simulation.scalar=q16.16"])
        .arg(&stiff)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("line 15: anchor[0].stiffness: 1e30 cannot be represented in q16.16"));
    fail(&["check", "--set", "nothing.dt=1"], "--set nothing.dt=1: unknown field `nothing`");
    fail(&["check", "--set", "simulation.dt.x=1"], "--set simulation.dt.x=1: \"dt\" is a value, not a table");
    fail(&["check", "--set", "simulation.dt"], "expected KEY=VALUE");
    fail(&["check", "--set", "particle.9.mass=1"], "index 9 out of range");
    fail(&["check", "--set", "simulation.dt=@"], "VALUE is not a TOML value");
    motes().args(["check", "/nonexistent.toml"]).assert().code(2).stderr(predicate::str::contains("cannot read"));
    motes().args(["frobnicate"]).assert().code(2);
    motes().assert().code(2);
    // lattice errors
    let lattice = std::fs::read_to_string(scenario("lattice-mesh-elasticity-test4")).unwrap();
    let path = write(dir.path(), "l.toml", &lattice.replace("faces = \"triangles\"", "faces = \"hexagons\""));
    motes()
        .arg("check")
        .arg(&path)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("lattice.faces: unknown value \"hexagons\""));
    let path = write(dir.path(), "l.toml", &lattice.replace("faces = \"triangles\"", "motion = \"bend\""));
    motes()
        .arg("check")
        .arg(&path)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("lattice.motion: the bend needs simulation.dimensions = 3"));
    let path = write(dir.path(), "l.toml", &lattice.replace("cells = [40, 40]", "cells = [40, 0]"));
    motes()
        .arg("check")
        .arg(&path)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("lattice.cells[1]: must be between 1 and 4000"));
}

/// Divergence and overflow exit 3, name the sub-step, particle and reason, and keep the outputs
/// up to the last good frame.
#[test]
fn failures_exit_3_and_keep_good_frames() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "osc.toml", OSC);
    let csv = dir.path().join("d.csv");
    let usd = dir.path().join("d.usda");
    let diverge = ["--set", "anchor.0.stiffness=1e30", "--set", "simulation.dt=1.0", "--set", "simulation.steps=1000"];
    motes().args(["run", "--quiet", "--csv"]).arg(&csv).arg(&path).args(diverge).assert().code(3).stderr(
        predicate::str::is_match(
            r"simulation failed at sub-step \d+: particle 0: diverged \(non-finite position or velocity\)",
        )
        .unwrap(),
    );
    let rows = csv_rows(&csv);
    assert!(rows.len() > 2 && rows.len() < 1001, "{}", rows.len());
    assert!(rows.iter().flatten().skip(3).all(|v| v.parse::<f64>().unwrap().is_finite()));
    // USD holds 32-bit floats: the run stops at the first frame it cannot hold, and both
    // outputs end at the frame before
    motes()
        .args(["run", "--quiet", "--csv"])
        .arg(&csv)
        .arg("--usd")
        .arg(&usd)
        .arg(&path)
        .args(diverge)
        .assert()
        .code(3)
        .stderr(
            predicate::str::is_match(r"d\.usda: frame \d+: particle 0: .* does not fit USD's 32-bit floats").unwrap(),
        );
    let rows = csv_rows(&csv);
    assert!(rows.len() >= 2);
    assert!(rows.iter().all(|r| (r[3].parse::<f64>().unwrap() as f32).is_finite()), "positions fit f32");
    assert!(std::fs::read_to_string(&usd).unwrap().contains(&format!("endTimeCode = {}", rows.len() - 1)));
    motes()
        .args(["run", "--quiet", "--no-output"])
        .arg(&path)
        .args([
            "--set",
            "simulation.scalar=\"q16.16\"",
            "--set",
            "anchor.0.stiffness=4000",
            "--set",
            "simulation.dt=0.05",
        ])
        .assert()
        .code(3)
        .stderr(predicate::str::contains("simulation failed at sub-step 2: particle 0: fixed-point overflow"));
}

/// The .usda files open in the real USD library (usd-core), when CI provides it through
/// MOTES_PYTHON (a Python with `pxr`).
#[test]
fn usd_opens_in_pxr() {
    let Ok(python) = std::env::var("MOTES_PYTHON") else {
        eprintln!("MOTES_PYTHON not set: skipping the usd-core check (CI sets it)");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/read_usd.py");
    let cases = [
        ("lattice-mesh", "Mesh", 1681, 51, Some(1600)),
        ("lattice-mesh-elasticity-test4", "Mesh", 1681, 401, Some(3200)),
        ("hanging-chain", "Points", 10, 501, None),
        ("oscillator-underdamped", "Points", 1, 1001, None),
    ];
    for (name, prim, points, frames, faces) in cases {
        let usd = dir.path().join(format!("{name}.usda"));
        motes().args(["run", "--quiet", "--usd"]).arg(&usd).arg(scenario(name)).assert().success();
        let mut cmd = std::process::Command::new(&python);
        cmd.arg(&script).arg(&usd).arg(prim).arg(points.to_string()).arg(frames.to_string());
        if let Some(f) = faces {
            cmd.arg(f.to_string());
        }
        let out = cmd.output().unwrap();
        assert!(out.status.success(), "{name}: {}", String::from_utf8_lossy(&out.stderr));
        assert!(String::from_utf8_lossy(&out.stdout).starts_with("ok "));
    }
}

/// The prescribed bend puts the sheet on a half-cylinder at the last frame.
#[test]
fn the_bend_ends_on_a_half_cylinder() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("bend.csv");
    motes().args(["run", "--quiet", "--csv"]).arg(&csv).arg(scenario("lattice-mesh")).assert().success();
    let rows = csv_rows(&csv);
    let last = &rows[50 * 1681..];
    let radius = 40.0 * 0.025 / std::f64::consts::PI;
    for row in last {
        let (x, z) = (row[3].parse::<f64>().unwrap(), row[5].parse::<f64>().unwrap());
        // on the circle of radius r centred at (0, r)
        assert!((x.hypot(z - radius) - radius).abs() < 1e-5, "{x} {z}");
    }
}

/// A plain lattice runs on the lattice's kernel, anything else on the spring list; `--verbose`
/// says which, and the step loop's time per particle-sub-step.
#[test]
fn verbose_names_the_kernel() {
    let pinch = scenario("lattice-mesh-elasticity-test2");
    let run = |path: &Path| {
        let out = motes()
            .args(["run", "--no-output", "--verbose", "--set", "simulation.steps=10"])
            .arg(path)
            .output()
            .unwrap();
        assert!(out.status.success());
        String::from_utf8(out.stderr).unwrap()
    };
    let said = run(&pinch);
    assert!(said.contains("kernel: lattice (GridSprings"), "{said}");
    // "...: the steps took T s, X ns per particle-sub-step (frames included)"
    let line = said.lines().find(|l| l.contains("ns per particle-sub-step")).expect(&said);
    let words: Vec<&str> = line.split_whitespace().collect();
    let ns: f64 = words[words.iter().position(|&w| w == "ns").unwrap() - 1].parse().unwrap();
    assert!(ns > 0.0 && ns.is_finite(), "{line}");
    let dir = tempfile::tempdir().unwrap();
    let osc = write(dir.path(), "osc.toml", OSC);
    assert!(run(&osc).contains("kernel: spring list\n"));
    // Zero-rest-length springs go into the compact list; one rest length keeps the general one.
    let pair = |rest: f64| {
        let text = format!(
            "{OSC}\n[[particle]]\nposition = [2.0]\nmass = 1.0\n\n[[spring]]\na = 0\nb = 1\nstiffness = 1.0\nrest_length = {rest:?}\n"
        );
        write(dir.path(), &format!("pair-{rest}.toml"), &text)
    };
    assert!(run(&pair(0.0)).contains("kernel: spring list (ZeroLengthSpring"));
    assert!(run(&pair(0.5)).contains("kernel: spring list\n"));
    motes().args(["run", "--quiet", "--verbose"]).arg(&pinch).assert().failure();
}

/// The implicit solver's default, stated tolerance: the 40 x 40 membrane in f32 stays within
/// 1e-5 of f64 iterated to its resolution (`solver.tolerance = 0`) over its first 10 steps
/// (`benches/implicit.sh` measures 1.1e-6; iterating f32 to its resolution too gives about 2e-7),
/// and `--verbose` reports the iterations. Bad `[solver]` values are usage errors naming the
/// field.
/// The corotated plate softened to `mu = 100` at twice its step: the elements in compression
/// make the Newton direction's definite Jacobian too stiff, and without the line search on
/// the merit's slope f64 stalled at sub-step 10. Both scalars converge over the whole run and
/// agree: f32's Newton tolerance (6.4e-6 relative per step) over 75 damped steps gives 4.4e-6
/// measured; the bound is 1e-4.
#[test]
fn a_compressed_corotated_plate_converges_at_twice_its_step() {
    let dir = tempfile::tempdir().unwrap();
    let run = |scalar: &str| {
        let csv = dir.path().join(format!("{scalar}.csv"));
        let out = motes()
            .args(["run", "--quiet", "--set", "material.mu=100", "--set", "simulation.dt=0.04"])
            .args(["--set", "simulation.steps=75", "--set"])
            .arg(format!("simulation.scalar=\"{scalar}\""))
            .arg("--csv")
            .arg(&csv)
            .arg(scenario("gmsh-plate"))
            .output()
            .unwrap();
        assert!(out.status.success(), "{scalar}: {}", String::from_utf8_lossy(&out.stderr));
        csv_rows(&csv)
    };
    let (a, b) = (run("f64"), run("f32"));
    assert_eq!(a.len(), b.len());
    let mut worst = 0.0_f64;
    for (ra, rb) in a.iter().zip(&b) {
        for k in 3..5 {
            worst = worst.max((ra[k].parse::<f64>().unwrap() - rb[k].parse::<f64>().unwrap()).abs());
        }
    }
    assert!(worst <= 1e-4 && worst > 0.0, "f32 against f64: {worst:e}");
}

#[test]
fn implicit_solver_defaults_are_accurate_and_reported() {
    let dir = tempfile::tempdir().unwrap();
    let membrane = scenario("membrane-stretch1");
    let run = |scalar: &str, extra: &[&str], csv: &Path| {
        let out = motes()
            .args(["run", "--verbose", "--set", "simulation.steps=10", "--set"])
            .arg(format!("simulation.scalar=\"{scalar}\""))
            .args(extra)
            .arg("--csv")
            .arg(csv)
            .arg(&membrane)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8(out.stderr).unwrap()
    };
    let (wide, narrow) = (dir.path().join("f64.csv"), dir.path().join("f32.csv"));
    run("f64", &["--set", "solver.tolerance=0"], &wide);
    let said = run("f32", &[], &narrow);
    // "...: implicit solve: Newton iterations per step N (max M), CG iterations per step C (max K)"
    let line = said.lines().find(|l| l.contains("implicit solve: Newton iterations per step")).expect(&said);
    let words: Vec<&str> = line.split_whitespace().collect();
    let newton: f64 = words[words.iter().position(|&w| w == "step").unwrap() + 1].parse().unwrap();
    assert!((1.0..=3.0).contains(&newton), "{line}");
    let (a, b) = (csv_rows(&wide), csv_rows(&narrow));
    assert_eq!(a.len(), b.len());
    let mut worst = 0.0_f64;
    for (ra, rb) in a.iter().zip(&b).filter(|(r, _)| r[0] != "0") {
        for k in 3..5 {
            worst = worst.max((ra[k].parse::<f64>().unwrap() - rb[k].parse::<f64>().unwrap()).abs());
        }
    }
    assert!(worst <= 1e-5 && worst > 0.0, "f32 default against f64 to resolution: {worst:e}");
    for (field, value, says) in [
        ("solver.tolerance", "2.0", "must be below 1"),
        ("solver.stall_tolerance", "0.0", "must be greater than zero"),
        ("solver.cg_iterations", "0", "must be between 1 and"),
        ("solver.newton_iterations", "100000", "must be between 1 and"),
    ] {
        motes()
            .args(["run", "--no-output", "--set"])
            .arg(format!("{field}={value}"))
            .arg(&membrane)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(field).and(predicate::str::contains(says)));
    }
    motes()
        .args(["run", "--no-output", "--set", "simulation.scalar=\"q16.16\"", "--set", "solver.tolerance=1e-9"])
        .arg(&membrane)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("solver.tolerance").and(predicate::str::contains("resolution")));
}

/// Outputs are checked before the run: an output that is the scenario, two outputs on one
/// path, a directory that does not exist, and conflicting flags are usage errors (exit 2) that
/// write nothing and leave the scenario as it was.
#[test]
fn output_paths_are_checked_before_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "osc.toml", OSC);
    let csv = dir.path().join("o.csv");
    let refuse = |args: &[&str], message: &str| {
        motes()
            .arg("run")
            .arg(&path)
            .args(args)
            .current_dir(dir.path())
            .assert()
            .code(2)
            .stderr(predicate::str::contains(message));
        assert_eq!(std::fs::read_to_string(&path).unwrap(), OSC);
        assert!(!csv.exists() && !dir.path().join("out").exists(), "{args:?} wrote a file");
    };
    refuse(&["--csv", "osc.toml"], "osc.toml: is the scenario file");
    refuse(&["--usd", "./osc.toml"], "is the scenario file");
    refuse(&["--csv", "o.csv", "--usd", "o.csv"], "o.csv: is named for two outputs");
    refuse(&["--csv", "o.csv", "--usd", "missing/x.usda"], "missing/x.usda");
    refuse(&["--no-output", "--csv", "o.csv"], "cannot be used with");
    refuse(&["--csv", "o.csv", "--out", "elsewhere"], "cannot be used with");
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(left, [std::ffi::OsString::from("osc.toml")], "no temporary file left");
}

/// Runs and scenarios whose estimated memory or output is above the limits are refused with
/// the figures, before anything is built; the limits can be raised.
#[test]
fn oversized_runs_are_refused_with_the_figures() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "osc.toml", OSC);
    let csv = dir.path().join("big.csv");
    motes()
        .arg("run")
        .arg(&path)
        .args(["--set", "simulation.steps=1000000000", "--csv"])
        .arg(&csv)
        .assert()
        .code(2)
        .stderr(predicate::str::is_match(r"would write about \d+\.\d GiB \(.*big\.csv \d+\.\d GiB; 1000000001 frames of 1 particle\), above the limit of 2\.0 GiB; raise it with --max-output").unwrap());
    assert!(!csv.exists());
    // 101 frames of one 1D f64 particle: rows of 2 numbers of 20 characters + 24 = 64 bytes, 6.3 KiB
    motes()
        .arg("run")
        .arg(&path)
        .args(["--max-output", "1K", "--csv"])
        .arg(&csv)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("above the limit of 1.0 KiB"));
    motes().arg("run").arg(&path).args(["--quiet", "--max-output", "20K", "--csv"]).arg(&csv).assert().success();
    let written = std::fs::metadata(&csv).unwrap().len();
    // the estimate (101 rows of 64 bytes, 6.3 KiB) is within a factor 2 of the file
    assert!((3_000..13_000).contains(&written), "{written}");
    let lattice = std::fs::read_to_string(scenario("lattice-mesh-elasticity-test4")).unwrap();
    let big = write(dir.path(), "big.toml", &lattice.replace("cells = [40, 40]", "cells = [4000, 4000]"));
    for command in ["check", "advise", "compare"] {
        motes()
            .arg(command)
            .arg(&big)
            .assert()
            .code(2)
            .stderr(predicate::str::is_match(r"needs about \d+\.\d GiB of memory \(16008001 particles").unwrap());
    }
}

/// A scenario file larger than the limit is refused without reading it all.
#[test]
fn huge_input_files_are_refused() {
    if !Path::new("/dev/zero").exists() {
        return;
    }
    motes()
        .args(["check", "/dev/zero"])
        .timeout(std::time::Duration::from_secs(20))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("larger than 16.0 MiB, the limit for scenario files"));
}

/// A run whose dt is above the advisor's limit is warned about; when it blows up beyond what
/// USD holds it fails (exit 3), even though f64 stays finite.
#[test]
fn unstable_runs_are_warned_about_and_fail_when_unrepresentable() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "osc.toml", OSC);
    let usd = dir.path().join("u.usda");
    // Forward Euler's limit is 0.1 here; at 0.5 the amplitude grows by 1.34 a step
    motes()
        .arg("run")
        .arg(&path)
        .args(["--set", "simulation.dt=0.5", "--set", "simulation.steps=1000", "--usd"])
        .arg(&usd)
        .assert()
        .code(3)
        .stderr(
            predicate::str::contains(
                "warning: simulation.dt = 0.5 is at or above its exact limit for forward-euler, 1.0000e-1",
            )
            .and(predicate::str::contains("does not fit USD's 32-bit floats")),
        );
    assert!(usd.exists(), "the frames before are kept");
    motes()
        .arg("run")
        .arg(&path)
        .args(["--quiet", "--no-output"])
        .assert()
        .success()
        .stderr(predicate::str::is_empty());
    motes()
        .arg("compare")
        .arg(&path)
        .args(["--set", "simulation.dt=0.5", "--set", "simulation.steps=1000"])
        .assert()
        .success()
        .stdout(predicate::str::contains("warning: simulation.dt = 0.5 is at or above its exact limit"));
}

/// A `dt` the scalar cannot hold is warned about with the value it becomes; one it holds (or
/// holds to 1e-6) is not.
#[test]
fn inexact_time_steps_are_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "osc.toml", OSC);
    motes().arg("run").arg(&path).args(["--no-output", "--set", "simulation.scalar=q16.16"]).assert().success().stderr(
        predicate::str::contains(
            "warning: simulation.dt = 0.01 is 0.0099945068359375 in q16.16 (5.5e-4 relative): the run's time drifts \
             by as much; a power of two such as 2^-7 = 0.0078125 is exact",
        ),
    );
    for (scalar, dt) in [("f32", "0.01"), ("q16.16", "0.0078125")] {
        motes()
            .arg("run")
            .arg(&path)
            .args([
                "--no-output",
                "--set",
                &format!("simulation.scalar={scalar}"),
                "--set",
                &format!("simulation.dt={dt}"),
            ])
            .assert()
            .success()
            .stderr(predicate::str::contains("warning").not());
    }
}

/// Reports into a closed pipe end quietly with success.
#[test]
fn a_closed_pipe_ends_quietly() {
    use std::io::Read;
    for args in [
        vec!["advise".to_owned(), scenario("hanging-chain").display().to_string()],
        vec!["check".to_owned(), scenario("hanging-chain").display().to_string()],
        vec!["compare".to_owned(), scenario("oscillator-underdamped").display().to_string()],
        vec![
            "run".to_owned(),
            "--quiet".to_owned(),
            "--csv".to_owned(),
            "-".to_owned(),
            scenario("lattice-mesh-elasticity-test2").display().to_string(),
        ],
    ] {
        let mut child = std::process::Command::new(assert_cmd::cargo::cargo_bin("motes"))
            .args(&args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let status = child.wait().unwrap();
        let mut stderr = String::new();
        child.stderr.take().unwrap().read_to_string(&mut stderr).unwrap();
        assert!(status.success(), "{args:?}: {status} {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    }
}

/// A write error during the run (the CSV on standard output, a full device) exits 4 with the
/// system's message and removes the other outputs' incomplete files.
#[test]
#[cfg(target_os = "linux")]
fn a_write_error_mid_run_exits_4_and_removes_incomplete_files() {
    let dir = tempfile::tempdir().unwrap();
    let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
    let out = std::process::Command::new(assert_cmd::cargo::cargo_bin("motes"))
        .args(["run", "--quiet", "--csv", "-", "--usd"])
        .arg(dir.path().join("pinch.usda"))
        .arg(scenario("lattice-mesh-elasticity-test2"))
        .stdout(full)
        .output()
        .unwrap();
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert_eq!(out.status.code(), Some(4), "{stderr}");
    assert!(stderr.contains("No space left on device") && stderr.contains("incomplete outputs removed"), "{stderr}");
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert!(left.is_empty(), "{left:?}");
}

/// Ctrl-C finishes the outputs at the last complete frame, says so and exits 130.
#[cfg(unix)]
#[test]
fn an_interrupted_run_keeps_complete_frames() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("pinch.csv");
    let usd = dir.path().join("pinch.usda");
    let child = std::process::Command::new(assert_cmd::cargo::cargo_bin("motes"))
        .args([
            "run",
            "--set",
            "simulation.steps=100000000",
            "--set",
            "simulation.output_every=2000",
            "--max-output",
            "1T",
        ])
        .arg(scenario("lattice-mesh-elasticity-test2"))
        .arg("--csv")
        .arg(&csv)
        .arg("--usd")
        .arg(&usd)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // wait until a few frames are out (the files are still under their temporary names)
    let start = std::time::Instant::now();
    loop {
        std::thread::sleep(std::time::Duration::from_millis(200));
        let size: u64 = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().metadata().unwrap().len()).sum();
        if size > 2_000_000 || start.elapsed().as_secs() > 60 {
            break;
        }
    }
    assert!(!csv.exists(), "the CSV appears only when complete");
    std::process::Command::new("kill").arg("-INT").arg(child.id().to_string()).status().unwrap();
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted after") && stderr.contains("complete frames before"), "{stderr}");
    let rows = csv_rows(&csv);
    assert!(!rows.is_empty() && rows.len().is_multiple_of(1681), "{} rows", rows.len());
    assert!(rows.iter().all(|r| r.len() == 9 && r.iter().all(|v| v.parse::<f64>().is_ok())));
    let frames = rows.len() / 1681;
    let text = std::fs::read_to_string(&usd).unwrap();
    assert!(text.contains(&format!("endTimeCode = {}", frames - 1)), "{frames}");
    assert!(text.trim_end().ends_with('}'));
    let left = std::fs::read_dir(dir.path()).unwrap().count();
    assert_eq!(left, 2, "no temporary file left");
}

/// A triangle of finite elements, two free particles and one pinned.
const TRIANGLE: &str = "[simulation]\nscalar = \"f64\"\ndimensions = 2\nintegrator = \"forward-euler\"\ndt = 0.01\nsteps = 20\n\n[material]\nmodel = \"stvk\"\nmu = 1.0\nlambda = 4.0\ndensity = 6.0\n\n[[element]]\nnodes = [0, 1, 2]\n\n[[particle]]\nposition = [0.0, 0.0]\npinned = true\n\n[[particle]]\nposition = [1.2, 0.0]\nrest_position = [1.0, 0.0]\n\n[[particle]]\nposition = [0.0, 1.0]\n";

/// Finite elements through the tool: `[material]` and `[[element]]` (rest positions, lumped
/// masses, the kernel's name), the lattice's triangles in every shipped membrane scenario
/// scalar, and each mistake named by field.
#[test]
fn finite_elements_run_and_their_mistakes_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let tri = write(dir.path(), "tri.toml", TRIANGLE);
    let out = motes().args(["run", "--no-output", "--verbose"]).arg(&tri).output().unwrap();
    let said = String::from_utf8(out.stderr).unwrap();
    assert!(out.status.success(), "{said}");
    assert!(said.contains("kernel: finite elements"), "{said}");
    // stretched along x at rest: the free corner at x = 1.2 is pulled back (mass 6 * 1/2 / 3 = 1)
    let csv = dir.path().join("tri.csv");
    motes().args(["run", "--quiet", "--csv"]).arg(&csv).arg(&tri).assert().success();
    let rows = csv_rows(&csv);
    let last: Vec<&Vec<String>> = rows.iter().filter(|r| r[0] == "20" && r[2] == "1").collect();
    let vx: f64 = last[0][5].parse().unwrap();
    assert!(vx < -0.01, "{vx}");
    let pinch = scenario("membrane-pinch");
    for scalar in ["f32", "q16.16"] {
        let set = format!("simulation.scalar=\"{scalar}\"");
        motes().args(["run", "--no-output", "--quiet", "--set", &set]).arg(&pinch).assert().success();
    }
    let cases = [
        ("model = \"stvk\"", "model = \"rubber\"", "material.model"),
        ("nodes = [0, 1, 2]", "nodes = [0, 1]", "element[0].nodes: must have 3 particle indices"),
        ("nodes = [0, 1, 2]", "nodes = [0, 1, 7]", "element[0].nodes[2]: particle index 7 out of range"),
        ("nodes = [0, 1, 2]", "nodes = [0, 2, 1]", "element[0].nodes: the element [0, 2, 1] is degenerate or inverted"),
        ("density = 6.0", "threshold = 0.2", "material.threshold: only the corotated model"),
        ("lambda = 4.0", "lambda = -4.0", "material.lambda: must not be negative"),
        ("[[element]]\nnodes = [0, 1, 2]\n", "", "material: no elements to act on"),
        ("density = 6.0", "", "particle[1].mass: missing"),
    ];
    for (from, to, message) in cases {
        assert!(TRIANGLE.contains(from), "{from}");
        let path = write(dir.path(), "bad.toml", &TRIANGLE.replacen(from, to, 1));
        motes().arg("check").arg(&path).assert().code(2).stderr(predicate::str::contains(message));
    }
}

/// The middle column's height (largest minus smallest y of nodes `20 * 41 .. 21 * 41`) at each
/// frame of a 40 x 40 sheet's CSV.
fn middle_heights(rows: &[Vec<String>]) -> Vec<f64> {
    let mut out = Vec::new();
    for frame in rows.chunks(41 * 41) {
        let ys: Vec<f64> = frame[20 * 41..21 * 41].iter().map(|r| r[4].parse().unwrap()).collect();
        out.push(ys.iter().fold(f64::MIN, |a, &b| a.max(b)) - ys.iter().fold(f64::MAX, |a, &b| a.min(b)));
    }
    out
}

/// MembraneStretch through the tool (`pinned = "sides"`, `motion = "stretch"`), against what
/// FE-DEMOS.md observed of the seed's C++ MembraneStretch1 (linear): the width 1 -> 1.4 over
/// frames 1-10, the middle column 0.36 tall at frame 40, 0.95 at frame 100, 0.61 at frame 300.
/// Tolerance 0.06, made of the seed's inexact solves (CG stopped at a residual of 1e-4 or 50
/// iterations, one Newton step) and its handles keeping their velocity after they stop (which
/// the Rayleigh term sees). Measured here: 0.386, 0.911, 0.625. The StVK and corotated
/// variants take the same handles (their own demos are quasi-static) and must pinch in too.
#[test]
fn membrane_stretch_matches_the_seeds_observations() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("s.csv");
    motes().args(["run", "--quiet", "--csv"]).arg(&csv).arg(scenario("membrane-stretch1")).assert().success();
    let rows = csv_rows(&csv);
    assert_eq!(rows.len(), 301 * 41 * 41);
    let width = |frame: usize| {
        let xs: Vec<f64> = rows[frame * 1681..(frame + 1) * 1681].iter().map(|r| r[3].parse().unwrap()).collect();
        xs.iter().fold(f64::MIN, |a, &b| a.max(b)) - xs.iter().fold(f64::MAX, |a, &b| a.min(b))
    };
    assert!((width(0) - 1.0).abs() < 1e-6 && (width(10) - 1.4).abs() < 1e-6, "{} {}", width(0), width(10));
    assert!((width(300) - 1.4).abs() < 1e-6, "the handles stay where they stopped");
    let h = middle_heights(&rows);
    for (frame, seed) in [(40, 0.36), (100, 0.95), (300, 0.61)] {
        assert!((h[frame] - seed).abs() < 0.06, "frame {frame}: {} against the seed's {seed}", h[frame]);
    }
    // the other models, 60 frames: pinched in at frame 40 as the linear one is
    let mut stvk = Vec::new();
    for n in [2, 3] {
        motes()
            .args(["run", "--quiet", "--set", "simulation.steps=60", "--csv"])
            .arg(&csv)
            .arg(scenario(&format!("membrane-stretch{n}")))
            .assert()
            .success();
        let rows = csv_rows(&csv);
        let h = middle_heights(&rows);
        assert!(h[40] < 0.5 && h[60] > h[40], "stretch{n}: {} then {}", h[40], h[60]);
        if n == 2 {
            stvk = rows;
        }
    }
    // St. Venant-Kirchhoff in Q16.16, 20 frames (its solve once stalled at sub-step 4): every
    // node within 2e-3 of f32 (measured 4.5e-4; one step's accepted Q16.16 Newton residual,
    // the force's rounding floor of about 0.012 in velocity, moves a node by up to 1.2e-3)
    motes()
        .args(["run", "--quiet", "--set", "simulation.scalar=\"q16.16\"", "--set", "simulation.steps=20", "--csv"])
        .arg(&csv)
        .arg(scenario("membrane-stretch2"))
        .assert()
        .success();
    let q = csv_rows(&csv);
    let frame = 20 * 1681..21 * 1681;
    for (a, b) in q[frame.clone()].iter().zip(&stvk[frame]) {
        for c in [3, 4] {
            let (x, y): (f64, f64) = (a[c].parse().unwrap(), b[c].parse().unwrap());
            assert!((x - y).abs() < 2e-3, "node {}: Q16.16 {x} against f32 {y}", a[2]);
        }
    }
    // linear in Q16.16, 40 frames: the same pinch
    motes()
        .args(["run", "--quiet", "--set", "simulation.scalar=\"q16.16\"", "--set", "simulation.steps=40", "--csv"])
        .arg(&csv)
        .arg(scenario("membrane-stretch1"))
        .assert()
        .success();
    let q = middle_heights(&csv_rows(&csv));
    assert!((q[40] - h[40]).abs() < 0.01, "Q16.16 {} against f32 {}", q[40], h[40]);
}

/// The seed's Demo3D ball through the tool: its USD is the boundary surface (2364 triangles
/// over all 2752 nodes, as FE-DEMOS.md counts them) and, with a smaller ball (3 cells), the
/// falling elastic body, unstressed, translates as one: every node follows backward Euler's
/// free fall `g h^2 n (n + 1) / 2` to 1e-3 of the drop (the accepted Newton residual, in f32,
/// summed over the steps). Its solve failed to converge in f32 before the implicit solver
/// accepted the force's own rounding floor.
/// A tetrahedral lattice's sheet-only options are named.
#[test]
fn tetrahedral_blocks_run_and_write_their_boundary() {
    let dir = tempfile::tempdir().unwrap();
    let usd = dir.path().join("ball.usda");
    let demo = scenario("demo3d");
    motes().args(["run", "--quiet", "--set", "simulation.steps=0", "--usd"]).arg(&usd).arg(&demo).assert().success();
    let text = std::fs::read_to_string(&usd).unwrap();
    assert!(text.contains("def Mesh \"MeshBoundarySurface\""));
    let counts = text.lines().find(|l| l.contains("faceVertexCounts")).unwrap();
    assert_eq!(counts.matches('3').count(), 2364);
    let frame0 = text.lines().find(|l| l.trim_start().starts_with("0: [(")).unwrap();
    assert_eq!(frame0.matches('(').count(), 2752);
    let csv = dir.path().join("ball.csv");
    motes().args(["run", "--quiet", "--set", "lattice.ball=3", "--csv"]).arg(&csv).arg(&demo).assert().success();
    let rows = csv_rows(&csv);
    let nodes = rows.iter().filter(|r| r[0] == "0").count();
    assert_eq!(rows.len(), 11 * nodes);
    for (i, row) in rows.iter().enumerate() {
        let (n, start) = ((i / nodes) as f64, &rows[i % nodes]);
        let fell = start[5].parse::<f64>().unwrap() - row[5].parse::<f64>().unwrap();
        let want = 9.81 * 0.04 * 0.04 * n * (n + 1.0) / 2.0;
        assert!((fell - want).abs() <= 1e-3 * want.max(0.01), "frame {n} node {}: fell {fell}, not {want}", row[2]);
    }
    let cases = [
        ("ball = 8", "ball = 8\nsprings = true", "lattice.springs: not for a block of tetrahedra"),
        ("pinned = \"none\"", "pinned = \"sides\"", "lattice.pinned: \"sides\" are a sheet's"),
        ("cells = [20, 20, 20]", "cells = [20, 20]", "lattice.cells: must have 3 numbers"),
        ("dimensions = 3", "dimensions = 2", "lattice.elements: tetrahedra need simulation.dimensions = 3"),
    ];
    let text = std::fs::read_to_string(&demo).unwrap();
    for (from, to, message) in cases {
        assert!(text.contains(from), "{from}");
        let path = write(dir.path(), "bad.toml", &text.replacen(from, to, 1));
        motes().arg("check").arg(&path).assert().code(2).stderr(predicate::str::contains(message));
    }
}

/// The scenario `name` with its `[mesh]` section replaced by `explicit` (particles and
/// elements).
fn without_mesh(name: &str, explicit: &str) -> String {
    let text = std::fs::read_to_string(scenario(name)).unwrap();
    let start = text.find("[mesh]").unwrap();
    let end = text[start..].find("\n\n").map_or(text.len(), |e| start + e + 2);
    format!("{}{}\n{explicit}", &text[..start], &text[end..])
}

/// The shipped Gmsh meshes, read by the tool, give the run that Gmsh's own reading of them gives
/// (`cli/tests/data/*-explicit.toml`, written from Gmsh's API by `scenarios/meshes/gen_meshes.py`:
/// the nodes, the elements, and the nodes of the physical group "left" pinned), bit for bit; in
/// f32 and, for the plate, Q16.16.
#[test]
fn gmsh_meshes_give_the_run_of_gmshs_own_reading() {
    let dir = tempfile::tempdir().unwrap();
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    for (name, explicit, scalars, steps) in [
        ("gmsh-plate", "plate-explicit.toml", &["f32", "q16.16"][..], 40),
        ("gmsh-beam", "beam-explicit.toml", &["f32"], 3),
    ] {
        let text = without_mesh(name, &std::fs::read_to_string(data.join(explicit)).unwrap());
        let reference = write(dir.path(), "reference.toml", &text);
        for scalar in scalars {
            let run = |path: &Path, csv: &str| {
                let csv = dir.path().join(csv);
                let set = format!("simulation.scalar={scalar}");
                let steps = format!("simulation.steps={steps}");
                motes()
                    .args(["run", "--quiet", "--set", &set, "--set", &steps, "--csv"])
                    .arg(&csv)
                    .arg(path)
                    .assert()
                    .success();
                std::fs::read_to_string(csv).unwrap()
            };
            let (a, b) = (run(&scenario(name), "mesh.csv"), run(&reference, "reference.csv"));
            assert_eq!(a.lines().count(), b.lines().count(), "{name} {scalar}");
            assert!(a == b, "{name} {scalar}: the runs differ");
            // the clamped side stays, the rest moves
            let rows: Vec<&str> = a.lines().collect();
            assert!(rows.len() > 2 * (steps + 1), "{name}");
        }
        let usd = dir.path().join("mesh.usda");
        motes()
            .args(["run", "--quiet", "--set", "simulation.steps=0", "--usd"])
            .arg(&usd)
            .arg(scenario(name))
            .assert()
            .success();
        let usd = std::fs::read_to_string(usd).unwrap();
        assert!(usd.contains(if name == "gmsh-plate" {
            "def Mesh \"MeshSurface\""
        } else {
            "def Mesh \"MeshBoundarySurface\""
        }));
    }
}

/// An OBJ sheet of quads and triangles (as Blender writes them, with normals and texture
/// coordinates) runs as its fan of triangles given as elements; mistakes in a mesh file or in
/// `[mesh]` are named with their lines.
#[test]
fn obj_sheets_run_and_mesh_mistakes_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let obj = "# Blender\no sheet\nv 0 0 0\nv 0.1 0 0\nv 0.2 0 0\nv 0 0.1 0\nv 0.1 0.1 0\nv 0.2 0.1 0\nv 0.1 0.2 0\n\
               vt 0 0\nvn 0 0 1\ns off\nf 1/1/1 2/1/1 5/1/1 4/1/1\nf 2/1/1 3/1/1 6/1/1 5/1/1\nf 4//1 5//1 7//1\n";
    std::fs::write(dir.path().join("sheet.obj"), obj).unwrap();
    let head = "[simulation]\nscalar = \"f64\"\ndimensions = 2\nintegrator = \"backward-euler\"\ndt = 0.05\nsteps = 20\n\n\
                [material]\nmodel = \"stvk\"\nmu = 1.0\nlambda = 2.0\ndensity = 100.0\n\n[gravity]\nacceleration = [0.0, -1.0]\n\n";
    let mesh = write(dir.path(), "obj.toml", &format!("{head}[mesh]\nfile = \"sheet.obj\"\npinned = [1, 2, 3]\n"));
    let mut explicit = head.to_owned();
    for (i, [x, y]) in
        [[0.0, 0.0], [0.1, 0.0], [0.2, 0.0], [0.0, 0.1], [0.1, 0.1], [0.2, 0.1], [0.1, 0.2]].iter().enumerate()
    {
        let pin = if i < 3 { "pinned = true\n" } else { "" };
        explicit += &format!("[[particle]]\nposition = [{x:?}, {y:?}]\n{pin}\n");
    }
    for nodes in [[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4], [3, 4, 6]] {
        explicit += &format!("[[element]]\nnodes = {nodes:?}\n\n");
    }
    let explicit = write(dir.path(), "explicit.toml", &explicit);
    let run = |path: &Path| {
        let csv = dir.path().join("out.csv");
        motes().args(["run", "--quiet", "--csv"]).arg(&csv).arg(path).assert().success();
        std::fs::read_to_string(csv).unwrap()
    };
    let a = run(&mesh);
    assert_eq!(a, run(&explicit));
    assert!(csv_rows(&dir.path().join("out.csv")).len() == 21 * 7);
    // the mistakes: (the scenario's [mesh], the mesh file, the message)
    let cases = [
        ("file = \"missing.obj\"\n", obj, "line 18: mesh.file: cannot read"),
        ("file = \"sheet.vtk\"\n", obj, "mesh.file: \"sheet.vtk\": expected a Gmsh .msh"),
        ("file = \"sheet.obj\"\npinned = [9]\n", obj, "mesh.pinned[0]: 9 is not a node of the mesh"),
        (
            "file = \"sheet.obj\"\npinned_groups = [\"left\"]\n",
            obj,
            "\"left\" is not a physical group of the mesh (it has: none)",
        ),
        (
            "file = \"sheet.obj\"\n",
            &obj.replace("v 0.1 0.2 0", "v 0.1 0.2 0.5"),
            "sheet.obj: line 9: node 7 has z = 0.5",
        ),
        (
            "file = \"sheet.obj\"\n",
            &obj.replace("f 4//1 5//1 7//1", "f 4//1 5//1 8//1"),
            "sheet.obj: line 15: face: vertex 8",
        ),
        ("file = \"sheet.obj\"\nmass = -1.0\n", obj, "mesh.mass: must be greater than zero"),
    ];
    for (section, file, message) in cases {
        std::fs::write(dir.path().join("sheet.obj"), file).unwrap();
        let path = write(dir.path(), "bad.toml", &format!("{head}[mesh]\n{section}"));
        motes().arg("check").arg(&path).assert().code(2).stderr(predicate::str::contains(message));
    }
    std::fs::write(dir.path().join("sheet.obj"), obj).unwrap();
    let lattice = format!(
        "{head}[mesh]\nfile = \"sheet.obj\"\n\n[lattice]\ncells = [2, 2]\nspacing = 0.1\nelements = \"triangles\"\n"
    );
    let path = write(dir.path(), "bad.toml", &lattice);
    motes()
        .arg("check")
        .arg(&path)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("a [lattice] or a [mesh], not both"));
    let gmsh = std::fs::read_to_string(scenarios().join("meshes/plate-with-hole.msh")).unwrap();
    std::fs::write(dir.path().join("plate.msh"), gmsh.replacen("4.1 0 8", "2.2 0 8", 1)).unwrap();
    let path = write(dir.path(), "bad.toml", &format!("{head}[mesh]\nfile = \"plate.msh\"\n"));
    motes()
        .arg("check")
        .arg(&path)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("plate.msh: line 2: Gmsh format version 2.2: only version 4.1 ASCII is read"));
}

/// The shipped contact scenarios through `motes run`, against their closed forms: the ball's
/// apexes are `0.8^2k` of the drop height within 1 %, the block stops at `v0^2 / (2 mu g)`
/// within 2 % and stays, and the 500 poured particles end inside the box, none inside another
/// by more than 5 % of a diameter.
#[test]
fn contact_scenarios_match_their_closed_forms() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, extra: &[&str]| {
        let csv = dir.path().join(format!("{name}.csv"));
        motes().args(["run", "--quiet", "--csv"]).arg(&csv).args(extra).arg(scenario(name)).assert().success();
        csv_rows(&csv)
    };
    let column = |rows: &[Vec<String>], c: usize| rows.iter().map(|r| r[c].parse::<f64>().unwrap()).collect::<Vec<_>>();
    let ball = run("bouncing-ball", &["--set", "simulation.output_every=1"]);
    let (y, vy) = (column(&ball, 4), column(&ball, 6));
    let mut apexes = Vec::new();
    for k in 1..y.len() - 1 {
        if vy[k] > 0.0 && vy[k + 1] <= 0.0 {
            apexes.push(y[k].max(y[k + 1]));
        }
    }
    assert!(apexes.len() >= 4, "{apexes:?}");
    for (k, apex) in apexes.iter().take(4).enumerate() {
        let expected = 0.64_f64.powi(k as i32 + 1);
        assert!((apex - expected).abs() <= 0.01 * expected, "bounce {k}: apex {apex}, expected {expected}");
    }
    assert!(y.iter().all(|&h| h >= 0.0));
    let block = run("sliding-block", &[]);
    let x = column(&block, 3);
    let expected = 4.0 / (2.0 * 0.4 * 9.81);
    let stop = x[x.len() - 1];
    assert!((stop - expected).abs() <= 0.02 * expected, "stopped at {stop}, expected {expected}");
    assert_eq!(x[x.len() - 1], x[x.len() - 20], "creeps after stopping");
    let pile = run("particles-in-box", &[]);
    let last = pile.last().unwrap()[0].clone();
    let points: Vec<[f64; 2]> =
        pile.iter().filter(|r| r[0] == last).map(|r| [r[3].parse().unwrap(), r[4].parse().unwrap()]).collect();
    assert_eq!(points.len(), 500);
    for p in &points {
        assert!((-0.28..=1.38).contains(&p[0]) && (-0.98..=2.98).contains(&p[1]), "{p:?} outside the box");
    }
    let mut worst: f64 = 0.0;
    for (i, a) in points.iter().enumerate() {
        for b in &points[i + 1..] {
            worst = worst.max(0.04 - ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt());
        }
    }
    assert!(worst <= 0.05 * 0.04, "overlap {worst}");
}

/// Contact sections' mistakes are named by field and line.
#[test]
fn contact_mistakes_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let base = "[simulation]\nscalar = \"f64\"\ndimensions = 2\nintegrator = \"symplectic-euler\"\ndt = 0.01\nsteps = 10\n\n[[particle]]\nposition = [0.0, 1.0]\nmass = 1.0\n\n[[collider]]\n";
    let cases = [
        (
            "shape = \"plane\"\npoint = [0.0, 0.0]\n",
            "line 12: collider[0].normal: missing: a plane needs its outward normal",
        ),
        (
            "shape = \"cone\"\npoint = [0.0, 0.0]\n",
            "line 13: collider[0].shape: unknown value \"cone\"; expected one of plane, sphere, box",
        ),
        (
            "shape = \"plane\"\npoint = [0.0, 0.0]\nnormal = [0.0, 0.0]\n",
            "line 15: collider[0].normal: must not be zero",
        ),
        (
            "shape = \"sphere\"\npoint = [0.0, 0.0]\nradius = 1.0\nnormal = [0.0, 1.0]\n",
            "line 16: collider[0].normal: only for shape = \"plane\"",
        ),
        (
            "shape = \"box\"\npoint = [0.0, 0.0]\nmax = [1.0, -1.0]\n",
            "line 15: collider[0].max: coordinate 1 (-1) is below the min corner's (point: 0)",
        ),
        (
            "shape = \"plane\"\npoint = [0.0, 0.0]\nnormal = [0.0, 1.0]\nrestitution = 1.5\n",
            "line 16: collider[0].restitution: must be between 0 and 1 (got 1.5)",
        ),
        (
            "shape = \"plane\"\npoint = [0.0, 0.0]\nnormal = [0.0, 1.0]\nmethod = \"penalty\"\nfriction = 0.2\n",
            "line 17: collider[0].friction: only for method = \"projection\"",
        ),
        (
            "shape = \"plane\"\npoint = [0.0, 0.0]\nnormal = [0.0, 1.0]\nmethod = \"penalty\"\n",
            "line 12: collider[0].stiffness: missing: a penalty collider needs a stiffness",
        ),
        (
            "shape = \"plane\"\npoint = [0.0, 0.0]\nnormal = [0.0, 1.0]\nparticles = [0, 4]\n",
            "line 16: collider[0].particles[1]: particle index 4 out of range",
        ),
        (
            "shape = \"plane\"\npoint = [0.0, 0.0]\nnormal = [0.0, 1.0]\n\n[collisions]\nradius = -0.1\n",
            "line 18: collisions.radius: must be greater than zero (got -0.1)",
        ),
    ];
    for (i, (tail, message)) in cases.iter().enumerate() {
        let file = write(dir.path(), &format!("c{i}.toml"), &format!("{base}{tail}"));
        motes().arg("check").arg(&file).assert().code(2).stderr(predicate::str::contains(*message));
    }
    // Q16.16 cannot hold a collider point of 1e6.
    let far =
        format!("{base}shape = \"plane\"\npoint = [0.0, 1e6]\nnormal = [0.0, 1.0]\n").replace("\"f64\"", "\"q16.16\"");
    let file = write(dir.path(), "far.toml", &far);
    motes()
        .arg("check")
        .arg(&file)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("collider[0].point: 1000000 cannot be represented in q16.16"));
}
