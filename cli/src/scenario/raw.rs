//! The scenario file as TOML gives it: every value with its span, unknown fields refused.

use serde::Deserialize;
use toml::Spanned;

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub(super) struct RawScenario {
    pub(super) simulation: Spanned<RawSimulation>,
    #[serde(default)]
    pub(super) particle: Vec<Spanned<RawParticle>>,
    #[serde(default)]
    pub(super) anchor: Vec<Spanned<RawAnchor>>,
    #[serde(default)]
    pub(super) spring: Vec<Spanned<RawSpring>>,
    pub(super) gravity: Option<Spanned<RawGravity>>,
    pub(super) drag: Option<Spanned<RawDrag>>,
    pub(super) lattice: Option<Spanned<RawLattice>>,
    pub(super) plot: Option<Spanned<RawPlot>>,
    pub(super) material: Option<Spanned<RawMaterial>>,
    #[serde(default)]
    pub(super) element: Vec<Spanned<RawElement>>,
    pub(super) mesh: Option<Spanned<RawMesh>>,
    #[serde(default)]
    pub(super) collider: Vec<Spanned<RawCollider>>,
    pub(super) collisions: Option<Spanned<RawCollisions>>,
    pub(super) solver: Option<Spanned<RawSolver>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSolver {
    pub(super) tolerance: Option<Spanned<f64>>,
    pub(super) stall_tolerance: Option<Spanned<f64>>,
    pub(super) cg_tolerance: Option<Spanned<f64>>,
    pub(super) newton_iterations: Option<Spanned<i64>>,
    pub(super) cg_iterations: Option<Spanned<i64>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub(super) struct RawCollider {
    pub(super) shape: Spanned<String>,
    pub(super) point: Spanned<Vec<f64>>,
    pub(super) normal: Option<Spanned<Vec<f64>>>,
    pub(super) radius: Option<Spanned<f64>>,
    pub(super) max: Option<Spanned<Vec<f64>>>,
    pub(super) inside: Option<Spanned<bool>>,
    pub(super) method: Option<Spanned<String>>,
    pub(super) restitution: Option<Spanned<f64>>,
    pub(super) friction: Option<Spanned<f64>>,
    pub(super) stiffness: Option<Spanned<f64>>,
    pub(super) damping: Option<Spanned<f64>>,
    pub(super) particles: Option<Spanned<Vec<i64>>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub(super) struct RawCollisions {
    pub(super) radius: Spanned<f64>,
    pub(super) restitution: Option<Spanned<f64>>,
    pub(super) friction: Option<Spanned<f64>>,
    pub(super) passes: Option<Spanned<i64>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub(super) struct RawMesh {
    pub(super) file: Spanned<String>,
    pub(super) mass: Option<Spanned<f64>>,
    pub(super) velocity: Option<Spanned<Vec<f64>>>,
    pub(super) pinned: Option<Spanned<Vec<i64>>>,
    pub(super) pinned_groups: Option<Spanned<Vec<String>>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub(super) struct RawMaterial {
    pub(super) model: Spanned<String>,
    pub(super) mu: Spanned<f64>,
    pub(super) lambda: Spanned<f64>,
    pub(super) rayleigh: Option<Spanned<f64>>,
    pub(super) density: Option<Spanned<f64>>,
    pub(super) threshold: Option<Spanned<f64>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub(super) struct RawElement {
    pub(super) nodes: Spanned<Vec<i64>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSimulation {
    pub(super) scalar: Spanned<String>,
    pub(super) dimensions: Spanned<i64>,
    pub(super) integrator: Spanned<String>,
    pub(super) dt: Spanned<f64>,
    pub(super) steps: Spanned<i64>,
    pub(super) output_every: Option<Spanned<i64>>,
    pub(super) name: Option<Spanned<String>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub(super) struct RawParticle {
    pub(super) position: Spanned<Vec<f64>>,
    pub(super) rest_position: Option<Spanned<Vec<f64>>>,
    pub(super) velocity: Option<Spanned<Vec<f64>>>,
    pub(super) mass: Option<Spanned<f64>>,
    pub(super) pinned: Option<Spanned<bool>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub(super) struct RawAnchor {
    pub(super) particle: Spanned<i64>,
    pub(super) at: Spanned<Vec<f64>>,
    pub(super) stiffness: Spanned<f64>,
    pub(super) damping: Option<Spanned<f64>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSpring {
    pub(super) a: Spanned<i64>,
    pub(super) b: Spanned<i64>,
    pub(super) stiffness: Spanned<f64>,
    pub(super) rest_length: Option<Spanned<f64>>,
    pub(super) damping: Option<Spanned<f64>>,
    pub(super) axial_damping: Option<Spanned<f64>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub(super) struct RawGravity {
    pub(super) acceleration: Spanned<Vec<f64>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub(super) struct RawDrag {
    pub(super) coefficient: Spanned<f64>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub(super) struct RawBlock {
    pub(super) size: Option<Spanned<i64>>,
    pub(super) offset: Spanned<Vec<f64>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub(super) struct RawLattice {
    pub(super) cells: Spanned<Vec<i64>>,
    pub(super) spacing: Spanned<f64>,
    pub(super) faces: Option<Spanned<String>>,
    pub(super) springs: Option<Spanned<bool>>,
    pub(super) stiffness: Option<Spanned<f64>>,
    pub(super) damping: Option<Spanned<f64>>,
    pub(super) mass: Option<Spanned<f64>>,
    pub(super) pinned: Option<Spanned<String>>,
    pub(super) block: Option<Spanned<RawBlock>>,
    pub(super) relax: Option<Spanned<i64>>,
    pub(super) relax_each_frame: Option<Spanned<i64>>,
    pub(super) motion: Option<Spanned<String>>,
    pub(super) motion_frames: Option<Spanned<i64>>,
    pub(super) elements: Option<Spanned<String>>,
    pub(super) ball: Option<Spanned<f64>>,
    pub(super) stretch: Option<Spanned<Vec<Vec<f64>>>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub(super) struct RawPlot {
    pub(super) particles: Option<Spanned<Vec<i64>>>,
}
