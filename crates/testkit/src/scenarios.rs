//! The scenarios the firmware runs on every board and the host test runs on the PC: a damped
//! oscillator and an 8 x 8 lattice (zero-rest-length springs, pinned boundary, lifted centre),
//! in f32 and Q16.16, with Forward Euler and a higher-order integrator, and a 6 x 6 corotated
//! finite-element membrane in Q16.16 with backward Euler. Each reports an FNV-1a
//! digest of the raw bits of its final state. Pure `no_std` code over `motes`, which the host
//! test (`tests/suite/firmware_digests.rs`) runs too.

use fixed::types::I16F16;
use motes::{
    AnchorSpring, BackwardEuler, FiniteElements, ForwardEuler, Integrator, Material, Midpoint, Model, Particle, Rk4,
    Scalar, Simplex, Spring, StepError, System,
};

/// Sub-steps per scenario.
pub const STEPS: usize = 200;
/// Lattice side (nodes).
pub const SIDE: usize = 8;
/// Lattice nodes.
pub const NODES: usize = SIDE * SIDE;
/// Springs of the lattice (to the 4 neighbours).
pub const SPRINGS: usize = 2 * SIDE * (SIDE - 1);

/// Raw bits of a scalar, for digests.
pub trait RawBits: Scalar {
    /// The value's bits.
    fn raw(self) -> u32;
}

impl RawBits for f32 {
    fn raw(self) -> u32 {
        self.to_bits()
    }
}

impl RawBits for I16F16 {
    fn raw(self) -> u32 {
        self.to_bits() as u32
    }
}

/// FNV-1a over the little-endian bytes of every position and velocity component.
pub fn digest<S: RawBits, const D: usize>(x: &[[S; D]], v: &[[S; D]]) -> u32 {
    let mut h: u32 = 0x811c_9dc5;
    for c in x.iter().chain(v).flatten() {
        for b in c.raw().to_le_bytes() {
            h ^= u32::from(b);
            h = h.wrapping_mul(0x0100_0193);
        }
    }
    h
}

fn s<S: Scalar>(x: f64) -> S {
    // Every constant below fits both formats; ZERO is never reached.
    S::from_f64(x).unwrap_or(S::ZERO)
}

/// The damped oscillator m = 1, k = 4, b = 0.4 from x = 1, v = 0.5, `STEPS` steps of 1/64.
#[inline(never)]
pub fn oscillator<S: RawBits, I: Integrator<S, 1>>(mut integrator: I) -> Result<u32, StepError> {
    let particle = Particle::free([s(1.0)], [s(0.5)], S::ONE).map_err(|_| StepError::InvalidTimeStep)?;
    let anchor = AnchorSpring::new(0, [S::ZERO], s(4.0), s(0.4)).map_err(|_| StepError::InvalidTimeStep)?;
    let mut sys: System<S, _, 1, 1, 6> =
        System::with_buffers(&[particle], [anchor]).map_err(|_| StepError::InvalidTimeStep)?;
    for _ in 0..STEPS {
        sys.step(&mut integrator, s(1.0 / 64.0))?;
    }
    Ok(digest(sys.positions(), sys.velocities()))
}

/// The lattice's springs, borrowed by the system (so that they are built once, in place).
pub type Springs<'a, S> = &'a [Spring<S>];

/// The 8 x 8 lattice in 3D: spacing 1/8, boundary pinned, the 2 x 2 centre block lifted by 1/4,
/// springs k = 1, b = 0.2 (relative), m = 1. Fills `springs` and `particles`.
#[inline(never)]
pub fn lattice_parts<S: Scalar>(
    springs: &mut [Spring<S>; SPRINGS],
    particles: &mut [Particle<S, 3>; NODES],
) -> Result<(), StepError> {
    let bad = |_| StepError::InvalidTimeStep;
    let mut n = 0;
    for i in 0..SIDE {
        for j in 0..SIDE {
            let id = i * SIDE + j;
            let (k, b) = (s(1.0), s(0.2));
            for other in [(i + 1 < SIDE).then_some(id + SIDE), (j + 1 < SIDE).then_some(id + 1)].into_iter().flatten() {
                if let Some(slot) = springs.get_mut(n) {
                    *slot = Spring::new(id, other, k).and_then(|x| x.with_damping(b)).map_err(bad)?;
                    n += 1;
                }
            }
        }
    }
    for (id, p) in particles.iter_mut().enumerate() {
        let (i, j) = (id / SIDE, id % SIDE);
        let lifted = (3..=4).contains(&i) && (3..=4).contains(&j);
        let x = [s(i as f64 / 8.0), s(j as f64 / 8.0), if lifted { s(0.25) } else { S::ZERO }];
        let boundary = i == 0 || j == 0 || i == SIDE - 1 || j == SIDE - 1;
        *p = if boundary { Particle::pinned(x, [S::ZERO; 3]) } else { Particle::free(x, [S::ZERO; 3], S::ONE) }
            .map_err(bad)?;
    }
    Ok(())
}

/// Placeholder values to fill with [`lattice_parts`] (storage is declared by the caller, so
/// that nothing large is returned by value: the Cortex-M0 board has 16 KiB of RAM).
pub fn placeholders<S: Scalar>() -> Result<(Spring<S>, Particle<S, 3>), StepError> {
    let spring = Spring::new(0, 1, S::ZERO).map_err(|_| StepError::InvalidTimeStep)?;
    let particle = Particle::pinned([S::ZERO; 3], [S::ZERO; 3]).map_err(|_| StepError::InvalidTimeStep)?;
    Ok((spring, particle))
}

/// The lattice stepped `STEPS` times by 0.01 with `I`, digest of the final state.
#[inline(never)]
pub fn lattice_run<S: RawBits, I: Integrator<S, 3>, const K: usize>(mut integrator: I) -> Result<u32, StepError> {
    let (spring, particle) = placeholders::<S>()?;
    let (mut springs, mut particles) = ([spring; SPRINGS], [particle; NODES]);
    lattice_parts(&mut springs, &mut particles)?;
    // Borrowed out of the `Result`, not moved: a move would copy the whole system on the
    // stack, which the Cortex-M0 board's 16 KiB cannot spare.
    let mut built: Result<System<S, Springs<'_, S>, NODES, 3, K>, _> = System::with_buffers(&particles, &springs[..]);
    let Ok(sys) = &mut built else { return Err(StepError::InvalidTimeStep) };
    for _ in 0..STEPS {
        sys.step(&mut integrator, s(0.01))?;
    }
    Ok(digest(sys.positions(), sys.velocities()))
}

/// Membrane side (cells).
pub const MEMBRANE_CELLS: usize = 6;
/// Membrane nodes.
pub const MEMBRANE_NODES: usize = (MEMBRANE_CELLS + 1) * (MEMBRANE_CELLS + 1);
/// Membrane triangles (two per cell).
pub const MEMBRANE_TRIANGLES: usize = 2 * MEMBRANE_CELLS * MEMBRANE_CELLS;
/// Backward Euler steps of the membrane.
pub const MEMBRANE_STEPS: usize = 10;

/// The 6 x 6 corotated membrane (MembraneStretch3's material: mu 1, lambda 4, Rayleigh 0.05,
/// density 1e2, lumped masses) on the unit square, its first and last columns pinned and
/// pulled apart by 0.1 each, so that the sheet starts stretched to 1.2 and relaxes; node
/// `(i, j)` = id `i (CELLS + 1) + j`, each cell split as the seed repository splits it. Fills
/// `elements` and `particles`.
#[inline(never)]
pub fn membrane_parts<S: Scalar>(
    elements: &mut [Simplex<S, 2>; MEMBRANE_TRIANGLES],
    particles: &mut [Particle<S, 2>; MEMBRANE_NODES],
) -> Result<Material<S>, StepError> {
    let bad = |_| StepError::InvalidTimeStep;
    let n = MEMBRANE_CELLS + 1;
    let dx = 1.0 / MEMBRANE_CELLS as f64;
    let mut rest = [[S::ZERO; 2]; MEMBRANE_NODES];
    for (id, r) in rest.iter_mut().enumerate() {
        *r = [s((id / n) as f64 * dx), s((id % n) as f64 * dx)];
    }
    let id = |i: usize, j: usize| (i * n + j) as u32;
    let mut k = 0;
    for i in 0..MEMBRANE_CELLS {
        for j in 0..MEMBRANE_CELLS {
            for tri in [[id(i, j), id(i + 1, j), id(i + 1, j + 1)], [id(i, j), id(i + 1, j + 1), id(i, j + 1)]] {
                if let Some(slot) = elements.get_mut(k) {
                    *slot = Simplex::new(&tri, &rest).map_err(bad)?;
                    k += 1;
                }
            }
        }
    }
    let material =
        Material::new(Model::Corotated, S::ONE, s(4.0)).and_then(|m| m.with_rayleigh(s(0.05))).map_err(bad)?;
    let mut masses = [S::ZERO; MEMBRANE_NODES];
    FiniteElements::new(material, &elements[..]).and_then(|f| f.lumped_masses(100.0, &mut masses)).map_err(bad)?;
    for (node, (p, m)) in particles.iter_mut().zip(masses).enumerate() {
        let i = node / n;
        let x = (i as f64 * dx - 0.5) * 1.2 + 0.5;
        let position = [s(x), s((node % n) as f64 * dx)];
        *p = if i == 0 || i == MEMBRANE_CELLS {
            Particle::pinned(position, [S::ZERO; 2])
        } else {
            Particle::free(position, [S::ZERO; 2], m)
        }
        .map_err(bad)?;
    }
    Ok(material)
}

/// The membrane's system over `elements` (filled here), built out of line so that the
/// particle specifications' frame is gone before the system steps (the Cortex-M0 board's
/// 16 KiB cannot hold both).
#[inline(never)]
pub fn membrane_system<S: Scalar>(
    elements: &mut [Simplex<S, 2>; MEMBRANE_TRIANGLES],
) -> Result<MembraneSystem<'_, S>, StepError> {
    let bad = |_| StepError::InvalidTimeStep;
    let particle = Particle::pinned([S::ZERO; 2], [S::ZERO; 2]).map_err(bad)?;
    let mut particles = [particle; MEMBRANE_NODES];
    let material = membrane_parts(elements, &mut particles)?;
    let fem = FiniteElements::new(material, &elements[..]).map_err(bad)?;
    System::with_buffers(&particles, fem).map_err(bad)
}

/// The membrane's system type: 49 nodes in 2D, the buffers backward Euler needs.
pub type MembraneSystem<'a, S> = System<S, FiniteElements<S, 2, &'a [Simplex<S, 2>]>, MEMBRANE_NODES, 2, 6>;

/// The membrane stepped [`MEMBRANE_STEPS`] times by 0.1 with backward Euler: `finish` of its
/// final positions and velocities (read in place: the Cortex-M0 board's 16 KiB cannot spare
/// a copy).
#[inline(never)]
pub fn membrane<S: Scalar, R>(finish: impl FnOnce(&[[S; 2]], &[[S; 2]]) -> R) -> Result<R, StepError> {
    let unit = [[S::ZERO; 2], [S::ONE, S::ZERO], [S::ZERO, S::ONE]];
    let element = Simplex::new(&[0, 1, 2], &unit).map_err(|_| StepError::InvalidTimeStep)?;
    let mut elements = [element; MEMBRANE_TRIANGLES];
    // Borrowed out of the `Result`, not moved (a move copies the system on the stack).
    let mut built = membrane_system(&mut elements);
    let Ok(sys) = &mut built else { return Err(StepError::InvalidTimeStep) };
    let mut integrator = BackwardEuler::default();
    for _ in 0..MEMBRANE_STEPS {
        sys.step(&mut integrator, s(0.1))?;
    }
    Ok(finish(sys.positions(), sys.velocities()))
}

/// The digest of [`membrane`]'s final state.
#[inline(never)]
pub fn membrane_run<S: RawBits>() -> Result<u32, StepError> {
    membrane(|x: &[[S; 2]], v: &[[S; 2]]| digest(x, v))
}

/// Particles poured into the box: side (particles) of the square block they start in.
pub const BOX_SIDE: usize = 8;
/// Particles in the box.
pub const BOX_PARTICLES: usize = BOX_SIDE * BOX_SIDE;
/// Steps of the box scenario.
pub const BOX_STEPS: usize = 256;

/// 64 particles of radius 1/32, an 8 x 8 block at spacing 3/32 above the floor of the box
/// [0, 1] x [0, 2], each with a small sideways velocity so that the columns mix, fall under
/// gravity and pile up: symplectic Euler at 2^-9 s through [`Collide`](motes::Collide), the
/// particles colliding with each other (restitution 1/2, friction 1/4, a spatial hash of 64
/// buckets) and then with the walls (restitution 1/2, friction 1/4; offset by the radius).
/// Every constant is exact in f32 and Q16.16.
#[inline(never)]
pub fn particles_in_box<S: RawBits>() -> Result<u32, StepError> {
    use motes::{Collide, Collider, Gravity, ParticleCollisions, ProjectionContact, Side, SymplecticEuler};
    let bad = |_| StepError::InvalidTimeStep;
    let particle = Particle::pinned([S::ZERO; 2], [S::ZERO; 2]).map_err(bad)?;
    let mut particles = [particle; BOX_PARTICLES];
    for (k, p) in particles.iter_mut().enumerate() {
        let (i, j) = ((k % BOX_SIDE) as f64, (k / BOX_SIDE) as f64);
        let x = [s(0.125 + 3.0 / 32.0 * i), s(0.5 + 3.0 / 32.0 * j)];
        let v = [s((((k * 7) % 5) as f64 - 2.0) / 8.0), S::ZERO];
        *p = Particle::free(x, v, s(1.0 / 64.0)).map_err(bad)?;
    }
    let gravity = Gravity::new([S::ZERO, s(-9.75)]).map_err(bad)?;
    let mut built: Result<System<S, Gravity<S, 2>, BOX_PARTICLES, 2, 3>, _> = System::with_buffers(&particles, gravity);
    let Ok(sys) = &mut built else { return Err(StepError::InvalidTimeStep) };
    let r = s::<S>(1.0 / 32.0);
    let walls = Collider::aabb([r, r], [S::ONE - r, s(2.0)], Side::Inside).map_err(bad)?;
    let walls = ProjectionContact::new(walls, s(0.5), s(0.25)).map_err(bad)?;
    let pairs =
        ParticleCollisions::new(r, s(0.5), s(0.25), [0_u64; BOX_PARTICLES], [0_u32; BOX_PARTICLES]).map_err(bad)?;
    let mut integrator = Collide::new(SymplecticEuler, (pairs, walls));
    for _ in 0..BOX_STEPS {
        sys.step(&mut integrator, s(1.0 / 512.0))?;
    }
    Ok(digest(sys.positions(), sys.velocities()))
}

/// Runs every scenario, reporting `(name, digest or error)`; with `LARGE` also the one that
/// needs more RAM than a 16 KiB board has.
pub fn all<const LARGE: bool>(report: &mut dyn FnMut(&str, Result<u32, StepError>)) {
    report("oscillator-f32-forward-euler", oscillator::<f32, _>(ForwardEuler));
    report("oscillator-f32-rk4", oscillator::<f32, _>(Rk4));
    report("oscillator-q16.16-forward-euler", oscillator::<I16F16, _>(ForwardEuler));
    report("oscillator-q16.16-rk4", oscillator::<I16F16, _>(Rk4));
    report("oscillator-f32-backward-euler", oscillator::<f32, _>(motes::BackwardEuler::default()));
    report("lattice-f32-forward-euler", lattice_run::<f32, _, 1>(ForwardEuler));
    report("lattice-f32-midpoint", lattice_run::<f32, _, 3>(Midpoint));
    report("lattice-q16.16-forward-euler", lattice_run::<I16F16, _, 1>(ForwardEuler));
    // The Cortex-M0 board's 16 KiB of RAM cannot hold this one (3 scratch buffers, Q16.16's
    // deeper step) next to the construction's temporaries; see the README.
    if LARGE {
        report("lattice-q16.16-midpoint", lattice_run::<I16F16, _, 3>(Midpoint));
    }
    report("membrane-q16.16-backward-euler", membrane_run::<I16F16>());
    report("particles-f32-symplectic-euler", particles_in_box::<f32>());
    report("particles-q16.16-symplectic-euler", particles_in_box::<I16F16>());
}
