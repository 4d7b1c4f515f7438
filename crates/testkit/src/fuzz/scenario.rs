//! Fuzz harness for the host tool's scenario parser and validator: arbitrary bytes and
//! structured TOML. Shared with the stable regression tests of `motes-cli`.

use arbitrary::{Result, Unstructured};
use motes_cli::output::{OutputError, Plan};
use motes_cli::scenario::{self, ScenarioError};
use motes_cli::simulate::{self, Control, RunError};
use motes_cli::{advise, build};

/// Every rejection must name a field or a line.
fn named(e: &ScenarioError) {
    assert!(e.line.is_some() || e.field.is_some(), "rejection names neither field nor line: {e}");
    assert!(!e.message.is_empty());
}

/// Parses (with overrides), and for small valid scenarios builds and runs a few steps into a
/// USD file and kept frames: never a panic, every rejection a named error, every output
/// finished (or refused for a value USD cannot hold).
pub fn check_text(text: &str, overrides: &[String]) {
    match scenario::parse_with_overrides(text, overrides, "fuzz", &scenario::no_files) {
        Err(e) => named(&e),
        Ok(mut s) => {
            let nodes = s.lattice.as_ref().map_or(0, |l| l.node_count());
            if nodes + s.particles.len() > 2000 {
                return;
            }
            match build::check(&s) {
                Err(e) => named(&e),
                Ok(_) => {
                    s.steps = s.steps.min(20);
                    if let Some(l) = &mut s.lattice {
                        l.relax = l.relax.min(5);
                        l.relax_each_frame = l.relax_each_frame.min(2);
                    }
                    let usd = std::env::temp_dir().join(format!("motes-fuzz-{}.usda", std::process::id()));
                    let plan = Plan { usd: Some(usd.clone()), keep_frames: true, ..Plan::default() };
                    match Control::quiet(|c| simulate::run(&s, s.scalar, &plan, c)) {
                        Err(RunError::Scenario(e)) => named(&e),
                        Err(RunError::Output(e)) => panic!("output failed: {e}"),
                        Ok(outcome) => {
                            assert!(
                                outcome.outputs.recorded >= 1
                                    || matches!(outcome.end, simulate::End::Unrepresentable(_))
                            );
                            if let Err(e) = outcome.outputs.finish(&s) {
                                assert!(!matches!(e, OutputError::Io { .. }), "{e}");
                            }
                            let _ = std::fs::remove_file(&usd);
                        }
                    }
                    let _ = advise::advise(&s);
                }
            }
        }
    }
}

const KEYS: [(&str, &[&str]); 9] = [
    ("simulation", &["scalar", "dimensions", "integrator", "dt", "steps", "output_every", "name", "bogus"]),
    ("[particle]", &["position", "velocity", "mass", "pinned"]),
    ("[anchor]", &["particle", "at", "stiffness", "damping"]),
    ("[spring]", &["a", "b", "stiffness", "rest_length", "damping", "axial_damping"]),
    ("gravity", &["acceleration"]),
    ("drag", &["coefficient"]),
    (
        "lattice",
        &[
            "cells",
            "spacing",
            "faces",
            "springs",
            "stiffness",
            "damping",
            "mass",
            "pinned",
            "block",
            "relax",
            "relax_each_frame",
            "motion",
            "motion_frames",
            "elements",
            "ball",
            "stretch",
        ],
    ),
    ("plot", &["particles"]),
    ("bogus", &["x"]),
];

fn toml_value(u: &mut Unstructured<'_>, depth: u32) -> Result<String> {
    Ok(match u.int_in_range(0..=11)? {
        0 => format!("{}", u.arbitrary::<i64>()?),
        1 => format!("{}", u.int_in_range(-3..=50)?),
        2 => format!("{:?}", f64::from(u.int_in_range(-1000..=1000)?) / 100.0),
        3 => ["nan", "inf", "-inf", "1e308", "-0.0", "1e-300"][u.choose_index(6)?].to_owned(),
        4 => format!(
            "{:?}",
            [
                "f32",
                "f64",
                "q16.16",
                "q8.24",
                "rk4",
                "backward-euler",
                "quads",
                "triangles",
                "boundary",
                "all",
                "bend",
                "none",
                ""
            ][u.choose_index(13)?]
        ),
        5 => format!("{:?}", u.arbitrary::<String>()?),
        6 => format!("{}", u.arbitrary::<bool>()?),
        7 | 8 if depth < 2 => {
            let n = u.int_in_range(0..=4)?;
            let items: Vec<String> = (0..n).map(|_| toml_value(u, depth + 1)).collect::<Result<_>>()?;
            format!("[{}]", items.join(", "))
        }
        9 if depth < 2 => format!("{{ size = {}, offset = {} }}", toml_value(u, depth + 1)?, toml_value(u, depth + 1)?),
        _ => format!("[{}, {}, {}]", u.int_in_range(-5..=5)?, u.int_in_range(-5..=5)?, u.int_in_range(-5..=5)?),
    })
}

/// A structured scenario: known sections and keys (sometimes unknown ones) with arbitrary
/// values, plus arbitrary `--set` overrides.
pub fn structured(u: &mut Unstructured<'_>) -> Result<()> {
    let mut text = String::new();
    for _ in 0..u.int_in_range(1..=12)? {
        let (section, keys) = KEYS[u.choose_index(KEYS.len())?];
        if let Some(array) = section.strip_prefix('[').and_then(|s| s.strip_suffix(']')) {
            text.push_str(&format!("[[{array}]]\n"));
        } else {
            text.push_str(&format!("[{section}]\n"));
        }
        for key in keys {
            if u.ratio(3, 4)? {
                text.push_str(&format!("{key} = {}\n", toml_value(u, 0)?));
            }
        }
    }
    let mut overrides = Vec::new();
    for _ in 0..u.int_in_range(0..=3)? {
        let (section, keys) = KEYS[u.choose_index(KEYS.len())?];
        let key = keys[u.choose_index(keys.len())?];
        let section = section.trim_matches(|c| c == '[' || c == ']');
        let index = if u.arbitrary()? { format!(".{}", u.int_in_range(0..=3)?) } else { String::new() };
        overrides.push(format!("{section}{index}.{key}={}", toml_value(u, 0)?));
    }
    check_text(&text, &overrides);
    Ok(())
}

/// The `scenario` target: the first byte picks raw bytes (as lossy UTF-8, with the tail after a
/// NUL byte split into `--set` arguments) or the structured generator.
pub fn scenario(data: &[u8]) {
    match data.split_first() {
        Some((0, rest)) => super::step::run(rest, structured),
        Some((_, rest)) => {
            let text = String::from_utf8_lossy(rest);
            let (body, sets) = text.split_once('\0').unwrap_or((&text, ""));
            let overrides: Vec<String> = sets.split('\0').filter(|s| !s.is_empty()).map(str::to_owned).collect();
            check_text(body, &overrides);
        }
        None => {}
    }
}
