//! Scenario files: TOML parsing with `--set` overrides, and validation that names the field and
//! its line.

use std::fmt;
use std::str::FromStr;

use serde::Deserialize;
use toml::Spanned;

/// A rejected scenario or command line: exit code 2.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScenarioError {
    /// 1-based line in the scenario file, when known.
    pub line: Option<usize>,
    /// The offending field, as a dotted path (`particle[1].mass`), when known.
    pub field: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(line) = self.line {
            write!(f, "line {line}: ")?;
        }
        if let Some(field) = &self.field {
            write!(f, "{field}: ")?;
        }
        f.write_str(&self.message)
    }
}

impl std::error::Error for ScenarioError {}

/// The number formats a scenario can run in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScalarKind {
    /// IEEE single precision.
    F32,
    /// IEEE double precision.
    F64,
    /// Q16.16 fixed point.
    Q16_16,
    /// Q8.24 fixed point.
    Q8_24,
}

impl ScalarKind {
    /// All formats, as named in scenario files.
    pub const ALL: [(&'static str, ScalarKind); 4] =
        [("f32", Self::F32), ("f64", Self::F64), ("q16.16", Self::Q16_16), ("q8.24", Self::Q8_24)];

    /// The scenario-file name.
    pub fn name(self) -> &'static str {
        Self::ALL.iter().find(|(_, k)| *k == self).map_or("?", |(n, _)| n)
    }
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    simulation: Spanned<RawSimulation>,
    #[serde(default)]
    particle: Vec<Spanned<RawParticle>>,
    #[serde(default)]
    anchor: Vec<Spanned<RawAnchor>>,
    #[serde(default)]
    spring: Vec<Spanned<RawSpring>>,
    gravity: Option<Spanned<RawGravity>>,
    drag: Option<Spanned<RawDrag>>,
    lattice: Option<Spanned<RawLattice>>,
    plot: Option<Spanned<RawPlot>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawSimulation {
    scalar: Spanned<String>,
    dimensions: Spanned<i64>,
    integrator: Spanned<String>,
    dt: Spanned<f64>,
    steps: Spanned<i64>,
    output_every: Option<Spanned<i64>>,
    name: Option<Spanned<String>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawParticle {
    position: Spanned<Vec<f64>>,
    velocity: Option<Spanned<Vec<f64>>>,
    mass: Option<Spanned<f64>>,
    pinned: Option<Spanned<bool>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawAnchor {
    particle: Spanned<i64>,
    at: Spanned<Vec<f64>>,
    stiffness: Spanned<f64>,
    damping: Option<Spanned<f64>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawSpring {
    a: Spanned<i64>,
    b: Spanned<i64>,
    stiffness: Spanned<f64>,
    rest_length: Option<Spanned<f64>>,
    damping: Option<Spanned<f64>>,
    axial_damping: Option<Spanned<f64>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawGravity {
    acceleration: Spanned<Vec<f64>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawDrag {
    coefficient: Spanned<f64>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawBlock {
    size: Option<Spanned<i64>>,
    offset: Spanned<Vec<f64>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawLattice {
    cells: Spanned<Vec<i64>>,
    spacing: Spanned<f64>,
    faces: Option<Spanned<String>>,
    springs: Option<Spanned<bool>>,
    stiffness: Option<Spanned<f64>>,
    damping: Option<Spanned<f64>>,
    mass: Option<Spanned<f64>>,
    pinned: Option<Spanned<String>>,
    block: Option<Spanned<RawBlock>>,
    relax: Option<Spanned<i64>>,
    relax_each_frame: Option<Spanned<i64>>,
    motion: Option<Spanned<String>>,
    motion_frames: Option<Spanned<i64>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawPlot {
    particles: Option<Spanned<Vec<i64>>>,
}

/// A validated particle.
#[derive(Clone, Debug, PartialEq)]
pub struct ParticleSpec {
    /// Position (D numbers).
    pub position: Vec<f64>,
    /// Velocity (D numbers).
    pub velocity: Vec<f64>,
    /// Mass; `None` when pinned.
    pub mass: Option<f64>,
}

/// A validated anchor spring.
#[derive(Clone, Debug, PartialEq)]
pub struct AnchorSpec {
    /// Particle index.
    pub particle: usize,
    /// Anchor point.
    pub at: Vec<f64>,
    /// Stiffness.
    pub stiffness: f64,
    /// Damping.
    pub damping: f64,
}

/// A validated spring.
#[derive(Clone, Debug, PartialEq)]
pub struct SpringSpec {
    /// First particle.
    pub a: usize,
    /// Second particle.
    pub b: usize,
    /// Stiffness.
    pub stiffness: f64,
    /// Rest length.
    pub rest_length: f64,
    /// Isotropic damping.
    pub damping: f64,
    /// Axial damping.
    pub axial_damping: f64,
}

/// Output faces of a lattice.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Faces {
    /// One quad per cell.
    Quads,
    /// Two triangles per cell.
    Triangles,
}

/// Which lattice nodes are pinned.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pinned {
    /// None.
    None,
    /// The boundary.
    Boundary,
    /// Every node (purely prescribed motion).
    All,
}

/// Prescribed motion of pinned lattice nodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Motion {
    /// They stay.
    None,
    /// The seed's half-cylinder bend: at frame f the sheet is bent by the angle pi f / frames.
    Bend,
}

/// A validated `[lattice]` section.
#[derive(Clone, Debug, PartialEq)]
pub struct LatticeSpec {
    /// Cells along the two lattice axes (nodes = cells + 1).
    pub cells: [usize; 2],
    /// Grid spacing.
    pub spacing: f64,
    /// Output faces.
    pub faces: Faces,
    /// Generate zero-rest-length springs to the 4 neighbours.
    pub springs: bool,
    /// Their stiffness.
    pub stiffness: f64,
    /// Their relative-velocity damping.
    pub damping: f64,
    /// Mass of each free node.
    pub mass: f64,
    /// Which nodes are pinned.
    pub pinned: Pinned,
    /// The displaced centre block: side (nodes) and offset.
    pub block: Option<(usize, Vec<f64>)>,
    /// Gauss-Seidel relaxation sweeps before the run, block held.
    pub relax: usize,
    /// Sweeps after every frame (quasi-static demos).
    pub relax_each_frame: usize,
    /// Prescribed motion of the pinned nodes.
    pub motion: Motion,
    /// Frames over which the bend completes.
    pub motion_frames: usize,
}

/// A validated scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Name for output files.
    pub name: String,
    /// Number format.
    pub scalar: ScalarKind,
    /// 1, 2 or 3.
    pub dimensions: usize,
    /// A name of the [integrator registry](crate::integrators).
    pub integrator: String,
    /// Sub-step.
    pub dt: f64,
    /// Number of sub-steps.
    pub steps: usize,
    /// Record every n-th sub-step.
    pub output_every: usize,
    /// Explicit particles (a lattice's nodes come first, then these).
    pub particles: Vec<ParticleSpec>,
    /// Anchor springs.
    pub anchors: Vec<AnchorSpec>,
    /// Springs.
    pub springs: Vec<SpringSpec>,
    /// Gravity.
    pub gravity: Option<Vec<f64>>,
    /// Drag coefficient.
    pub drag: Option<f64>,
    /// Lattice generator.
    pub lattice: Option<LatticeSpec>,
    /// Particles to plot (default: the first few).
    pub plot: Option<Vec<usize>>,
}

/// Line numbers of a source text.
struct Source<'a> {
    text: &'a str,
}

impl Source<'_> {
    fn line(&self, offset: usize) -> usize {
        self.text.get(..offset).map_or(0, |s| s.matches('\n').count()) + 1
    }

    fn err<T>(
        &self,
        span: std::ops::Range<usize>,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Result<T, ScenarioError> {
        Err(ScenarioError { line: Some(self.line(span.start)), field: Some(field.into()), message: message.into() })
    }

    fn finite(&self, v: &Spanned<f64>, field: &str) -> Result<f64, ScenarioError> {
        let x = *v.get_ref();
        if x.is_finite() { Ok(x) } else { self.err(v.span(), field, format!("must be finite (got {x})")) }
    }

    fn non_negative(&self, v: &Spanned<f64>, field: &str) -> Result<f64, ScenarioError> {
        let x = self.finite(v, field)?;
        if x >= 0.0 { Ok(x) } else { self.err(v.span(), field, format!("must not be negative (got {x})")) }
    }

    fn positive(&self, v: &Spanned<f64>, field: &str) -> Result<f64, ScenarioError> {
        let x = self.finite(v, field)?;
        if x > 0.0 { Ok(x) } else { self.err(v.span(), field, format!("must be greater than zero (got {x})")) }
    }

    fn count(&self, v: &Spanned<i64>, field: &str, min: i64, max: i64) -> Result<usize, ScenarioError> {
        let x = *v.get_ref();
        if (min..=max).contains(&x) {
            usize::try_from(x).or_else(|_| self.err(v.span(), field, "out of range"))
        } else {
            self.err(v.span(), field, format!("must be between {min} and {max} (got {x})"))
        }
    }

    fn vector(&self, v: &Spanned<Vec<f64>>, field: &str, dims: usize) -> Result<Vec<f64>, ScenarioError> {
        let x = v.get_ref();
        if x.len() != dims {
            return self.err(v.span(), field, format!("must have {dims} numbers, one per dimension (got {})", x.len()));
        }
        if let Some(bad) = x.iter().find(|c| !c.is_finite()) {
            return self.err(v.span(), field, format!("must be finite (got {bad})"));
        }
        Ok(x.clone())
    }

    fn choice<T: Copy>(&self, v: &Spanned<String>, field: &str, options: &[(&str, T)]) -> Result<T, ScenarioError> {
        options.iter().find(|(n, _)| n == v.get_ref()).map(|(_, t)| *t).map_or_else(
            || {
                let names: Vec<&str> = options.iter().map(|(n, _)| *n).collect();
                self.err(
                    v.span(),
                    field,
                    format!("unknown value \"{}\"; expected one of {}", v.get_ref(), names.join(", ")),
                )
            },
            Ok,
        )
    }
}

/// Applies `--set KEY=VALUE` overrides to the TOML text. KEY is a dotted path into the
/// document (`simulation.dt`, `particle.0.mass`, `lattice.block.offset`); tables missing on the
/// way are created, and an index one past the end of an array of tables appends an entry.
/// VALUE is a TOML value (`0.005`, `"f32"`, `[1.0, 0.0]`, `true`); a bare word that is not
/// one (`f32`, `rk4`, `q16.16`) is taken as a string.
///
/// # Errors
///
/// A [`ScenarioError`] naming the key when it is malformed or names no table.
pub fn apply_overrides(text: &str, overrides: &[String]) -> Result<String, ScenarioError> {
    if overrides.is_empty() {
        return Ok(text.to_owned());
    }
    let mut doc = toml_edit::DocumentMut::from_str(text).map_err(|e| parse_error(text, e.message(), e.span()))?;
    for o in overrides {
        let usage = |message: String| ScenarioError { line: None, field: Some(format!("--set {o}")), message };
        let (key, value) = o.split_once('=').ok_or_else(|| usage("expected KEY=VALUE".into()))?;
        let value = value.trim();
        let bare = !value.is_empty() && value.chars().all(|c| c.is_ascii_alphanumeric() || "._+-".contains(c));
        let value = match toml_edit::Value::from_str(value) {
            Ok(v) => v,
            Err(_) if bare => toml_edit::Value::from(value),
            Err(e) => return Err(usage(format!("VALUE is not a TOML value: {}", e.to_string().trim()))),
        };
        let path: Vec<&str> = key.trim().split('.').collect();
        if path.iter().any(|p| p.is_empty()) {
            return Err(usage("malformed KEY".into()));
        }
        set_in(doc.as_table_mut(), &path, value).map_err(usage)?;
    }
    Ok(doc.to_string())
}

/// Sets `path` (relative to `table`) to `value`; an array of tables takes an index segment.
fn set_in(table: &mut dyn toml_edit::TableLike, path: &[&str], value: toml_edit::Value) -> Result<(), String> {
    match path {
        [] => Err("empty KEY".into()),
        [key] => {
            table.insert(key, toml_edit::Item::Value(value));
            Ok(())
        }
        [key, rest @ ..] => {
            if table.get(key).is_none() {
                let item = match rest.first() {
                    Some(index) if index.parse::<usize>().is_ok() => {
                        toml_edit::Item::ArrayOfTables(toml_edit::ArrayOfTables::new())
                    }
                    _ => toml_edit::Item::Table(toml_edit::Table::new()),
                };
                table.insert(key, item);
            }
            match table.get_mut(key) {
                Some(toml_edit::Item::ArrayOfTables(array)) => {
                    let (index, rest) = rest.split_first().ok_or_else(|| format!("\"{key}\" needs an index"))?;
                    let i: usize = index.parse().map_err(|_| format!("\"{index}\" must be an index into \"{key}\""))?;
                    let len = array.len();
                    if i == len {
                        array.push(toml_edit::Table::new());
                    }
                    let t = array.get_mut(i).ok_or_else(|| {
                        format!("index {i} out of range (\"{key}\" has {len} entries; {len} appends one)")
                    })?;
                    set_in(t, rest, value)
                }
                Some(toml_edit::Item::Table(t)) => set_in(t, rest, value),
                Some(toml_edit::Item::Value(toml_edit::Value::InlineTable(t))) => set_in(t, rest, value),
                _ => Err(format!("\"{key}\" is a value, not a table")),
            }
        }
    }
}

fn parse_error(text: &str, message: &str, span: Option<std::ops::Range<usize>>) -> ScenarioError {
    let src = Source { text };
    let line = span.as_ref().map(|s| src.line(s.start));
    let field = line.and_then(|l| field_at(text, l));
    ScenarioError { line, field, message: message.trim().replace('\n', " ") }
}

/// The dotted name of the key defined on `line` (1-based): the nearest table header above it
/// and the key before `=` (array-of-tables entries get their index), when the line has one.
fn field_at(text: &str, line: usize) -> Option<String> {
    let lines: Vec<&str> = text.lines().collect();
    let here = lines.get(line.checked_sub(1)?)?;
    let key = here.split_once('=').map(|(k, _)| k.trim()).filter(|k| !k.is_empty() && !k.starts_with('['));
    let mut header: Option<String> = None;
    for (i, l) in lines.iter().enumerate().take(line).rev() {
        let t = l.trim();
        if let Some(name) = t.strip_prefix("[[").and_then(|r| r.split_once("]]")).map(|(n, _)| n.trim()) {
            // index = number of earlier headers with the same name
            let index = lines[..i]
                .iter()
                .filter(|x| {
                    x.trim()
                        .strip_prefix("[[")
                        .is_some_and(|r| r.starts_with(name) && r[name.len()..].trim_start().starts_with("]]"))
                })
                .count();
            header = Some(format!("{name}[{index}]"));
            break;
        }
        if let Some(name) = t.strip_prefix('[').and_then(|r| r.split_once(']')).map(|(n, _)| n.trim()) {
            header = Some(name.to_owned());
            break;
        }
    }
    match (header, key) {
        (Some(h), Some(k)) => Some(format!("{h}.{k}")),
        (None, Some(k)) => Some(k.to_owned()),
        (Some(h), None) => Some(h),
        (None, None) => None,
    }
}

/// Parses and validates `text` after applying `overrides` (as [`apply_overrides`]). Errors
/// name lines of the original text: a field set by `--set` is reported as that option, and
/// any other field at its line in the original (the overrides may have shifted lines).
///
/// # Errors
///
/// As [`parse`] and [`apply_overrides`].
pub fn parse_with_overrides(text: &str, overrides: &[String], default_name: &str) -> Result<Scenario, ScenarioError> {
    if overrides.is_empty() {
        return parse(text, default_name);
    }
    let modified = apply_overrides(text, overrides)?;
    parse(&modified, default_name).map_err(|e| locate(text, overrides, e))
}

/// Names where an error of a scenario built from `text` and `overrides` comes from: a field
/// set or created by `--set` is reported as that option, any other at its line in `text` (the
/// line of its table for a lattice node's field). Errors that already have a line are kept.
pub fn locate(text: &str, overrides: &[String], mut e: ScenarioError) -> ScenarioError {
    if e.line.is_some() && overrides.is_empty() {
        return e;
    }
    let Some(field) = e.field.clone() else { return e };
    let key_of = |o: &String| o.split_once('=').map(|(k, _)| bracketed(k.trim()));
    let exact = overrides.iter().find(|o| key_of(o).is_some_and(|k| k == field));
    // a table that --set created: its errors are the option's
    let created = overrides.iter().find(|o| {
        key_of(o).is_some_and(|k| k.starts_with(&format!("{field}.")) || k.starts_with(&format!("{field}[")))
    });
    let created = created.filter(|_| !text.contains(&format!("[{field}]")) && !text.contains(&format!("[[{field}]]")));
    if let Some(o) = exact.or(created) {
        e.line = None;
        e.field = Some(format!("--set {o}"));
        return e;
    }
    let lines = text.lines().count();
    let line_of = |name: &str| (1..=lines).find(|&l| field_at(text, l).as_deref() == Some(name));
    e.line = line_of(&field).or_else(|| {
        // a lattice node's field, or a field left at its default: the line of its table
        let table = if field.starts_with("lattice node") { "lattice" } else { field.split('.').next()? };
        let table = table.split('[').next()?;
        (1..=lines).find(|&l| {
            let t = text.lines().nth(l - 1).unwrap_or("").trim();
            t == format!("[{table}]") || t == format!("[[{table}]]")
        })
    });
    e
}

/// `particle.0.mass` as the validator names it, `particle[0].mass`.
fn bracketed(key: &str) -> String {
    let mut out = String::new();
    for part in key.split('.') {
        if !out.is_empty() && part.parse::<usize>().is_ok() {
            out.push_str(&format!("[{part}]"));
        } else {
            if !out.is_empty() {
                out.push('.');
            }
            out.push_str(part);
        }
    }
    out
}

/// Parses and validates a scenario.
///
/// # Errors
///
/// A [`ScenarioError`] naming the field and line of the first problem.
pub fn parse(text: &str, default_name: &str) -> Result<Scenario, ScenarioError> {
    let raw: RawScenario = toml::from_str(text).map_err(|e| {
        let message = e.message().to_owned();
        parse_error(text, &message, e.span())
    })?;
    let src = Source { text };
    let sim = raw.simulation.get_ref();
    let scalar = src.choice(&sim.scalar, "simulation.scalar", &ScalarKind::ALL)?;
    let dims = src.count(&sim.dimensions, "simulation.dimensions", 1, 3)?;
    let names: Vec<(&str, &str)> = crate::integrators::all().iter().map(|e| (e.name, e.name)).collect();
    let integrator = src.choice(&sim.integrator, "simulation.integrator", &names)?.to_owned();
    let dt = src.positive(&sim.dt, "simulation.dt")?;
    let steps = src.count(&sim.steps, "simulation.steps", 0, 1_000_000_000)?;
    let output_every = match &sim.output_every {
        Some(v) => src.count(v, "simulation.output_every", 1, 1_000_000_000)?,
        None => 1,
    };
    let name = sim.name.as_ref().map_or_else(|| default_name.to_owned(), |n| n.get_ref().clone());
    if name.is_empty() || name.contains(['/', '\\']) {
        let span = sim.name.as_ref().map_or(raw.simulation.span(), Spanned::span);
        return src.err(span, "simulation.name", "must be a non-empty file name without slashes");
    }

    let lattice = match &raw.lattice {
        Some(l) => Some(lattice(&src, l, dims)?),
        None => None,
    };
    let lattice_nodes = lattice.as_ref().map_or(0, |l| (l.cells[0] + 1) * (l.cells[1] + 1));

    let mut particles = Vec::with_capacity(raw.particle.len());
    for (i, p) in raw.particle.iter().enumerate() {
        let f = |name: &str| format!("particle[{i}].{name}");
        let p = p.get_ref();
        let position = src.vector(&p.position, &f("position"), dims)?;
        let velocity = match &p.velocity {
            Some(v) => src.vector(v, &f("velocity"), dims)?,
            None => vec![0.0; dims],
        };
        let pinned = p.pinned.as_ref().is_some_and(|b| *b.get_ref());
        let mass = match (&p.mass, pinned) {
            (Some(m), false) => Some(src.positive(m, &f("mass"))?),
            (Some(m), true) => {
                src.positive(m, &f("mass"))?;
                None
            }
            (None, true) => None,
            (None, false) => {
                return src.err(p.position.span(), f("mass"), "missing: a particle that is not pinned needs a mass");
            }
        };
        particles.push(ParticleSpec { position, velocity, mass });
    }
    let n = lattice_nodes + particles.len();
    if n == 0 {
        return src.err(
            raw.simulation.span(),
            "particle",
            "the scenario has no particles (add [[particle]] or [lattice])",
        );
    }
    let index = |v: &Spanned<i64>, field: String| -> Result<usize, ScenarioError> {
        let i = *v.get_ref();
        match usize::try_from(i) {
            Ok(i) if i < n => Ok(i),
            _ => src.err(
                v.span(),
                field,
                format!(
                    "particle index {i} out of range (the scenario has {}, 0 to {})",
                    if n == 1 { "1 particle".to_owned() } else { format!("{n} particles") },
                    n - 1
                ),
            ),
        }
    };

    let mut anchors = Vec::new();
    for (i, a) in raw.anchor.iter().enumerate() {
        let f = |name: &str| format!("anchor[{i}].{name}");
        let a = a.get_ref();
        anchors.push(AnchorSpec {
            particle: index(&a.particle, f("particle"))?,
            at: src.vector(&a.at, &f("at"), dims)?,
            stiffness: src.non_negative(&a.stiffness, &f("stiffness"))?,
            damping: a.damping.as_ref().map_or(Ok(0.0), |d| src.non_negative(d, &f("damping")))?,
        });
    }
    let mut springs = Vec::new();
    for (i, s) in raw.spring.iter().enumerate() {
        let f = |name: &str| format!("spring[{i}].{name}");
        let s = s.get_ref();
        let (a, b) = (index(&s.a, f("a"))?, index(&s.b, f("b"))?);
        if a == b {
            return src.err(s.b.span(), f("b"), format!("a spring cannot connect particle {a} to itself"));
        }
        let opt = |v: &Option<Spanned<f64>>, name: &str| v.as_ref().map_or(Ok(0.0), |v| src.non_negative(v, &f(name)));
        springs.push(SpringSpec {
            a,
            b,
            stiffness: src.non_negative(&s.stiffness, &f("stiffness"))?,
            rest_length: opt(&s.rest_length, "rest_length")?,
            damping: opt(&s.damping, "damping")?,
            axial_damping: opt(&s.axial_damping, "axial_damping")?,
        });
    }
    let gravity = match &raw.gravity {
        Some(g) => Some(src.vector(&g.get_ref().acceleration, "gravity.acceleration", dims)?),
        None => None,
    };
    let drag = match &raw.drag {
        Some(d) => Some(src.non_negative(&d.get_ref().coefficient, "drag.coefficient")?),
        None => None,
    };
    let plot = match raw.plot.as_ref().and_then(|p| p.get_ref().particles.as_ref()) {
        Some(list) => {
            let mut out = Vec::new();
            for (i, _) in list.get_ref().iter().enumerate() {
                let v = Spanned::new(list.span(), list.get_ref()[i]);
                out.push(index(&v, format!("plot.particles[{i}]"))?);
            }
            Some(out)
        }
        None => None,
    };
    Ok(Scenario {
        name,
        scalar,
        dimensions: dims,
        integrator,
        dt,
        steps,
        output_every,
        particles,
        anchors,
        springs,
        gravity,
        drag,
        lattice,
        plot,
    })
}

fn lattice(src: &Source<'_>, l: &Spanned<RawLattice>, dims: usize) -> Result<LatticeSpec, ScenarioError> {
    let raw = l.get_ref();
    if dims < 2 {
        return src.err(l.span(), "lattice", "a lattice needs simulation.dimensions = 2 or 3");
    }
    let cells = raw.cells.get_ref();
    if cells.len() != 2 {
        return src.err(raw.cells.span(), "lattice.cells", format!("must have 2 numbers (got {})", cells.len()));
    }
    let mut c = [0usize; 2];
    for (k, v) in cells.iter().enumerate() {
        c[k] = src.count(&Spanned::new(raw.cells.span(), *v), &format!("lattice.cells[{k}]"), 1, 4000)?;
    }
    let opt = |v: &Option<Spanned<f64>>, name: &str, default: f64| {
        v.as_ref().map_or(Ok(default), |v| src.non_negative(v, &format!("lattice.{name}")))
    };
    let block = match &raw.block {
        Some(b) => {
            let side = match &b.get_ref().size {
                Some(s) => src.count(s, "lattice.block.size", 1, 4001)?,
                None => 3,
            };
            if side > c[0] + 1 || side > c[1] + 1 {
                return src.err(b.span(), "lattice.block.size", "the block does not fit the lattice");
            }
            Some((side, src.vector(&b.get_ref().offset, "lattice.block.offset", dims)?))
        }
        None => None,
    };
    let mass = match &raw.mass {
        Some(m) => src.positive(m, "lattice.mass")?,
        None => 1.0,
    };
    if let Some(m) = &raw.motion
        && m.get_ref() == "bend"
        && dims != 3
    {
        return src.err(m.span(), "lattice.motion", "the bend needs simulation.dimensions = 3");
    }
    Ok(LatticeSpec {
        cells: c,
        spacing: src.positive(&raw.spacing, "lattice.spacing")?,
        faces: match &raw.faces {
            Some(f) => src.choice(f, "lattice.faces", &[("quads", Faces::Quads), ("triangles", Faces::Triangles)])?,
            None => Faces::Quads,
        },
        springs: raw.springs.as_ref().is_none_or(|s| *s.get_ref()),
        stiffness: opt(&raw.stiffness, "stiffness", 1.0)?,
        damping: opt(&raw.damping, "damping", 0.0)?,
        mass,
        pinned: match &raw.pinned {
            Some(p) => src.choice(
                p,
                "lattice.pinned",
                &[("none", Pinned::None), ("boundary", Pinned::Boundary), ("all", Pinned::All)],
            )?,
            None => Pinned::Boundary,
        },
        block,
        relax: raw.relax.as_ref().map_or(Ok(0), |r| src.count(r, "lattice.relax", 0, 1_000_000))?,
        relax_each_frame: raw
            .relax_each_frame
            .as_ref()
            .map_or(Ok(0), |r| src.count(r, "lattice.relax_each_frame", 0, 1_000_000))?,
        motion: match &raw.motion {
            Some(m) => src.choice(m, "lattice.motion", &[("none", Motion::None), ("bend", Motion::Bend)])?,
            None => Motion::None,
        },
        motion_frames: raw
            .motion_frames
            .as_ref()
            .map_or(Ok(50), |r| src.count(r, "lattice.motion_frames", 1, 1_000_000))?,
    })
}
