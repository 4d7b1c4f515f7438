//! The run's outputs, each written frame by frame as the run goes: CSV (a file or standard
//! output), USD ASCII, a PNG plot, and frames kept in memory for `compare`. Files appear under
//! their names only when complete ([`file::AtomicFile`]).

pub mod csv;
pub mod file;
pub mod gif;
pub mod picture;
pub mod plot;
pub mod usd;

use std::fmt;
use std::io;
use std::path::{Path, PathBuf};

use motes::Scalar;

use crate::lattice::Lattice;
use crate::scenario::Scenario;

/// One frame as the step loop hands it over, in the run's scalar.
pub struct FrameRef<'a, S, const D: usize> {
    /// Frame number (0 = initial state).
    pub index: usize,
    /// Simulated time.
    pub time: f64,
    /// Positions.
    pub positions: &'a [[S; D]],
    /// Velocities.
    pub velocities: &'a [[S; D]],
    /// Kinetic and potential energy, when [`Outputs::wants_energy`] (and they did not overflow).
    pub energy: Option<[f64; 2]>,
}

/// One recorded frame, converted to `f64` and padded to 3D (for comparisons and tests).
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

/// Why an output could not take a frame.
#[derive(Debug)]
pub enum OutputError {
    /// Reading or writing a file failed.
    Io {
        /// The output's path (`-` for standard output).
        path: PathBuf,
        /// The error.
        error: io::Error,
    },
    /// The reader of standard output went away (a closed pipe): the run ends quietly.
    ReaderClosed,
    /// A value the output's format cannot hold (USD stores 32-bit floats).
    Unrepresentable {
        /// The output's path.
        path: PathBuf,
        /// The frame.
        frame: usize,
        /// The particle.
        particle: usize,
        /// The value.
        value: f64,
    },
    /// The plotting library failed.
    Plot {
        /// The output's path.
        path: PathBuf,
        /// Its message.
        message: String,
    },
}

impl OutputError {
    pub(crate) fn io(path: &Path, error: io::Error) -> Self {
        Self::Io { path: path.to_owned(), error }
    }

    pub(crate) fn stdout(error: io::Error) -> Self {
        if error.kind() == io::ErrorKind::BrokenPipe {
            Self::ReaderClosed
        } else {
            Self::Io { path: PathBuf::from("-"), error }
        }
    }
}

impl fmt::Display for OutputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Io { path, error } => write!(f, "{}: {error}", path.display()),
            Self::ReaderClosed => f.write_str("standard output was closed"),
            Self::Unrepresentable { path, frame, particle, value } => write!(
                f,
                "{}: frame {frame}: particle {particle}: {value:e} does not fit USD's 32-bit floats",
                path.display()
            ),
            Self::Plot { path, message } => write!(f, "{}: the plot could not be drawn: {message}", path.display()),
        }
    }
}

impl std::error::Error for OutputError {}

/// Which outputs to write.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Plan {
    /// CSV: a path, or `-` for standard output.
    pub csv: Option<PathBuf>,
    /// USD ASCII.
    pub usd: Option<PathBuf>,
    /// PNG plot.
    pub plot: Option<PathBuf>,
    /// Animated GIF.
    pub gif: Option<PathBuf>,
    /// Keep every frame in memory ([`Outputs::frames`]).
    pub keep_frames: bool,
}

impl Plan {
    /// The files this plan writes (standard output excluded).
    pub fn files(&self) -> impl Iterator<Item = &Path> {
        [
            self.csv.as_deref().filter(|p| *p != Path::new("-")),
            self.usd.as_deref(),
            self.plot.as_deref(),
            self.gif.as_deref(),
        ]
        .into_iter()
        .flatten()
    }
}

/// The outputs of a run in progress.
pub struct Outputs {
    csv: Option<csv::CsvWriter>,
    usd: Option<usd::UsdWriter>,
    plot: Option<plot::PlotRecorder>,
    gif: Option<gif::GifRecorder>,
    frames: Option<Vec<Frame>>,
    positions: Vec<[f64; 3]>,
    velocities: Vec<[f64; 3]>,
    /// Frames taken.
    pub recorded: usize,
}

impl Outputs {
    /// Opens every output of `plan` (files under temporary names), so that a path that cannot
    /// be written fails before the run.
    ///
    /// # Errors
    ///
    /// [`OutputError::Io`] naming the first path that cannot be created.
    pub fn open(
        plan: &Plan,
        scenario: &Scenario,
        lattice: Option<&Lattice>,
        particles: usize,
    ) -> Result<Self, OutputError> {
        let csv = match plan.csv.as_deref() {
            Some(p) if p == Path::new("-") => Some(csv::CsvWriter::stdout()),
            Some(p) => Some(csv::CsvWriter::file(p)?),
            None => None,
        };
        let usd = plan.usd.as_deref().map(|p| usd::UsdWriter::create(p, scenario, lattice, particles)).transpose()?;
        let frames = scenario.steps / scenario.output_every.max(1) + 1;
        let plot = plan
            .plot
            .as_deref()
            .map(|p| plot::PlotRecorder::new(p, scenario, lattice, particles, frames))
            .transpose()?;
        let gif =
            plan.gif.as_deref().map(|p| gif::GifRecorder::new(p, scenario, lattice, particles, frames)).transpose()?;
        let mut outputs = Self {
            csv,
            usd,
            plot,
            gif,
            frames: plan.keep_frames.then(Vec::new),
            positions: Vec::new(),
            velocities: Vec::new(),
            recorded: 0,
        };
        if let Some(c) = outputs.csv.as_mut() {
            c.begin(scenario.dimensions)?;
        }
        Ok(outputs)
    }

    /// Takes one frame. A frame an output cannot represent is taken by none of them.
    ///
    /// # Errors
    ///
    /// [`OutputError::Unrepresentable`] (nothing written), [`OutputError::Io`] or
    /// [`OutputError::ReaderClosed`].
    pub fn record<S: Scalar, const D: usize>(&mut self, frame: &FrameRef<'_, S, D>) -> Result<(), OutputError> {
        let wide = |v: &[[S; D]], out: &mut Vec<[f64; 3]>| {
            out.clear();
            out.extend(v.iter().map(|p| {
                let mut q = [0.0; 3];
                for (o, c) in q.iter_mut().zip(p) {
                    *o = c.to_f64();
                }
                q
            }));
        };
        let needs_wide = self.usd.is_some() || self.plot.is_some() || self.gif.is_some() || self.frames.is_some();
        if needs_wide {
            wide(frame.positions, &mut self.positions);
        }
        if let Some(u) = &self.usd {
            u.representable(frame.index, &self.positions)?;
        }
        if let Some(c) = self.csv.as_mut() {
            c.frame(frame)?;
        }
        if let Some(u) = self.usd.as_mut() {
            u.frame(frame.index, &self.positions)?;
        }
        if let Some(p) = self.plot.as_mut() {
            p.frame(frame.index, frame.time, &self.positions, frame.energy);
        }
        if let Some(g) = self.gif.as_mut() {
            g.frame(frame.index, frame.time, &self.positions);
        }
        if let Some(frames) = self.frames.as_mut() {
            wide(frame.velocities, &mut self.velocities);
            frames.push(Frame {
                index: frame.index,
                time: frame.time,
                positions: self.positions.clone(),
                velocities: self.velocities.clone(),
            });
        }
        self.recorded += 1;
        Ok(())
    }

    /// Whether an output shows energies (the step loop computes them only then).
    pub fn wants_energy(&self) -> bool {
        self.plot.is_some()
    }

    /// The frames kept (empty unless the plan asked for them).
    pub fn frames(&self) -> &[Frame] {
        self.frames.as_deref().unwrap_or_default()
    }

    /// Finishes every output: the files are renamed into place. Gives the files written.
    ///
    /// # Errors
    ///
    /// The first output's error; the files not yet finished are removed.
    pub fn finish(self, scenario: &Scenario) -> Result<Vec<PathBuf>, OutputError> {
        let mut written = Vec::new();
        if let Some(c) = self.csv {
            written.extend(c.finish()?);
        }
        if let Some(u) = self.usd {
            written.push(u.finish()?);
        }
        if let Some(p) = self.plot {
            written.push(p.finish(scenario)?);
        }
        if let Some(g) = self.gif {
            written.push(g.finish(scenario)?);
        }
        Ok(written)
    }
}
