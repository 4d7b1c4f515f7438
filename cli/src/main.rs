//! `motes`: run particle-system scenarios on the host through the firmware's kernels.

use std::io::{self, IsTerminal, Read, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use clap::{Args, Parser, Subcommand};
use motes_cli::advise::{self, Advice};
use motes_cli::budget::{self, Estimate, Size, plural};
use motes_cli::output::file::{AtomicFile, resolved};
use motes_cli::output::{Frame, OutputError, Plan};
use motes_cli::scenario::{self, ScalarKind, Scenario, ScenarioError};
use motes_cli::simulate::{self, Control, End, Event, RunError};
use motes_cli::{build, exit, integrators};

/// Run particle-system scenario files through the motes library.
#[derive(Parser)]
#[command(name = "motes", version, about, after_help = exit::TABLE)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// The options every command that reads a scenario takes.
#[derive(Args)]
struct Input {
    /// The scenario file (TOML).
    scenario: PathBuf,
    /// Override a field: --set simulation.dt=0.005 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Refuse to run when the estimated memory is above this (K, M, G, T: powers of 1024).
    #[arg(long, value_name = "SIZE", default_value = "4G", value_parser = budget::parse_size)]
    max_memory: u64,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario and write its outputs (default: out/NAME.usda, NAME.png and NAME.gif).
    #[command(after_help = exit::TABLE)]
    Run {
        #[command(flatten)]
        input: Input,
        /// CSV output path, or - for standard output.
        #[arg(long, value_name = "PATH")]
        csv: Option<PathBuf>,
        /// USD ASCII output path.
        #[arg(long, value_name = "PATH")]
        usd: Option<PathBuf>,
        /// PNG picture output path (mesh snapshots or trajectories, and the energies).
        #[arg(long, value_name = "PATH")]
        plot: Option<PathBuf>,
        /// Animated GIF output path.
        #[arg(long, value_name = "PATH")]
        gif: Option<PathBuf>,
        /// Directory for the default outputs NAME.usda, NAME.png and NAME.gif.
        #[arg(long, value_name = "DIR", conflicts_with_all = ["csv", "usd", "plot", "gif"])]
        out: Option<PathBuf>,
        /// Write no output files.
        #[arg(long, conflicts_with_all = ["csv", "usd", "plot", "gif", "out"])]
        no_output: bool,
        /// Refuse to run when the outputs' estimated size is above this.
        #[arg(long, value_name = "SIZE", default_value = "2G", value_parser = budget::parse_size)]
        max_output: u64,
        /// No progress, summary or warnings.
        #[arg(long)]
        quiet: bool,
        /// Also say which kernel the forces run on.
        #[arg(long, conflicts_with = "quiet")]
        verbose: bool,
    },
    /// Validate a scenario without running it.
    #[command(after_help = exit::TABLE)]
    Check {
        #[command(flatten)]
        input: Input,
    },
    /// The stability advisor's largest stable dt for each explicit integrator.
    #[command(after_help = exit::TABLE)]
    Advise {
        #[command(flatten)]
        input: Input,
    },
    /// Run in f64, f32 and q16.16 and report each one's largest deviation from f64.
    #[command(after_help = exit::TABLE)]
    Compare {
        #[command(flatten)]
        input: Input,
    },
}

/// How a command ended when not with success: the exit code and the message (empty: none).
struct Failure {
    code: u8,
    message: String,
}

impl Failure {
    fn usage(path: &Path, e: &dyn std::fmt::Display) -> Self {
        Self { code: exit::USAGE, message: format!("{}: {e}", path.display()) }
    }
}

/// Writes a report line to standard output; a closed pipe ends the command quietly.
fn say(out: &mut impl Write, line: std::fmt::Arguments<'_>) -> Result<(), Failure> {
    out.write_fmt(line).and_then(|()| out.write_all(b"\n")).map_err(|e| {
        if e.kind() == io::ErrorKind::BrokenPipe {
            Failure { code: exit::OK, message: String::new() }
        } else {
            Failure { code: exit::IO, message: format!("standard output: {e}") }
        }
    })
}

/// The largest scenario file read (a scenario is a few kilobytes; lattices are generated).
const MAX_INPUT: u64 = 16 << 20;

/// A scenario as read: its text (for naming lines) and what it parses to.
struct Loaded {
    text: String,
    scenario: Scenario,
}

impl Loaded {
    /// A rejection of the built scenario, with the line or the `--set` option it comes from.
    fn reject(&self, input: &Input, e: ScenarioError) -> Failure {
        Failure::usage(&input.scenario, &scenario::locate(&self.text, &input.set, e))
    }
}

fn load(input: &Input) -> Result<Loaded, Failure> {
    let path = &input.scenario;
    let text =
        read_text(path, MAX_INPUT, "scenario").map_err(|e| Failure::usage(path, &format!("cannot read: {e}")))?;
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("scenario");
    let folder = path.parent().unwrap_or(Path::new("."));
    let read = |name: &str| read_mesh(&folder.join(name));
    let scenario =
        scenario::parse_with_overrides(&text, &input.set, stem, &read).map_err(|e| Failure::usage(path, &e))?;
    Ok(Loaded { text, scenario })
}

/// The largest mesh file read (a 20^3-cell tetrahedral block is about 2 MiB in Gmsh's format).
const MAX_MESH: u64 = 256 << 20;

/// The text of a mesh file a scenario names, or why it cannot be read.
fn read_mesh(path: &Path) -> Result<String, String> {
    read_text(path, MAX_MESH, "mesh").map_err(|e| format!("{}: {e}", path.display()))
}

/// The UTF-8 text of the file at `path`, at most `limit` bytes (`kind` names the files the
/// limit is for), or why it cannot be read.
fn read_text(path: &Path, limit: u64, kind: &str) -> Result<String, String> {
    let file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let mut bytes = Vec::new();
    file.take(limit + 1).read_to_end(&mut bytes).map_err(|e| e.to_string())?;
    if bytes.len() as u64 > limit {
        return Err(format!("larger than {}, the limit for {kind} files", Size(limit)));
    }
    String::from_utf8(bytes).map_err(|e| format!("not UTF-8 text ({e})"))
}

/// Refuses a scenario whose estimated needs are above the limits.
fn within(input: &Input, estimate: &Estimate, max_output: u64) -> Result<(), Failure> {
    estimate.within(input.max_memory, max_output).map_err(|m| Failure::usage(&input.scenario, &m))
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { exit::USAGE } else { exit::OK };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match dispatch(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            if !f.message.is_empty() {
                eprintln!("error: {}", f.message);
            }
            ExitCode::from(f.code)
        }
    }
}

fn dispatch(command: Command) -> Result<(), Failure> {
    match command {
        Command::Check { input } => check(&input),
        Command::Advise { input } => advise(&input),
        Command::Compare { input } => compare(&input),
        Command::Run { input, csv, usd, plot, gif, out, no_output, max_output, quiet, verbose } => {
            let loaded = load(&input)?;
            let s = &loaded.scenario;
            let explicit = csv.is_some() || usd.is_some() || plot.is_some() || gif.is_some();
            let dir = out.unwrap_or_else(|| PathBuf::from("out"));
            let plan = if no_output {
                Plan::default()
            } else if explicit {
                Plan { csv, usd, plot, gif, keep_frames: false }
            } else {
                let named = |ext: &str| Some(dir.join(format!("{}.{ext}", s.name)));
                Plan { csv: None, usd: named("usda"), plot: named("png"), gif: named("gif"), keep_frames: false }
            };
            within(&input, &Estimate::of(s, &plan, 0), max_output)?;
            distinct(&input.scenario, &plan)?;
            if !no_output && !explicit {
                std::fs::create_dir_all(&dir).map_err(|e| Failure::usage(&dir, &format!("cannot create: {e}")))?;
            }
            for p in plan.files() {
                drop(AtomicFile::create(p).map_err(|e| Failure { code: exit::USAGE, message: e.to_string() })?);
            }
            run(&input, &loaded, &plan, quiet, verbose)
        }
    }
}

/// Refuses outputs that are the scenario file or each other.
fn distinct(scenario: &Path, plan: &Plan) -> Result<(), Failure> {
    let input = std::fs::canonicalize(scenario).ok();
    let mut seen: Vec<PathBuf> = Vec::new();
    for p in plan.files() {
        let Some(r) = resolved(p) else { continue };
        if input.as_ref() == Some(&r) {
            return Err(Failure::usage(p, &"is the scenario file; choose another output path"));
        }
        if seen.contains(&r) {
            return Err(Failure::usage(p, &"is named for two outputs"));
        }
        seen.push(r);
    }
    Ok(())
}

fn run(input: &Input, loaded: &Loaded, plan: &Plan, quiet: bool, verbose: bool) -> Result<(), Failure> {
    let s = &loaded.scenario;
    let interrupt = Arc::new(AtomicBool::new(false));
    // A second Ctrl-C ends the process at once.
    let _ = signal_hook::flag::register_conditional_shutdown(
        signal_hook::consts::SIGINT,
        i32::from(exit::INTERRUPTED),
        Arc::clone(&interrupt),
    );
    let _ = signal_hook::flag::register(signal_hook::consts::SIGINT, Arc::clone(&interrupt));
    let show = !quiet && io::stderr().is_terminal();
    let start = Instant::now();
    let mut bar: Option<indicatif::ProgressBar> = None;
    let total = s.steps as u64;
    let mut events = |event: Event| match event {
        Event::Building if show => {
            let spinner = indicatif::ProgressBar::new_spinner().with_message("building the system");
            spinner.enable_steady_tick(Duration::from_millis(120));
            bar = Some(spinner);
        }
        Event::Stepping(done) if show => {
            if bar.as_ref().is_none_or(|b| b.length().is_none()) && start.elapsed() > Duration::from_millis(500) {
                if let Some(b) = bar.take() {
                    b.finish_and_clear();
                }
                let b = indicatif::ProgressBar::new(total).with_style(
                    indicatif::ProgressStyle::with_template(
                        "{bar:30} {human_pos}/{human_len} sub-steps  {per_sec}  ETA {eta}",
                    )
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
                );
                bar = Some(b);
            }
            if let Some(b) = &bar {
                b.set_position(done as u64);
            }
        }
        Event::Warning(w) if !quiet => match &bar {
            Some(b) => b.suspend(|| eprintln!("warning: {w}")),
            None => eprintln!("warning: {w}"),
        },
        _ => {}
    };
    let control = Control { events: &mut events, interrupt: &interrupt };
    let result = simulate::run(s, s.scalar, plan, control);
    if let Some(b) = bar.take() {
        b.finish_and_clear();
    }
    let outcome = result.map_err(|e| match e {
        RunError::Scenario(e) => loaded.reject(input, e),
        RunError::Output(OutputError::ReaderClosed) => Failure { code: exit::OK, message: String::new() },
        RunError::Output(e) => Failure { code: exit::IO, message: format!("{e}; incomplete outputs removed") },
    })?;
    if verbose {
        eprintln!("{}: kernel: {}", s.name, outcome.kernel);
        let seconds = outcome.stepping.as_secs_f64();
        let per = outcome.steps as f64 * outcome.particles as f64;
        if per > 0.0 {
            eprintln!(
                "{}: the steps took {seconds:.3} s, {:.2} ns per particle-sub-step (frames included)",
                s.name,
                seconds * 1e9 / per
            );
        }
        if let Some(solver) = outcome.solver {
            eprintln!("{}: implicit solve: {solver}", s.name);
        }
    }
    let recorded = outcome.outputs.recorded;
    let written = outcome
        .outputs
        .finish(s)
        .map_err(|e| Failure { code: exit::IO, message: format!("{e}; incomplete outputs removed") })?;
    let files: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
    let wrote = if files.is_empty() { String::new() } else { format!(", wrote {}", files.join(", ")) };
    let summary = |what: &str| {
        format!(
            "{}: {} sub-steps, {} in {:.2} s{wrote}{what}",
            s.name,
            outcome.steps,
            plural(recorded as u64, "frame"),
            start.elapsed().as_secs_f64()
        )
    };
    let path = input.scenario.display();
    match outcome.end {
        End::Completed => {
            if !quiet {
                eprintln!("{}", summary(""));
            }
            Ok(())
        }
        End::ReaderClosed => Ok(()),
        End::Failed(f) => {
            if !quiet {
                eprintln!("{}", summary(" (up to the last good frame)"));
            }
            Err(Failure { code: exit::FAILED, message: format!("{path}: simulation failed at {f}") })
        }
        End::Unrepresentable(e) => {
            if !quiet {
                eprintln!("{}", summary(" (up to the last good frame)"));
            }
            Err(Failure { code: exit::FAILED, message: format!("{path}: {e}") })
        }
        End::Interrupted => Err(Failure {
            code: exit::INTERRUPTED,
            message: format!(
                "{path}: interrupted after {} sub-steps; the outputs hold the {} before{wrote}",
                outcome.steps,
                plural(recorded as u64, "complete frame")
            ),
        }),
    }
}

fn check(input: &Input) -> Result<(), Failure> {
    let loaded = load(input)?;
    let s = &loaded.scenario;
    within(input, &Estimate::of(s, &Plan::default(), 0), u64::MAX)?;
    let n = build::check(s).map_err(|e| loaded.reject(input, e))?;
    say(
        &mut io::stdout(),
        format_args!(
            "{}: ok ({}, {}D, {}, {}, dt {}, {} steps)",
            input.scenario.display(),
            plural(n as u64, "particle"),
            s.dimensions,
            s.scalar.name(),
            s.integrator,
            s.dt,
            s.steps
        ),
    )
}

fn advise(input: &Input) -> Result<(), Failure> {
    let loaded = load(input)?;
    let s = &loaded.scenario;
    within(input, &Estimate::of(s, &Plan::default(), 0), u64::MAX)?;
    let (limits, how) = advise::advise(s).map_err(|e| loaded.reject(input, e))?;
    let out = &mut io::stdout();
    match how {
        Advice::Exact => say(
            out,
            format_args!(
                "largest stable dt (exact, from the step matrix of the system linearised at its start; scenario dt = {}):",
                s.dt
            ),
        )?,
        Advice::Bound { unknowns } => say(
            out,
            format_args!(
                "largest stable dt (conservative bound from the forces: {unknowns} unknowns, above {} for the exact limit; scenario dt = {}):",
                advise::EXACT_UNKNOWNS,
                s.dt
            ),
        )?,
    }
    for (name, limit) in limits {
        let verdict = if s.dt < limit { "inside" } else { "OUTSIDE" };
        let marker = if name == s.integrator { "  <- scenario's integrator" } else { "" };
        say(out, format_args!("  {name:18} {limit:>14.6e}  dt {verdict}{marker}"))?;
    }
    if integrators::find(&s.integrator).is_some_and(|e| !e.bounded) {
        say(
            out,
            format_args!(
                "  {:18} {:>14}  dt inside  <- scenario's integrator (implicit, A-stable)",
                s.integrator, "unbounded"
            ),
        )?;
    }
    Ok(())
}

fn compare(input: &Input) -> Result<(), Failure> {
    let loaded = load(input)?;
    let s = &loaded.scenario;
    let plan = Plan { keep_frames: true, ..Plan::default() };
    within(input, &Estimate::of(s, &plan, 2), u64::MAX)?;
    let path = &input.scenario;
    let out = &mut io::stdout();
    let mut warnings = Vec::new();
    let mut runs: Vec<(ScalarKind, Result<Deviation, ScenarioError>)> = Vec::new();
    let mut reference: Vec<Frame> = Vec::new();
    for kind in [ScalarKind::F64, ScalarKind::F32, ScalarKind::Q16_16] {
        let never = AtomicBool::new(false);
        let mut events = |e: Event| {
            if let Event::Warning(w) = e
                && kind == ScalarKind::F64
            {
                warnings.push(w);
            }
        };
        let result = simulate::run(s, kind, &plan, Control { events: &mut events, interrupt: &never });
        let result = match result {
            Ok(o) => {
                let failure = match o.end {
                    End::Failed(f) => Some(f.to_string()),
                    _ => None,
                };
                let frames = o.outputs.frames().to_vec();
                Ok((frames, failure))
            }
            Err(RunError::Scenario(e)) => Err(e),
            Err(RunError::Output(e)) => return Err(Failure { code: exit::IO, message: e.to_string() }),
        };
        if kind == ScalarKind::F64 {
            match &result {
                Ok((frames, None)) => reference = frames.clone(),
                Ok((_, Some(f))) => {
                    return Err(Failure {
                        code: exit::FAILED,
                        message: format!("{}: the f64 reference run failed at {f}", path.display()),
                    });
                }
                Err(e) => return Err(loaded.reject(input, e.clone())),
            }
        }
        runs.push((kind, result.map(|(frames, failure)| Deviation::of(&frames, &reference, failure))));
    }
    for w in &warnings {
        say(out, format_args!("warning: {w}"))?;
    }
    say(out, format_args!("{:8} {:>16} {:>10}  status", "scalar", "max |x - x_f64|", "frames"))?;
    for (kind, result) in runs {
        match result {
            Err(e) => {
                let e = scenario::locate(&loaded.text, &input.set, e);
                say(out, format_args!("{:8} {:>16} {:>10}  not representable: {e}", kind.name(), "-", 0))?;
            }
            Ok(d) => {
                let status = match d.failure {
                    None => "completed".to_owned(),
                    Some(f) => format!("FAILED at {f}"),
                };
                say(out, format_args!("{:8} {:>16.3e} {:>10}  {status}", kind.name(), d.worst, d.frames))?;
            }
        }
    }
    Ok(())
}

/// One scalar's run against the f64 reference.
struct Deviation {
    /// The largest position difference.
    worst: f64,
    /// Frames recorded.
    frames: usize,
    /// Where it failed, if it did.
    failure: Option<String>,
}

impl Deviation {
    fn of(frames: &[Frame], reference: &[Frame], failure: Option<String>) -> Self {
        let mut worst = 0.0_f64;
        for (a, b) in frames.iter().zip(reference) {
            for (p, q) in a.positions.iter().zip(&b.positions) {
                for k in 0..3 {
                    worst = worst.max((p[k] - q[k]).abs());
                }
            }
        }
        Self { worst, frames: frames.len(), failure }
    }
}
