//! Fuzz harnesses for the library's steps: systems built from arbitrary bytes, invariants
//! checked after every step. Shared by the cargo-fuzz targets and by the stable regression
//! tests in `tests/suite/fuzz_regressions.rs`.

use arbitrary::{Result, Unstructured};
use motes::{
    AnchorSpring, BackwardEuler, Drag, DynSystem, Force, ForwardEuler, Gravity, GridSprings, Heun, ImplicitMidpoint,
    Midpoint, Particle, Rk4, Scalar, SolverSettings, Spring, StepError, SymplecticEuler, VelocityVerlet,
    ZeroLengthSpring,
};

/// The force set of every harness.
pub type Forces<S, const D: usize> =
    (Vec<Spring<S>>, Vec<ZeroLengthSpring<S>>, Vec<AnchorSpring<S, D>>, Gravity<S, D>, Drag<S>);
/// The system of every harness.
pub type Sys<S, const D: usize> = DynSystem<S, Forces<S, D>, D>;

/// A value for `S`: mostly moderate, sometimes zero, huge, tiny, negative, NaN or infinite
/// (those the scalar cannot hold become zero).
pub fn value<S: Scalar>(u: &mut Unstructured<'_>) -> Result<S> {
    let x = match u.int_in_range(0..=15)? {
        0 => f64::from_bits(u.arbitrary()?),
        1 => 0.0,
        2 => f64::from(u.int_in_range(-30..=30)?) * 1e3,
        3 => 1e-7 * f64::from(u.int_in_range(-100..=100)?),
        4 => [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, f64::MAX, f64::MIN_POSITIVE][u.choose_index(5)?],
        _ => f64::from(u.int_in_range(-1000..=1000)?) / 100.0,
    };
    Ok(S::from_f64(x).unwrap_or(S::ZERO))
}

fn vector<S: Scalar, const D: usize>(u: &mut Unstructured<'_>) -> Result<[S; D]> {
    let mut out = [S::ZERO; D];
    for c in &mut out {
        *c = value(u)?;
    }
    Ok(out)
}

/// The system of the `step_grid` harness: a lattice of `GridSprings` among other particles.
pub type GridSys<S, const D: usize> = DynSystem<S, (GridSprings<S>, Gravity<S, D>, Drag<S>), D>;

/// Bitwise snapshot of the state.
pub fn bits<S: Scalar, F: Force<S, D>, const D: usize>(sys: &DynSystem<S, F, D>) -> Vec<u64> {
    sys.positions().iter().chain(sys.velocities()).flatten().map(|c| c.to_f64().to_bits()).collect()
}

/// One step with integrator number `which`.
///
/// # Errors
///
/// The step's error.
pub fn step_with<S: Scalar, F: Force<S, D>, const D: usize>(
    sys: &mut DynSystem<S, F, D>,
    which: u8,
    dt: S,
    settings: SolverSettings<S>,
) -> core::result::Result<(), StepError> {
    match which % 8 {
        0 => sys.step(&mut ForwardEuler, dt),
        1 => sys.step(&mut SymplecticEuler, dt),
        2 => sys.step(&mut VelocityVerlet, dt),
        3 => sys.step(&mut Midpoint, dt),
        4 => sys.step(&mut Heun, dt),
        5 => sys.step(&mut Rk4, dt),
        6 => sys.step(&mut BackwardEuler::new(settings), dt),
        _ => sys.step(&mut ImplicitMidpoint::new(settings), dt),
    }
}

/// Builds an arbitrary system: up to 32 particles (mass, pinned), springs and anchors with
/// arbitrary (possibly invalid) indices and parameters, gravity, drag. `None` when the library
/// rejects it, which must be a typed error (it is: `Result`), never a panic.
pub fn arbitrary_system<S: Scalar, const D: usize>(u: &mut Unstructured<'_>) -> Result<Option<Sys<S, D>>> {
    let n = u.int_in_range(1..=32usize)?;
    let mut particles = Vec::with_capacity(n);
    for _ in 0..n {
        let (x, v) = (vector::<S, D>(u)?, vector::<S, D>(u)?);
        let p = if u.ratio(1, 5)? { Particle::pinned(x, v) } else { Particle::free(x, v, value(u)?) };
        match p {
            Ok(p) => particles.push(p),
            Err(_) => particles.push(Particle::pinned([S::ZERO; D], [S::ZERO; D]).expect("zero state is valid")),
        }
    }
    let mut springs = Vec::new();
    for _ in 0..u.int_in_range(0..=48)? {
        let (a, b) = (usize::from(u.arbitrary::<u8>()?) % (n + 2), usize::from(u.arbitrary::<u8>()?) % (n + 2));
        let s = Spring::new(a, b, value(u)?)
            .and_then(|s| s.with_rest_length(value(u).unwrap_or(S::ZERO)))
            .and_then(|s| s.with_damping(value(u).unwrap_or(S::ZERO)))
            .and_then(|s| s.with_axial_damping(value(u).unwrap_or(S::ZERO)));
        if let Ok(s) = s {
            springs.push(s);
        }
    }
    let mut compact = Vec::new();
    for _ in 0..u.int_in_range(0..=16)? {
        let (a, b) =
            (u32::from(u.arbitrary::<u8>()?) % (n as u32 + 2), u32::from(u.arbitrary::<u8>()?) % (n as u32 + 2));
        if let Ok(s) = ZeroLengthSpring::new(a, b, value(u)?).and_then(|s| s.with_damping(value(u).unwrap_or(S::ZERO)))
        {
            compact.push(s);
        }
    }
    let mut anchors = Vec::new();
    for _ in 0..u.int_in_range(0..=8)? {
        let p = usize::from(u.arbitrary::<u8>()?) % (n + 1);
        if let Ok(a) = AnchorSpring::new(p, vector(u)?, value(u)?, value(u)?) {
            anchors.push(a);
        }
    }
    let gravity = Gravity::new(vector(u)?).unwrap_or(Gravity::new([S::ZERO; D]).expect("zero gravity is valid"));
    let drag = Drag::new(value(u)?).unwrap_or(Drag::new(S::ZERO).expect("zero drag is valid"));
    Ok(DynSystem::new(&particles, (springs, compact, anchors, gravity, drag)).ok())
}

/// The `step_f32` / `step_fixed` invariants: no panic; every failure a typed step error with the
/// state bitwise unchanged (and, in fixed point, never `NonFinite`: overflow is reported as
/// such); every success leaves a finite state. Also drives prescribed motion, diagnostics and
/// (rarely) the stability advisor.
pub fn steps<S: Scalar, const D: usize>(u: &mut Unstructured<'_>) -> Result<()> {
    let Some(mut sys) = arbitrary_system::<S, D>(u)? else { return Ok(()) };
    drive(u, &mut sys)
}

/// The `step_grid` invariants, those of [`steps`], on a `GridSprings` lattice (1 to 7 x 1 to 7
/// nodes at an offset of 0 to 3, up to 2 particles after it) with arbitrary states, masses,
/// stiffness and damping, plus gravity and drag: the grid's flagged fast path, its checked
/// fallback and the integrators' use of `Evaluate::assign`.
pub fn grid_steps<S: Scalar, const D: usize>(u: &mut Unstructured<'_>) -> Result<()> {
    let (rows, cols) = (u.int_in_range(1..=7usize)?, u.int_in_range(1..=7usize)?);
    let offset = u.int_in_range(0..=3usize)?;
    let n = offset + rows * cols + u.int_in_range(0..=2usize)?;
    let mut particles = Vec::with_capacity(n);
    for _ in 0..n {
        let (x, v) = (vector::<S, D>(u)?, vector::<S, D>(u)?);
        let p = if u.ratio(1, 5)? { Particle::pinned(x, v) } else { Particle::free(x, v, value(u)?) };
        particles.push(p.unwrap_or(Particle::pinned([S::ZERO; D], [S::ZERO; D]).expect("zero state is valid")));
    }
    let (k, b) = (value(u)?, value(u)?);
    let grid = GridSprings::new(rows, cols, k).and_then(|g| g.with_damping(b));
    let Ok(grid) = grid else { return Ok(()) };
    // The bare grid half of the time, otherwise followed by gravity and drag: both are fused
    // into one pass (`fused_euler`), with the blocks (`assign_blocks`) as its fallback.
    if u.arbitrary()? {
        let mut sys = match DynSystem::new(&particles, grid.with_offset(offset)) {
            Ok(sys) => sys,
            Err(e @ motes::ConfigError::ParticleOutOfRange { .. }) => panic!("the grid fits the particles: {e}"),
            Err(_) => return Ok(()),
        };
        return drive(u, &mut sys);
    }
    let gravity = Gravity::new(vector(u)?).unwrap_or(Gravity::new([S::ZERO; D]).expect("zero gravity is valid"));
    let drag = Drag::new(value(u)?).unwrap_or(Drag::new(S::ZERO).expect("zero drag is valid"));
    let mut sys: GridSys<S, D> = match DynSystem::new(&particles, (grid.with_offset(offset), gravity, drag)) {
        Ok(sys) => sys,
        Err(e @ motes::ConfigError::ParticleOutOfRange { .. }) => panic!("the grid fits the particles: {e}"),
        Err(_) => return Ok(()), // e.g. a mass whose inverse does not fit: a typed error
    };
    drive(u, &mut sys)
}

/// Steps `sys` with arbitrary integrators and time steps, checking the [`steps`] invariants.
fn drive<S: Scalar, F: Force<S, D>, const D: usize>(
    u: &mut Unstructured<'_>,
    sys: &mut DynSystem<S, F, D>,
) -> Result<()> {
    let settings = SolverSettings {
        newton_iterations: u.int_in_range(0..=30)?,
        cg_iterations: u.int_in_range(0..=60)?,
        ..SolverSettings::default()
    };
    let n = sys.len();
    for _ in 0..u.int_in_range(1..=64)? {
        let dt: S = value(u)?;
        let which: u8 = u.arbitrary()?;
        let before = bits(sys);
        match step_with(sys, which, dt, settings) {
            Ok(()) => assert!(
                sys.positions().iter().chain(sys.velocities()).flatten().all(|c| c.is_finite()),
                "non-finite state after Ok"
            ),
            Err(e) => {
                assert_eq!(before, bits(sys), "state changed by a failed step: {e:?}");
                match e {
                    StepError::InvalidTimeStep
                    | StepError::Overflow { .. }
                    | StepError::NotConverged { .. }
                    | StepError::Unresolvable { .. } => {}
                    StepError::NonFinite { particle } => {
                        assert!(!S::IS_FIXED, "fixed point reported NonFinite");
                        assert!(particle < n);
                    }
                    other => panic!("unexpected step error {other:?}"),
                }
                if e == StepError::InvalidTimeStep {
                    assert!(!(dt.is_finite() && dt > S::ZERO), "valid dt {dt} rejected");
                }
            }
        }
        match u.int_in_range(0..=7)? {
            0 => {
                let i = usize::from(u.arbitrary::<u8>()?) % (n + 1);
                let x = vector::<S, D>(u)?;
                let ok = sys.set_position(i, x).is_ok();
                assert_eq!(ok, i < n && x.iter().all(|c| c.is_finite()));
            }
            1 => {
                let _ = sys.diagnostics();
            }
            2 if u.ratio(1, 16)? => {
                let _ = sys.stable_dt::<ForwardEuler>();
            }
            _ => {}
        }
    }
    Ok(())
}

/// Dispatches a harness over D = 1, 2, 3 by the first byte.
#[macro_export]
macro_rules! by_dimension {
    ($u:expr, $f:ident::<$s:ty>) => {
        match $u.int_in_range(1..=3u8)? {
            1 => $f::<$s, 1>($u),
            2 => $f::<$s, 2>($u),
            _ => $f::<$s, 3>($u),
        }
    };
}

/// The `energy` invariant. Passive systems (zero-rest-length springs and anchors with
/// stiffness and damping >= 0, drag, pinned particles at rest, no gravity, no prescribed
/// motion), in f64:
///
/// - backward Euler (any dt): total energy never rises, up to the solver tolerance:
///   `E_{n+1} <= E_n + 1e-9 (E_0 + 1)`;
/// - symplectic Euler at `dt = a * limit` (advisor, `a` in [0.05, 0.5]): with
///   `alpha = dt sqrt(stiffness bound) / 2 <= a`, the energy stays within
///   `E_n <= E_0 (1 + alpha) / (1 - alpha) + 1e-9`, the bound the scheme's modified energy gives
///   for every undamped mode (damping only removes energy).
pub fn energy<const D: usize>(u: &mut Unstructured<'_>) -> Result<()> {
    let n = u.int_in_range(1..=16usize)?;
    let mut particles = Vec::new();
    for _ in 0..n {
        let x: [f64; D] =
            core::array::from_fn(|_| u.int_in_range(-100..=100).map_or(0.0, |v: i32| f64::from(v) / 50.0));
        let v: [f64; D] =
            core::array::from_fn(|_| u.int_in_range(-100..=100).map_or(0.0, |v: i32| f64::from(v) / 50.0));
        particles.push(if u.ratio(1, 4)? {
            Particle::pinned(x, [0.0; D]).expect("finite")
        } else {
            Particle::free(x, v, f64::from(u.int_in_range(1..=100)?) / 10.0).expect("positive mass")
        });
    }
    let param = |u: &mut Unstructured<'_>, max: i32| -> Result<f64> { Ok(f64::from(u.int_in_range(0..=max)?) / 10.0) };
    let mut springs = Vec::new();
    for _ in 0..u.int_in_range(0..=32)? {
        let (a, b) = (u.choose_index(n)?, u.choose_index(n)?);
        if a != b {
            springs
                .push(Spring::new(a, b, param(u, 1000)?).expect("k >= 0").with_damping(param(u, 50)?).expect("b >= 0"));
        }
    }
    let mut anchors = Vec::new();
    for _ in 0..u.int_in_range(0..=4)? {
        anchors.push(AnchorSpring::new(u.choose_index(n)?, [0.0; D], param(u, 1000)?, param(u, 50)?).expect("valid"));
    }
    let forces = (
        springs,
        Vec::new(),
        anchors,
        Gravity::new([0.0; D]).expect("zero"),
        Drag::new(param(u, 20)?).expect("c >= 0"),
    );
    let mut sys: Sys<f64, D> = DynSystem::new(&particles, forces).expect("valid passive system");
    let e0 = sys.diagnostics().expect("f64").total;
    let steps = u.int_in_range(1..=200)?;
    if u.arbitrary()? {
        let dt = f64::from(u.int_in_range(1..=10_000)?) / 1000.0;
        let mut be = BackwardEuler::new(SolverSettings { newton_iterations: 20, ..SolverSettings::default() });
        let mut last = e0;
        for _ in 0..steps {
            if sys.step(&mut be, dt).is_err() {
                return Ok(()); // a typed NotConverged is allowed; energy is only checked on success
            }
            let e = sys.diagnostics().expect("f64").total;
            assert!(e <= last + 1e-9 * (e0 + 1.0), "backward Euler energy rose {last} -> {e} (dt {dt})");
            last = e;
        }
    } else {
        let bounds = sys.stability_bounds().expect("f64");
        let limit = bounds.stable_dt::<SymplecticEuler>();
        if !limit.is_finite() || limit <= 0.0 {
            return Ok(());
        }
        let a = f64::from(u.int_in_range(5..=50)?) / 100.0;
        let dt = a * limit;
        let alpha = dt * bounds.stiffness.sqrt() / 2.0;
        assert!(alpha <= a + 1e-9, "advisor limit above 2 / w: alpha {alpha}");
        let bound = e0 * (1.0 + alpha) / (1.0 - alpha) + 1e-9;
        for _ in 0..steps {
            sys.step(&mut SymplecticEuler, dt).expect("stable step");
            let e = sys.diagnostics().expect("f64").total;
            assert!(e <= bound, "symplectic Euler energy {e} above {bound} (E0 {e0}, alpha {alpha})");
        }
    }
    Ok(())
}

/// The `differential` invariant: a well-conditioned system (masses 0.5..2, stiffness 0.1..10,
/// damping 0..1, states in [-1, 1]) stepped with an explicit integrator at a quarter of the
/// advisor's limit gives the same positions in f32 as in f64 within
/// `1e-5 * scale * (1 + steps)`, and in Q16.16 within `2e-3 * scale * (1 + steps)`,
/// `scale = 1 + max |x0| + max |v0|`: each format's per-step rounding (f32 2^-24, Q16.16 2^-16,
/// times the few dozen operations of a step) accumulated linearly by a stable system. The
/// systems are linear (zero-rest-length springs): with rest lengths they can buckle, and a
/// spring whose ends come close is ill-conditioned (its direction `d / |d|` carries the format's
/// absolute rounding of `d` relative to `|d|`); the fuzzer showed both at once.
pub fn differential<const D: usize>(u: &mut Unstructured<'_>) -> Result<()> {
    let n = u.int_in_range(1..=12usize)?;
    let unit = |u: &mut Unstructured<'_>| -> Result<f64> { Ok(f64::from(u.int_in_range(-64..=64)?) / 64.0) };
    let mut specs = Vec::new();
    for _ in 0..n {
        let x: Vec<f64> = (0..D).map(|_| unit(u)).collect::<Result<_>>()?;
        let v: Vec<f64> = (0..D).map(|_| unit(u)).collect::<Result<_>>()?;
        let m = if u.ratio(1, 5)? { None } else { Some(0.5 + f64::from(u.int_in_range(0..=6)?) / 4.0) };
        specs.push((x, v, m));
    }
    let mut springs = Vec::new();
    for _ in 0..u.int_in_range(0..=24)? {
        let (a, b) = (u.choose_index(n)?, u.choose_index(n)?);
        let k = 0.1 + f64::from(u.int_in_range(0..=99)?) / 10.0;
        let c = f64::from(u.int_in_range(0..=8)?) / 8.0;
        // Zero rest length only: a spring with rest length makes the system nonlinear, and a
        // compressed one physically unstable (buckling), where f32 and f64 trajectories part
        // exponentially whatever the integrator (found by this target; see fuzz/README.md).
        let rest = 0.0;
        if a != b {
            springs.push((a, b, k, c, rest));
        }
    }
    let which: u8 = u.int_in_range(0..=7)?;
    let steps = u.int_in_range(1..=200usize)?;
    fn build<S: Scalar, const D: usize>(
        specs: &[(Vec<f64>, Vec<f64>, Option<f64>)],
        springs: &[(usize, usize, f64, f64, f64)],
    ) -> Sys<S, D> {
        let s = |x: f64| S::from_f64(x).expect("moderate values fit");
        let particles: Vec<Particle<S, D>> = specs
            .iter()
            .map(|(x, v, m)| {
                let (x, v) = (core::array::from_fn(|k| s(x[k])), core::array::from_fn(|k| s(v[k])));
                m.map_or_else(|| Particle::pinned(x, v), |m| Particle::free(x, v, s(m))).expect("valid")
            })
            .collect();
        let springs = springs
            .iter()
            .map(|&(a, b, k, c, l)| {
                Spring::new(a, b, s(k))
                    .and_then(|x| x.with_damping(s(c)))
                    .and_then(|x| x.with_rest_length(s(l)))
                    .expect("valid")
            })
            .collect();
        DynSystem::new(
            &particles,
            (
                springs,
                Vec::new(),
                Vec::new(),
                Gravity::new([S::ZERO; D]).expect("zero"),
                Drag::new(S::ZERO).expect("zero"),
            ),
        )
        .expect("valid")
    }
    let mut wide = build::<f64, D>(&specs, &springs);
    let limit = match which {
        0 => wide.stable_dt::<ForwardEuler>(),
        1 => wide.stable_dt::<SymplecticEuler>(),
        2 => wide.stable_dt::<VelocityVerlet>(),
        3 => wide.stable_dt::<Midpoint>(),
        4 => wide.stable_dt::<Heun>(),
        5 => wide.stable_dt::<Rk4>(),
        // implicit schemes: any dt is stable; the one Forward Euler would need, or 0.05
        _ => Ok(wide.stable_dt::<ForwardEuler>().expect("f64").clamp(0.01, 0.05) * 4.0),
    }
    .expect("f64");
    if !(limit.is_finite() && limit > 1e-3) {
        return Ok(());
    }
    let dt = (0.25 * limit).min(0.1);
    let scale = 1.0 + specs.iter().flat_map(|(x, v, _)| x.iter().chain(v)).fold(0.0_f64, |m, c| m.max(c.abs()));
    let mut single = build::<f32, D>(&specs, &springs);
    let mut q = build::<fixed::types::I16F16, D>(&specs, &springs);
    let settings = SolverSettings::default();
    for step in 0..steps {
        // The fixed-point dt differs from f64's by up to 2^-17; compare at the same dt.
        let qdt = fixed::types::I16F16::from_f64(dt).expect("dt fits");
        let dt = qdt.to_f64();
        step_with(&mut wide, which, dt, SolverSettings::default()).expect("stable f64 step");
        #[allow(clippy::cast_possible_truncation)]
        step_with(&mut single, which, dt as f32, SolverSettings::default()).expect("stable f32 step");
        let q_result = step_with(&mut q, which, qdt, settings);
        let q_ok = q_result.is_ok();
        // A fixed-point overflow while the f64 run stays a hundredth of the range inside is
        // spurious: a failure (the f64 state after the step, which Q16.16 failed to reach).
        let largest = wide.positions().iter().chain(wide.velocities()).flatten().fold(0.0_f64, |m, c| m.max(c.abs()));
        if let Err(StepError::Overflow { .. }) = q_result {
            assert!(largest > 327.0, "spurious q16.16 overflow at step {step} (f64 reaches {largest})");
        }
        let tol32 = 1e-5 * scale * (1 + step) as f64;
        let tolq = 2e-3 * scale * (1 + step) as f64;
        for ((a, b), c) in wide.positions().iter().zip(single.positions()).zip(q.positions()) {
            for k in 0..D {
                let d32 = (a[k] - f64::from(b[k])).abs();
                assert!(d32 <= tol32, "f32 deviates by {d32} > {tol32} at step {step}");
                if q_ok {
                    let dq = (a[k] - c[k].to_f64()).abs();
                    assert!(dq <= tolq, "q16.16 deviates by {dq} > {tolq} at step {step}");
                }
            }
        }
        if !q_ok {
            break; // overflow in Q16.16 is reported, not wrapped: the comparison ends there
        }
    }
    Ok(())
}

/// Runs `f` on the bytes, ignoring running out of data.
pub fn run(data: &[u8], f: impl FnOnce(&mut Unstructured<'_>) -> Result<()>) {
    let mut u = Unstructured::new(data);
    let _ = f(&mut u);
}
