//! The step loop, written once for every scalar, dimension, integrator and kernel: prescribed
//! motion, per-frame relaxation, recording into the outputs, interruption and progress.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use motes::{Collide, DynSystem, Force, Integrator, Scalar, StepError};

use crate::build::{self, InScalar, config, library, vector};
use crate::contact;
use crate::integrators::{self, Task};
use crate::lattice::Lattice;
use crate::output::{FrameRef, OutputError, Outputs, Plan};
use crate::scenario::{Motion, ScalarKind, Scenario, ScenarioError};

/// Why the library stopped a run: exit code 3.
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
            StepError::Unresolvable { .. } => "implicit solve below the scalar's resolution",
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

/// How a run ended.
#[derive(Debug)]
pub enum End {
    /// Every sub-step done.
    Completed,
    /// The library stopped it (the outputs hold the frames before).
    Failed(Failure),
    /// A frame the outputs cannot represent (none of them took it).
    Unrepresentable(OutputError),
    /// Interrupted (SIGINT) after `steps` sub-steps.
    Interrupted,
    /// Standard output's reader went away.
    ReaderClosed,
}

/// A finished (or stopped) run. Its outputs are still open: finish them with
/// [`Outputs::finish`].
pub struct Outcome {
    /// Sub-steps completed.
    pub steps: usize,
    /// How it ended.
    pub end: End,
    /// The kernel the forces ran on (what `--verbose` prints).
    pub kernel: &'static str,
    /// Wall time of the step loop: from after frame 0 to the end, the frames it recorded
    /// included.
    pub stepping: Duration,
    /// Particles in the system.
    pub particles: usize,
    /// The outputs, holding every frame recorded.
    pub outputs: Outputs,
    /// The implicit solver's iterations over the completed sub-steps (implicit schemes only).
    pub solver: Option<SolverSummary>,
}

/// Newton and conjugate-gradient iterations of a run's implicit steps: totals and the largest
/// of one step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SolverSummary {
    /// Steps counted.
    pub steps: u64,
    /// Newton iterations, all steps.
    pub newton: u64,
    /// The most Newton iterations of one step.
    pub newton_max: u32,
    /// Conjugate-gradient iterations, all steps.
    pub cg: u64,
    /// The most conjugate-gradient iterations of one step.
    pub cg_max: u32,
}

impl SolverSummary {
    /// Adds one step's figures.
    pub fn add(&mut self, stats: motes::SolveStats) {
        self.steps += 1;
        self.newton += u64::from(stats.newton);
        self.cg += u64::from(stats.cg);
        self.newton_max = self.newton_max.max(stats.newton);
        self.cg_max = self.cg_max.max(stats.cg);
    }
}

impl std::fmt::Display for SolverSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let steps = self.steps.max(1) as f64;
        write!(
            f,
            "Newton iterations per step {:.2} (max {}), CG iterations per step {:.1} (max {})",
            self.newton as f64 / steps,
            self.newton_max,
            self.cg as f64 / steps,
            self.cg_max
        )
    }
}

/// Why a run did not start, or lost an output.
#[derive(Debug)]
pub enum RunError {
    /// The scenario does not fit the scalar or the library (exit code 2).
    Scenario(ScenarioError),
    /// An output failed (exit code 4; files not finished are removed).
    Output(OutputError),
}

impl From<ScenarioError> for RunError {
    fn from(e: ScenarioError) -> Self {
        Self::Scenario(e)
    }
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Scenario(e) => e.fmt(f),
            Self::Output(e) => e.fmt(f),
        }
    }
}

/// What the caller sees of a run in progress.
pub enum Event {
    /// Building the system (and relaxing a lattice).
    Building,
    /// Stepping: sub-steps done.
    Stepping(usize),
    /// Something the user should know before the steps (a `dt` above the stability limit).
    Warning(String),
}

/// The caller's side of a run: where events go, and the flag that interrupts it.
pub struct Control<'a> {
    /// Receives events.
    pub events: &'a mut dyn FnMut(Event),
    /// Set (by a signal handler) to stop after the current sub-step.
    pub interrupt: &'a AtomicBool,
}

impl Control<'_> {
    /// A control that ignores events and is never interrupted.
    pub fn quiet<R>(f: impl FnOnce(Control<'_>) -> R) -> R {
        let never = AtomicBool::new(false);
        let mut ignore = |_: Event| {};
        f(Control { events: &mut ignore, interrupt: &never })
    }
}

/// Systems with at most this many unknowns get the exact stability limit in the warning a run
/// gives before its steps (it costs a dense eigenvalue problem); larger ones the bound.
pub const WARN_EXACT_UNKNOWNS: usize = 48;

/// Runs `scenario` in `scalar` (the file's own, or another for `compare`) into the outputs of
/// `plan`, on the fastest kernel that computes its physics: the lattice's own
/// ([`build::build_grid`]) when its springs are all the scenario has, otherwise the spring
/// list. The system is built once.
///
/// # Errors
///
/// [`RunError::Scenario`] when the scenario does not fit the scalar or the library,
/// [`RunError::Output`] when an output cannot be created or written.
pub fn run(scenario: &Scenario, scalar: ScalarKind, plan: &Plan, control: Control<'_>) -> Result<Outcome, RunError> {
    struct Run<'a, 'c> {
        plan: &'a Plan,
        control: Control<'c>,
    }
    impl InScalar for Run<'_, '_> {
        type Output = Result<Outcome, RunError>;
        fn run<S: Scalar, const D: usize>(self, scenario: &Scenario) -> Self::Output {
            let dt = build::time_step::<S>(scenario)?;
            let stepper = Stepper::<S, D> { scenario, dt, plan: self.plan, control: self.control };
            integrators::with(&scenario.integrator, &scenario.solver, stepper)?.ok_or_else(|| {
                config("simulation.integrator", format!("unknown integrator \"{}\"", scenario.integrator))
            })?
        }
    }
    build::in_scalar(scenario, scalar, Run { plan, control })
}

struct Stepper<'a, 'c, S, const D: usize> {
    scenario: &'a Scenario,
    dt: S,
    plan: &'a Plan,
    control: Control<'c>,
}

impl<S: Scalar, const D: usize> Task<S, D> for Stepper<'_, '_, S, D> {
    type Output = Result<Outcome, RunError>;
    fn run<I: Integrator<S, D>, W: Integrator<f64, D> + Default>(mut self, integrator: I) -> Self::Output {
        (self.control.events)(Event::Building);
        self.warn_inexact_dt();
        let particles = build::all_particles(self.scenario).0.len();
        // Every run steps through the contact wrapper, which does nothing without contacts: one
        // step loop per scheme, not two.
        let integrator = Collide::new(integrator, contact::contacts::<S, D>(self.scenario, particles)?);
        // Only the Euler schemes, whose steps the lattice's kernel fuses with its force, and
        // only in 2D and 3D (a lattice has two axes): every step loop compiled for a second
        // force type costs build time.
        if I::WRITES_NEXT
            && D >= 2
            && let Some((sys, lattice)) = build::build_grid::<S, D>(self.scenario)?
        {
            self.warn_unstable::<_, I, W>(&sys)?;
            return self.steps(sys, lattice, integrator, KERNEL_LATTICE);
        }
        let (sys, lattice) = build::build::<S, D>(self.scenario)?;
        self.warn_unstable::<_, I, W>(&sys)?;
        let kernel =
            if sys.forces().4.elements().is_empty() { sys.forces().0.kernel_name() } else { build::KERNEL_ELEMENTS };
        self.steps(sys, lattice, integrator, kernel)
    }
}

/// [`Outcome::kernel`] of a plain lattice.
pub const KERNEL_LATTICE: &str = "lattice (GridSprings: the 4-neighbour stencil, fused with Euler steps)";

impl<S: Scalar, const D: usize> Stepper<'_, '_, S, D> {
    /// Warns when `simulation.dt` is not exact in the scalar by more than 1e-6 relative (Q16.16
    /// holds 0.01 as 0.0099945): every step is then that much shorter or longer, and the
    /// simulated time drifts from the frames' nominal times by as much.
    fn warn_inexact_dt(&mut self) {
        let (asked, got) = (self.scenario.dt, self.dt.to_f64());
        let relative = ((got - asked) / asked).abs();
        if relative > 1e-6 {
            let exponent = asked.log2().round();
            (self.control.events)(Event::Warning(format!(
                "simulation.dt = {asked} is {got} in {} ({relative:.1e} relative): the run's time drifts by as \
                 much; a power of two such as 2^{exponent} = {} is exact",
                S::NAME,
                exponent.exp2()
            )));
        }
    }

    /// Warns when `dt` is at or above the scheme's stability limit: the exact one for small
    /// systems, otherwise the advisor's conservative bound.
    fn warn_unstable<F: Force<S, D>, I: Integrator<S, D>, W: Integrator<f64, D> + Default>(
        &mut self,
        sys: &DynSystem<S, F, D>,
    ) -> Result<(), ScenarioError> {
        if I::UNCONDITIONALLY_STABLE {
            return Ok(());
        }
        let unknowns = 2 * D * (0..sys.len()).filter(|&i| !sys.is_pinned(i)).count();
        let (limit, how) = if unknowns <= WARN_EXACT_UNKNOWNS {
            let (wide, _) = build::build::<f64, D>(self.scenario)?;
            (wide.stable_dt_exact::<W>(), "its exact limit")
        } else {
            (sys.stable_dt::<I>(), "the advisor's conservative bound")
        };
        let dt = self.dt.to_f64();
        match limit {
            Ok(limit) if dt >= limit => (self.control.events)(Event::Warning(format!(
                "simulation.dt = {dt} is at or above {how} for {}, {limit:.4e}: the run may diverge",
                I::NAME
            ))),
            Ok(_) => {}
            Err(e) => (self.control.events)(Event::Warning(format!("the stability advisor failed: {e}"))),
        }
        Ok(())
    }

    /// The step loop of a built system.
    fn steps<F: Force<S, D>, I: Integrator<S, D>>(
        self,
        mut sys: DynSystem<S, F, D>,
        lattice: Option<Lattice>,
        mut integrator: I,
        kernel: &'static str,
    ) -> Result<Outcome, RunError> {
        let Self { scenario, dt, plan, control } = self;
        let mut outputs = Outputs::open(plan, scenario, lattice.as_ref(), sys.len()).map_err(RunError::Output)?;
        let dt64 = dt.to_f64();
        let spec = scenario.lattice.as_ref();
        let free: Vec<bool> = (0..sys.len()).map(|i| !sys.is_pinned(i)).collect();
        let no_hold = vec![false; sys.len()];
        // Prescribed motion puts the pinned nodes where frame `f` says, before the steps to f + 1.
        let prescribe = |sys: &mut DynSystem<S, F, D>, frame: usize| -> Result<(), ScenarioError> {
            if let (Some(l), Some(spec)) = (&lattice, spec)
                && spec.motion != Motion::None
            {
                let frame_time = dt64 * scenario.output_every as f64;
                for id in 0..l.particles.len() {
                    if !sys.is_pinned(id) {
                        continue;
                    }
                    if let Some(p) = l.bent(spec, id, frame) {
                        let x = vector::<S, D>(&p[..D], "lattice.motion")?;
                        sys.set_position(id, x).map_err(|e| library("lattice.motion", e))?;
                    }
                    if let Some([x, v]) = l.stretched(spec, id, frame, frame_time) {
                        let (x, v) = (vector::<S, D>(&x, "lattice.motion")?, vector::<S, D>(&v, "lattice.stretch")?);
                        sys.set_position(id, x).map_err(|e| library("lattice.motion", e))?;
                        sys.set_velocity(id, v).map_err(|e| library("lattice.stretch", e))?;
                    }
                }
            }
            Ok(())
        };
        let relax = |sys: &mut DynSystem<S, F, D>| -> Result<(), ScenarioError> {
            if let (Some(l), Some(spec)) = (&lattice, spec)
                && spec.relax_each_frame > 0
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
            Ok(())
        };
        // A frame that ends the run (an output could not take it), or an I/O error.
        let record = |outputs: &mut Outputs, sys: &DynSystem<S, F, D>, index: usize, time: f64| {
            let energy = if outputs.wants_energy() {
                match (sys.kinetic_energy(), sys.potential_energy()) {
                    (Ok(k), Ok(p)) => Some([k.to_f64(), p.to_f64()]),
                    _ => None,
                }
            } else {
                None
            };
            let frame = FrameRef { index, time, positions: sys.positions(), velocities: sys.velocities(), energy };
            match outputs.record(&frame) {
                Ok(()) => Ok(None),
                Err(e @ OutputError::Unrepresentable { .. }) => Ok(Some(End::Unrepresentable(e))),
                Err(OutputError::ReaderClosed) => Ok(Some(End::ReaderClosed)),
                Err(e) => Err(RunError::Output(e)),
            }
        };
        prescribe(&mut sys, 0)?;
        relax(&mut sys)?;
        let mut end = record(&mut outputs, &sys, 0, 0.0)?;
        let mut frame = 0;
        let mut done = 0;
        let mut solver: Option<SolverSummary> = None;
        sys.reserve::<I>();
        let start = Instant::now();
        while end.is_none() && done < scenario.steps {
            if control.interrupt.load(Ordering::Relaxed) {
                end = Some(End::Interrupted);
                break;
            }
            if let Err(error) = sys.step(&mut integrator, dt) {
                end = Some(End::Failed(Failure { substep: done, error }));
                break;
            }
            done += 1;
            if let Some(stats) = integrator.solve_stats() {
                solver.get_or_insert_default().add(stats);
            }
            if done.is_multiple_of(scenario.output_every) {
                frame += 1;
                prescribe(&mut sys, frame)?;
                relax(&mut sys)?;
                end = record(&mut outputs, &sys, frame, done as f64 * dt64)?;
            }
            if done.is_multiple_of(256) || done == scenario.steps {
                (control.events)(Event::Stepping(done));
            }
        }
        let stepping = start.elapsed();
        Ok(Outcome {
            steps: done,
            end: end.unwrap_or(End::Completed),
            kernel,
            stepping,
            particles: sys.len(),
            outputs,
            solver,
        })
    }
}
