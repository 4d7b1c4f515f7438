//! What a run will take, estimated from the scenario before anything is built: memory, and the
//! size of each output. A run above the user's limits is refused with the figures.

use std::fmt;

use crate::output::Plan;
use crate::scenario::{ScalarKind, Scenario};

/// Bytes of memory per particle for building and running a system: the scenario's
/// description of it, the lattice generator's copy, the system's state (two copies for the
/// Euler schemes, scratch for the others), the spring list and the USD topology, in `f64` in
/// 3D with an implicit scheme, the largest case: the peak resident size of `motes run` with
/// USD and plot on a 1000 x 1000 lattice is 930 bytes per node; this is that with 30 % margin.
pub const BYTES_PER_PARTICLE: u64 = 1200;

/// Bytes per particle per frame kept in memory by `compare` (positions and velocities in `f64`,
/// padded to 3D).
pub const BYTES_PER_KEPT_POINT: u64 = 48;

/// The default memory limit: 4 GiB.
pub const DEFAULT_MAX_MEMORY: u64 = 4 << 30;

/// The default limit on all output files together: 2 GiB.
pub const DEFAULT_MAX_OUTPUT: u64 = 2 << 30;

/// A run's estimated needs.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Estimate {
    /// Particles (a lattice's nodes and the explicit ones).
    pub particles: u64,
    /// Frames recorded (the initial state included).
    pub frames: u64,
    /// Memory in bytes.
    pub memory: u64,
    /// Each output file's name and estimated size in bytes.
    pub outputs: Vec<(String, u64)>,
}

/// Characters of one number in CSV: what the scalar's `Display` prints for typical values
/// (shortest round-trip digits), with its comma.
fn csv_number(scalar: ScalarKind) -> u64 {
    match scalar {
        ScalarKind::F32 => 12,
        ScalarKind::F64 => 20,
        ScalarKind::Q16_16 => 11,
        ScalarKind::Q8_24 => 13,
    }
}

/// Characters of one point in USD: `(x, y, z), ` with 32-bit floats.
const USD_POINT: u64 = 3 * 11 + 8;

impl Estimate {
    /// Estimates `scenario` written to `plan`; `kept_runs` runs keep their frames in memory at
    /// the same time (`compare`: 2).
    pub fn of(scenario: &Scenario, plan: &Plan, kept_runs: u64) -> Self {
        let nodes = scenario.lattice.as_ref().map_or(0, |l| l.node_count() as u64);
        let particles = nodes + scenario.particles.len() as u64;
        let frames = scenario.steps as u64 / scenario.output_every.max(1) as u64 + 1;
        let points = particles.saturating_mul(frames);
        let mut memory = particles.saturating_mul(BYTES_PER_PARTICLE);
        if plan.keep_frames {
            memory = memory.saturating_add(points.saturating_mul(BYTES_PER_KEPT_POINT).saturating_mul(kept_runs));
        }
        let mut outputs = Vec::new();
        if let Some(p) = &plan.csv {
            let d = scenario.dimensions as u64;
            let row = 2 * d * csv_number(scenario.scalar) + 24;
            outputs.push((p.display().to_string(), points.saturating_mul(row)));
        }
        if let Some(p) = &plan.usd {
            // the points, the faces (a quad or two triangles per cell: up to 8 indices of 8 bytes)
            let faces = nodes.saturating_mul(64);
            outputs.push((p.display().to_string(), points.saturating_mul(USD_POINT).saturating_add(faces)));
            memory = memory.saturating_add(frames.saturating_mul(32));
        }
        if let Some(p) = &plan.gif {
            // line drawings compress to a few tens of kilobytes a frame
            let kept = frames.min(crate::output::gif::MAX_FRAMES as u64 + 1);
            outputs.push((p.display().to_string(), kept * 40_000));
            memory = memory.saturating_add(kept * 4096 * 24);
        }
        Self { particles, frames, memory, outputs }
    }

    /// All outputs together.
    pub fn output_total(&self) -> u64 {
        self.outputs.iter().map(|(_, b)| *b).fold(0, u64::saturating_add)
    }

    /// Refuses the run when it is above a limit: the message gives the figures and the flag
    /// that raises the limit.
    ///
    /// # Errors
    ///
    /// The message.
    pub fn within(&self, max_memory: u64, max_output: u64) -> Result<(), String> {
        if self.memory > max_memory {
            return Err(format!(
                "needs about {} of memory ({}{}), above the limit of {}; raise it with --max-memory",
                Size(self.memory),
                plural(self.particles, "particle"),
                if self.frames > 1 { format!(", {}", plural(self.frames, "frame")) } else { String::new() },
                Size(max_memory)
            ));
        }
        let total = self.output_total();
        if total > max_output {
            let each: Vec<String> = self.outputs.iter().map(|(p, b)| format!("{p} {}", Size(*b))).collect();
            return Err(format!(
                "would write about {} ({}; {} of {}), above the limit of {}; raise it with --max-output, \
                 or record fewer frames (simulation.output_every)",
                Size(total),
                each.join(", "),
                plural(self.frames, "frame"),
                plural(self.particles, "particle"),
                Size(max_output)
            ));
        }
        Ok(())
    }
}

/// `1 particle`, `3 particles`.
pub fn plural(n: impl Into<u64>, what: &str) -> String {
    match n.into() {
        1 => format!("1 {what}"),
        n => format!("{n} {what}s"),
    }
}

/// A byte count for people: `1.5 GiB`, `320 KiB`, `12 B`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Size(pub u64);

impl fmt::Display for Size {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let units = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
        let mut value = self.0 as f64;
        let mut unit = 0;
        while value >= 1024.0 && unit + 1 < units.len() {
            value /= 1024.0;
            unit += 1;
        }
        if unit == 0 { write!(f, "{} B", self.0) } else { write!(f, "{value:.1} {}", units[unit]) }
    }
}

/// Parses a size for `--max-memory` and `--max-output`: a number with an optional unit `K`,
/// `M`, `G` or `T` (powers of 1024; `KiB`, `MB`, `g` are accepted too).
///
/// # Errors
///
/// A message saying what is expected.
pub fn parse_size(text: &str) -> Result<u64, String> {
    let t = text.trim();
    let split = t.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(t.len());
    let (number, unit) = t.split_at(split);
    let value: f64 = number.parse().map_err(|_| format!("\"{text}\" is not a size (examples: 800M, 4G, 1.5T)"))?;
    let unit = unit.trim().to_ascii_uppercase();
    let unit = unit.trim_end_matches('B').trim_end_matches('I');
    let scale: u64 = match unit {
        "" => 1,
        "K" => 1 << 10,
        "M" => 1 << 20,
        "G" => 1 << 30,
        "T" => 1 << 40,
        _ => return Err(format!("\"{text}\": unknown unit (use K, M, G or T)")),
    };
    let bytes = value * scale as f64;
    if bytes.is_finite() && bytes >= 0.0 && bytes < u64::MAX as f64 {
        Ok(bytes as u64)
    } else {
        Err(format!("\"{text}\" is out of range"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_and_print() {
        assert_eq!(parse_size("4G"), Ok(4 << 30));
        assert_eq!(parse_size("800MiB"), Ok(800 << 20));
        assert_eq!(parse_size("1.5k"), Ok(1536));
        assert_eq!(parse_size("12"), Ok(12));
        assert!(parse_size("lots").is_err());
        assert!(parse_size("3X").is_err());
        assert_eq!(Size(12).to_string(), "12 B");
        assert_eq!(Size(3 << 29).to_string(), "1.5 GiB");
    }
}
