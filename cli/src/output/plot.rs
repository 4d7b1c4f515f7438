//! PNG plots: the chosen particles' coordinates over time, with the exact solution overlaid
//! for a single damped oscillator. The samples are kept as the run goes, at most
//! [`MAX_SAMPLES`] per line (every second one is dropped when full), so memory does not grow
//! with the run's length.

use std::path::{Path, PathBuf};

use motes::DampedOscillator;

use super::OutputError;
use crate::lattice::Lattice;
use crate::scenario::Scenario;

/// The most samples kept per plotted line.
pub const MAX_SAMPLES: usize = 4096;

/// The samples of a plot being recorded.
pub struct PlotRecorder {
    path: PathBuf,
    chosen: Vec<usize>,
    /// Record every `stride`-th frame.
    stride: usize,
    seen: usize,
    times: Vec<f64>,
    /// Per sample, the chosen particles' positions.
    values: Vec<Vec<[f64; 3]>>,
}

impl PlotRecorder {
    /// A plot of the scenario's `[plot] particles` (default: the first three, or a lattice's
    /// centre node), to be written to `path`. Checks now that `path`'s directory exists.
    ///
    /// # Errors
    ///
    /// [`OutputError::Io`] when the directory does not exist.
    pub fn new(
        path: &Path,
        scenario: &Scenario,
        lattice: Option<&Lattice>,
        particles: usize,
    ) -> Result<Self, OutputError> {
        drop(super::file::AtomicFile::create(path)?);
        let chosen: Vec<usize> = match (&scenario.plot, lattice) {
            (Some(list), _) => list.iter().copied().filter(|&p| p < particles).collect(),
            (None, Some(l)) => vec![(l.nodes[0] / 2) * l.nodes[1] + l.nodes[1] / 2],
            (None, None) => (0..particles.min(3)).collect(),
        };
        Ok(Self { path: path.to_owned(), chosen, stride: 1, seen: 0, times: Vec::new(), values: Vec::new() })
    }

    /// Records a frame (every `stride`-th one is kept).
    pub fn frame(&mut self, time: f64, positions: &[[f64; 3]]) {
        self.seen += 1;
        if !(self.seen - 1).is_multiple_of(self.stride) {
            return;
        }
        if self.times.len() == MAX_SAMPLES {
            halve(&mut self.times);
            halve(&mut self.values);
            self.stride *= 2;
            if !(self.seen - 1).is_multiple_of(self.stride) {
                return;
            }
        }
        self.times.push(time);
        self.values.push(self.chosen.iter().map(|&p| positions[p]).collect());
    }

    /// Draws the plot into a temporary PNG and renames it into place.
    ///
    /// # Errors
    ///
    /// [`OutputError::Io`], or [`OutputError::Plot`] with the plotting library's error.
    pub fn finish(self, scenario: &Scenario) -> Result<PathBuf, OutputError> {
        let dir = match self.path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let tmp = super::file::builder(".motes-plot.", ".png")
            .tempfile_in(dir)
            .map_err(|e| OutputError::io(&self.path, e))?;
        draw(scenario, &self, tmp.path()).map_err(|message| OutputError::Plot { path: self.path.clone(), message })?;
        tmp.persist(&self.path).map_err(|e| OutputError::io(&self.path, e.error))?;
        Ok(self.path)
    }
}

/// Registers a system sans-serif font for plot labels, if one is installed; `false` otherwise
/// (the plot is then drawn without text).
fn font() -> bool {
    use std::sync::OnceLock;
    static FONT: OnceLock<bool> = OnceLock::new();
    *FONT.get_or_init(|| {
        let candidates = [
            "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
            "/usr/share/fonts/TTF/DejaVuSans.ttf",
            "/usr/share/fonts/dejavu/DejaVuSans.ttf",
            "/System/Library/Fonts/Supplemental/Arial.ttf",
            "C:\\Windows\\Fonts\\arial.ttf",
        ];
        candidates.iter().find_map(|p| std::fs::read(p).ok()).is_some_and(|bytes| {
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            plotters::style::register_font("sans-serif", plotters::style::FontStyle::Normal, bytes).is_ok()
        })
    })
}

/// The oscillator, `x0 - at`, `v0` and the anchor point `at`, per axis.
pub type Overlay = (DampedOscillator, Vec<f64>, Vec<f64>, Vec<f64>);

/// A plotted line: label, points, and whether it is the exact solution.
type Series = (String, Vec<(f64, f64)>, bool);

/// The exact solution when the scenario is a single damped oscillator (one free particle, one
/// anchor, nothing else): per axis, `x(t) = at + X(t)` with `X` the damped oscillator from
/// `x0 - at`, `v0`.
pub fn analytic_overlay(scenario: &Scenario) -> Option<Overlay> {
    let single = scenario.lattice.is_none()
        && scenario.particles.len() == 1
        && scenario.anchors.len() == 1
        && scenario.springs.is_empty()
        && scenario.gravity.as_ref().is_none_or(|g| g.iter().all(|c| *c == 0.0))
        && scenario.drag.is_none_or(|c| c == 0.0);
    if !single {
        return None;
    }
    let (p, a) = (&scenario.particles[0], &scenario.anchors[0]);
    let osc = DampedOscillator::new(p.mass?, a.stiffness, a.damping).ok()?;
    let x0: Vec<f64> = p.position.iter().zip(&a.at).map(|(x, c)| x - c).collect();
    Some((osc, x0, p.velocity.clone(), a.at.clone()))
}

/// Keeps every second element, from the first.
fn halve<T>(v: &mut Vec<T>) {
    let mut i = 0;
    v.retain(|_| {
        i += 1;
        i % 2 == 1
    });
}

/// Draws the recorded lines into the PNG at `path`.
fn draw(scenario: &Scenario, rec: &PlotRecorder, path: &Path) -> Result<(), String> {
    use plotters::prelude::*;
    let d = scenario.dimensions;
    let mut series: Vec<Series> = Vec::new();
    for (slot, &p) in rec.chosen.iter().enumerate() {
        for k in 0..d {
            let points: Vec<(f64, f64)> = rec.times.iter().zip(&rec.values).map(|(t, v)| (*t, v[slot][k])).collect();
            series.push((format!("particle {p} {}", ["x", "y", "z"][k]), points, false));
        }
    }
    if let Some((osc, x0, v0, at)) = analytic_overlay(scenario) {
        let t_end = rec.times.last().copied().unwrap_or(0.0);
        for k in 0..d {
            let points: Vec<(f64, f64)> = (0..=1000)
                .map(|i| {
                    let t = t_end * f64::from(i) / 1000.0;
                    (t, at[k] + osc.state_at(x0[k], v0[k], t).position)
                })
                .collect();
            series.push((format!("exact {}", ["x", "y", "z"][k]), points, true));
        }
    }
    let (mut t0, mut t1, mut y0, mut y1) = (0.0_f64, 0.0_f64, f64::INFINITY, f64::NEG_INFINITY);
    for (_, pts, _) in &series {
        for &(t, y) in pts {
            if y.is_finite() {
                t0 = t0.min(t);
                t1 = t1.max(t);
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
        }
    }
    if !(y0.is_finite() && y1.is_finite()) {
        (y0, y1) = (-1.0, 1.0);
    }
    if y1 - y0 < 1e-12 {
        (y0, y1) = (y0 - 1.0, y1 + 1.0);
    }
    if t1 <= t0 {
        t1 = t0 + 1.0;
    }
    let pad = 0.05 * (y1 - y0);
    let root = BitMapBackend::new(path, (1024, 640)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let text = font();
    let mut builder = ChartBuilder::on(&root);
    builder.margin(20).x_label_area_size(if text { 40 } else { 10 }).y_label_area_size(if text { 70 } else { 10 });
    if text {
        builder.caption(
            format!("{}: {} in {}", scenario.name, scenario.integrator, scenario.scalar.name()),
            ("sans-serif", 24),
        );
    }
    let mut chart = builder.build_cartesian_2d(t0..t1, (y0 - pad)..(y1 + pad)).map_err(|e| e.to_string())?;
    let mut mesh = chart.configure_mesh();
    if text {
        mesh.x_desc("time (s)").y_desc("coordinate");
    } else {
        mesh.disable_x_axis().disable_y_axis();
    }
    mesh.draw().map_err(|e| e.to_string())?;
    for (i, (label, pts, exact)) in series.into_iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        let style = if exact { BLACK.stroke_width(1) } else { color.stroke_width(2) };
        let drawn = chart.draw_series(LineSeries::new(pts, style)).map_err(|e| e.to_string())?;
        if text {
            drawn.label(label).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        }
    }
    if text {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| e.to_string())?;
    }
    root.present().map_err(|e| e.to_string())
}
