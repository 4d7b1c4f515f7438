//! Scenario files: TOML parsing (`sections`: one parser per section), `--set` overrides
//! (`overrides`), and validation that names the field and its line (`source`).

mod overrides;
mod raw;
mod sections;
mod source;

use std::fmt;

pub use overrides::{apply_overrides, locate, parse_with_overrides};
pub use sections::{parse, parse_reading};

/// Reads a file a scenario names (`mesh.file`), by the name as written there, to its text;
/// `Err` says why it cannot. The host tool reads relative to the scenario's folder.
pub type ReadFile<'a> = &'a dyn Fn(&str) -> Result<String, String>;

/// A [`ReadFile`] that reads nothing: scenarios that name no file.
pub fn no_files(name: &str) -> Result<String, String> {
    Err(format!("\"{name}\": files are not read here"))
}

/// A rejected scenario or command line: exit code 2.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScenarioError {
    /// 1-based line in the scenario file, when known.
    pub line: Option<usize>,
    /// The offending field, as a dotted path (`particle[1].mass`), when known.
    pub field: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(line) = self.line {
            write!(f, "line {line}: ")?;
        }
        if let Some(field) = &self.field {
            write!(f, "{field}: ")?;
        }
        f.write_str(&self.message)
    }
}

impl std::error::Error for ScenarioError {}

/// The number formats a scenario can run in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScalarKind {
    /// IEEE single precision.
    F32,
    /// IEEE double precision.
    F64,
    /// Q16.16 fixed point.
    Q16_16,
    /// Q8.24 fixed point.
    Q8_24,
}

impl ScalarKind {
    /// All formats, as named in scenario files.
    pub const ALL: [(&'static str, ScalarKind); 4] =
        [("f32", Self::F32), ("f64", Self::F64), ("q16.16", Self::Q16_16), ("q8.24", Self::Q8_24)];

    /// The scenario-file name.
    pub fn name(self) -> &'static str {
        Self::ALL.iter().find(|(_, k)| *k == self).map_or("?", |(n, _)| n)
    }
}

/// A validated particle.
#[derive(Clone, Debug, PartialEq)]
pub struct ParticleSpec {
    /// Position (D numbers).
    pub position: Vec<f64>,
    /// Velocity (D numbers).
    pub velocity: Vec<f64>,
    /// Mass; `None` when pinned. With `material.density`, the lumped mass of the elements is
    /// added to it (a free particle may then give none: 0).
    pub mass: Option<f64>,
    /// Rest position of the finite elements (D numbers; default: the position).
    pub rest_position: Option<Vec<f64>>,
}

/// A validated `[material]`: the finite elements' model and parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct MaterialSpec {
    /// Constitutive model.
    pub model: motes::Model,
    /// Shear modulus.
    pub mu: f64,
    /// Lame's first parameter.
    pub lambda: f64,
    /// Rayleigh (stiffness-proportional) damping coefficient.
    pub rayleigh: f64,
    /// Density, for lumped masses.
    pub density: Option<f64>,
    /// Lower clamp of the singular values (corotated).
    pub threshold: Option<f64>,
}

/// A validated `[mesh]`: where the mesh's particles and elements came from (they are the
/// first of [`Scenario::particles`] and [`Scenario::elements`]).
#[derive(Clone, Debug, PartialEq)]
pub struct MeshSpec {
    /// The file, as the scenario names it.
    pub file: String,
    /// The file's number of each particle of the mesh (Gmsh node tag, OBJ vertex number).
    pub numbers: Vec<u64>,
    /// How many elements the mesh gave.
    pub elements: usize,
}

/// A validated anchor spring.
#[derive(Clone, Debug, PartialEq)]
pub struct AnchorSpec {
    /// Particle index.
    pub particle: usize,
    /// Anchor point.
    pub at: Vec<f64>,
    /// Stiffness.
    pub stiffness: f64,
    /// Damping.
    pub damping: f64,
}

/// A validated spring.
#[derive(Clone, Debug, PartialEq)]
pub struct SpringSpec {
    /// First particle.
    pub a: usize,
    /// Second particle.
    pub b: usize,
    /// Stiffness.
    pub stiffness: f64,
    /// Rest length.
    pub rest_length: f64,
    /// Isotropic damping.
    pub damping: f64,
    /// Axial damping.
    pub axial_damping: f64,
}

/// Output faces of a lattice.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Faces {
    /// One quad per cell.
    Quads,
    /// Two triangles per cell.
    Triangles,
}

/// Which lattice nodes are pinned.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pinned {
    /// None.
    None,
    /// The boundary.
    Boundary,
    /// Every node (purely prescribed motion).
    All,
    /// The first and last columns of a sheet (`i = 0` and `i = cells[0]`): the seed's handles.
    Sides,
}

impl Pinned {
    /// Whether a node is pinned: one on the `boundary`, or on a sheet's first or last column
    /// (`side`).
    pub fn pins(self, boundary: bool, side: bool) -> bool {
        match self {
            Self::None => false,
            Self::Boundary => boundary,
            Self::All => true,
            Self::Sides => side,
        }
    }
}

/// Prescribed motion of pinned lattice nodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Motion {
    /// They stay.
    None,
    /// The seed's half-cylinder bend: at frame f the sheet is bent by the angle pi f / frames.
    Bend,
    /// The seed's handles pulled apart: the pinned nodes of the first and last columns move
    /// with the velocities `stretch` for `motion_frames` frames, then stop.
    Stretch,
}

/// A validated `[lattice]` section.
#[derive(Clone, Debug, PartialEq)]
pub struct LatticeSpec {
    /// Cells along the lattice's axes (nodes = cells + 1); the third is 0 for a sheet.
    pub cells: [usize; 3],
    /// Grid spacing.
    pub spacing: f64,
    /// Output faces.
    pub faces: Faces,
    /// Generate zero-rest-length springs to the 4 neighbours.
    pub springs: bool,
    /// Their stiffness.
    pub stiffness: f64,
    /// Their relative-velocity damping.
    pub damping: f64,
    /// Mass of each free node.
    pub mass: f64,
    /// Which nodes are pinned.
    pub pinned: Pinned,
    /// The displaced centre block: side (nodes) and offset.
    pub block: Option<(usize, Vec<f64>)>,
    /// Gauss-Seidel relaxation sweeps before the run, block held.
    pub relax: usize,
    /// Sweeps after every frame (quasi-static demos).
    pub relax_each_frame: usize,
    /// Prescribed motion of the pinned nodes.
    pub motion: Motion,
    /// Frames over which the bend completes, or the handles move.
    pub motion_frames: usize,
    /// The velocities of the first and last columns' handles (`motion = "stretch"`).
    pub stretch: [Vec<f64>; 2],
    /// Finite elements on the cells.
    pub elements: LatticeElements,
    /// A tetrahedral block keeps the cells whose corner index lies within this many cells of
    /// the block's centre (the seed's Demo3D ball); `None`: every cell.
    pub ball: Option<f64>,
}

impl LatticeSpec {
    /// Whether the lattice is a block of tetrahedra (otherwise a sheet).
    pub fn is_block(&self) -> bool {
        self.elements == LatticeElements::Tetrahedra
    }

    /// The number of nodes the lattice makes.
    pub fn node_count(&self) -> usize {
        if self.is_block() && self.ball.is_some() {
            crate::mesh::TetBlock::new(self.cells, self.spacing, self.ball).positions.len()
        } else if self.is_block() {
            self.cells.iter().map(|c| c + 1).product()
        } else {
            (self.cells[0] + 1) * (self.cells[1] + 1)
        }
    }
}

/// Finite elements a lattice carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LatticeElements {
    /// None (springs or nothing).
    None,
    /// A sheet's two triangles per cell, in the order of its faces.
    Triangles,
    /// A block's six tetrahedra per cube cell (`cells` has three numbers).
    Tetrahedra,
}

/// A validated scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Name for output files.
    pub name: String,
    /// Number format.
    pub scalar: ScalarKind,
    /// 1, 2 or 3.
    pub dimensions: usize,
    /// A name of the [integrator registry](crate::integrators).
    pub integrator: String,
    /// Sub-step.
    pub dt: f64,
    /// Number of sub-steps.
    pub steps: usize,
    /// Record every n-th sub-step.
    pub output_every: usize,
    /// Particles: a `[mesh]`'s nodes, then the `[[particle]]`s (a lattice's nodes come first,
    /// then these).
    pub particles: Vec<ParticleSpec>,
    /// Anchor springs.
    pub anchors: Vec<AnchorSpec>,
    /// Springs.
    pub springs: Vec<SpringSpec>,
    /// Gravity.
    pub gravity: Option<Vec<f64>>,
    /// Drag coefficient.
    pub drag: Option<f64>,
    /// Lattice generator.
    pub lattice: Option<LatticeSpec>,
    /// Particles to plot (default: the first few).
    pub plot: Option<Vec<usize>>,
    /// The finite elements' material.
    pub material: Option<MaterialSpec>,
    /// Finite elements: D + 1 particle indices each (a `[mesh]`'s, then the `[[element]]`s).
    pub elements: Vec<Vec<usize>>,
    /// The mesh file the first particles and elements were read from.
    pub mesh: Option<MeshSpec>,
    /// Colliders (`[[collider]]`).
    pub colliders: Vec<ColliderSpec>,
    /// Particle-particle collisions (`[collisions]`).
    pub collisions: Option<CollisionsSpec>,
    /// The implicit schemes' solver settings (`[solver]`); `None` fields keep the library's
    /// defaults.
    pub solver: SolverSpec,
}

/// A validated `[solver]`: each field overrides the library's `SolverSettings` default.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolverSpec {
    /// Newton tolerance (`SolverSettings::tolerance`; zero: to the scalar's resolution).
    pub tolerance: Option<f64>,
    /// What a stagnated solve accepts (`SolverSettings::stall_tolerance`).
    pub stall_tolerance: Option<f64>,
    /// CG forcing term (`SolverSettings::cg_tolerance`).
    pub cg_tolerance: Option<f64>,
    /// Newton iteration cap.
    pub newton_iterations: Option<u32>,
    /// CG iteration cap per Newton iteration.
    pub cg_iterations: Option<u32>,
}

/// A collider's shape.
#[derive(Clone, Debug, PartialEq)]
pub enum ShapeSpec {
    /// The half-space on the normal's side of the plane through `point`.
    Plane {
        /// A point of the plane.
        point: Vec<f64>,
        /// Its outward normal (any length but zero).
        normal: Vec<f64>,
    },
    /// A sphere (circle in 2D).
    Sphere {
        /// Centre.
        centre: Vec<f64>,
        /// Radius.
        radius: f64,
        /// Particles are kept inside (a container) or outside (an obstacle).
        inside: bool,
    },
    /// An axis-aligned box.
    Box {
        /// Minimum corner.
        min: Vec<f64>,
        /// Maximum corner.
        max: Vec<f64>,
        /// Particles are kept inside (a container) or outside (an obstacle).
        inside: bool,
    },
}

/// How a collider acts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ContactMethod {
    /// Moved back to the surface after each step, with restitution and friction.
    Projection {
        /// Restitution `e` in [0, 1].
        restitution: f64,
        /// Friction coefficient `mu`.
        friction: f64,
    },
    /// A penalty spring to the surface.
    Penalty {
        /// Stiffness `k`.
        stiffness: f64,
        /// Damping along the normal.
        damping: f64,
    },
}

/// A validated `[[collider]]`.
#[derive(Clone, Debug, PartialEq)]
pub struct ColliderSpec {
    /// Shape and where it is.
    pub shape: ShapeSpec,
    /// Contact method.
    pub method: ContactMethod,
    /// Only these particles collide (`None`: all).
    pub particles: Option<Vec<usize>>,
}

/// A validated `[collisions]`: particles of one radius colliding with each other.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CollisionsSpec {
    /// Particle radius.
    pub radius: f64,
    /// Restitution `e` in [0, 1].
    pub restitution: f64,
    /// Friction coefficient `mu`.
    pub friction: f64,
    /// Passes over the pairs per step.
    pub passes: u32,
}
