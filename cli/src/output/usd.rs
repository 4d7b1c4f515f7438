//! USD ASCII (`.usda`) output, streamed: each frame's `points` sample is written as it comes;
//! the per-frame extents (28 bytes a frame) are kept and written at the end, and the end time
//! code is filled in when the run's last frame is known.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::OutputError;
use super::file::AtomicFile;
use crate::lattice::Lattice;
use crate::mesh::boundary;
use crate::scenario::Scenario;

/// The width of every point of a `Points` prim (scene units).
pub const POINT_WIDTH: f32 = 0.05;

/// Room left after `endTimeCode = ` for the number, filled in by [`UsdWriter::finish`].
const END_FIELD: usize = 20;

/// Appends `items` separated by `, `.
fn list<T: std::fmt::Display>(s: &mut String, items: impl Iterator<Item = T>) {
    for (i, x) in items.enumerate() {
        let _ = if i == 0 { write!(s, "{x}") } else { write!(s, ", {x}") };
    }
}

/// What a `Mesh` prim shows.
struct Surface {
    /// `MeshSurface` (a sheet's faces, 2D elements) or `MeshBoundarySurface` (the boundary of
    /// tetrahedra), as the seed repository names them.
    prim: &'static str,
    faces: Vec<Vec<usize>>,
    /// Points written per frame: a lattice's nodes, or every particle when `[[element]]`s
    /// may use any of them.
    points: usize,
}

/// The scenario's surface: a lattice's faces, and the `[[element]]`s' triangles (2D) or their
/// boundary triangles (3D); `None` (a `Points` prim) when it has neither.
fn surface(scenario: &Scenario, lattice: Option<&Lattice>, particles: usize) -> Option<Surface> {
    let mut faces = lattice.map(|l| l.faces.clone()).unwrap_or_default();
    let tetrahedra =
        scenario.dimensions == 3 && (!scenario.elements.is_empty() || lattice.is_some_and(|l| l.sheet.is_none()));
    let prim = if tetrahedra { "MeshBoundarySurface" } else { "MeshSurface" };
    if scenario.elements.is_empty() {
        return lattice.map(|l| Surface { prim, faces, points: l.particles.len() });
    }
    if scenario.dimensions == 2 {
        faces.extend(scenario.elements.iter().cloned());
    } else {
        // the scenario's checks rejected a face shared by more than two tetrahedra
        faces.extend(boundary(&scenario.elements).unwrap_or_default().iter().map(|f| f.to_vec()));
    }
    Some(Surface { prim, faces, points: particles })
}

/// A USD file being written: a `Mesh` with the lattice's faces, or `Points`.
pub struct UsdWriter {
    file: AtomicFile,
    /// Where the end time code goes.
    end_offset: u64,
    /// Points written per frame (a lattice's nodes, or every particle).
    count: usize,
    /// Half the point width for `Points` (the extent includes it), 0 for a mesh.
    radius: f32,
    extents: Vec<(usize, [f32; 3], [f32; 3])>,
    text: String,
}

impl UsdWriter {
    /// Creates the file (under a temporary name) and writes its header and topology.
    ///
    /// # Errors
    ///
    /// [`OutputError::Io`].
    pub fn create(
        path: &Path,
        scenario: &Scenario,
        lattice: Option<&Lattice>,
        particles: usize,
    ) -> Result<Self, OutputError> {
        let mut file = AtomicFile::create(path)?;
        let fps = 1.0 / (scenario.dt * scenario.output_every as f64);
        let mesh = surface(scenario, lattice, particles);
        let prim = match &mesh {
            Some(m) => m.prim,
            None => "Particles",
        };
        // 2D scenarios lie in the x-y plane with gravity along -y: y is up there.
        let up = if scenario.dimensions == 2 { "Y" } else { "Z" };
        let head = format!("#usda 1.0\n(\n    defaultPrim = \"{prim}\"\n    startTimeCode = 0\n    endTimeCode = ");
        file.write(head.as_bytes())?;
        let end_offset = head.len() as u64;
        let mut s = " ".repeat(END_FIELD);
        let _ = write!(s, "\n    timeCodesPerSecond = {fps}\n    metersPerUnit = 1\n    upAxis = \"{up}\"\n)\n\n");
        let (count, radius) = match mesh {
            Some(m) => {
                let _ = writeln!(s, "def Mesh \"{prim}\"\n{{");
                s.push_str("    int[] faceVertexCounts = [");
                list(&mut s, m.faces.iter().map(Vec::len));
                s.push_str("]\n    int[] faceVertexIndices = [");
                list(&mut s, m.faces.iter().flatten().copied());
                s.push_str("]\n");
                let _ = writeln!(s, "    uniform token subdivisionScheme = \"none\"");
                (m.points, 0.0)
            }
            None => {
                let _ = writeln!(s, "def Points \"{prim}\"\n{{");
                s.push_str("    float[] widths = [");
                list(&mut s, (0..particles).map(|_| POINT_WIDTH));
                s.push_str("]\n");
                (particles, POINT_WIDTH / 2.0)
            }
        };
        let _ = writeln!(s, "    point3f[] points.timeSamples = {{");
        file.write(s.as_bytes())?;
        Ok(Self { file, end_offset, count, radius, extents: Vec::new(), text: String::new() })
    }

    /// Checks that every point of frame `index` fits USD's 32-bit floats.
    ///
    /// # Errors
    ///
    /// [`OutputError::Unrepresentable`] for the first point that does not.
    pub fn representable(&self, index: usize, positions: &[[f64; 3]]) -> Result<(), OutputError> {
        for (particle, p) in positions.iter().take(self.count).enumerate() {
            if let Some(&value) = p.iter().find(|c| !(**c as f32).is_finite()) {
                let path = self.file.path().to_owned();
                return Err(OutputError::Unrepresentable { path, frame: index, particle, value });
            }
        }
        Ok(())
    }

    /// Writes frame `index`'s points (checked with [`representable`](Self::representable)).
    ///
    /// # Errors
    ///
    /// [`OutputError::Io`].
    pub fn frame(&mut self, index: usize, positions: &[[f64; 3]]) -> Result<(), OutputError> {
        let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        let _ = write!(self.text, "        {index}: [");
        for (i, p) in positions.iter().take(self.count).enumerate() {
            let q = p.map(|c| c as f32);
            for k in 0..3 {
                lo[k] = lo[k].min(q[k] - self.radius);
                hi[k] = hi[k].max(q[k] + self.radius);
            }
            let sep = if i == 0 { "" } else { ", " };
            let _ = write!(self.text, "{sep}({}, {}, {})", q[0], q[1], q[2]);
        }
        self.text.push_str("],\n");
        self.file.write(self.text.as_bytes())?;
        self.text.clear();
        if positions.is_empty() {
            (lo, hi) = ([0.0; 3], [0.0; 3]);
        }
        self.extents.push((index, lo, hi));
        Ok(())
    }

    /// Writes the extents, fills in the end time code (the last frame written) and renames the
    /// file into place.
    ///
    /// # Errors
    ///
    /// [`OutputError::Io`].
    pub fn finish(mut self) -> Result<PathBuf, OutputError> {
        let mut s = String::from("    }\n    float3[] extent.timeSamples = {\n");
        for (index, lo, hi) in &self.extents {
            let _ =
                writeln!(s, "        {index}: [({}, {}, {}), ({}, {}, {})],", lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]);
        }
        s.push_str("    }\n}\n");
        self.file.write(s.as_bytes())?;
        let end = self.extents.last().map_or(0, |e| e.0).to_string();
        self.file.patch(self.end_offset, end.as_bytes())?;
        self.file.commit()
    }
}
