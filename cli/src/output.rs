//! Outputs: USD ASCII (`.usda`) and PNG plots.

use std::fmt::Write as _;
use std::path::Path;

use motes::DampedOscillator;

use crate::run::{Frame, Outcome};
use crate::scenario::Scenario;

/// The USD ASCII text of a run: a `Mesh` prim with the lattice's faces, or a `Points` prim,
/// `points` and `extent` time-sampled per frame (time code = frame number), start and end time
/// codes, and frames per second from the scenario's frame interval.
pub fn usda(scenario: &Scenario, outcome: &Outcome) -> String {
    let mut s = String::new();
    let end = outcome.frames.last().map_or(0, |f| f.index);
    let fps = 1.0 / (scenario.dt * scenario.output_every as f64);
    let prim = if outcome.lattice.is_some() { "MeshSurface" } else { "Particles" };
    let _ = writeln!(s, "#usda 1.0\n(\n    defaultPrim = \"{prim}\"\n    startTimeCode = 0\n    endTimeCode = {end}");
    let _ = writeln!(s, "    timeCodesPerSecond = {fps}\n    upAxis = \"Z\"\n)\n");
    match &outcome.lattice {
        Some(l) => {
            let _ = writeln!(s, "def Mesh \"{prim}\"\n{{");
            let counts: Vec<String> = l.faces.iter().map(|f| f.len().to_string()).collect();
            let indices: Vec<String> = l.faces.iter().flatten().map(ToString::to_string).collect();
            let _ = writeln!(s, "    int[] faceVertexCounts = [{}]", counts.join(", "));
            let _ = writeln!(s, "    int[] faceVertexIndices = [{}]", indices.join(", "));
            let _ = writeln!(s, "    uniform token subdivisionScheme = \"none\"");
        }
        None => {
            let _ = writeln!(s, "def Points \"{prim}\"\n{{");
            let n = outcome.frames.first().map_or(0, |f| f.positions.len());
            let _ = writeln!(s, "    float[] widths = [{}]", vec!["0.05"; n].join(", "));
        }
    }
    let node_count = outcome.lattice.as_ref().map(|l| l.particles.len());
    let points = |f: &Frame| -> Vec<[f64; 3]> {
        match node_count {
            Some(n) => f.positions.iter().take(n).copied().collect(),
            None => f.positions.clone(),
        }
    };
    let _ = writeln!(s, "    point3f[] points.timeSamples = {{");
    for f in &outcome.frames {
        let p: Vec<String> =
            points(f).iter().map(|p| format!("({}, {}, {})", p[0] as f32, p[1] as f32, p[2] as f32)).collect();
        let _ = writeln!(s, "        {}: [{}],", f.index, p.join(", "));
    }
    let _ = writeln!(s, "    }}\n    float3[] extent.timeSamples = {{");
    for f in &outcome.frames {
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for p in points(f) {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let _ = writeln!(
            s,
            "        {}: [({}, {}, {}), ({}, {}, {})],",
            f.index, lo[0] as f32, lo[1] as f32, lo[2] as f32, hi[0] as f32, hi[1] as f32, hi[2] as f32
        );
    }
    let _ = writeln!(s, "    }}\n}}");
    s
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

/// Writes the PNG plot: the chosen particles' coordinates over time (default: the first three,
/// or a lattice's centre node), with the exact solution overlaid for a single damped oscillator.
///
/// # Errors
///
/// The plotting backend's error, as text.
pub fn plot(scenario: &Scenario, outcome: &Outcome, path: &Path) -> Result<(), String> {
    use plotters::prelude::*;
    let n = outcome.frames.first().map_or(0, |f| f.positions.len());
    let chosen: Vec<usize> = match (&scenario.plot, &outcome.lattice) {
        (Some(list), _) => list.clone(),
        (None, Some(l)) => vec![(l.nodes[0] / 2) * l.nodes[1] + l.nodes[1] / 2],
        (None, None) => (0..n.min(3)).collect(),
    };
    let d = scenario.dimensions;
    let mut series: Vec<Series> = Vec::new();
    for &p in &chosen {
        for k in 0..d {
            let points: Vec<(f64, f64)> =
                outcome.frames.iter().filter_map(|f| f.positions.get(p).map(|x| (f.time, x[k]))).collect();
            series.push((format!("particle {p} {}", ["x", "y", "z"][k]), points, false));
        }
    }
    if let Some((osc, x0, v0, at)) = analytic_overlay(scenario) {
        let t_end = outcome.frames.last().map_or(0.0, |f| f.time);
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
