//! `motes`: run particle-system scenarios on the host through the firmware's kernels.

use std::fs::File;
use std::io::{BufWriter, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use clap::{Parser, Subcommand};
use motes_cli::output;
use motes_cli::run::{self, Options, Outcome};
use motes_cli::scenario::{self, EXPLICIT, ScalarKind, Scenario, ScenarioError};

/// Run particle-system scenario files through the motes library.
#[derive(Parser)]
#[command(name = "motes", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario and write CSV, USD and PNG outputs.
    Run {
        /// The scenario file (TOML).
        scenario: PathBuf,
        /// CSV output path, or - for standard output.
        #[arg(long)]
        csv: Option<String>,
        /// USD ASCII output path.
        #[arg(long)]
        usd: Option<PathBuf>,
        /// PNG plot output path.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Directory for the default outputs NAME.csv, NAME.usda, NAME.png.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Write no output files.
        #[arg(long)]
        no_output: bool,
        /// Override a field: --set simulation.dt=0.005 (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// No progress bar or summary.
        #[arg(long)]
        quiet: bool,
        /// Also say which kernel the forces run on.
        #[arg(long, conflicts_with = "quiet")]
        verbose: bool,
    },
    /// Validate a scenario without running it.
    Check {
        /// The scenario file.
        scenario: PathBuf,
        /// Override a field (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// The stability advisor's largest stable dt for each explicit integrator.
    Advise {
        /// The scenario file.
        scenario: PathBuf,
        /// Override a field (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Run in f64, f32 and q16.16 and report each one's largest deviation from f64.
    Compare {
        /// The scenario file.
        scenario: PathBuf,
        /// Override a field (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
}

/// How a command failed: the message and the exit code.
struct Failure {
    code: u8,
    message: String,
}

impl Failure {
    fn usage(path: &Path, e: &ScenarioError) -> Self {
        Self { code: 2, message: format!("{}: {e}", path.display()) }
    }
    fn io(what: &str, e: &std::io::Error) -> Self {
        Self { code: 1, message: format!("{what}: {e}") }
    }
}

fn load(path: &Path, set: &[String]) -> Result<Scenario, Failure> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Failure { code: 2, message: format!("{}: cannot read: {e}", path.display()) })?;
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("scenario");
    let scenario = scenario::parse_with_overrides(&text, set, stem).map_err(|e| Failure::usage(path, &e))?;
    Ok(scenario)
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match dispatch(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}

fn dispatch(command: Command) -> Result<(), Failure> {
    match command {
        Command::Check { scenario, set } => {
            let s = load(&scenario, &set)?;
            let n = run::check(&s).map_err(|e| Failure::usage(&scenario, &e))?;
            println!(
                "{}: ok ({} particles, {}D, {}, {}, dt {}, {} steps)",
                scenario.display(),
                n,
                s.dimensions,
                s.scalar.name(),
                s.integrator,
                s.dt,
                s.steps
            );
            Ok(())
        }
        Command::Advise { scenario, set } => {
            let s = load(&scenario, &set)?;
            let (limits, how) = run::advise(&s).map_err(|e| Failure::usage(&scenario, &e))?;
            match how {
                run::Advice::Exact => println!(
                    "largest stable dt (exact, from the step matrix of the system linearised at its start; scenario dt = {}):",
                    s.dt
                ),
                run::Advice::Bound { unknowns } => println!(
                    "largest stable dt (conservative bound from the forces: {unknowns} unknowns, above {} for the exact limit; scenario dt = {}):",
                    run::EXACT_UNKNOWNS,
                    s.dt
                ),
            }
            for (name, limit) in limits {
                let verdict = if s.dt < limit { "inside" } else { "OUTSIDE" };
                let marker = if name == s.integrator { "  <- scenario's integrator" } else { "" };
                println!("  {name:18} {limit:>14.6e}  dt {verdict}{marker}");
            }
            if !EXPLICIT.contains(&s.integrator.as_str()) {
                println!(
                    "  {:18} {:>14}  dt inside  <- scenario's integrator (implicit, A-stable)",
                    s.integrator, "unbounded"
                );
            }
            Ok(())
        }
        Command::Compare { scenario, set } => compare(&scenario, &set),
        Command::Run { scenario, csv, usd, plot, out, no_output, set, quiet, verbose } => {
            let s = load(&scenario, &set)?;
            run::check(&s).map_err(|e| Failure::usage(&scenario, &e))?;
            let defaults = !no_output && csv.is_none() && usd.is_none() && plot.is_none();
            let in_out = |ext: &str| out.join(format!("{}.{ext}", s.name));
            let csv_path = if defaults {
                Some(in_out("csv").display().to_string())
            } else if no_output {
                None
            } else {
                csv
            };
            let usd_path = if defaults {
                Some(in_out("usda"))
            } else if no_output {
                None
            } else {
                usd
            };
            let plot_path = if defaults {
                Some(in_out("png"))
            } else if no_output {
                None
            } else {
                plot
            };
            if defaults {
                std::fs::create_dir_all(&out).map_err(|e| Failure::io(&out.display().to_string(), &e))?;
            }
            let mut csv_writer: Option<Box<dyn Write>> = match csv_path.as_deref() {
                Some("-") => Some(Box::new(BufWriter::new(std::io::stdout().lock()))),
                Some(p) => Some(Box::new(BufWriter::new(File::create(p).map_err(|e| Failure::io(p, &e))?))),
                None => None,
            };
            let show = !quiet && std::io::stderr().is_terminal();
            let start = Instant::now();
            let mut bar: Option<indicatif::ProgressBar> = None;
            let total = s.steps as u64;
            let mut progress = |done: usize| {
                if show && bar.is_none() && start.elapsed() > Duration::from_secs(1) {
                    bar = Some(indicatif::ProgressBar::new(total));
                }
                if let Some(b) = &bar {
                    b.set_position(done as u64);
                }
            };
            let options = Options {
                csv: csv_writer.as_mut().map(|w| w.as_mut() as &mut dyn Write),
                keep_frames: usd_path.is_some() || plot_path.is_some(),
                progress: &mut progress,
            };
            let outcome = run::run(&s, s.scalar, options).map_err(|e| Failure::usage(&scenario, &e))?;
            if let Some(b) = &bar {
                b.finish_and_clear();
            }
            if verbose {
                eprintln!("{}: kernel: {}", s.name, outcome.kernel);
            }
            if let Some(mut w) = csv_writer {
                w.flush().map_err(|e| Failure::io("csv", &e))?;
            }
            write_outputs(&s, &outcome, usd_path.as_deref(), plot_path.as_deref())?;
            if !quiet {
                let written: Vec<String> = [
                    csv_path.filter(|p| p != "-"),
                    usd_path.map(|p| p.display().to_string()),
                    plot_path.map(|p| p.display().to_string()),
                ]
                .into_iter()
                .flatten()
                .collect();
                eprintln!(
                    "{}: {} sub-steps, {} frames in {:.2} s{}{}",
                    s.name,
                    outcome.steps,
                    outcome.recorded,
                    start.elapsed().as_secs_f64(),
                    if written.is_empty() { String::new() } else { format!(", wrote {}", written.join(", ")) },
                    if outcome.failure.is_some() { " (up to the last good frame)" } else { "" }
                );
            }
            match outcome.failure {
                Some(f) => {
                    Err(Failure { code: 3, message: format!("{}: simulation failed at {f}", scenario.display()) })
                }
                None => Ok(()),
            }
        }
    }
}

fn write_outputs(s: &Scenario, outcome: &Outcome, usd: Option<&Path>, plot: Option<&Path>) -> Result<(), Failure> {
    if let Some(p) = usd {
        std::fs::write(p, output::usda(s, outcome)).map_err(|e| Failure::io(&p.display().to_string(), &e))?;
    }
    if let Some(p) = plot {
        output::plot(s, outcome, p).map_err(|e| Failure { code: 1, message: format!("{}: {e}", p.display()) })?;
    }
    Ok(())
}

fn compare(path: &Path, set: &[String]) -> Result<(), Failure> {
    let s = load(path, set)?;
    let mut quiet = |_: usize| {};
    let mut runs = Vec::new();
    for kind in [ScalarKind::F64, ScalarKind::F32, ScalarKind::Q16_16] {
        let options = Options { csv: None, keep_frames: true, progress: &mut quiet };
        let outcome = run::run(&s, kind, options);
        runs.push((kind, outcome));
    }
    let reference = match &runs[0].1 {
        Ok(o) if o.failure.is_none() => o.clone(),
        Ok(o) => {
            let f = o.failure.clone().map(|f| f.to_string()).unwrap_or_default();
            return Err(Failure {
                code: 3,
                message: format!("{}: the f64 reference run failed at {f}", path.display()),
            });
        }
        Err(e) => return Err(Failure::usage(path, e)),
    };
    println!("{:8} {:>16} {:>10}  status", "scalar", "max |x - x_f64|", "frames");
    for (kind, outcome) in &runs {
        match outcome {
            Err(e) => println!("{:8} {:>16} {:>10}  not representable: {e}", kind.name(), "-", 0),
            Ok(o) => {
                let mut worst = 0.0_f64;
                for (a, b) in o.frames.iter().zip(&reference.frames) {
                    for (p, q) in a.positions.iter().zip(&b.positions) {
                        for k in 0..3 {
                            worst = worst.max((p[k] - q[k]).abs());
                        }
                    }
                }
                let status = match &o.failure {
                    None => "finite and in range".to_owned(),
                    Some(f) => format!("FAILED at {f}"),
                };
                println!("{:8} {:>16.3e} {:>10}  {status}", kind.name(), worst, o.frames.len());
            }
        }
    }
    Ok(())
}
