//! CSV output, streamed frame by frame: one row per particle per frame, every number printed
//! with its scalar's `Display`, which parses back to the same value.

use std::fmt::Write as _;
use std::io::{self, Write};
use std::path::Path;

use motes::Scalar;

use super::file::AtomicFile;
use super::{FrameRef, OutputError};

/// Where the rows go.
enum Target {
    File(AtomicFile),
    Stdout(io::BufWriter<io::Stdout>),
}

/// A CSV output being written.
pub struct CsvWriter {
    target: Target,
    text: String,
}

/// The CSV header for `d` dimensions.
pub fn header(d: usize) -> String {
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

impl CsvWriter {
    /// Starts a CSV file at `path` (written under a temporary name until finished).
    ///
    /// # Errors
    ///
    /// [`OutputError::Io`] when the file cannot be created.
    pub fn file(path: &Path) -> Result<Self, OutputError> {
        Ok(Self { target: Target::File(AtomicFile::create(path)?), text: String::new() })
    }

    /// Starts CSV on standard output.
    pub fn stdout() -> Self {
        Self { target: Target::Stdout(io::BufWriter::with_capacity(1 << 16, io::stdout())), text: String::new() }
    }

    fn put(&mut self) -> Result<(), OutputError> {
        let result = match &mut self.target {
            Target::File(f) => f.write(self.text.as_bytes()),
            Target::Stdout(out) => out.write_all(self.text.as_bytes()).map_err(OutputError::stdout),
        };
        self.text.clear();
        result
    }

    /// Writes the header row.
    ///
    /// # Errors
    ///
    /// [`OutputError::Io`], or [`OutputError::ReaderClosed`] on a closed standard output.
    pub fn begin(&mut self, dims: usize) -> Result<(), OutputError> {
        self.text.push_str(&header(dims));
        self.put()
    }

    /// Writes one frame's rows.
    ///
    /// # Errors
    ///
    /// As [`begin`](Self::begin).
    pub fn frame<S: Scalar, const D: usize>(&mut self, frame: &FrameRef<'_, S, D>) -> Result<(), OutputError> {
        for (i, (x, v)) in frame.positions.iter().zip(frame.velocities).enumerate() {
            let _ = write!(self.text, "{},{},{i}", frame.index, frame.time);
            for c in x.iter().chain(v) {
                let _ = write!(self.text, ",{c}");
            }
            self.text.push('\n');
        }
        self.put()
    }

    /// Finishes the output: flushes standard output, or renames the file into place. Gives the
    /// file's path (`None` for standard output).
    ///
    /// # Errors
    ///
    /// As [`begin`](Self::begin).
    pub fn finish(self) -> Result<Option<std::path::PathBuf>, OutputError> {
        match self.target {
            Target::File(f) => f.commit().map(Some),
            Target::Stdout(mut out) => match out.flush().map_err(OutputError::stdout) {
                Ok(()) | Err(OutputError::ReaderClosed) => Ok(None),
                Err(e) => Err(e),
            },
        }
    }
}
