//! Implicit integrators: backward Euler and the implicit midpoint rule, solved by Newton's
//! method with a matrix-free conjugate-gradient linear solve (Baraff and Witkin, "Large steps in
//! cloth simulation", SIGGRAPH 1998).

use super::{Integrator, Workspace, axpy, buffers, commit, halve, overflow};
use crate::vector::{add_scaled, dot, scale, sub};
use crate::{Force, Scalar, State, StepError};

/// Iteration caps and tolerances of the implicit solve.
///
/// A step of length `h` solves for the new velocity `v'` the nonlinear system
/// `R(v') = M (v' - v) - h f(x + h v', v') = 0`. Each Newton iteration solves
/// `(M - h df/dv - h^2 df/dx) dv = -R` by conjugate gradients (matrix-free, through
/// [`Force::jacobian_product`]); pinned particles' rows are removed exactly (their velocity is
/// not an unknown). The step converges when the residual in velocity units, `max |R_i| / m_i`,
/// is at most `tolerance * max(1, max |v'_i|)`; if that takes more than `newton_iterations`
/// iterations (halvings of a Newton step that increased the residual count as iterations) the
/// step fails with [`StepError::NotConverged`] and the state is unchanged. Each CG
/// solve stops when its residual norm has fallen by `cg_tolerance` or after `cg_iterations`
/// iterations (an inexact Newton step is fine: the Newton test above decides).
///
/// # Examples
///
/// ```
/// use mote::SolverSettings;
/// let s = SolverSettings::<f64>::default();
/// assert_eq!((s.newton_iterations, s.cg_iterations), (100, 200));
/// assert!(s.tolerance < 1e-9);
/// let q = SolverSettings::<fixed::types::I16F16>::default();
/// assert_eq!(q.tolerance.to_bits(), 16); // 16 ulp: fixed point cannot do much better
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct SolverSettings<S> {
    /// Newton iterations allowed per step.
    pub newton_iterations: u32,
    /// Conjugate-gradient iterations allowed per Newton iteration.
    pub cg_iterations: u32,
    /// Newton tolerance (relative, with a floor of 1, on the velocity-unit residual).
    pub tolerance: S,
    /// Relative reduction of the CG residual norm at which a linear solve stops.
    pub cg_tolerance: S,
}

impl<S: Scalar> Default for SolverSettings<S> {
    /// 100 Newton and 200 CG iterations (a stiff spring with rest length, compressed during the
    /// iteration, has its Jacobian clamped and can need dozens). Tolerances, with `eps` the scalar's resolution at 1:
    /// floats `eps^(2/3)` (f64 3.7e-11, f32 2.4e-5) and `eps^(1/2)` for CG; fixed point 16 `eps`
    /// (Q16.16 2.4e-4), a few times the rounding floor of the residual, and 4 `eps` for CG.
    fn default() -> Self {
        let eps = S::EPSILON.to_f64();
        let (newton, cg) =
            if S::IS_FIXED { (16.0 * eps, 4.0 * eps) } else { (libm::pow(eps, 2.0 / 3.0), libm::sqrt(eps)) };
        let pick = |t: f64| S::from_f64(t).unwrap_or(S::EPSILON);
        Self { newton_iterations: 100, cg_iterations: 200, tolerance: pick(newton), cg_tolerance: pick(cg) }
    }
}

/// The state at the start of the step: positions, velocities, masses, inverse masses.
type Frozen<'a, S, const D: usize> = (&'a [[S; D]], &'a [[S; D]], &'a [S], &'a [S]);

/// Solves one backward-Euler step of length `h`: on success `vn` holds `v'` and `xn` holds
/// `x + h v'`. Uses four more buffers. Returns the Newton iterations used.
#[allow(clippy::too_many_arguments)]
fn solve<S: Scalar, const D: usize, F: Force<S, D> + ?Sized>(
    settings: &SolverSettings<S>,
    (position, velocity, mass, inv_mass): Frozen<'_, S, D>,
    forces: &F,
    h: S,
    [vn, xn, f, r, p, dv]: [&mut [[S; D]]; 6],
) -> Result<u32, StepError> {
    let none = StepError::Overflow { particle: None };
    let h2 = h.checked_mul(h).ok_or(none)?;
    let (cx, cv) = (S::ZERO.checked_sub(h2).ok_or(none)?, S::ZERO.checked_sub(h).ok_or(none)?);
    vn.copy_from_slice(velocity.get(..vn.len()).ok_or(none)?);
    // Residual at the last accepted iterate, and halvings of the current Newton step so far.
    let mut accepted: Option<S> = None;
    let mut halvings = 0;
    for iteration in 0..=settings.newton_iterations {
        // x' = x + h v', f = f(x', v'), rhs r = h f - M (v' - v) (zero on pinned rows).
        for (i, ((xn, vn), x)) in xn.iter_mut().zip(vn.iter()).zip(position).enumerate() {
            *xn = axpy(*x, h, *vn).ok_or(overflow(i))?;
        }
        super::evaluate(forces, xn, vn, mass, f)?;
        let mut worst = S::ZERO;
        let mut finite = true;
        let mut speed = S::ONE;
        for (i, ((r, f), ((vn, v), (&m, &w)))) in
            r.iter_mut().zip(f.iter()).zip(vn.iter().zip(velocity).zip(mass.iter().zip(inv_mass))).enumerate()
        {
            let e = overflow(i);
            *r = if m == S::ZERO {
                [S::ZERO; D]
            } else {
                sub(scale(h, *f).ok_or(e)?, scale(m, sub(*vn, *v).ok_or(e)?).ok_or(e)?).ok_or(e)?
            };
            for (rc, vc) in r.iter().zip(vn) {
                let res = rc.checked_abs().ok_or(e)?.checked_mul(w).ok_or(e)?;
                finite &= res.is_finite();
                if res > worst {
                    worst = res;
                }
                let s = vc.checked_abs().ok_or(e)?;
                if s > speed {
                    speed = s;
                }
            }
        }
        if !finite {
            return Err(StepError::NonFinite {
                particle: r.iter().position(|r| !crate::vector::is_finite(r)).unwrap_or(0),
            });
        }
        if worst <= settings.tolerance.checked_mul(speed).ok_or(none)? {
            return Ok(iteration);
        }
        if iteration == settings.newton_iterations {
            break;
        }
        // Backtracking: a Newton step that increased the residual is halved (up to 8 times)
        // before the next linear solve; far from the solution of a stiff nonlinear spring, full
        // steps can overshoot.
        if accepted.is_some_and(|a| worst > a) && halvings < 8 {
            halvings += 1;
            for (i, (vn, dv)) in vn.iter_mut().zip(dv.iter_mut()).enumerate() {
                for (v, d) in vn.iter_mut().zip(dv.iter_mut()) {
                    *d = crate::force::half(*d).ok_or(overflow(i))?;
                    *v = v.checked_sub(*d).ok_or(overflow(i))?;
                }
            }
            continue;
        }
        accepted = Some(worst);
        halvings = 0;
        conjugate_gradient(settings, State { position: xn, velocity: vn, mass }, forces, (cx, cv), [r, p, f, dv])?;
        for (i, (vn, dv)) in vn.iter_mut().zip(dv.iter()).enumerate() {
            *vn = crate::vector::add(*vn, *dv).ok_or(overflow(i))?;
        }
    }
    Err(StepError::NotConverged { iterations: settings.newton_iterations })
}

/// Solves `(M + cv df/dv + cx df/dx) dv = r` (`cx = -h^2`, `cv = -h`) by conjugate gradients,
/// pinned rows held at zero. `r` is consumed as the CG residual, `ap` is scratch.
fn conjugate_gradient<S: Scalar, const D: usize, F: Force<S, D> + ?Sized>(
    settings: &SolverSettings<S>,
    state: State<'_, S, D>,
    forces: &F,
    (cx, cv): (S, S),
    [r, p, ap, dv]: [&mut [[S; D]]; 4],
) -> Result<(), StepError> {
    let none = StepError::Overflow { particle: None };
    dv.fill([S::ZERO; D]);
    // CG is linear in the right-hand side: scale it by 2^k so that its largest component is in
    // [1/2, 1), solve, and scale back. Exact for floats (powers of two); in fixed point it keeps
    // the inner products (sums of squares) from underflowing to zero, and in floats from
    // overflowing.
    let doublings = normalise(r)?;
    // (a zip, not `copy_from_slice`: that panics on a length mismatch the optimiser cannot
    // rule out here, and the panic-never link check in firmware/ would fail)
    for (p, r) in p.iter_mut().zip(r.iter()) {
        *p = *r;
    }
    let mut rr = dot_all(r, r)?;
    let stop = rr.checked_mul(settings.cg_tolerance.checked_mul(settings.cg_tolerance).ok_or(none)?).ok_or(none)?;
    for _ in 0..settings.cg_iterations {
        if rr <= stop || rr == S::ZERO {
            break;
        }
        // ap = J p
        for (i, (ap, (p, &m))) in ap.iter_mut().zip(p.iter().zip(state.mass)).enumerate() {
            *ap = scale(m, *p).ok_or(overflow(i))?;
        }
        forces.jacobian_product(&state, cx, cv, p, ap)?;
        for (ap, &m) in ap.iter_mut().zip(state.mass) {
            if m == S::ZERO {
                *ap = [S::ZERO; D];
            }
        }
        let pap = dot_all(p, ap)?;
        if pap.partial_cmp(&S::ZERO) != Some(core::cmp::Ordering::Greater) {
            break; // not positive definite along p (or underflow): keep the iterate so far
        }
        let alpha = rr.checked_div(pap).ok_or(none)?;
        let neg_alpha = S::ZERO.checked_sub(alpha).ok_or(none)?;
        for (i, ((dv, r), (p, ap))) in dv.iter_mut().zip(r.iter_mut()).zip(p.iter().zip(ap.iter())).enumerate() {
            *dv = add_scaled(*dv, alpha, *p).ok_or(overflow(i))?;
            *r = add_scaled(*r, neg_alpha, *ap).ok_or(overflow(i))?;
        }
        let next = dot_all(r, r)?;
        let beta = if rr == S::ZERO { S::ZERO } else { next.checked_div(rr).ok_or(none)? };
        rr = next;
        for (i, (p, r)) in p.iter_mut().zip(r.iter()).enumerate() {
            *p = add_scaled(*r, beta, *p).ok_or(overflow(i))?;
        }
    }
    rescale(dv, -doublings)
}

/// Scales `r` by a power of two so that its largest component magnitude is in [1/2, 1)
/// (nothing for a zero `r`; at most 126 halvings or doublings); returns the exponent `e` of the
/// factor `2^e`.
fn normalise<S: Scalar, const D: usize>(r: &mut [[S; D]]) -> Result<i32, StepError> {
    let none = StepError::Overflow { particle: None };
    let mut largest = S::ZERO;
    for (i, c) in r.iter().enumerate().flat_map(|(i, r)| r.iter().map(move |c| (i, c))) {
        let a = c.checked_abs().ok_or(overflow(i))?;
        if a > largest {
            largest = a;
        }
    }
    let half = crate::force::half(S::ONE).ok_or(none)?;
    let mut exponent = 0;
    while largest >= S::ONE && exponent > -126 {
        largest = crate::force::half(largest).ok_or(none)?;
        exponent -= 1;
    }
    while largest < half && largest > S::ZERO && exponent < 126 {
        largest = largest.checked_add(largest).ok_or(none)?;
        exponent += 1;
    }
    rescale(r, exponent)?;
    Ok(exponent)
}

/// Multiplies `r` by `2^exponent`, by repeated doubling or halving (exact for floats away from
/// the subnormals; halving rounds to nearest even in fixed point).
fn rescale<S: Scalar, const D: usize>(r: &mut [[S; D]], exponent: i32) -> Result<(), StepError> {
    for _ in 0..exponent.unsigned_abs() {
        for (i, r) in r.iter_mut().enumerate() {
            for c in r {
                *c = if exponent > 0 { c.checked_add(*c) } else { crate::force::half(*c) }.ok_or(overflow(i))?;
            }
        }
    }
    Ok(())
}

/// `sum_i a_i . b_i`.
fn dot_all<S: Scalar, const D: usize>(a: &[[S; D]], b: &[[S; D]]) -> Result<S, StepError> {
    let mut acc = S::ZERO;
    for (i, (a, b)) in a.iter().zip(b).enumerate() {
        acc = acc.checked_add(dot(*a, *b).ok_or(overflow(i))?).ok_or(overflow(i))?;
    }
    Ok(acc)
}

/// Backward (implicit) Euler, the right-rectangle rule:
///
/// ```text
/// v_{k+1} = v_k + (dt / m) f(x_{k+1}, v_{k+1})
/// x_{k+1} = x_k + dt v_{k+1}
/// ```
///
/// solved by Newton-CG as [`SolverSettings`] describes.
///
/// - Order 1.
/// - Stability: A-stable (and L-stable): every damped linear system decays for every `dt`;
///   it also damps undamped oscillations (numerical dissipation grows with `w dt`), so energy
///   decays.
/// - Cost: per Newton iteration one force evaluation and one CG solve (one Jacobian product
///   per CG iteration). Linear forces (zero-rest-length springs, anchors, drag) converge in one
///   Newton iteration, up to the CG tolerance.
/// - Scratch: six buffers, `6 D * size_of::<S>()` bytes per particle.
///
/// # Examples
///
/// ```
/// use mote::{AnchorSpring, BackwardEuler, Particle, System};
/// // stiff: k = 1e4, dt = 0.1 is 500 times Forward Euler's limit b / k = 2e-4 ... and stable
/// let mut sys = System::new([Particle::free([1.0_f64], [0.0], 1.0)?], [AnchorSpring::new(0, [0.0], 1e4, 2.0)?])?
///     .with_scratch::<6>();
/// let mut be = BackwardEuler::default();
/// for _ in 0..10 {
///     sys.step(&mut be, 0.1)?;
/// }
/// assert!(sys.position(0).unwrap()[0].abs() < 1e-2);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct BackwardEuler<S> {
    /// Caps and tolerances.
    pub settings: SolverSettings<S>,
    /// Newton iterations of the last successful step.
    pub last_iterations: u32,
}

impl<S: Scalar> Default for BackwardEuler<S> {
    /// Default [`SolverSettings`].
    fn default() -> Self {
        Self::new(SolverSettings::default())
    }
}

impl<S: Scalar> BackwardEuler<S> {
    /// Backward Euler with the given solver settings.
    #[must_use]
    pub const fn new(settings: SolverSettings<S>) -> Self {
        Self { settings, last_iterations: 0 }
    }
}

impl<S: Scalar, const D: usize> Integrator<S, D> for BackwardEuler<S> {
    const NAME: &'static str = "backward-euler";
    const SCRATCH: usize = 6;
    const UNCONDITIONALLY_STABLE: bool = true;

    fn step<F: Force<S, D> + ?Sized>(&mut self, ws: Workspace<'_, S, D>, forces: &F, dt: S) -> Result<(), StepError> {
        let Workspace { position, velocity, mass, inv_mass, scratch } = ws;
        let [vn, xn, f, r, p, dv] = buffers::<S, D, 6>(scratch, position.len())?;
        let state = (&*position, &*velocity, mass, inv_mass);
        let iterations = solve(&self.settings, state, forces, dt, [&mut *vn, &mut *xn, f, r, p, dv])?;
        // `solve` left v' in vn and x + dt v' in xn.
        commit(position, velocity, xn, vn)?;
        self.last_iterations = iterations;
        Ok(())
    }
}

/// The implicit midpoint rule: the derivative at the average of the old and new states.
///
/// ```text
/// x_{k+1} = x_k + dt v_m,   v_{k+1} = v_k + (dt / m) f(x_m, v_m),
/// x_m = (x_k + x_{k+1}) / 2, v_m = (v_k + v_{k+1}) / 2
/// ```
///
/// Equivalently `v_m` is a backward-Euler step of `dt / 2`, and the new state its linear
/// extrapolation (`v_{k+1} = 2 v_m - v_k`, `x_{k+1} = x_k + dt v_m`); that is how it is solved,
/// by the same Newton-CG as [`BackwardEuler`].
///
/// - Order 2.
/// - Stability: A-stable, and symplectic: undamped linear oscillations keep their energy
///   exactly (up to the solver tolerance) for every `dt`; damped ones decay for every `dt`.
/// - Cost: as [`BackwardEuler`].
/// - Scratch: six buffers, `6 D * size_of::<S>()` bytes per particle.
///
/// # Examples
///
/// ```
/// use mote::{AnchorSpring, ImplicitMidpoint, Particle, System};
/// let mut sys = System::new([Particle::free([1.0_f64], [0.0], 1.0)?], [AnchorSpring::new(0, [0.0], 1.0, 0.0)?])?
///     .with_scratch::<6>();
/// let mut im = ImplicitMidpoint::default();
/// let e0 = sys.diagnostics()?.total;
/// for _ in 0..100 {
///     sys.step(&mut im, 0.5)?;
/// }
/// assert!((sys.diagnostics()?.total - e0).abs() < 1e-9);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ImplicitMidpoint<S> {
    /// Caps and tolerances.
    pub settings: SolverSettings<S>,
    /// Newton iterations of the last successful step.
    pub last_iterations: u32,
}

impl<S: Scalar> Default for ImplicitMidpoint<S> {
    /// Default [`SolverSettings`].
    fn default() -> Self {
        Self::new(SolverSettings::default())
    }
}

impl<S: Scalar> ImplicitMidpoint<S> {
    /// The implicit midpoint rule with the given solver settings.
    #[must_use]
    pub const fn new(settings: SolverSettings<S>) -> Self {
        Self { settings, last_iterations: 0 }
    }
}

impl<S: Scalar, const D: usize> Integrator<S, D> for ImplicitMidpoint<S> {
    const NAME: &'static str = "implicit-midpoint";
    const SCRATCH: usize = 6;
    const UNCONDITIONALLY_STABLE: bool = true;

    fn step<F: Force<S, D> + ?Sized>(&mut self, ws: Workspace<'_, S, D>, forces: &F, dt: S) -> Result<(), StepError> {
        let Workspace { position, velocity, mass, inv_mass, scratch } = ws;
        let [vm, xn, f, r, p, dv] = buffers::<S, D, 6>(scratch, position.len())?;
        let state = (&*position, &*velocity, mass, inv_mass);
        let iterations = solve(&self.settings, state, forces, halve(dt)?, [&mut *vm, &mut *xn, f, r, p, dv])?;
        let two = S::ONE.checked_add(S::ONE).ok_or(StepError::Overflow { particle: None })?;
        for (i, ((vm, xn), (x, v))) in
            vm.iter_mut().zip(xn.iter_mut()).zip(position.iter().zip(velocity.iter())).enumerate()
        {
            *xn = axpy(*x, dt, *vm).ok_or(overflow(i))?;
            *vm = sub(scale(two, *vm).ok_or(overflow(i))?, *v).ok_or(overflow(i))?;
        }
        commit(position, velocity, xn, vm)?;
        self.last_iterations = iterations;
        Ok(())
    }
}
