//! From a scenario to a system: the scenario's particles, springs and uniform forces in the
//! run's scalar, built with the library's constructors, every rejection named by field.

use fixed::types::{I8F24, I16F16};
use motes::{
    AnchorSpring, ConfigError, DampingProfile, Derivative, Drag, DynSystem, FiniteElements, Force, Gravity,
    GridSprings, JacobianProduct, Material, Model, Particle, Scalar, Simplex, Spring, State, StepError, StiffnessCache,
    ZeroLengthSpring,
};

use crate::contact::{Penalties, penalties};
use crate::lattice::Lattice;
use crate::scenario::{ParticleSpec, ScalarKind, Scenario, ScenarioError};

/// The force set of a general scenario: a spring list, anchor springs, gravity, drag, finite
/// elements and penalty colliders.
pub type Forces<S, const D: usize> =
    (Springs<S>, Vec<AnchorSpring<S, D>>, Gravity<S, D>, Drag<S>, Elements<S, D>, Penalties<S, D>);

/// A scenario's finite elements, each with its [`StiffnessCache`] slot.
pub type Elements<S, const D: usize> = FiniteElements<S, D, Vec<Simplex<S, D>>, Vec<StiffnessCache<S, D>>>;

/// A scenario's spring list, in the library's compact [`ZeroLengthSpring`]s when every spring
/// has zero rest length and no axial damping (the same values, bit for bit, in half the memory
/// and fewer instructions), otherwise as [`Spring`]s. One force type for both, so that the
/// step loops are compiled once.
#[derive(Clone, Debug)]
pub enum Springs<S> {
    /// Some spring has a rest length or axial damping.
    General(Vec<Spring<S>>),
    /// Every spring is a zero-rest-length spring with isotropic damping.
    ZeroLength(Vec<ZeroLengthSpring<S>>),
}

impl<S: Scalar> Springs<S> {
    /// The compact list when there are springs, every one allows it and its indices fit `u32`.
    fn new(springs: Vec<Spring<S>>) -> Self {
        if springs.is_empty() {
            return Self::General(springs);
        }
        let compact = |s: &Spring<S>| {
            let (a, b) = s.particles();
            if s.rest_length() != S::ZERO || s.axial_damping() != S::ZERO {
                return None;
            }
            ZeroLengthSpring::new(a.try_into().ok()?, b.try_into().ok()?, s.stiffness())
                .ok()?
                .with_damping(s.damping())
                .ok()
        };
        match springs.iter().map(compact).collect::<Option<Vec<_>>>() {
            Some(list) => Self::ZeroLength(list),
            None => Self::General(springs),
        }
    }

    /// What `--verbose` calls the list.
    pub fn kernel_name(&self) -> &'static str {
        match self {
            Self::General(_) => KERNEL_LIST,
            Self::ZeroLength(_) => KERNEL_ZERO_LENGTH,
        }
    }
}

/// [`Springs::kernel_name`] of a list of general springs.
pub const KERNEL_LIST: &str = "spring list";
/// What `--verbose` calls a scenario with finite elements.
pub const KERNEL_ELEMENTS: &str = "finite elements (FiniteElements, element by element; springs as a list)";
/// [`Springs::kernel_name`] of a list of zero-rest-length springs.
pub const KERNEL_ZERO_LENGTH: &str = "spring list (ZeroLengthSpring: zero rest length, 16 bytes a spring in f32)";

impl<S: Scalar, const D: usize> Force<S, D> for Springs<S> {
    fn validate(&self, particles: usize) -> Result<(), ConfigError> {
        match self {
            Self::General(l) => Force::<S, D>::validate(l, particles),
            Self::ZeroLength(l) => Force::<S, D>::validate(l, particles),
        }
    }
    fn accumulate(&self, state: &State<'_, S, D>, force: &mut [[S; D]]) -> Result<(), StepError> {
        match self {
            Self::General(l) => l.accumulate(state, force),
            Self::ZeroLength(l) => l.accumulate(state, force),
        }
    }
    fn potential_energy(&self, state: &State<'_, S, D>) -> Result<S, StepError> {
        match self {
            Self::General(l) => l.potential_energy(state),
            Self::ZeroLength(l) => l.potential_energy(state),
        }
    }
    fn jacobian_product(&self, state: &State<'_, S, D>, product: JacobianProduct<'_, S, D>) -> Result<(), StepError> {
        match self {
            Self::General(l) => l.jacobian_product(state, product),
            Self::ZeroLength(l) => l.jacobian_product(state, product),
        }
    }
    fn row_bounds(&self, state: &State<'_, S, D>, derivative: Derivative, rows: &mut [S]) -> Result<(), StepError> {
        match self {
            Self::General(l) => l.row_bounds(state, derivative, rows),
            Self::ZeroLength(l) => l.row_bounds(state, derivative, rows),
        }
    }
    fn damping_profile(&self) -> Option<DampingProfile> {
        match self {
            Self::General(l) => Force::<S, D>::damping_profile(l),
            Self::ZeroLength(l) => Force::<S, D>::damping_profile(l),
        }
    }
}

pub(crate) fn config(field: impl Into<String>, message: impl Into<String>) -> ScenarioError {
    ScenarioError { line: None, field: Some(field.into()), message: message.into() }
}

/// `value` in `S`, or an error naming the field.
pub(crate) fn scalar<S: Scalar>(value: f64, field: &str) -> Result<S, ScenarioError> {
    S::from_f64(value).ok_or_else(|| config(field, format!("{} cannot be represented in {}", shown(value), S::NAME)))
}

/// A value as people write it: `1e30`, not thirty-one digits.
fn shown(value: f64) -> String {
    if value != 0.0 && !(1e-6..1e9).contains(&value.abs()) { format!("{value:e}") } else { format!("{value}") }
}

pub(crate) fn vector<S: Scalar, const D: usize>(values: &[f64], field: &str) -> Result<[S; D], ScenarioError> {
    let mut out = [S::ZERO; D];
    for (o, v) in out.iter_mut().zip(values) {
        *o = scalar(*v, field)?;
    }
    Ok(out)
}

pub(crate) fn library(field: &str, e: ConfigError) -> ScenarioError {
    config(field, e.to_string())
}

/// All particles: the lattice's nodes, then the explicit ones.
pub fn all_particles(scenario: &Scenario) -> (Vec<ParticleSpec>, Option<Lattice>) {
    let lattice = scenario.lattice.as_ref().map(|l| Lattice::new(l, scenario.dimensions));
    let mut particles = lattice.as_ref().map(|l| l.particles.clone()).unwrap_or_default();
    particles.extend(scenario.particles.iter().cloned());
    (particles, lattice)
}

/// A built system and its lattice.
pub type Built<S, const D: usize> = (DynSystem<S, Forces<S, D>, D>, Option<Lattice>);

/// Particles in `S`, the lattice, and the specifications the particles were made from.
type Made<S, const D: usize> = (Vec<Particle<S, D>>, Option<Lattice>, Vec<ParticleSpec>);

/// The scenario's particles in `S` (the lattice's nodes first, after its initial relaxation),
/// the lattice, and the particles' specifications they were made from.
fn particles<S: Scalar, const D: usize>(scenario: &Scenario) -> Result<Made<S, D>, ScenarioError> {
    let (mut specs, lattice) = all_particles(scenario);
    if let (Some(l), Some(spec)) = (&lattice, &scenario.lattice)
        && spec.relax > 0
    {
        {
            let mut positions: Vec<Vec<f64>> = specs.iter().map(|p| p.position.clone()).collect();
            let free: Vec<bool> = (0..specs.len()).map(|i| i < l.block.len() && specs[i].mass.is_some()).collect();
            l.relax(&mut positions, &free, &l.block, spec.relax);
            for (p, x) in specs.iter_mut().zip(positions) {
                p.position = x;
            }
        }
    }
    let name = |i: usize, f: &str| particle_field(scenario, lattice.as_ref(), i, f);
    let lumped = lumped_masses::<D>(scenario, &specs, lattice.as_ref())?;
    let mut particles = Vec::with_capacity(specs.len());
    for (i, p) in specs.iter().enumerate() {
        let x = vector::<S, D>(&p.position, &name(i, "position"))?;
        let v = vector::<S, D>(&p.velocity, &name(i, "velocity"))?;
        let particle = match p.mass {
            Some(m) => {
                let m = m + lumped.get(i).copied().unwrap_or(0.0);
                if m <= 0.0 {
                    return Err(config(name(i, "mass"), "missing: the particle is in no element, so it needs a mass"));
                }
                Particle::free(x, v, scalar(m, &name(i, "mass"))?)
            }
            None => Particle::pinned(x, v),
        };
        particles.push(particle.map_err(|e| library(&name(i, "mass"), e))?);
    }
    Ok((particles, lattice, specs))
}

/// Every element of the scenario: the lattice's (when `lattice.elements`), then the
/// `[[element]]`s, each with the name of its field in errors.
fn element_nodes(scenario: &Scenario, lattice: Option<&Lattice>) -> Vec<(Vec<usize>, String)> {
    let mut out = Vec::new();
    if let Some(l) = lattice {
        let shape = if l.sheet.is_some() { "triangle" } else { "tetrahedron" };
        out.extend(l.elements.iter().enumerate().map(|(i, e)| (e.clone(), format!("lattice.elements ({shape} {i})"))));
    }
    let from_mesh = scenario.mesh.as_ref().map_or(0, |m| m.elements);
    out.extend(scenario.elements.iter().enumerate().map(|(i, e)| {
        let field = match &scenario.mesh {
            Some(m) if i < from_mesh => format!("mesh.file ({} element {i})", m.file),
            _ => format!("element[{}].nodes", i - from_mesh),
        };
        (e.clone(), field)
    }));
    out
}

/// The rest positions of the particles in `S`: `rest_position`, else the position.
fn rest_positions<S: Scalar, const D: usize>(
    scenario: &Scenario,
    specs: &[ParticleSpec],
    lattice: Option<&Lattice>,
) -> Result<Vec<[S; D]>, ScenarioError> {
    specs
        .iter()
        .enumerate()
        .map(|(i, p)| {
            vector::<S, D>(
                p.rest_position.as_ref().unwrap_or(&p.position),
                &particle_field(scenario, lattice, i, "rest_position"),
            )
        })
        .collect()
}

/// The elements in `S`, each rest shape checked and named.
fn simplices<S: Scalar, const D: usize>(
    scenario: &Scenario,
    specs: &[ParticleSpec],
    lattice: Option<&Lattice>,
) -> Result<Vec<Simplex<S, D>>, ScenarioError> {
    let rest = rest_positions::<S, D>(scenario, specs, lattice)?;
    let mut out = Vec::new();
    for (nodes, field) in element_nodes(scenario, lattice) {
        let ids: Vec<u32> = nodes.iter().map(|&n| u32::try_from(n).unwrap_or(u32::MAX)).collect();
        let element = Simplex::new(&ids, &rest).map_err(|e| match e {
            ConfigError::InvalidElement { .. } => config(
                &field,
                format!("the element {nodes:?} is degenerate or inverted at rest (its nodes must run counter-clockwise in 2D, with positive volume in 3D)"),
            ),
            other => library(&field, other),
        })?;
        out.push(element);
    }
    Ok(out)
}

/// Each particle's share of the elements' mass, `density W / (D + 1)` summed in `f64` (all
/// zero without a density).
fn lumped_masses<const D: usize>(
    scenario: &Scenario,
    specs: &[ParticleSpec],
    lattice: Option<&Lattice>,
) -> Result<Vec<f64>, ScenarioError> {
    let mut masses = vec![0.0; specs.len()];
    let Some(density) = scenario.material.as_ref().and_then(|m| m.density) else { return Ok(masses) };
    for element in simplices::<f64, D>(scenario, specs, lattice)? {
        for &n in element.nodes() {
            if let Some(m) = usize::try_from(n).ok().and_then(|n| masses.get_mut(n)) {
                *m += density * element.volume() / (D + 1) as f64;
            }
        }
    }
    Ok(masses)
}

/// The scenario's finite elements in `S` (none without a `[material]`) on the particles
/// `specs`.
fn finite_elements<S: Scalar, const D: usize>(
    scenario: &Scenario,
    specs: &[ParticleSpec],
    lattice: Option<&Lattice>,
) -> Result<Elements<S, D>, ScenarioError> {
    let empty = || Material::new(Model::Linear, S::ZERO, S::ZERO).map_err(|e| library("material", e));
    let Some(spec) = &scenario.material else {
        return FiniteElements::new(empty()?, Vec::new())
            .map(|f| f.with_cache(Vec::new()))
            .map_err(|e| library("material", e));
    };
    let elements = simplices::<S, D>(scenario, specs, lattice)?;
    let value = |v: f64, field: &str| scalar::<S>(v, field);
    let rayleigh = value(spec.rayleigh, "material.rayleigh")?;
    let mut material =
        Material::new(spec.model, value(spec.mu, "material.mu")?, value(spec.lambda, "material.lambda")?)
            .and_then(|m| m.with_rayleigh(rayleigh))
            .map_err(|e| library("material", e))?;
    if let Some(t) = spec.threshold {
        material =
            material.with_threshold(value(t, "material.threshold")?).map_err(|e| library("material.threshold", e))?;
    }
    let cache = vec![StiffnessCache::new(); elements.len()];
    FiniteElements::new(material, elements).map(|f| f.with_cache(cache)).map_err(|e| library("material", e))
}

/// The name of particle `i`'s field `f` in errors: a lattice node, a mesh node or an explicit
/// particle.
fn particle_field(scenario: &Scenario, lattice: Option<&Lattice>, i: usize, f: &str) -> String {
    let offset = lattice.map_or(0, |l| l.particles.len());
    let Some(j) = i.checked_sub(offset) else { return format!("lattice node {i} {f}") };
    match &scenario.mesh {
        Some(m) if j < m.numbers.len() => format!("mesh.file ({} node {}) {f}", m.file, m.numbers[j]),
        Some(m) => format!("particle[{}].{f}", j - m.numbers.len()),
        None => format!("particle[{j}].{f}"),
    }
}

/// Builds the system in `S` (after the lattice's initial relaxation).
///
/// # Errors
///
/// A [`ScenarioError`] when a value does not fit the scalar or the library rejects the
/// configuration.
pub fn build<S: Scalar, const D: usize>(scenario: &Scenario) -> Result<Built<S, D>, ScenarioError> {
    let (particles, lattice, specs) = particles::<S, D>(scenario)?;
    let mut springs = Vec::new();
    let lattice_springs = lattice.as_ref().map(|l| l.springs.clone()).unwrap_or_default();
    for (i, s) in lattice_springs.iter().chain(&scenario.springs).enumerate() {
        let field = if i < lattice_springs.len() {
            "lattice".to_owned()
        } else {
            format!("spring[{}]", i - lattice_springs.len())
        };
        let value = |v: f64, what: &str| scalar::<S>(v, &format!("{field}.{what}"));
        let (rest, damping, axial) = (
            value(s.rest_length, "rest_length")?,
            value(s.damping, "damping")?,
            value(s.axial_damping, "axial_damping")?,
        );
        let spring = Spring::new(s.a, s.b, value(s.stiffness, "stiffness")?)
            .and_then(|x| x.with_rest_length(rest))
            .and_then(|x| x.with_damping(damping))
            .and_then(|x| x.with_axial_damping(axial))
            .map_err(|e| library(&field, e))?;
        springs.push(spring);
    }
    let mut anchors = Vec::new();
    for (i, a) in scenario.anchors.iter().enumerate() {
        let f = |n: &str| format!("anchor[{i}].{n}");
        let anchor = AnchorSpring::new(
            a.particle,
            vector(&a.at, &f("at"))?,
            scalar(a.stiffness, &f("stiffness"))?,
            scalar(a.damping, &f("damping"))?,
        )
        .map_err(|e| library(&f("stiffness"), e))?;
        anchors.push(anchor);
    }
    let (gravity, drag) = uniform::<S, D>(scenario)?;
    let elements = finite_elements::<S, D>(scenario, &specs, lattice.as_ref())?;
    let forces = (Springs::new(springs), anchors, gravity, drag, elements, penalties::<S, D>(scenario)?);
    let system = new_system(scenario, &particles, forces, lattice.as_ref())?;
    Ok((system, lattice))
}

/// The forces of a lattice whose springs are all the scenario has: the library's lattice of
/// zero-rest-length springs to the 4 neighbours, then gravity and drag.
pub type GridForces<S, const D: usize> = (GridSprings<S>, Gravity<S, D>, Drag<S>);

/// A system built on the lattice's kernel, and its lattice.
pub type BuiltGrid<S, const D: usize> = (DynSystem<S, GridForces<S, D>, D>, Option<Lattice>);

/// The scenario's system on the lattice's own kernel ([`GridSprings`], whose Euler steps fuse
/// the force with the update), when the lattice's springs are all the springs: no `[[spring]]`,
/// no `[[anchor]]` and no penalty `[[collider]]`. The same physics as [`build`]'s spring list; the sums run in another
/// order, so floating-point results agree to rounding (in fixed point, to the rounding of the
/// products). `None` for any other scenario.
///
/// # Errors
///
/// A [`ScenarioError`] when a value does not fit the scalar or the library rejects the
/// configuration.
pub fn build_grid<S: Scalar, const D: usize>(scenario: &Scenario) -> Result<Option<BuiltGrid<S, D>>, ScenarioError> {
    let Some(spec) = scenario.lattice.as_ref() else { return Ok(None) };
    let penalty = scenario.colliders.iter().any(|c| matches!(c.method, crate::scenario::ContactMethod::Penalty { .. }));
    if !spec.springs
        || !scenario.springs.is_empty()
        || !scenario.anchors.is_empty()
        || scenario.material.is_some()
        || penalty
    {
        return Ok(None);
    }
    let (particles, lattice, _) = particles::<S, D>(scenario)?;
    let (rows, cols) = (spec.cells[0] + 1, spec.cells[1] + 1);
    let k = scalar::<S>(spec.stiffness, "lattice.stiffness")?;
    let b = scalar::<S>(spec.damping, "lattice.damping")?;
    let grid =
        GridSprings::new(rows, cols, k).and_then(|g| g.with_damping(b)).map_err(|e| library("lattice.stiffness", e))?;
    let (gravity, drag) = uniform::<S, D>(scenario)?;
    let system = new_system(scenario, &particles, (grid, gravity, drag), lattice.as_ref())?;
    Ok(Some((system, lattice)))
}

/// The scenario's gravity and drag (zero when absent).
fn uniform<S: Scalar, const D: usize>(scenario: &Scenario) -> Result<(Gravity<S, D>, Drag<S>), ScenarioError> {
    let g = match &scenario.gravity {
        Some(g) => vector(g, "gravity.acceleration")?,
        None => [S::ZERO; D],
    };
    let gravity = Gravity::new(g).map_err(|e| library("gravity.acceleration", e))?;
    let drag = Drag::new(scalar(scenario.drag.unwrap_or(0.0), "drag.coefficient")?)
        .map_err(|e| library("drag.coefficient", e))?;
    Ok((gravity, drag))
}

/// The system of `particles` and `forces`, its errors named by field.
fn new_system<S: Scalar, F: Force<S, D>, const D: usize>(
    scenario: &Scenario,
    particles: &[Particle<S, D>],
    forces: F,
    lattice: Option<&Lattice>,
) -> Result<DynSystem<S, F, D>, ScenarioError> {
    DynSystem::new(particles, forces).map_err(|e| match e {
        ConfigError::Overflow { index: Some(i), .. } => {
            config(particle_field(scenario, lattice, i, "mass"), e.to_string())
        }
        other => config("scenario", other.to_string()),
    })
}

/// The run's `dt` in `S`: representable and not rounded to zero.
///
/// # Errors
///
/// A [`ScenarioError`] naming `simulation.dt`.
pub fn time_step<S: Scalar>(scenario: &Scenario) -> Result<S, ScenarioError> {
    let dt = scalar::<S>(scenario.dt, "simulation.dt")?;
    if dt <= S::ZERO {
        return Err(config("simulation.dt", format!("{} rounds to zero in {}", scenario.dt, S::NAME)));
    }
    Ok(dt)
}

/// Something done in the scalar and dimension a scenario runs in.
pub trait InScalar {
    /// What it gives.
    type Output;
    /// Does it in `S` and `D` dimensions.
    fn run<S: Scalar, const D: usize>(self, scenario: &Scenario) -> Self::Output;
}

/// Runs `task` in `scalar` (the scenario's own, or another for `compare`) and the scenario's
/// dimension.
pub fn in_scalar<T: InScalar>(scenario: &Scenario, scalar: ScalarKind, task: T) -> T::Output {
    fn dims<S: Scalar, T: InScalar>(scenario: &Scenario, task: T) -> T::Output {
        match scenario.dimensions {
            1 => task.run::<S, 1>(scenario),
            2 => task.run::<S, 2>(scenario),
            _ => task.run::<S, 3>(scenario),
        }
    }
    match scalar {
        ScalarKind::F32 => dims::<f32, T>(scenario, task),
        ScalarKind::F64 => dims::<f64, T>(scenario, task),
        ScalarKind::Q16_16 => dims::<I16F16, T>(scenario, task),
        ScalarKind::Q8_24 => dims::<I8F24, T>(scenario, task),
    }
}

/// Builds the scenario's system (in its own scalar and dimension) without running it: every
/// check a run does before its first step. Gives the number of particles.
///
/// # Errors
///
/// A [`ScenarioError`] when a value does not fit the scalar or the library rejects the
/// configuration.
pub fn check(scenario: &Scenario) -> Result<usize, ScenarioError> {
    struct Check;
    impl InScalar for Check {
        type Output = Result<usize, ScenarioError>;
        fn run<S: Scalar, const D: usize>(self, scenario: &Scenario) -> Self::Output {
            time_step::<S>(scenario)?;
            let len = build::<S, D>(scenario)?.0.len();
            crate::contact::contacts::<S, D>(scenario, len)?;
            Ok(len)
        }
    }
    in_scalar(scenario, scenario.scalar, Check)
}

#[cfg(test)]
mod tests {
    use super::*;
    use motes::ForwardEuler;

    /// The shipped pinch scenario, with gravity and drag added so that the terms run too.
    fn pinch() -> Scenario {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../scenarios/lattice-mesh-elasticity-test2.toml"
        ))
        .unwrap();
        let mut s = crate::scenario::parse(&text, "pinch").unwrap();
        s.gravity = Some(vec![0.0, 0.0, -0.5]);
        s.drag = Some(0.05);
        s
    }

    /// The largest difference between the lattice's kernel and the spring list after `steps`
    /// Forward Euler steps, in `S`.
    fn largest_difference<S: Scalar>(steps: usize) -> f64 {
        let scenario = pinch();
        let (mut grid, _) = build_grid::<S, 3>(&scenario).unwrap().expect("the pinch is a plain lattice");
        let (mut list, _) = build::<S, 3>(&scenario).unwrap();
        let dt = S::from_f64(scenario.dt).unwrap();
        for _ in 0..steps {
            grid.step(&mut ForwardEuler, dt).unwrap();
            list.step(&mut ForwardEuler, dt).unwrap();
        }
        let pairs =
            grid.positions().iter().zip(list.positions()).chain(grid.velocities().iter().zip(list.velocities()));
        pairs.flat_map(|(a, b)| a.iter().zip(b).map(|(a, b)| (a.to_f64() - b.to_f64()).abs())).fold(0.0, f64::max)
    }

    /// The two kernels compute the same physics; their sums run in another order, so they
    /// agree to rounding: per step each force component adds at most a few rounding errors
    /// of the format at the state's magnitude (about 1), over 200 steps.
    #[test]
    fn the_lattice_kernel_agrees_with_the_spring_list() {
        assert!(largest_difference::<f64>(200) < 200.0 * 8.0 * f64::EPSILON, "f64");
        assert!(largest_difference::<f32>(200) < 200.0 * 8.0 * f64::from(f32::EPSILON), "f32");
        // Q16.16: k = 1 multiplies exactly, the damping products round once per spring in
        // the list and once per node in the kernel (half an LSB each, 4 springs).
        assert!(largest_difference::<I16F16>(200) < 200.0 * 4.0 * I16F16::DELTA.to_num::<f64>(), "Q16.16");
    }

    #[test]
    fn only_plain_lattices_take_the_lattice_kernel() {
        let mut scenario = pinch();
        assert!(build_grid::<f32, 3>(&scenario).unwrap().is_some());
        scenario.anchors.push(crate::scenario::AnchorSpec {
            particle: 0,
            at: vec![0.0; 3],
            stiffness: 1.0,
            damping: 0.0,
        });
        assert!(build_grid::<f32, 3>(&scenario).unwrap().is_none());
        scenario.anchors.clear();
        scenario.lattice.as_mut().unwrap().springs = false;
        assert!(build_grid::<f32, 3>(&scenario).unwrap().is_none());
    }
}
