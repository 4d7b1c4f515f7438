//! Runs a scenario through the library's kernels (`DynSystem`), in the scalar, dimension and
//! integrator it names.

use std::fmt::Write as _;
use std::io::Write;

use fixed::types::{I8F24, I16F16};
use motes::{
    AnchorSpring, BackwardEuler, ConfigError, Drag, DynSystem, Force, ForwardEuler, Gravity, GridSprings, Heun,
    ImplicitMidpoint, Integrator, Midpoint, Particle, Rk4, Scalar, Spring, StepError, SymplecticEuler, VelocityVerlet,
};

use crate::lattice::Lattice;
use crate::scenario::{ParticleSpec, ScalarKind, Scenario, ScenarioError};

/// The force set every scenario uses.
pub type Forces<S, const D: usize> = (Vec<Spring<S>>, Vec<AnchorSpring<S, D>>, Gravity<S, D>, Drag<S>);

/// One recorded frame, converted to `f64` and padded to 3D (for USD, plots, comparisons).
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Frame number (0 = initial state).
    pub index: usize,
    /// Simulated time.
    pub time: f64,
    /// Positions.
    pub positions: Vec<[f64; 3]>,
    /// Velocities.
    pub velocities: Vec<[f64; 3]>,
}

/// Why a run stopped early: exit code 3.
#[derive(Clone, Debug, PartialEq)]
pub struct Failure {
    /// The failing sub-step (0-based).
    pub substep: usize,
    /// The library's error.
    pub error: StepError,
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let reason = match self.error {
            StepError::NonFinite { .. } => "diverged (non-finite position or velocity)",
            StepError::Overflow { .. } => "fixed-point overflow",
            StepError::NotConverged { .. } => "implicit solve did not converge",
            _ => "step failed",
        };
        let particle = match self.error {
            StepError::NonFinite { particle } | StepError::ParticleOutOfRange { particle } => Some(particle),
            StepError::Overflow { particle } => particle,
            _ => None,
        };
        write!(f, "sub-step {}: ", self.substep)?;
        if let Some(p) = particle {
            write!(f, "particle {p}: ")?;
        }
        write!(f, "{reason} ({})", self.error)
    }
}

/// A finished (or stopped) run.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The recorded frames, up to the last good one (empty unless `keep_frames`).
    pub frames: Vec<Frame>,
    /// Frames recorded (written to CSV or kept).
    pub recorded: usize,
    /// Sub-steps completed.
    pub steps: usize,
    /// Set when the simulation failed.
    pub failure: Option<Failure>,
    /// The lattice, for face topology.
    pub lattice: Option<Lattice>,
    /// The kernel the forces ran on (what `--verbose` prints).
    pub kernel: &'static str,
}

/// What to do while running.
pub struct Options<'a> {
    /// Write CSV rows here (header included).
    pub csv: Option<&'a mut dyn Write>,
    /// Keep frames in memory (USD, plot, compare).
    pub keep_frames: bool,
    /// Called with the number of sub-steps done.
    pub progress: &'a mut dyn FnMut(usize),
}

/// Runs `scenario` in `scalar` (which may differ from the file's, for `compare`).
///
/// # Errors
///
/// A [`ScenarioError`] when a value does not fit the scalar or the library rejects the
/// configuration; I/O errors of the CSV writer as a `ScenarioError` without a line.
pub fn run(scenario: &Scenario, scalar: ScalarKind, options: Options<'_>) -> Result<Outcome, ScenarioError> {
    match scalar {
        ScalarKind::F32 => by_dims::<f32>(scenario, options),
        ScalarKind::F64 => by_dims::<f64>(scenario, options),
        ScalarKind::Q16_16 => by_dims::<I16F16>(scenario, options),
        ScalarKind::Q8_24 => by_dims::<I8F24>(scenario, options),
    }
}

fn by_dims<S: Scalar>(scenario: &Scenario, options: Options<'_>) -> Result<Outcome, ScenarioError> {
    match scenario.dimensions {
        1 => by_integrator::<S, 1>(scenario, options),
        2 => by_integrator::<S, 2>(scenario, options),
        _ => by_integrator::<S, 3>(scenario, options),
    }
}

fn by_integrator<S: Scalar, const D: usize>(
    scenario: &Scenario,
    options: Options<'_>,
) -> Result<Outcome, ScenarioError> {
    match scenario.integrator.as_str() {
        "forward-euler" => simulate::<S, D, _>(scenario, ForwardEuler, options),
        "symplectic-euler" => simulate::<S, D, _>(scenario, SymplecticEuler, options),
        "velocity-verlet" => simulate::<S, D, _>(scenario, VelocityVerlet, options),
        "midpoint" => simulate::<S, D, _>(scenario, Midpoint, options),
        "heun" => simulate::<S, D, _>(scenario, Heun, options),
        "rk4" => simulate::<S, D, _>(scenario, Rk4, options),
        "backward-euler" => simulate::<S, D, _>(scenario, BackwardEuler::default(), options),
        _ => simulate::<S, D, _>(scenario, ImplicitMidpoint::default(), options),
    }
}

fn config(field: impl Into<String>, message: impl Into<String>) -> ScenarioError {
    ScenarioError { line: None, field: Some(field.into()), message: message.into() }
}

/// `value` in `S`, or an error naming the field.
fn scalar<S: Scalar>(value: f64, field: &str) -> Result<S, ScenarioError> {
    S::from_f64(value).ok_or_else(|| config(field, format!("{value} cannot be represented in {}", S::NAME)))
}

fn vector<S: Scalar, const D: usize>(values: &[f64], field: &str) -> Result<[S; D], ScenarioError> {
    let mut out = [S::ZERO; D];
    for (o, v) in out.iter_mut().zip(values) {
        *o = scalar(*v, field)?;
    }
    Ok(out)
}

fn library(field: &str, e: ConfigError) -> ScenarioError {
    config(field, e.to_string())
}

/// All particles: the lattice's nodes, then the explicit ones.
pub fn all_particles(scenario: &Scenario) -> (Vec<ParticleSpec>, Option<Lattice>) {
    let lattice = scenario.lattice.as_ref().map(|l| Lattice::new(l, scenario.dimensions));
    let mut particles = lattice.as_ref().map(|l| l.particles.clone()).unwrap_or_default();
    particles.extend(scenario.particles.iter().cloned());
    (particles, lattice)
}

/// A built system and its lattice.
pub type Built<S, const D: usize> = (DynSystem<S, Forces<S, D>, D>, Option<Lattice>);

/// The scenario's particles in `S` (the lattice's nodes first, after its initial relaxation),
/// and the lattice.
fn particles<S: Scalar, const D: usize>(
    scenario: &Scenario,
) -> Result<(Vec<Particle<S, D>>, Option<Lattice>), ScenarioError> {
    let (mut specs, lattice) = all_particles(scenario);
    if let (Some(l), Some(spec)) = (&lattice, &scenario.lattice)
        && spec.relax > 0
    {
        {
            let mut positions: Vec<Vec<f64>> = specs.iter().map(|p| p.position.clone()).collect();
            let free: Vec<bool> = (0..specs.len()).map(|i| i < l.block.len() && specs[i].mass.is_some()).collect();
            l.relax(&mut positions, &free, &l.block, spec.relax);
            for (p, x) in specs.iter_mut().zip(positions) {
                p.position = x;
            }
        }
    }
    let name = |i: usize, f: &str| particle_field(lattice.as_ref(), i, f);
    let mut particles = Vec::with_capacity(specs.len());
    for (i, p) in specs.iter().enumerate() {
        let x = vector::<S, D>(&p.position, &name(i, "position"))?;
        let v = vector::<S, D>(&p.velocity, &name(i, "velocity"))?;
        let particle = match p.mass {
            Some(m) => Particle::free(x, v, scalar(m, &name(i, "mass"))?),
            None => Particle::pinned(x, v),
        };
        particles.push(particle.map_err(|e| library(&name(i, "mass"), e))?);
    }
    Ok((particles, lattice))
}

/// The name of particle `i`'s field `f` in errors: a lattice node or an explicit particle.
fn particle_field(lattice: Option<&Lattice>, i: usize, f: &str) -> String {
    let offset = lattice.map_or(0, |l| l.particles.len());
    if i < offset { format!("lattice node {i} {f}") } else { format!("particle[{}].{f}", i - offset) }
}

/// Builds the system in `S` (after the lattice's initial relaxation).
///
/// # Errors
///
/// As [`run`].
pub fn build<S: Scalar, const D: usize>(scenario: &Scenario) -> Result<Built<S, D>, ScenarioError> {
    let (particles, lattice) = particles::<S, D>(scenario)?;
    let mut springs = Vec::new();
    let lattice_springs = lattice.as_ref().map(|l| l.springs.clone()).unwrap_or_default();
    for (i, s) in lattice_springs.iter().chain(&scenario.springs).enumerate() {
        let field = if i < lattice_springs.len() {
            "lattice.stiffness".to_owned()
        } else {
            format!("spring[{}]", i - lattice_springs.len())
        };
        let value = |v: f64, what: &str| scalar::<S>(v, &format!("{field}.{what}"));
        let (rest, damping, axial) = (
            value(s.rest_length, "rest_length")?,
            value(s.damping, "damping")?,
            value(s.axial_damping, "axial_damping")?,
        );
        let spring = Spring::new(s.a, s.b, scalar(s.stiffness, &field)?)
            .and_then(|x| x.with_rest_length(rest))
            .and_then(|x| x.with_damping(damping))
            .and_then(|x| x.with_axial_damping(axial))
            .map_err(|e| library(&field, e))?;
        springs.push(spring);
    }
    let mut anchors = Vec::new();
    for (i, a) in scenario.anchors.iter().enumerate() {
        let f = |n: &str| format!("anchor[{i}].{n}");
        let anchor = AnchorSpring::new(
            a.particle,
            vector(&a.at, &f("at"))?,
            scalar(a.stiffness, &f("stiffness"))?,
            scalar(a.damping, &f("damping"))?,
        )
        .map_err(|e| library(&f("stiffness"), e))?;
        anchors.push(anchor);
    }
    let (gravity, drag) = uniform::<S, D>(scenario)?;
    let system = new_system(&particles, (springs, anchors, gravity, drag), lattice.as_ref())?;
    Ok((system, lattice))
}

/// The forces of a lattice whose springs are all the scenario has: the library's lattice of
/// zero-rest-length springs to the 4 neighbours, then gravity and drag.
pub type GridForces<S, const D: usize> = (GridSprings<S>, Gravity<S, D>, Drag<S>);

/// A system built on the lattice's kernel, and its lattice.
pub type BuiltGrid<S, const D: usize> = (DynSystem<S, GridForces<S, D>, D>, Option<Lattice>);

/// The scenario's system on the lattice's own kernel ([`GridSprings`], whose Euler steps fuse
/// the force with the update), when the lattice's springs are all the springs: no `[[spring]]`
/// and no `[[anchor]]`. The same physics as [`build`]'s spring list; the sums run in another
/// order, so floating-point results agree to rounding (in fixed point, to the rounding of the
/// products). `None` for any other scenario.
///
/// # Errors
///
/// As [`run`].
pub fn build_grid<S: Scalar, const D: usize>(scenario: &Scenario) -> Result<Option<BuiltGrid<S, D>>, ScenarioError> {
    let Some(spec) = scenario.lattice.as_ref() else { return Ok(None) };
    if !spec.springs || !scenario.springs.is_empty() || !scenario.anchors.is_empty() {
        return Ok(None);
    }
    let (particles, lattice) = particles::<S, D>(scenario)?;
    let (rows, cols) = (spec.cells[0] + 1, spec.cells[1] + 1);
    let k = scalar::<S>(spec.stiffness, "lattice.stiffness")?;
    let b = scalar::<S>(spec.damping, "lattice.damping")?;
    let grid =
        GridSprings::new(rows, cols, k).and_then(|g| g.with_damping(b)).map_err(|e| library("lattice.stiffness", e))?;
    let (gravity, drag) = uniform::<S, D>(scenario)?;
    let system = new_system(&particles, (grid, gravity, drag), lattice.as_ref())?;
    Ok(Some((system, lattice)))
}

/// The scenario's gravity and drag (zero when absent).
fn uniform<S: Scalar, const D: usize>(scenario: &Scenario) -> Result<(Gravity<S, D>, Drag<S>), ScenarioError> {
    let g = match &scenario.gravity {
        Some(g) => vector(g, "gravity.acceleration")?,
        None => [S::ZERO; D],
    };
    let gravity = Gravity::new(g).map_err(|e| library("gravity.acceleration", e))?;
    let drag = Drag::new(scalar(scenario.drag.unwrap_or(0.0), "drag.coefficient")?)
        .map_err(|e| library("drag.coefficient", e))?;
    Ok((gravity, drag))
}

/// The system of `particles` and `forces`, its errors named by field.
fn new_system<S: Scalar, F: Force<S, D>, const D: usize>(
    particles: &[Particle<S, D>],
    forces: F,
    lattice: Option<&Lattice>,
) -> Result<DynSystem<S, F, D>, ScenarioError> {
    DynSystem::new(particles, forces).map_err(|e| match e {
        ConfigError::Overflow { index: Some(i), .. } => config(particle_field(lattice, i, "mass"), e.to_string()),
        other => config("scenario", other.to_string()),
    })
}

fn padded<S: Scalar, const D: usize>(v: &[[S; D]]) -> Vec<[f64; 3]> {
    v.iter()
        .map(|p| {
            let mut out = [0.0; 3];
            for (o, c) in out.iter_mut().zip(p) {
                *o = c.to_f64();
            }
            out
        })
        .collect()
}

/// Writes the CSV rows of one frame (every number with the scalar's `Display`, which prints
/// enough digits to parse back to the same value).
fn csv_rows<S: Scalar, const D: usize>(out: &mut String, frame: usize, time: f64, x: &[[S; D]], v: &[[S; D]]) {
    for (i, (x, v)) in x.iter().zip(v).enumerate() {
        let _ = write!(out, "{frame},{time},{i}");
        for c in x.iter().chain(v) {
            let _ = write!(out, ",{c}");
        }
        out.push('\n');
    }
}

/// The CSV header for `d` dimensions.
pub fn csv_header(d: usize) -> String {
    let axes = ["x", "y", "z"];
    let mut h = String::from("frame,time,particle");
    for a in &axes[..d] {
        h.push(',');
        h.push_str(a);
    }
    for a in &axes[..d] {
        h.push_str(",v");
        h.push_str(a);
    }
    h.push('\n');
    h
}

/// Runs the scenario on the fastest kernel that computes its physics: the lattice's own
/// ([`build_grid`]) when its springs are all the scenario has, otherwise the spring list.
fn simulate<S: Scalar, const D: usize, I: Integrator<S, D>>(
    scenario: &Scenario,
    integrator: I,
    options: Options<'_>,
) -> Result<Outcome, ScenarioError> {
    // Only the Euler schemes, whose steps the lattice's kernel fuses with its force, and only
    // in 2D and 3D (a lattice has two axes): every step loop compiled for a second force type
    // costs build time (the tool's release build took 192 s with all eight schemes in every
    // dimension, 150 s with the Euler schemes, against 105 s without).
    if I::WRITES_NEXT
        && D >= 2
        && let Some((sys, lattice)) = build_grid::<S, D>(scenario)?
    {
        let outcome = simulate_system(scenario, sys, lattice, integrator, options)?;
        return Ok(Outcome { kernel: KERNEL_LATTICE, ..outcome });
    }
    let (sys, lattice) = build::<S, D>(scenario)?;
    simulate_system(scenario, sys, lattice, integrator, options)
}

/// [`Outcome::kernel`] of a plain lattice.
pub const KERNEL_LATTICE: &str = "lattice (GridSprings: the 4-neighbour stencil, fused with Euler steps)";
/// [`Outcome::kernel`] of any other scenario.
pub const KERNEL_LIST: &str = "spring list";

/// The step loop of a built system: prescribed motion, relaxation and recording per frame.
fn simulate_system<S: Scalar, F: Force<S, D>, const D: usize, I: Integrator<S, D>>(
    scenario: &Scenario,
    mut sys: DynSystem<S, F, D>,
    lattice: Option<Lattice>,
    mut integrator: I,
    mut options: Options<'_>,
) -> Result<Outcome, ScenarioError> {
    let dt = scalar::<S>(scenario.dt, "simulation.dt")?;
    if dt <= S::ZERO {
        return Err(config("simulation.dt", format!("{} rounds to zero in {}", scenario.dt, S::NAME)));
    }
    let dt64 = dt.to_f64();
    let io = |e: std::io::Error| config("--csv", format!("cannot write: {e}"));
    let mut frames = Vec::new();
    let mut recorded = 0;
    let mut text = String::new();
    if let Some(w) = options.csv.as_mut() {
        w.write_all(csv_header(D).as_bytes()).map_err(io)?;
    }
    let mut record =
        |sys: &DynSystem<S, F, D>, frame: usize, time: f64, options: &mut Options<'_>| -> Result<(), ScenarioError> {
            if let Some(w) = options.csv.as_mut() {
                text.clear();
                csv_rows(&mut text, frame, time, sys.positions(), sys.velocities());
                w.write_all(text.as_bytes()).map_err(io)?;
            }
            if options.keep_frames {
                frames.push(Frame {
                    index: frame,
                    time,
                    positions: padded(sys.positions()),
                    velocities: padded(sys.velocities()),
                });
            }
            recorded += 1;
            Ok(())
        };
    let lattice_spec = scenario.lattice.as_ref();
    let free: Vec<bool> = (0..sys.len()).map(|i| !sys.is_pinned(i)).collect();
    let no_hold = vec![false; sys.len()];
    // Prescribed motion puts the pinned nodes where frame `f` says, before the steps to f + 1.
    let prescribe = |sys: &mut DynSystem<S, F, D>, frame: usize| -> Result<(), ScenarioError> {
        if let (Some(l), Some(spec)) = (&lattice, lattice_spec) {
            for id in 0..l.particles.len() {
                if !sys.is_pinned(id) {
                    continue;
                }
                if let Some(p) = l.bent(spec, id, frame) {
                    let x = vector::<S, D>(&p[..D], "lattice.motion")?;
                    sys.set_position(id, x).map_err(|e| library("lattice.motion", e))?;
                }
            }
        }
        Ok(())
    };
    let relax_frame = |sys: &mut DynSystem<S, F, D>| -> Result<(), ScenarioError> {
        if let (Some(l), Some(spec)) = (&lattice, lattice_spec)
            && spec.relax_each_frame > 0
        {
            {
                let mut positions: Vec<Vec<f64>> =
                    sys.positions().iter().map(|p| p.iter().map(|c| c.to_f64()).collect()).collect();
                let held = if spec.block.is_some() { &l.block } else { &no_hold };
                l.relax(&mut positions, &free, held, spec.relax_each_frame);
                for (id, p) in positions.iter().enumerate().take(l.particles.len()) {
                    if free[id] {
                        sys.set_position(id, vector::<S, D>(p, "lattice.relax_each_frame")?)
                            .map_err(|e| library("lattice", e))?;
                    }
                }
            }
        }
        Ok(())
    };
    prescribe(&mut sys, 0)?;
    relax_frame(&mut sys)?;
    record(&sys, 0, 0.0, &mut options)?;
    let mut failure = None;
    let mut frame = 0;
    let mut done = 0;
    for step in 0..scenario.steps {
        if let Err(error) = sys.step(&mut integrator, dt) {
            failure = Some(Failure { substep: step, error });
            break;
        }
        done = step + 1;
        if (step + 1) % scenario.output_every == 0 {
            frame += 1;
            prescribe(&mut sys, frame)?;
            relax_frame(&mut sys)?;
            record(&sys, frame, (step + 1) as f64 * dt64, &mut options)?;
        }
        (options.progress)(step + 1);
    }
    Ok(Outcome { frames, recorded, steps: done, failure, lattice, kernel: KERNEL_LIST })
}

/// Builds the scenario's system (in its own scalar and dimension) without running it: every
/// check a run would do before its first step.
///
/// # Errors
///
/// As [`run`].
pub fn check(scenario: &Scenario) -> Result<usize, ScenarioError> {
    fn go<S: Scalar, const D: usize>(scenario: &Scenario) -> Result<usize, ScenarioError> {
        let dt = scalar::<S>(scenario.dt, "simulation.dt")?;
        if dt <= S::ZERO {
            return Err(config("simulation.dt", format!("{} rounds to zero in {}", scenario.dt, S::NAME)));
        }
        Ok(build::<S, D>(scenario)?.0.len())
    }
    dispatch!(scenario, go)
}

/// Calls `$go::<S, D>($scenario)` for the scenario's scalar and dimension.
macro_rules! dispatch {
    ($scenario:expr, $go:ident) => {{
        macro_rules! dims {
            ($s:ty) => {
                match $scenario.dimensions {
                    1 => $go::<$s, 1>($scenario),
                    2 => $go::<$s, 2>($scenario),
                    _ => $go::<$s, 3>($scenario),
                }
            };
        }
        match $scenario.scalar {
            ScalarKind::F32 => dims!(f32),
            ScalarKind::F64 => dims!(f64),
            ScalarKind::Q16_16 => dims!(I16F16),
            ScalarKind::Q8_24 => dims!(I8F24),
        }
    }};
}
use dispatch;

/// Systems with at most this many unknowns (position and velocity components of the free
/// particles) get the exact limit ([`motes::DynSystem::stable_dt_exact`]: dense matrices of this
/// side, 48 products each per bisection point); larger ones the advisor's conservative bound.
pub const EXACT_UNKNOWNS: usize = 600;

/// How [`advise`] computed its limits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Advice {
    /// The exact limit of the linearised system (its f64 build), from the step matrix.
    Exact,
    /// The bound from the forces (conservative), in the scenario's own scalar: the system has
    /// more than [`EXACT_UNKNOWNS`] unknowns.
    Bound {
        /// The system's unknowns.
        unknowns: usize,
    },
}

/// The advised limits, `(integrator name, largest stable dt)`, and how they were computed.
pub type Limits = (Vec<(&'static str, f64)>, Advice);

/// The largest stable dt for the scenario, one per explicit integrator: exact for systems of at
/// most [`EXACT_UNKNOWNS`] unknowns, otherwise the advisor's bound.
///
/// # Errors
///
/// As [`run`], and overflow while bounding (fixed point).
pub fn advise(scenario: &Scenario) -> Result<Limits, ScenarioError> {
    fn go<S: Scalar, const D: usize>(scenario: &Scenario) -> Result<Limits, ScenarioError> {
        let (sys, _) = build::<S, D>(scenario)?;
        let unknowns = 2 * D * (0..sys.len()).filter(|&i| !sys.is_pinned(i)).count();
        let failed = |e: motes::StepError| config("scenario", e.to_string());
        if unknowns <= EXACT_UNKNOWNS {
            let (wide, _) = build::<f64, D>(scenario)?;
            let limits = vec![
                ("forward-euler", wide.stable_dt_exact::<ForwardEuler>().map_err(failed)?),
                ("symplectic-euler", wide.stable_dt_exact::<SymplecticEuler>().map_err(failed)?),
                ("velocity-verlet", wide.stable_dt_exact::<VelocityVerlet>().map_err(failed)?),
                ("midpoint", wide.stable_dt_exact::<Midpoint>().map_err(failed)?),
                ("heun", wide.stable_dt_exact::<Heun>().map_err(failed)?),
                ("rk4", wide.stable_dt_exact::<Rk4>().map_err(failed)?),
            ];
            return Ok((limits, Advice::Exact));
        }
        let b = sys.stability_bounds().map_err(failed)?;
        let limits = vec![
            ("forward-euler", b.stable_dt::<ForwardEuler>()),
            ("symplectic-euler", b.stable_dt::<SymplecticEuler>()),
            ("velocity-verlet", b.stable_dt::<VelocityVerlet>()),
            ("midpoint", b.stable_dt::<Midpoint>()),
            ("heun", b.stable_dt::<Heun>()),
            ("rk4", b.stable_dt::<Rk4>()),
        ];
        Ok((limits, Advice::Bound { unknowns }))
    }
    dispatch!(scenario, go)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shipped pinch scenario, with gravity and drag added so that the terms run too.
    fn pinch() -> Scenario {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../scenarios/lattice-mesh-elasticity-test2.toml"
        ))
        .unwrap();
        let mut s = crate::scenario::parse(&text, "pinch").unwrap();
        s.gravity = Some(vec![0.0, 0.0, -0.5]);
        s.drag = Some(0.05);
        s
    }

    /// The largest difference between the lattice's kernel and the spring list after `steps`
    /// Forward Euler steps, in `S`.
    fn largest_difference<S: Scalar>(steps: usize) -> f64 {
        let scenario = pinch();
        let (mut grid, _) = build_grid::<S, 3>(&scenario).unwrap().expect("the pinch is a plain lattice");
        let (mut list, _) = build::<S, 3>(&scenario).unwrap();
        let dt = S::from_f64(scenario.dt).unwrap();
        for _ in 0..steps {
            grid.step(&mut ForwardEuler, dt).unwrap();
            list.step(&mut ForwardEuler, dt).unwrap();
        }
        let pairs =
            grid.positions().iter().zip(list.positions()).chain(grid.velocities().iter().zip(list.velocities()));
        pairs.flat_map(|(a, b)| a.iter().zip(b).map(|(a, b)| (a.to_f64() - b.to_f64()).abs())).fold(0.0, f64::max)
    }

    /// The two kernels compute the same physics; their sums run in another order, so they
    /// agree to rounding: per step each force component adds at most a few rounding errors
    /// of the format at the state's magnitude (about 1), over 200 steps.
    #[test]
    fn the_lattice_kernel_agrees_with_the_spring_list() {
        assert!(largest_difference::<f64>(200) < 200.0 * 8.0 * f64::EPSILON, "f64");
        assert!(largest_difference::<f32>(200) < 200.0 * 8.0 * f64::from(f32::EPSILON), "f32");
        // Q16.16: k = 1 multiplies exactly, the damping products round once per spring in
        // the list and once per node in the kernel (half an LSB each, 4 springs).
        assert!(largest_difference::<I16F16>(200) < 200.0 * 4.0 * I16F16::DELTA.to_num::<f64>(), "Q16.16");
    }

    #[test]
    fn only_plain_lattices_take_the_lattice_kernel() {
        let mut scenario = pinch();
        assert!(build_grid::<f32, 3>(&scenario).unwrap().is_some());
        scenario.anchors.push(crate::scenario::AnchorSpec {
            particle: 0,
            at: vec![0.0; 3],
            stiffness: 1.0,
            damping: 0.0,
        });
        assert!(build_grid::<f32, 3>(&scenario).unwrap().is_none());
        scenario.anchors.clear();
        scenario.lattice.as_mut().unwrap().springs = false;
        assert!(build_grid::<f32, 3>(&scenario).unwrap().is_none());
    }
}
