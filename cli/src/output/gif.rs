//! The animated GIF (`--gif`): the mesh or the particles drawn as in the PNG's snapshots, at
//! most [`MAX_FRAMES`] frames evenly spaced over the run (the last always), one view and colour
//! scale for all. The frames' drawn nodes are kept (at most 64 x 64 of a lattice) and encoded
//! at the end.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::OutputError;
use super::picture::{self, Shape, View};
use crate::lattice::Lattice;
use crate::scenario::Scenario;

/// The most frames in the GIF.
pub const MAX_FRAMES: usize = 36;

/// The GIF's size in pixels.
pub const SIZE: (u32, u32) = (400, 320);

/// How long each frame shows, in milliseconds.
pub const DELAY_MS: u32 = 120;

/// A kept frame: index, time, the drawn nodes' positions.
type Kept = (usize, f64, Vec<[f64; 3]>);

/// The frames of a GIF being recorded.
pub struct GifRecorder {
    path: PathBuf,
    shape: Shape,
    stride: usize,
    frames: Vec<Kept>,
    latest: Option<Kept>,
}

impl GifRecorder {
    /// A GIF of a run of `frames` frames, to be written to `path`. Checks now that `path`'s
    /// directory exists.
    ///
    /// # Errors
    ///
    /// [`OutputError::Io`] when the directory does not exist.
    pub fn new(
        path: &Path,
        scenario: &Scenario,
        lattice: Option<&Lattice>,
        particles: usize,
        frames: usize,
    ) -> Result<Self, OutputError> {
        drop(super::file::AtomicFile::create(path)?);
        Ok(Self {
            path: path.to_owned(),
            shape: Shape::of(lattice, particles, scenario.dimensions),
            stride: frames.div_ceil(MAX_FRAMES).max(1),
            frames: Vec::new(),
            latest: None,
        })
    }

    /// Records a frame (every `stride`-th is kept, and the latest).
    pub fn frame(&mut self, index: usize, time: f64, positions: &[[f64; 3]]) {
        if index.is_multiple_of(self.stride) {
            self.frames.push((index, time, self.shape.sample(positions)));
            self.latest = None;
        } else {
            self.shape.keep_latest(&mut self.latest, index, time, positions);
        }
    }

    /// Encodes the GIF into a temporary file and renames it into place.
    ///
    /// # Errors
    ///
    /// [`OutputError::Io`], or [`OutputError::Plot`] with the plotting library's error.
    pub fn finish(mut self, scenario: &Scenario) -> Result<PathBuf, OutputError> {
        if let Some(last) = self.latest.take() {
            self.frames.push(last);
        }
        super::file::render(&self.path, ".gif", |tmp| self.encode(scenario, tmp))
    }

    fn encode(&self, scenario: &Scenario, path: &Path) -> Result<(), String> {
        let Some(start) = self.frames.first().map(|f| &f.2) else { return Ok(()) };
        let view = View::of(&self.shape, self.frames.iter().map(|f| &f.2[..]), start);
        let text = super::plot::font();
        let root =
            BitMapBackend::gif(path, SIZE, DELAY_MS).map_err(|e| picture::backend_in_words(&e))?.into_drawing_area();
        for (index, time, points) in &self.frames {
            root.fill(&WHITE).map_err(picture::in_words)?;
            let title =
                format!("{}  frame {index}  t = {} s", scenario.name, super::plot::number(*time, time.abs().max(1e-3)));
            picture::draw(&root, &self.shape, points, start, &view, text.then_some(title.as_str()))?;
            root.present().map_err(picture::in_words)?;
        }
        Ok(())
    }
}
