//! The PNG: for a lattice, snapshots of the mesh at four frames (shared view and colour
//! scale, frame and time in each title) over the energies; for particles, the chosen
//! particles' coordinates over time (the exact solution overlaid for a single damped
//! oscillator) over the energies. The run's samples are kept as it goes, at most
//! [`MAX_SAMPLES`] per line (every second one is dropped when full), so memory does not grow
//! with the run's length.

use std::path::{Path, PathBuf};

use motes::DampedOscillator;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::OutputError;
use super::picture::{self, Shape, View};
use crate::lattice::Lattice;
use crate::scenario::Scenario;

/// The most samples kept per plotted line.
pub const MAX_SAMPLES: usize = 4096;

/// The PNG's size in pixels.
pub const SIZE: (u32, u32) = (1280, 900);

/// Samples of a run at a stride that doubles whenever [`MAX_SAMPLES`] are kept.
#[derive(Clone, Debug)]
pub struct Decimated<T> {
    stride: usize,
    seen: usize,
    items: Vec<T>,
}

impl<T> Default for Decimated<T> {
    fn default() -> Self {
        Self { stride: 1, seen: 0, items: Vec::new() }
    }
}

impl<T> Decimated<T> {
    /// Offers the next sample; `make` is called only for the samples kept.
    pub fn offer(&mut self, make: impl FnOnce() -> T) {
        self.seen += 1;
        let index = self.seen - 1;
        if !index.is_multiple_of(self.stride) {
            return;
        }
        if self.items.len() == MAX_SAMPLES {
            let mut i = 0;
            self.items.retain(|_| {
                i += 1;
                i % 2 == 1
            });
            self.stride *= 2;
            if !index.is_multiple_of(self.stride) {
                return;
            }
        }
        self.items.push(make());
    }

    /// The samples kept, in order.
    pub fn items(&self) -> &[T] {
        &self.items
    }
}

/// One kept sample: time, the chosen particles' positions, kinetic and potential energy.
type Sample = (f64, Vec<[f64; 3]>, Option<[f64; 2]>);

/// The samples of a plot being recorded.
pub struct PlotRecorder {
    path: PathBuf,
    shape: Shape,
    mesh: bool,
    chosen: Vec<usize>,
    samples: Decimated<Sample>,
    /// The frames shown as snapshots (a lattice): 0, a third, two thirds and the last.
    targets: [usize; 4],
    snapshots: Vec<(usize, f64, Vec<[f64; 3]>)>,
    latest: Option<(usize, f64, Vec<[f64; 3]>)>,
}

impl PlotRecorder {
    /// A plot of a run of `frames` frames to be written to `path`. Checks now that `path`'s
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
        let chosen: Vec<usize> = match (&scenario.plot, lattice) {
            (Some(list), _) => list.iter().copied().filter(|&p| p < particles).collect(),
            (None, Some(l)) => vec![l.centre()],
            (None, None) => (0..particles.min(3)).collect(),
        };
        let last = frames.saturating_sub(1);
        Ok(Self {
            path: path.to_owned(),
            shape: Shape::of(lattice, particles, scenario.dimensions),
            mesh: lattice.is_some(),
            chosen,
            samples: Decimated::default(),
            targets: [0, last / 3, 2 * last / 3, last],
            snapshots: Vec::new(),
            latest: None,
        })
    }

    /// Records a frame.
    pub fn frame(&mut self, index: usize, time: f64, positions: &[[f64; 3]], energy: Option<[f64; 2]>) {
        let chosen = &self.chosen;
        self.samples.offer(|| (time, chosen.iter().map(|&p| positions[p]).collect(), energy));
        if self.mesh {
            if self.targets[..3].contains(&index) && self.snapshots.last().is_none_or(|s| s.0 != index) {
                self.snapshots.push((index, time, self.shape.sample(positions)));
            }
            self.shape.keep_latest(&mut self.latest, index, time, positions);
        }
    }

    /// Draws the plot into a temporary PNG and renames it into place.
    ///
    /// # Errors
    ///
    /// [`OutputError::Io`], or [`OutputError::Plot`] with the plotting library's error.
    pub fn finish(mut self, scenario: &Scenario) -> Result<PathBuf, OutputError> {
        if let Some(last) = self.latest.take()
            && self.snapshots.last().is_none_or(|s| s.0 != last.0)
        {
            self.snapshots.push(last);
        }
        super::file::render(&self.path, ".png", |tmp| draw(scenario, &self, tmp))
    }
}

/// Registers a system sans-serif font for plot labels, if one is installed; `false` otherwise
/// (the plot is then drawn without text).
pub(crate) fn font() -> bool {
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

/// A tick label or scale figure: as many decimals as the axis range needs, no `-0`.
pub fn number(v: f64, range: f64) -> String {
    let range = if range.is_finite() && range > 0.0 { range } else { 1.0 };
    if v != 0.0 && !(1e-4..1e6).contains(&range) {
        return format!("{v:.2e}");
    }
    let decimals = (2.0 - range.log10().floor()).clamp(0.0, 9.0) as usize;
    let s = format!("{v:.decimals$}");
    if s.parse::<f64>() == Ok(0.0) { "0".to_owned() } else { s }
}

/// A plotted line: label, colour, width, points.
type Line = (String, RGBColor, u32, Vec<(f64, f64)>);

/// The colours of the lines, in order.
const COLOURS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// Draws `lines` on a chart in `area`, the legend to the right of the data.
fn chart<DB: DrawingBackend<ErrorType: 'static>>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    y_name: &str,
    lines: &[Line],
    text: bool,
) -> Result<(), String> {
    let (mut t0, mut t1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for (_, _, _, pts) in lines {
        for &(t, y) in pts {
            if t.is_finite() && y.is_finite() {
                (t0, t1, y0, y1) = (t0.min(t), t1.max(t), y0.min(y), y1.max(y));
            }
        }
    }
    if !t0.is_finite() {
        (t0, t1, y0, y1) = (0.0, 1.0, -1.0, 1.0);
    }
    if t1 <= t0 {
        t1 = t0 + 1.0;
    }
    if y1 - y0 < 1e-12 * y0.abs().max(1e-300) {
        (y0, y1) = (y0 - 0.5 * y0.abs().max(1.0), y1 + 0.5 * y1.abs().max(1.0));
    }
    let pad = 0.05 * (y1 - y0);
    let (y0, y1) = (y0 - pad, y1 + pad);
    let (w, _) = area.dim_in_pixel();
    let (plot, legend) = area.split_horizontally(w.saturating_sub(if text { 190 } else { 0 }));
    let mut builder = ChartBuilder::on(&plot);
    builder.margin(12).x_label_area_size(if text { 40 } else { 8 }).y_label_area_size(if text { 80 } else { 8 });
    if text {
        builder.caption(title, ("sans-serif", 20));
    }
    let mut chart = builder.build_cartesian_2d(t0..t1, y0..y1).map_err(picture::in_words)?;
    let mut mesh = chart.configure_mesh();
    let (tr, yr) = (t1 - t0, y1 - y0);
    let x_label = move |v: &f64| number(*v, tr);
    let y_label = move |v: &f64| number(*v, yr);
    if text {
        mesh.x_desc("time (s)").y_desc(y_name).x_label_formatter(&x_label).y_label_formatter(&y_label);
    } else {
        mesh.disable_x_axis().disable_y_axis();
    }
    mesh.light_line_style(WHITE.mix(0.0)).draw().map_err(picture::in_words)?;
    for (_, colour, width, pts) in lines {
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), colour.stroke_width(*width)))
            .map_err(picture::in_words)?;
    }
    if text {
        let style = ("sans-serif", 15).into_font().color(&BLACK);
        for (i, (label, colour, width, _)) in lines.iter().enumerate() {
            let y = 40 + 22 * i as i32;
            legend
                .draw(&PathElement::new(vec![(8, y + 8), (34, y + 8)], colour.stroke_width(*width + 1)))
                .map_err(picture::in_words)?;
            legend.draw_text(label, &style, (40, y)).map_err(picture::in_words)?;
        }
    }
    Ok(())
}

/// The energy lines of the samples (none when a sample has no energies).
fn energy_lines(samples: &[Sample]) -> Vec<Line> {
    let pick = |k: usize| samples.iter().filter_map(|(t, _, e)| e.map(|e| (*t, e[k]))).collect::<Vec<_>>();
    let (kinetic, potential) = (pick(0), pick(1));
    if kinetic.is_empty() {
        return Vec::new();
    }
    let total = kinetic.iter().zip(&potential).map(|(a, b)| (a.0, a.1 + b.1)).collect();
    vec![
        ("kinetic".to_owned(), COLOURS[0], 2, kinetic),
        ("potential".to_owned(), COLOURS[1], 2, potential),
        ("total".to_owned(), RGBColor(0, 0, 0), 2, total),
    ]
}

/// Draws the figure into the PNG at `path`.
fn draw(scenario: &Scenario, rec: &PlotRecorder, path: &Path) -> Result<(), String> {
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(picture::in_words)?;
    let text = font();
    let root = if text {
        let title =
            format!("{}: {}, {}, dt = {} s", scenario.name, scenario.integrator, scenario.scalar.name(), scenario.dt);
        root.titled(&title, ("sans-serif", 26)).map_err(picture::in_words)?
    } else {
        root
    };
    let (_, h) = root.dim_in_pixel();
    let (top, bottom) = root.split_vertically(h * 55 / 100);
    let samples = rec.samples.items();
    if rec.mesh && !rec.snapshots.is_empty() {
        let (panels, bar) = top.split_vertically(top.dim_in_pixel().1.saturating_sub(48));
        let start = &rec.snapshots[0].2;
        let view = View::of(&rec.shape, rec.snapshots.iter().map(|s| &s.2[..]), start);
        let cells = panels.split_evenly((1, rec.snapshots.len()));
        for (cell, (index, time, points)) in cells.iter().zip(&rec.snapshots) {
            let title = format!("frame {index}, t = {} s", number(*time, time.abs().max(1e-3)));
            picture::draw(cell, &rec.shape, points, start, &view, text.then_some(title.as_str()))?;
        }
        picture::colour_bar(&bar, &rec.shape, &view, text)?;
    } else {
        let axes = ["x", "y", "z"];
        let mut lines: Vec<Line> = Vec::new();
        for (slot, &p) in rec.chosen.iter().enumerate() {
            for (k, axis) in axes.iter().enumerate().take(scenario.dimensions) {
                let pts = samples.iter().map(|(t, v, _)| (*t, v[slot][k])).collect();
                lines.push((format!("particle {p} {axis}"), COLOURS[lines.len() % COLOURS.len()], 2, pts));
            }
        }
        if let Some((osc, x0, v0, at)) = analytic_overlay(scenario) {
            let t_end = samples.last().map_or(0.0, |s| s.0);
            for (k, axis) in axes.iter().enumerate().take(scenario.dimensions) {
                let pts = (0..=1000)
                    .map(|i| {
                        let t = t_end * f64::from(i) / 1000.0;
                        (t, at[k] + osc.state_at(x0[k], v0[k], t).position)
                    })
                    .collect();
                lines.push((format!("exact {axis}"), RGBColor(0, 0, 0), 1, pts));
            }
        }
        chart(&top, "positions", "coordinate", &lines, text)?;
    }
    let energies = energy_lines(samples);
    if !energies.is_empty() {
        chart(&bottom, "energy", "energy (J)", &energies, text)?;
    }
    root.present().map_err(picture::in_words)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_evenly_spaced_samples_within_the_cap() {
        let mut d = Decimated::default();
        for i in 0..10 * MAX_SAMPLES {
            d.offer(|| i);
        }
        let items = d.items();
        assert!(items.len() <= MAX_SAMPLES && items.len() > MAX_SAMPLES / 2, "{}", items.len());
        assert_eq!(items[0], 0);
        let step = items[1] - items[0];
        assert!(step.is_power_of_two());
        assert!(items.windows(2).all(|w| w[1] - w[0] == step));
    }

    #[test]
    fn numbers_have_the_decimals_their_range_needs_and_no_negative_zero() {
        assert_eq!(number(-0.0001, 1.0), "0");
        assert_eq!(number(0.25, 1.0), "0.25");
        assert_eq!(number(12.5, 10.0), "12.5");
        assert_eq!(number(40.0, 100.0), "40");
        assert_eq!(number(3.0e-7, 1e-6), "3.00e-7");
    }
}
