//! One parser per section of a scenario file, each validating its values and naming the field
//! and line of the first problem.

use toml::Spanned;

use super::overrides::parse_error;
use super::raw::{
    RawAnchor, RawCollider, RawCollisions, RawElement, RawLattice, RawMaterial, RawMesh, RawParticle, RawPlot,
    RawScenario, RawSimulation, RawSolver, RawSpring,
};
use super::source::Source;
use super::{
    AnchorSpec, ColliderSpec, CollisionsSpec, ContactMethod, Faces, LatticeElements, LatticeSpec, MaterialSpec,
    MeshSpec, Motion, ParticleSpec, Pinned, ReadFile, ScalarKind, Scenario, ScenarioError, ShapeSpec, SolverSpec,
    SpringSpec,
};
use crate::meshfile::{self, Format, MeshFile};

/// Parses and validates a scenario that names no file (a `[mesh]` is refused).
///
/// # Errors
///
/// A [`ScenarioError`] naming the field and line of the first problem.
pub fn parse(text: &str, default_name: &str) -> Result<Scenario, ScenarioError> {
    parse_reading(text, default_name, &super::no_files)
}

/// Parses and validates a scenario, reading the files it names (`mesh.file`) with `read`.
///
/// # Errors
///
/// A [`ScenarioError`] naming the field and line of the first problem; for a problem in a
/// mesh file, the field `mesh.file` and the file's line in the message.
pub fn parse_reading(text: &str, default_name: &str, read: ReadFile<'_>) -> Result<Scenario, ScenarioError> {
    let raw: RawScenario = toml::from_str(text).map_err(|e| parse_error(text, e.message(), e.span()))?;
    let src = Source { text };
    let sim = simulation(&src, &raw.simulation, default_name)?;
    let dims = sim.dimensions;
    let material = raw.material.as_ref().map(|m| material(&src, m, dims)).transpose()?;
    let density = material.as_ref().is_some_and(|m| m.density.is_some());
    let lattice = raw.lattice.as_ref().map(|l| lattice(&src, l, dims, density)).transpose()?;
    if let (Some(m), Some(_)) = (&raw.mesh, &raw.lattice) {
        return src.err(m.span(), "mesh", "a scenario has a [lattice] or a [mesh], not both");
    }
    let nodes = lattice.as_ref().map_or(0, LatticeSpec::node_count);
    let (mut particles, mesh_elements, mesh) = match &raw.mesh {
        Some(m) => mesh(&src, m, dims, density, read)?,
        None => (Vec::new(), Vec::new(), None),
    };
    particles.extend(self::particles(&src, &raw.particle, dims, density)?);
    let count = nodes + particles.len();
    if count == 0 {
        return src.err(
            raw.simulation.span(),
            "particle",
            "the scenario has no particles (add [[particle]] or [lattice])",
        );
    }
    let index = Indexer { src: &src, count };
    let elements = elements(&index, mesh_elements, &raw.element, dims)?;
    let lattice_elements = lattice.as_ref().is_some_and(|l| l.elements != LatticeElements::None);
    match (&raw.material, elements.is_empty() && !lattice_elements) {
        (None, false) => {
            let first = raw.mesh.as_ref().map(Spanned::span).or_else(|| raw.element.first().map(Spanned::span));
            let span = first.unwrap_or_else(|| raw.simulation.span());
            return src.err(span, "material", "missing: finite elements need a [material] section");
        }
        (Some(m), true) => {
            return src.err(m.span(), "material", "no elements to act on (add [[element]] or lattice.elements)");
        }
        _ => {}
    }
    Ok(Scenario {
        particles,
        anchors: anchors(&src, &index, &raw.anchor, dims)?,
        springs: springs(&src, &index, &raw.spring)?,
        gravity: raw
            .gravity
            .as_ref()
            .map(|g| src.vector(&g.get_ref().acceleration, "gravity.acceleration", dims))
            .transpose()?,
        drag: raw.drag.as_ref().map(|d| src.non_negative(&d.get_ref().coefficient, "drag.coefficient")).transpose()?,
        lattice,
        plot: raw.plot.as_ref().map(|p| plot(&index, p)).transpose()?.flatten(),
        material,
        elements,
        mesh,
        colliders: colliders(&src, &index, &raw.collider, dims)?,
        collisions: raw.collisions.as_ref().map(|c| collisions(&src, c)).transpose()?,
        solver: raw.solver.as_ref().map(|c| solver(&src, c)).transpose()?.unwrap_or_default(),
        ..sim
    })
}

/// `[[collider]]`.
fn colliders(
    src: &Source<'_>,
    index: &Indexer<'_, '_>,
    raw: &[Spanned<RawCollider>],
    dims: usize,
) -> Result<Vec<ColliderSpec>, ScenarioError> {
    #[derive(Clone, Copy, PartialEq)]
    enum Kind {
        Plane,
        Sphere,
        Box,
    }
    let mut out = Vec::with_capacity(raw.len());
    for (i, spanned) in raw.iter().enumerate() {
        let f = |name: &str| format!("collider[{i}].{name}");
        let c = spanned.get_ref();
        let kind =
            src.choice(&c.shape, &f("shape"), &[("plane", Kind::Plane), ("sphere", Kind::Sphere), ("box", Kind::Box)])?;
        // A field the shape or method does not use is an error, not silently ignored.
        let unused = |present: bool, span: Option<std::ops::Range<usize>>, name: &str, only: &str| {
            if present { src.err(span.unwrap_or(spanned.span()), f(name), format!("only for {only}")) } else { Ok(()) }
        };
        let required = |name: &str, what: &str| ScenarioError {
            line: Some(src.line(spanned.span().start)),
            field: Some(f(name)),
            message: format!("missing: {what}"),
        };
        unused(
            kind != Kind::Plane && c.normal.is_some(),
            c.normal.as_ref().map(Spanned::span),
            "normal",
            "shape = \"plane\"",
        )?;
        unused(
            kind != Kind::Sphere && c.radius.is_some(),
            c.radius.as_ref().map(Spanned::span),
            "radius",
            "shape = \"sphere\"",
        )?;
        unused(kind != Kind::Box && c.max.is_some(), c.max.as_ref().map(Spanned::span), "max", "shape = \"box\"")?;
        unused(
            kind == Kind::Plane && c.inside.is_some(),
            c.inside.as_ref().map(Spanned::span),
            "inside",
            "spheres and boxes",
        )?;
        let point = src.vector(&c.point, &f("point"), dims)?;
        let inside = c.inside.as_ref().is_some_and(|b| *b.get_ref());
        let shape = match kind {
            Kind::Plane => {
                let Some(n) = &c.normal else { return Err(required("normal", "a plane needs its outward normal")) };
                let normal = src.vector(n, &f("normal"), dims)?;
                if normal.iter().all(|x| *x == 0.0) {
                    return src.err(n.span(), f("normal"), "must not be zero");
                }
                ShapeSpec::Plane { point, normal }
            }
            Kind::Sphere => {
                let Some(r) = &c.radius else { return Err(required("radius", "a sphere needs a radius")) };
                ShapeSpec::Sphere { centre: point, radius: src.positive(r, &f("radius"))?, inside }
            }
            Kind::Box => {
                let Some(m) = &c.max else { return Err(required("max", "a box needs its max corner")) };
                let max = src.vector(m, &f("max"), dims)?;
                if let Some(k) = (0..dims).find(|&k| point[k] > max[k]) {
                    return src.err(
                        m.span(),
                        f("max"),
                        format!("coordinate {k} ({}) is below the min corner's (point: {})", max[k], point[k]),
                    );
                }
                ShapeSpec::Box { min: point, max, inside }
            }
        };
        let penalty = match &c.method {
            Some(m) => src.choice(m, &f("method"), &[("projection", false), ("penalty", true)])?,
            None => false,
        };
        let (projection_only, penalty_only) = ("method = \"projection\"", "method = \"penalty\"");
        unused(
            penalty && c.restitution.is_some(),
            c.restitution.as_ref().map(Spanned::span),
            "restitution",
            projection_only,
        )?;
        unused(penalty && c.friction.is_some(), c.friction.as_ref().map(Spanned::span), "friction", projection_only)?;
        unused(!penalty && c.stiffness.is_some(), c.stiffness.as_ref().map(Spanned::span), "stiffness", penalty_only)?;
        unused(!penalty && c.damping.is_some(), c.damping.as_ref().map(Spanned::span), "damping", penalty_only)?;
        let opt = |v: &Option<Spanned<f64>>, name: &str| v.as_ref().map_or(Ok(0.0), |v| src.non_negative(v, &f(name)));
        let method = if penalty {
            let Some(k) = &c.stiffness else {
                return Err(required("stiffness", "a penalty collider needs a stiffness"));
            };
            ContactMethod::Penalty {
                stiffness: src.non_negative(k, &f("stiffness"))?,
                damping: opt(&c.damping, "damping")?,
            }
        } else {
            let restitution = opt(&c.restitution, "restitution")?;
            if restitution > 1.0 {
                let span = c.restitution.as_ref().map_or(spanned.span(), Spanned::span);
                return src.err(span, f("restitution"), format!("must be between 0 and 1 (got {restitution})"));
            }
            ContactMethod::Projection { restitution, friction: opt(&c.friction, "friction")? }
        };
        let particles = match &c.particles {
            Some(list) => {
                let mut ids = Vec::with_capacity(list.get_ref().len());
                for (k, p) in list.get_ref().iter().enumerate() {
                    ids.push(index.index(&Spanned::new(list.span(), *p), f(&format!("particles[{k}]")))?);
                }
                Some(ids)
            }
            None => None,
        };
        out.push(ColliderSpec { shape, method, particles });
    }
    Ok(out)
}

/// `[collisions]`.
fn collisions(src: &Source<'_>, raw: &Spanned<RawCollisions>) -> Result<CollisionsSpec, ScenarioError> {
    let c = raw.get_ref();
    let restitution = c.restitution.as_ref().map_or(Ok(0.0), |v| src.non_negative(v, "collisions.restitution"))?;
    if restitution > 1.0 {
        let span = c.restitution.as_ref().map_or(raw.span(), Spanned::span);
        return src.err(span, "collisions.restitution", format!("must be between 0 and 1 (got {restitution})"));
    }
    Ok(CollisionsSpec {
        radius: src.positive(&c.radius, "collisions.radius")?,
        restitution,
        friction: c.friction.as_ref().map_or(Ok(0.0), |v| src.non_negative(v, "collisions.friction"))?,
        passes: c.passes.as_ref().map_or(Ok(1), |p| src.count(p, "collisions.passes", 1, 100))? as u32,
    })
}

/// `[solver]`: the implicit schemes' settings (every field optional).
fn solver(src: &Source<'_>, raw: &Spanned<RawSolver>) -> Result<SolverSpec, ScenarioError> {
    let c = raw.get_ref();
    let below_one = |v: &Spanned<f64>, field: &str, zero: bool| -> Result<f64, ScenarioError> {
        let x = if zero { src.non_negative(v, field)? } else { src.positive(v, field)? };
        if x < 1.0 { Ok(x) } else { src.err(v.span(), field, format!("must be below 1 (got {x})")) }
    };
    Ok(SolverSpec {
        tolerance: c.tolerance.as_ref().map(|v| below_one(v, "solver.tolerance", true)).transpose()?,
        stall_tolerance: c
            .stall_tolerance
            .as_ref()
            .map(|v| below_one(v, "solver.stall_tolerance", false))
            .transpose()?,
        cg_tolerance: c.cg_tolerance.as_ref().map(|v| below_one(v, "solver.cg_tolerance", false)).transpose()?,
        newton_iterations: c
            .newton_iterations
            .as_ref()
            .map(|v| src.count(v, "solver.newton_iterations", 1, 10_000).map(|n| n as u32))
            .transpose()?,
        cg_iterations: c
            .cg_iterations
            .as_ref()
            .map(|v| src.count(v, "solver.cg_iterations", 1, 100_000).map(|n| n as u32))
            .transpose()?,
    })
}

/// The particles, elements and description of a `[mesh]`.
type Mesh = (Vec<ParticleSpec>, Vec<Vec<usize>>, Option<MeshSpec>);

/// `[mesh]`: reads the file and makes its nodes particles (a mass each, or the elements' with
/// a density) and its elements.
fn mesh(
    src: &Source<'_>,
    raw: &Spanned<RawMesh>,
    dims: usize,
    density: bool,
    read: ReadFile<'_>,
) -> Result<Mesh, ScenarioError> {
    let m = raw.get_ref();
    let name = m.file.get_ref();
    let span = m.file.span();
    let Some(format) = Format::of(name) else {
        return src.err(
            span,
            "mesh.file",
            format!("\"{name}\": expected a Gmsh .msh (4.1 ASCII) or a Wavefront .obj file"),
        );
    };
    let text = read(name).or_else(|e| src.err(span.clone(), "mesh.file", format!("cannot read {e}")))?;
    let file: MeshFile =
        meshfile::read(&text, format, dims).or_else(|e| src.err(span, "mesh.file", format!("{name}: {e}")))?;
    let velocity = match &m.velocity {
        Some(v) => src.vector(v, "mesh.velocity", dims)?,
        None => vec![0.0; dims],
    };
    let mass = match &m.mass {
        Some(v) => Some(src.positive(v, "mesh.mass")?),
        None if density => Some(0.0),
        None => return src.err(raw.span(), "mesh.mass", "missing: the mesh's nodes need a mass (or material.density)"),
    };
    let mut pinned = vec![false; file.positions.len()];
    if let Some(p) = &m.pinned {
        for (k, &number) in p.get_ref().iter().enumerate() {
            let node = u64::try_from(number).ok().and_then(|n| file.particle(n));
            let Some(slot) = node.and_then(|n| pinned.get_mut(n)) else {
                return src.err(
                    p.span(),
                    format!("mesh.pinned[{k}]"),
                    format!("{number} is not a node of the mesh's elements (give the file's node numbers)"),
                );
            };
            *slot = true;
        }
    }
    if let Some(g) = &m.pinned_groups {
        for (k, name) in g.get_ref().iter().enumerate() {
            let Some(nodes) = file.group(name) else {
                let names: Vec<&str> = file.groups.iter().map(|(n, _)| n.as_str()).collect();
                let have = if names.is_empty() { "none".to_owned() } else { names.join(", ") };
                return src.err(
                    g.span(),
                    format!("mesh.pinned_groups[{k}]"),
                    format!("\"{name}\" is not a physical group of the mesh (it has: {have})"),
                );
            };
            for &n in nodes {
                if let Some(slot) = pinned.get_mut(n) {
                    *slot = true;
                }
            }
        }
    }
    let particles = file
        .positions
        .iter()
        .zip(&pinned)
        .map(|(x, &pin)| ParticleSpec {
            position: x.clone(),
            velocity: velocity.clone(),
            mass: if pin { None } else { mass },
            rest_position: None,
        })
        .collect();
    let spec = MeshSpec { file: name.clone(), numbers: file.numbers, elements: file.elements.len() };
    Ok((particles, file.elements, Some(spec)))
}

/// `[material]`.
fn material(src: &Source<'_>, raw: &Spanned<RawMaterial>, dims: usize) -> Result<MaterialSpec, ScenarioError> {
    use motes::Model;
    let m = raw.get_ref();
    if dims < 2 {
        return src.err(raw.span(), "material", "finite elements need simulation.dimensions = 2 or 3");
    }
    let model = src.choice(
        &m.model,
        "material.model",
        &[
            ("linear", Model::Linear),
            ("stvk", Model::StVenantKirchhoff),
            ("corotated", Model::Corotated),
            ("neohookean", Model::NeoHookean),
        ],
    )?;
    let threshold = m.threshold.as_ref().map(|t| src.finite(t, "material.threshold")).transpose()?;
    if let (Some(t), false) = (&m.threshold, model == Model::Corotated) {
        return src.err(t.span(), "material.threshold", "only the corotated model clamps its singular values");
    }
    Ok(MaterialSpec {
        model,
        mu: src.non_negative(&m.mu, "material.mu")?,
        lambda: src.non_negative(&m.lambda, "material.lambda")?,
        rayleigh: m.rayleigh.as_ref().map_or(Ok(0.0), |r| src.non_negative(r, "material.rayleigh"))?,
        density: m.density.as_ref().map(|d| src.positive(d, "material.density")).transpose()?,
        threshold,
    })
}

/// `[[element]]`, after the mesh's elements `first`.
fn elements(
    index: &Indexer<'_, '_>,
    first: Vec<Vec<usize>>,
    raw: &[Spanned<RawElement>],
    dims: usize,
) -> Result<Vec<Vec<usize>>, ScenarioError> {
    let mut out = first;
    out.reserve(raw.len());
    for (i, e) in raw.iter().enumerate() {
        let nodes = &e.get_ref().nodes;
        if nodes.get_ref().len() != dims + 1 {
            let shape = if dims == 2 { "a triangle" } else { "a tetrahedron" };
            return index.src.err(
                nodes.span(),
                format!("element[{i}].nodes"),
                format!("must have {} particle indices ({shape} in {dims}D; got {})", dims + 1, nodes.get_ref().len()),
            );
        }
        let mut ids = Vec::with_capacity(dims + 1);
        for (k, n) in nodes.get_ref().iter().enumerate() {
            ids.push(index.index(&Spanned::new(nodes.span(), *n), format!("element[{i}].nodes[{k}]"))?);
        }
        out.push(ids);
    }
    if dims == 3
        && let Err(face) = crate::mesh::boundary(&out)
    {
        let span = raw.first().map_or(0..0, Spanned::span);
        return index.src.err(
            span,
            "element",
            format!("the face {face:?} is shared by more than two tetrahedra (the mesh overlaps itself)"),
        );
    }
    Ok(out)
}

/// `[simulation]`: a scenario with everything else empty.
fn simulation(src: &Source<'_>, raw: &Spanned<RawSimulation>, default_name: &str) -> Result<Scenario, ScenarioError> {
    let sim = raw.get_ref();
    let names: Vec<(&str, &str)> = crate::integrators::all().iter().map(|e| (e.name, e.name)).collect();
    let name = sim.name.as_ref().map_or_else(|| default_name.to_owned(), |n| n.get_ref().clone());
    if name.is_empty() || name.contains(['/', '\\']) {
        let span = sim.name.as_ref().map_or(raw.span(), Spanned::span);
        return src.err(span, "simulation.name", "must be a non-empty file name without slashes");
    }
    Ok(Scenario {
        name,
        scalar: src.choice(&sim.scalar, "simulation.scalar", &ScalarKind::ALL)?,
        dimensions: src.count(&sim.dimensions, "simulation.dimensions", 1, 3)?,
        integrator: src.choice(&sim.integrator, "simulation.integrator", &names)?.to_owned(),
        dt: src.positive(&sim.dt, "simulation.dt")?,
        steps: src.count(&sim.steps, "simulation.steps", 0, 1_000_000_000)?,
        output_every: match &sim.output_every {
            Some(v) => src.count(v, "simulation.output_every", 1, 1_000_000_000)?,
            None => 1,
        },
        particles: Vec::new(),
        anchors: Vec::new(),
        springs: Vec::new(),
        gravity: None,
        drag: None,
        lattice: None,
        plot: None,
        material: None,
        elements: Vec::new(),
        mesh: None,
        colliders: Vec::new(),
        collisions: None,
        solver: SolverSpec::default(),
    })
}

/// `[[particle]]`.
fn particles(
    src: &Source<'_>,
    raw: &[Spanned<RawParticle>],
    dims: usize,
    density: bool,
) -> Result<Vec<ParticleSpec>, ScenarioError> {
    let mut particles = Vec::with_capacity(raw.len());
    for (i, p) in raw.iter().enumerate() {
        let f = |name: &str| format!("particle[{i}].{name}");
        let p = p.get_ref();
        let position = src.vector(&p.position, &f("position"), dims)?;
        let velocity = match &p.velocity {
            Some(v) => src.vector(v, &f("velocity"), dims)?,
            None => vec![0.0; dims],
        };
        let pinned = p.pinned.as_ref().is_some_and(|b| *b.get_ref());
        let mass = match (&p.mass, pinned) {
            (Some(m), false) => Some(src.positive(m, &f("mass"))?),
            (Some(m), true) => {
                src.positive(m, &f("mass"))?;
                None
            }
            (None, true) => None,
            // the elements' lumped mass is added at build time
            (None, false) if density => Some(0.0),
            (None, false) => {
                return src.err(p.position.span(), f("mass"), "missing: a particle that is not pinned needs a mass");
            }
        };
        let rest_position = p.rest_position.as_ref().map(|r| src.vector(r, &f("rest_position"), dims)).transpose()?;
        particles.push(ParticleSpec { position, velocity, mass, rest_position });
    }
    Ok(particles)
}

/// Checks particle indices against the scenario's particle count.
struct Indexer<'a, 'b> {
    src: &'a Source<'b>,
    count: usize,
}

impl Indexer<'_, '_> {
    fn index(&self, v: &Spanned<i64>, field: String) -> Result<usize, ScenarioError> {
        let (i, n) = (*v.get_ref(), self.count);
        match usize::try_from(i) {
            Ok(i) if i < n => Ok(i),
            _ => {
                let have = if n == 1 { "1 particle".to_owned() } else { format!("{n} particles") };
                self.src.err(
                    v.span(),
                    field,
                    format!("particle index {i} out of range (the scenario has {have}, 0 to {})", n - 1),
                )
            }
        }
    }
}

/// `[[anchor]]`.
fn anchors(
    src: &Source<'_>,
    index: &Indexer<'_, '_>,
    raw: &[Spanned<RawAnchor>],
    dims: usize,
) -> Result<Vec<AnchorSpec>, ScenarioError> {
    let mut anchors = Vec::with_capacity(raw.len());
    for (i, a) in raw.iter().enumerate() {
        let f = |name: &str| format!("anchor[{i}].{name}");
        let a = a.get_ref();
        anchors.push(AnchorSpec {
            particle: index.index(&a.particle, f("particle"))?,
            at: src.vector(&a.at, &f("at"), dims)?,
            stiffness: src.non_negative(&a.stiffness, &f("stiffness"))?,
            damping: a.damping.as_ref().map_or(Ok(0.0), |d| src.non_negative(d, &f("damping")))?,
        });
    }
    Ok(anchors)
}

/// `[[spring]]`.
fn springs(
    src: &Source<'_>,
    index: &Indexer<'_, '_>,
    raw: &[Spanned<RawSpring>],
) -> Result<Vec<SpringSpec>, ScenarioError> {
    let mut springs = Vec::with_capacity(raw.len());
    for (i, s) in raw.iter().enumerate() {
        let f = |name: &str| format!("spring[{i}].{name}");
        let s = s.get_ref();
        let (a, b) = (index.index(&s.a, f("a"))?, index.index(&s.b, f("b"))?);
        if a == b {
            return src.err(s.b.span(), f("b"), format!("a spring cannot connect particle {a} to itself"));
        }
        let opt = |v: &Option<Spanned<f64>>, name: &str| v.as_ref().map_or(Ok(0.0), |v| src.non_negative(v, &f(name)));
        springs.push(SpringSpec {
            a,
            b,
            stiffness: src.non_negative(&s.stiffness, &f("stiffness"))?,
            rest_length: opt(&s.rest_length, "rest_length")?,
            damping: opt(&s.damping, "damping")?,
            axial_damping: opt(&s.axial_damping, "axial_damping")?,
        });
    }
    Ok(springs)
}

/// `[plot]`.
fn plot(index: &Indexer<'_, '_>, raw: &Spanned<RawPlot>) -> Result<Option<Vec<usize>>, ScenarioError> {
    let Some(list) = raw.get_ref().particles.as_ref() else { return Ok(None) };
    let mut out = Vec::with_capacity(list.get_ref().len());
    for (i, p) in list.get_ref().iter().enumerate() {
        out.push(index.index(&Spanned::new(list.span(), *p), format!("plot.particles[{i}]"))?);
    }
    Ok(Some(out))
}

/// `[lattice]`.
fn lattice(
    src: &Source<'_>,
    l: &Spanned<RawLattice>,
    dims: usize,
    density: bool,
) -> Result<LatticeSpec, ScenarioError> {
    let raw = l.get_ref();
    if dims < 2 {
        return src.err(l.span(), "lattice", "a lattice needs simulation.dimensions = 2 or 3");
    }
    let elements = match &raw.elements {
        Some(e) => src.choice(
            e,
            "lattice.elements",
            &[
                ("none", LatticeElements::None),
                ("triangles", LatticeElements::Triangles),
                ("tetrahedra", LatticeElements::Tetrahedra),
            ],
        )?,
        None => LatticeElements::None,
    };
    let block3 = elements == LatticeElements::Tetrahedra;
    if let (Some(e), true) = (&raw.elements, block3 && dims != 3) {
        return src.err(e.span(), "lattice.elements", "tetrahedra need simulation.dimensions = 3");
    }
    let cells = raw.cells.get_ref();
    let (axes, largest) = if block3 { (3, 100) } else { (2, 4000) };
    if cells.len() != axes {
        let what = if block3 { "3 numbers for a block of tetrahedra" } else { "2 numbers" };
        return src.err(raw.cells.span(), "lattice.cells", format!("must have {what} (got {})", cells.len()));
    }
    let mut c = [0usize; 3];
    for (k, v) in cells.iter().enumerate() {
        c[k] = src.count(&Spanned::new(raw.cells.span(), *v), &format!("lattice.cells[{k}]"), 1, largest)?;
    }
    if block3 {
        // a block is made of its cells' tetrahedra only
        let sheet_only = [
            ("lattice.springs", raw.springs.as_ref().map(Spanned::span)),
            ("lattice.block", raw.block.as_ref().map(Spanned::span)),
            ("lattice.relax", raw.relax.as_ref().map(Spanned::span)),
            ("lattice.relax_each_frame", raw.relax_each_frame.as_ref().map(Spanned::span)),
            ("lattice.motion", raw.motion.as_ref().map(Spanned::span)),
            ("lattice.faces", raw.faces.as_ref().map(Spanned::span)),
        ];
        if let Some((field, Some(span))) = sheet_only.into_iter().find(|(_, s)| s.is_some()) {
            return src.err(span, field, "not for a block of tetrahedra (a sheet's option)");
        }
        if let Some(p) = raw.pinned.as_ref().filter(|p| p.get_ref() == "sides") {
            return src.err(p.span(), "lattice.pinned", "\"sides\" are a sheet's first and last columns");
        }
    }
    let stretch = match (&raw.stretch, raw.motion.as_ref().map(Spanned::get_ref).map(String::as_str)) {
        (Some(v), Some("stretch")) => {
            let pair = v.get_ref();
            if pair.len() != 2 {
                return src.err(v.span(), "lattice.stretch", "must have 2 velocities (first and last column)");
            }
            let one =
                |k: usize| src.vector(&Spanned::new(v.span(), pair[k].clone()), &format!("lattice.stretch[{k}]"), dims);
            [one(0)?, one(1)?]
        }
        (Some(v), _) => return src.err(v.span(), "lattice.stretch", "only with motion = \"stretch\""),
        (None, Some("stretch")) => {
            return src.err(l.span(), "lattice.stretch", "missing: motion = \"stretch\" needs the handles' velocities");
        }
        (None, _) => [vec![0.0; dims], vec![0.0; dims]],
    };
    let ball = match &raw.ball {
        Some(b) if !block3 => return src.err(b.span(), "lattice.ball", "only for elements = \"tetrahedra\""),
        Some(b) => Some(src.positive(b, "lattice.ball")?),
        None => None,
    };
    let opt = |v: &Option<Spanned<f64>>, name: &str, default: f64| {
        v.as_ref().map_or(Ok(default), |v| src.non_negative(v, &format!("lattice.{name}")))
    };
    let block = match &raw.block {
        Some(b) => {
            let side = match &b.get_ref().size {
                Some(s) => src.count(s, "lattice.block.size", 1, 4001)?,
                None => 3,
            };
            if side > c[0] + 1 || side > c[1] + 1 {
                return src.err(b.span(), "lattice.block.size", "the block does not fit the lattice");
            }
            Some((side, src.vector(&b.get_ref().offset, "lattice.block.offset", dims)?))
        }
        None => None,
    };
    if let (Some(f), LatticeElements::Triangles) = (&raw.faces, elements)
        && f.get_ref() != "triangles"
    {
        return src.err(f.span(), "lattice.faces", "the elements' faces are triangles");
    }
    // with a density the nodes' masses come from the elements (plus lattice.mass if given)
    let mass = match &raw.mass {
        Some(m) => src.positive(m, "lattice.mass")?,
        None if density => 0.0,
        None => 1.0,
    };
    if let Some(m) = &raw.motion
        && m.get_ref() == "bend"
        && dims != 3
    {
        return src.err(m.span(), "lattice.motion", "the bend needs simulation.dimensions = 3");
    }
    Ok(LatticeSpec {
        cells: c,
        spacing: src.positive(&raw.spacing, "lattice.spacing")?,
        faces: match &raw.faces {
            Some(f) => src.choice(f, "lattice.faces", &[("quads", Faces::Quads), ("triangles", Faces::Triangles)])?,
            None if elements != LatticeElements::None => Faces::Triangles,
            None => Faces::Quads,
        },
        // with elements, the neighbour springs only when asked for
        springs: raw.springs.as_ref().map_or(elements == LatticeElements::None, |s| *s.get_ref()),
        stiffness: opt(&raw.stiffness, "stiffness", 1.0)?,
        damping: opt(&raw.damping, "damping", 0.0)?,
        mass,
        pinned: match &raw.pinned {
            Some(p) => src.choice(
                p,
                "lattice.pinned",
                &[
                    ("none", Pinned::None),
                    ("boundary", Pinned::Boundary),
                    ("all", Pinned::All),
                    ("sides", Pinned::Sides),
                ],
            )?,
            None => Pinned::Boundary,
        },
        block,
        relax: raw.relax.as_ref().map_or(Ok(0), |r| src.count(r, "lattice.relax", 0, 1_000_000))?,
        relax_each_frame: raw
            .relax_each_frame
            .as_ref()
            .map_or(Ok(0), |r| src.count(r, "lattice.relax_each_frame", 0, 1_000_000))?,
        motion: match &raw.motion {
            Some(m) => src.choice(
                m,
                "lattice.motion",
                &[("none", Motion::None), ("bend", Motion::Bend), ("stretch", Motion::Stretch)],
            )?,
            None => Motion::None,
        },
        motion_frames: raw
            .motion_frames
            .as_ref()
            .map_or(Ok(50), |r| src.count(r, "lattice.motion_frames", 1, 1_000_000))?,
        elements,
        ball,
        stretch,
    })
}
