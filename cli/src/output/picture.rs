//! Drawing a state: a lattice as its grid lines (in 3D seen from above at an angle, coloured by
//! height; in 2D in its plane, coloured by displacement), free particles as dots. Shared by
//! the PNG's snapshots and the GIF's frames, which keep only the nodes drawn.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters_backend::DrawingErrorKind;
use plotters_bitmap::BitMapBackendError;

use crate::lattice::Lattice;

/// The most nodes drawn along each lattice axis (larger lattices are drawn every s-th node).
pub const MAX_SIDE: usize = 64;

/// What a picture draws: some nodes of the state and the lines between them.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Shape {
    /// Indices of the particles drawn.
    pub nodes: Vec<usize>,
    /// Lines between drawn nodes (indices into `nodes`).
    pub edges: Vec<(usize, usize)>,
    /// The scenario's dimensions.
    pub dims: usize,
}

impl Shape {
    /// A lattice's grid (every node, or every s-th so that at most [`MAX_SIDE`] are drawn per
    /// axis, the last row and column always), or every particle as a dot.
    pub fn of(lattice: Option<&Lattice>, particles: usize, dims: usize) -> Self {
        let Some([ni, nj]) = lattice.and_then(|l| l.sheet) else {
            return Self { nodes: (0..particles.min(MAX_SIDE * MAX_SIDE)).collect(), edges: Vec::new(), dims };
        };
        let axis = |n: usize| -> Vec<usize> {
            let stride = n.div_ceil(MAX_SIDE).max(1);
            let mut picked: Vec<usize> = (0..n).step_by(stride).collect();
            if picked.last() != Some(&(n - 1)) {
                picked.push(n - 1);
            }
            picked
        };
        let (rows, cols) = (axis(ni), axis(nj));
        let mut nodes = Vec::with_capacity(rows.len() * cols.len());
        let mut edges = Vec::new();
        for (a, &i) in rows.iter().enumerate() {
            for (b, &j) in cols.iter().enumerate() {
                let here = nodes.len();
                nodes.push(i * nj + j);
                if b > 0 {
                    edges.push((here - 1, here));
                }
                if a > 0 {
                    edges.push((here - cols.len(), here));
                }
            }
        }
        Self { nodes, edges, dims }
    }

    /// The drawn nodes' positions in a frame.
    pub fn sample(&self, positions: &[[f64; 3]]) -> Vec<[f64; 3]> {
        self.nodes.iter().map(|&i| positions.get(i).copied().unwrap_or_default()).collect()
    }

    /// Keeps frame `index` as the latest one, reusing the buffer of the one it replaces.
    pub fn keep_latest(
        &self,
        latest: &mut Option<(usize, f64, Vec<[f64; 3]>)>,
        index: usize,
        time: f64,
        positions: &[[f64; 3]],
    ) {
        let (i, t, points) = latest.get_or_insert_with(|| (index, time, Vec::new()));
        (*i, *t) = (index, time);
        points.clear();
        points.extend(self.nodes.iter().map(|&n| positions.get(n).copied().unwrap_or_default()));
    }

    /// What a node's colour shows: its height `z` in 3D, its distance from where it started
    /// otherwise.
    pub fn value(&self, p: [f64; 3], start: [f64; 3]) -> f64 {
        if self.dims == 3 { p[2] } else { ((p[0] - start[0]).powi(2) + (p[1] - start[1]).powi(2)).sqrt() }
    }

    /// What the colour scale is called.
    pub fn value_name(&self) -> &'static str {
        if self.dims == 3 { "height z" } else { "displacement from frame 0" }
    }

    /// The picture-plane coordinates of a point: 3D seen from above at 30 degrees, turned by
    /// 35 degrees; 2D and 1D as they are.
    pub fn project(&self, p: [f64; 3]) -> (f64, f64) {
        if self.dims < 3 {
            return (p[0], p[1]);
        }
        let (yaw, pitch) = (35_f64.to_radians(), 30_f64.to_radians());
        let u = p[0] * yaw.cos() - p[1] * yaw.sin();
        let w = p[0] * yaw.sin() + p[1] * yaw.cos();
        (u, p[2] * pitch.cos() + w * pitch.sin())
    }
}

/// The ranges shared by every picture of a run: the picture plane and the colour scale.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// Picture-plane bounds, lower corner.
    pub lo: (f64, f64),
    /// Picture-plane bounds, upper corner.
    pub hi: (f64, f64),
    /// Colour scale range.
    pub values: (f64, f64),
}

impl View {
    /// The view that holds every frame of `frames` (each the drawn nodes' positions; the first
    /// is the start for displacements).
    pub fn of<'a>(shape: &Shape, frames: impl Iterator<Item = &'a [[f64; 3]]> + Clone, start: &[[f64; 3]]) -> Self {
        let (mut lo, mut hi) = ((f64::INFINITY, f64::INFINITY), (f64::NEG_INFINITY, f64::NEG_INFINITY));
        let mut values = (f64::INFINITY, f64::NEG_INFINITY);
        for frame in frames {
            for (p, s) in frame.iter().zip(start) {
                let (u, v) = shape.project(*p);
                let c = shape.value(*p, *s);
                if u.is_finite() && v.is_finite() && c.is_finite() {
                    lo = (lo.0.min(u), lo.1.min(v));
                    hi = (hi.0.max(u), hi.1.max(v));
                    values = (values.0.min(c), values.1.max(c));
                }
            }
        }
        if !lo.0.is_finite() {
            (lo, hi, values) = ((-1.0, -1.0), (1.0, 1.0), (0.0, 1.0));
        }
        let pad = |a: f64, b: f64| if b - a < 1e-12 { (a - 0.5, b + 0.5) } else { (a, b) };
        let (x, y) = (pad(lo.0, hi.0), pad(lo.1, hi.1));
        let values = if values.1 - values.0 < 1e-12 { (values.0, values.0 + 1e-12) } else { values };
        Self { lo: (x.0, y.0), hi: (x.1, y.1), values }
    }
}

/// A colour of the viridis scale, `t` in [0, 1].
pub fn viridis(t: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 5] =
        [(68.0, 1.0, 84.0), (59.0, 82.0, 139.0), (33.0, 145.0, 140.0), (94.0, 201.0, 98.0), (253.0, 231.0, 37.0)];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 } * 4.0;
    let i = (t.floor() as usize).min(3);
    let f = t - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let mix = |x: f64, y: f64| (x + (y - x) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Draws one frame of the drawn nodes into `area`, fitted to `view` (equal scales on both
/// axes), with `title` above it when text can be drawn.
///
/// # Errors
///
/// The plotting library's error, as text.
pub fn draw<DB: DrawingBackend<ErrorType: 'static>>(
    area: &DrawingArea<DB, Shift>,
    shape: &Shape,
    points: &[[f64; 3]],
    start: &[[f64; 3]],
    view: &View,
    title: Option<&str>,
) -> Result<(), String> {
    let area = match title {
        Some(t) => area.titled(t, ("sans-serif", 18)).map_err(in_words)?,
        None => area.clone(),
    };
    let (w, h) = area.dim_in_pixel();
    let margin = 8.0;
    let (sx, sy) = (view.hi.0 - view.lo.0, view.hi.1 - view.lo.1);
    let scale = ((f64::from(w) - 2.0 * margin) / sx).min((f64::from(h) - 2.0 * margin) / sy);
    let (ox, oy) =
        ((f64::from(w) - scale * sx) / 2.0 - scale * view.lo.0, (f64::from(h) + scale * sy) / 2.0 + scale * view.lo.1);
    let pixel = |p: [f64; 3]| {
        let (u, v) = shape.project(p);
        ((ox + scale * u).round() as i32, (oy - scale * v).round() as i32)
    };
    // 16 levels: banding too fine to see, and far fewer colours for the GIF to encode
    let colour = |p: [f64; 3], s: [f64; 3]| {
        let t = (shape.value(p, s) - view.values.0) / (view.values.1 - view.values.0);
        viridis((t * 15.0).round() / 15.0)
    };
    let zero = [0.0; 3];
    if shape.edges.is_empty() {
        for (i, p) in points.iter().enumerate() {
            let c = colour(*p, *start.get(i).unwrap_or(&zero));
            area.draw(&Circle::new(pixel(*p), 3, c.filled())).map_err(in_words)?;
        }
        return Ok(());
    }
    for &(a, b) in &shape.edges {
        let (Some(&p), Some(&q)) = (points.get(a), points.get(b)) else { continue };
        let (sa, sb) = (*start.get(a).unwrap_or(&zero), *start.get(b).unwrap_or(&zero));
        let mid = [(p[0] + q[0]) / 2.0, (p[1] + q[1]) / 2.0, (p[2] + q[2]) / 2.0];
        let smid = [(sa[0] + sb[0]) / 2.0, (sa[1] + sb[1]) / 2.0, (sa[2] + sb[2]) / 2.0];
        let style = colour(mid, smid).stroke_width(1);
        area.draw(&PathElement::new(vec![pixel(p), pixel(q)], style)).map_err(in_words)?;
    }
    Ok(())
}

/// Draws the colour scale as a horizontal bar with its range and name.
///
/// # Errors
///
/// The plotting library's error, as text.
pub fn colour_bar<DB: DrawingBackend<ErrorType: 'static>>(
    area: &DrawingArea<DB, Shift>,
    shape: &Shape,
    view: &View,
    text: bool,
) -> Result<(), String> {
    let (w, _) = area.dim_in_pixel();
    let (x0, x1) = (w as i32 / 4, 3 * w as i32 / 4);
    for x in x0..x1 {
        let c = viridis(f64::from(x - x0) / f64::from(x1 - x0));
        area.draw(&Rectangle::new([(x, 6), (x + 1, 20)], c.filled())).map_err(in_words)?;
    }
    if text {
        let style = ("sans-serif", 15).into_font().color(&BLACK);
        let (lo, hi) = view.values;
        area.draw_text(&super::plot::number(lo, hi - lo), &style, (x0 - 70, 5)).map_err(in_words)?;
        area.draw_text(&super::plot::number(hi, hi - lo), &style, (x1 + 8, 5)).map_err(in_words)?;
        area.draw_text(shape.value_name(), &style, ((x0 + x1) / 2 - 40, 24)).map_err(in_words)?;
    }
    Ok(())
}

/// A plotting error in words: what failed, with the system's message for an I/O error (the
/// plotting library's own text for its image backend is a `Debug` dump).
pub fn in_words<E: std::error::Error + Send + Sync + 'static>(e: DrawingAreaErrorKind<E>) -> String {
    match e {
        DrawingAreaErrorKind::BackendError(DrawingErrorKind::DrawingError(e)) => backend_in_words(&e),
        DrawingAreaErrorKind::BackendError(DrawingErrorKind::FontError(e)) => {
            format!("the labels' font could not be used ({e})")
        }
        DrawingAreaErrorKind::SharingError => "the image was drawn from two places at once".to_owned(),
        DrawingAreaErrorKind::LayoutError => "the picture's panels do not fit the image".to_owned(),
    }
}

/// An image backend's error in words ([`in_words`]).
pub fn backend_in_words(e: &(dyn std::error::Error + 'static)) -> String {
    match e.downcast_ref::<BitMapBackendError>() {
        Some(BitMapBackendError::IOError(e)) => format!("writing the image failed: {e}"),
        Some(BitMapBackendError::ImageError(e)) => format!("encoding the PNG failed: {e}"),
        Some(BitMapBackendError::GifEncodingError(e)) => format!("encoding the GIF failed: {e}"),
        Some(BitMapBackendError::InvalidBuffer) => "the image buffer does not match the image's size".to_owned(),
        None => e.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{Faces, LatticeElements, LatticeSpec, Motion, Pinned};

    fn lattice(cells: usize) -> Lattice {
        let spec = LatticeSpec {
            cells: [cells, cells, 0],
            spacing: 0.1,
            faces: Faces::Quads,
            springs: true,
            stiffness: 1.0,
            damping: 0.0,
            mass: 1.0,
            pinned: Pinned::Boundary,
            block: None,
            relax: 0,
            relax_each_frame: 0,
            motion: Motion::None,
            motion_frames: 1,
            elements: LatticeElements::None,
            ball: None,
            stretch: [vec![0.0; 3], vec![0.0; 3]],
        };
        Lattice::new(&spec, 3)
    }

    #[test]
    fn a_small_lattice_is_drawn_whole_and_a_large_one_sampled() {
        let small = Shape::of(Some(&lattice(2)), 9, 3);
        assert_eq!(small.nodes, (0..9).collect::<Vec<_>>());
        assert_eq!(small.edges.len(), 12); // 3 rows of 2 and 3 columns of 2
        let large = Shape::of(Some(&lattice(200)), 201 * 201, 3);
        // every 4th node of 201 (51 of them) and the last one is already on the stride
        assert_eq!(large.nodes.len(), 51 * 51);
        assert_eq!(large.nodes.last(), Some(&(201 * 201 - 1)));
        assert_eq!(large.edges.len(), 2 * 51 * 50);
        let dots = Shape::of(None, 10, 2);
        assert!(dots.edges.is_empty() && dots.nodes.len() == 10);
    }

    #[test]
    fn the_view_holds_every_frame_and_the_colours_span_the_scale() {
        let shape = Shape::of(None, 2, 3);
        let a = [[0.0, 0.0, -1.0], [1.0, 0.0, 0.0]];
        let b = [[0.0, 0.0, 2.0], [1.0, 1.0, 0.0]];
        let view = View::of(&shape, [&a[..], &b[..]].into_iter(), &a);
        assert_eq!(view.values, (-1.0, 2.0));
        for p in a.iter().chain(&b) {
            let (u, v) = shape.project(*p);
            assert!(view.lo.0 <= u && u <= view.hi.0 && view.lo.1 <= v && v <= view.hi.1);
        }
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(f64::NAN), RGBColor(68, 1, 84));
    }

    /// The plotting library's errors read as sentences, the system's message kept.
    #[test]
    fn plot_errors_in_words() {
        let full = std::io::Error::from_raw_os_error(28);
        let system = full.to_string();
        let e: DrawingAreaErrorKind<BitMapBackendError> =
            DrawingAreaErrorKind::BackendError(DrawingErrorKind::DrawingError(BitMapBackendError::IOError(full)));
        assert_eq!(in_words(e), format!("writing the image failed: {system}"));
        let e: DrawingAreaErrorKind<BitMapBackendError> =
            DrawingAreaErrorKind::BackendError(DrawingErrorKind::DrawingError(BitMapBackendError::InvalidBuffer));
        assert_eq!(in_words(e), "the image buffer does not match the image's size");
        let layout = || -> DrawingAreaErrorKind<BitMapBackendError> { DrawingAreaErrorKind::LayoutError };
        assert_eq!(in_words(layout()), "the picture's panels do not fit the image");
        assert!(!in_words(layout()).contains("Error"));
    }
}
