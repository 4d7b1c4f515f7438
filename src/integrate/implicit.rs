//! Implicit integrators: backward Euler and the implicit midpoint rule, solved by Newton's
//! method with a matrix-free conjugate-gradient linear solve (Baraff and Witkin, "Large steps in
//! cloth simulation", SIGGRAPH 1998).

use super::{Integrator, Scheme, Workspace, axpy, buffers, commit, halve, overflow};
use crate::vector::{add_scaled, dot, scale, sub};
use crate::{Derivative, Force, JacobianProduct, Scalar, State, StepError};

/// Iteration caps and tolerances of the implicit solve.
///
/// A step of length `h` solves for the new velocity `v'` the nonlinear system
/// `R(v') = h M^-1 f(x + h v', v') - (v' - v) = 0`. Each Newton iteration solves
/// `(M - h df/dv - h^2 df/dx) dv = M R` by conjugate gradients (matrix-free, through
/// [`Force::jacobian_product`]); pinned particles' rows are removed exactly (their velocity is
/// not an unknown). In fixed point the residual is formed in velocity units and the linear
/// system is scaled by powers of two so that the largest mass and the right-hand side are of
/// order 1: light nodes and short steps keep their bits (floats form `M R` directly: their
/// relative rounding loses nothing there).
///
/// Newton stops at the first of:
/// - **the tolerance**: every velocity-unit residual component beyond its rounding floor at
///   most `tolerance` (times `max(1, max |v'_i|)` in floats). The floor is `eps` in fixed point
///   (`h f / m` rounds to a unit; `eps` the scalar's resolution at 1) and
///   `eps (|h f_i| + |m_i (v'_i - v_i)|) / m_i` in floats. The new velocities are then within
///   about the tolerance of the step's exact solution (the system matrix is `M` plus a positive
///   semi-definite part, so the remaining correction `A^-1 M R` is no larger than `R` in the
///   mass norm) and the positions within `h` times it. These errors add up over steps where
///   the dynamics do not damp them: on the random networks of tests/suite/numerics.rs
///   (`dt` 2^-7 to 2^-9, up to 512 steps) the f32 default ends up to 2.5e-4 from f64, where
///   iterating to the resolution gives 6.4e-6. The floats' default is `eps^(3/4)`; fixed
///   point's is zero: iterate to the resolution, as a step stopped a few units short of its
///   solution moves towards the old velocity every time, an error that grows as `dt` shrinks.
///   Set `tolerance` to zero to iterate to the resolution in any scalar.
/// - the residual within its rounding floor everywhere, or a last Newton correction of at most
///   `4 eps` (times `max(1, max |v'_i|)` in floats);
/// - Newton stagnates (four iterations, halvings included, without reducing the residual, or
///   a correction halved down to one unit that does not; the floor is then the rounding of the
///   forces themselves, e.g. `l - L` of a stiff spring with rest length) at a residual of at
///   most `stall_tolerance` (times `max(1, max |v'_i|)` in floats) or, in floats, at most the
///   force's own rounding floor, `max_i h eps_x B_i / m_i` with `B_i` the
///   [`Force::row_bounds`] of `df/dx` at the step's start and `eps_x = eps max(1, max |x_j|)`
///   the positions' resolution, whichever is larger: the best iterate is the step. The floor
///   matters for light nodes among stiff forces (a tetrahedral mesh's corners in f32).
///   It stands in for `stall_tolerance` only when the solve reduced the residual of its load
///   (the first iterate's); a solve stalled within the floor that did not fails with
///   [`StepError::Unresolvable`]: its answer would be the old velocity, not the step (f32
///   positions far from the origin among stiff elements, whose forces round by as much as the
///   load).
/// - Fixed point only: the solve has taken a correction, its last full correction moves no
///   position by more than two units (`h |dv| <= 2 eps`) and the residual has not fallen in
///   two iterations in a row: the positions are at their resolution, and the best iterate is
///   the step. Fixed point forms the residual at the positions `x + h v'` rounded to the
///   format and corrects it to first order for what was rounded off
///   (`h M^-1 (df/dx) d`, [`Scalar::mul_rounding`]); what is left is the forces' own
///   rounding, which for stiff elements (a unit of position moving `h f / m` by more than the
///   step's load) no iterate gets below. A linear solve that broke down (an inner product
///   beyond the format) does not count as a correction.
///
/// Each Newton correction is a line search on the merit `|v' - v|_M^2 / 2 + U(x + h v')` (the
/// incremental potential where the forces have one) through its slope along the correction,
/// `dv . M R`, which needs no energy: a trial that increased the largest residual is halved
/// (up to 8 times) unless, in floats, the merit still falls at its end and the residual is
/// above the force's rounding floor; in floats a full step that reduced the residual but whose
/// slope at its end is above half that at its start (`dv . A dv`, from CG) is stretched by 2
/// or 4 (the power of two below the zero of the slope's linear model, at most 4: 8 overshot
/// more often than not on the plate below), and kept when it reduces the residual further.
/// In fixed point a trial that increased the largest residual is kept when the slope at its
/// end is at least `-dv . M dv / 2` (it has not overshot the merit's minimum by more than half
/// the way back; the forces' rounding, in every component, cancels in the sum). Trials count
/// as Newton iterations. On the corotated plate `scenarios/gmsh-plate.toml`
/// (`benches/plate-steps.sh`) with `mu = 100`, f64 backward Euler then converges at `dt`
/// 0.02 to 0.16 (it stalled from 0.04 without the slope), f32 at 0.02 and 0.04; with
/// `mu = 200`, f64 at 0.02 to 0.08 (it stalled from 0.04) and f32 at 0.02 and 0.04. Where it
/// does not, f64 reaches the iteration cap and f32 stalls within its forces' rounding with a
/// residual above its load's (`Unresolvable`).
///
/// A stagnated solve above `stall_tolerance`, or more than `newton_iterations` iterations
/// (halvings of a Newton step that increased the residual count as iterations) with a residual
/// above `stall_tolerance`, fail with [`StepError::NotConverged`] and the state is unchanged.
/// An iterate that overflows the fixed-point format is a Newton step that went too far: it is
/// halved, and if eight halvings do not help the step fails with `NotConverged`, never with
/// [`StepError::Overflow`] (which is reserved for the state the step starts from).
///
/// Each CG solve starts from its right-hand side scaled by a power of two to a largest
/// component in `[1/2, 1)` and stops when its residual is small enough, its largest component
/// is at most `4 eps`, it stagnates or diverges in rounding noise, or after `cg_iterations`
/// iterations; it never returns an iterate whose residual grew out of the rounding floor (an
/// inexact Newton step is fine: the Newton test above decides). Small enough: in floats, every
/// component of the linear residual in velocity units (`r_i / m_i`) at most
/// `max(goal / 2, eta |R|)`, `goal` the Newton tolerance above and `eta` a forcing term
/// (Eisenstat and Walker's second choice): `cg_tolerance` at the first Newton iteration, then
/// `0.9 (|R_k| / |R_k-1|)^2` capped by `cg_tolerance`. A linear force converges in one Newton
/// iteration; a nonlinear one is solved loosely while Newton is far from the solution. In fixed
/// point, the residual norm fallen by `cg_tolerance`.
///
/// Accuracy: floats as stated above (tests/suite/numerics.rs: on random nonlinear networks,
/// f32 and Q8.24 within 5e-6 and Q16.16 within 1.5e-3 of f64, as the explicit schemes are;
/// `benches/implicit.sh`: the 40 x 40 membrane `scenarios/membrane-stretch1.toml` in f32 is
/// within 2.2e-6 of f64 solved to rounding over its first 10 steps). Q16.16 on stiff
/// cantilevers (mu = lambda = 1000, 80 triangles, 100 steps of 0.05, tests/suite/fem.rs):
/// within 8.3e-4 of the f64 displacement over the run. Where the scaled linear system's inner
/// products leave the format (`h^2 mu / m` in the hundreds: that cantilever at `dt = 1/2`,
/// `scenarios/gmsh-beam.toml`), the step fails with `NotConverged`.
///
/// Cost (`benches/implicit.sh`, `motes run --verbose`): that membrane takes 1.1 Newton and
/// 15.6 CG iterations a step in f32 with the defaults (10 Newton and 78 CG iterations when
/// floats iterated to their resolution).
///
/// # Examples
///
/// ```
/// use motes::SolverSettings;
/// let s = SolverSettings::<f64>::default();
/// assert_eq!((s.newton_iterations, s.cg_iterations), (100, 200));
/// assert!(s.tolerance < 1e-11 && s.stall_tolerance < 1e-10);
/// let f = SolverSettings::<f32>::default();
/// assert!((f.tolerance - 6.4e-6).abs() < 1e-7); // eps^(3/4)
/// let q = SolverSettings::<fixed::types::I16F16>::default();
/// assert_eq!(q.tolerance.to_bits(), 0); // to the resolution
/// assert_eq!(q.stall_tolerance.to_bits(), 64); // accepted at stagnation: 64 units of rounding noise
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct SolverSettings<S> {
    /// Newton iterations allowed per step.
    pub newton_iterations: u32,
    /// Conjugate-gradient iterations allowed per Newton iteration.
    pub cg_iterations: u32,
    /// The velocity-unit residual at which Newton stops: relative to `max(1, max |v'|)` in
    /// floats, absolute in fixed point; zero iterates to the scalar's resolution.
    pub tolerance: S,
    /// The largest velocity-unit residual a stagnated (or capped) Newton solve accepts, in the
    /// units of `tolerance`.
    pub stall_tolerance: S,
    /// Floats: the cap of the CG forcing term (the linear residual relative to the Newton
    /// residual); fixed point: the relative reduction of the CG residual norm at which a linear
    /// solve stops.
    pub cg_tolerance: S,
}

impl<S: Scalar> Default for SolverSettings<S> {
    /// 100 Newton and 200 CG iterations (a stiff spring with rest length, compressed during the
    /// iteration, has its Jacobian clamped and can need dozens). Tolerances, with `eps` the
    /// scalar's resolution at 1: floats stop at `eps^(3/4)` (f64 1.8e-12, f32 6.4e-6: the
    /// membrane of `benches/implicit.sh` 2.2e-6 from f64 in f32, where `eps^(2/3)`, 2.4e-5,
    /// gave 8.1e-6 with CG stopped at a quarter of it), accept `eps^(2/3)` at stagnation
    /// (f64 3.7e-11, f32 2.4e-5), and cap the
    /// forcing term at `eps^(1/2)` (f32 3.5e-4: on that membrane and its corotated twin fewer
    /// CG iterations in all than a looser 0.1 or 0.01); fixed point iterates to its resolution,
    /// accepts 64 `eps` at stagnation (Q16.16 9.8e-4), the rounding noise of a residual summed
    /// over a few springs, and stops CG at 4 `eps`.
    fn default() -> Self {
        let eps = S::EPSILON.to_f64();
        let (newton, stall, cg) = if S::IS_FIXED {
            (0.0, 64.0 * eps, 4.0 * eps)
        } else {
            (libm::pow(eps, 0.75), libm::pow(eps, 2.0 / 3.0), libm::sqrt(eps))
        };
        let pick = |t: f64| S::from_f64(t).unwrap_or(S::EPSILON);
        Self {
            newton_iterations: 100,
            cg_iterations: 200,
            tolerance: S::from_f64(newton).unwrap_or(S::ZERO),
            stall_tolerance: pick(stall),
            cg_tolerance: pick(cg),
        }
    }
}

/// What the last successful step of an implicit scheme took: Newton iterations (halvings of a
/// step included) and conjugate-gradient iterations summed over them.
///
/// # Examples
///
/// ```
/// use motes::{AnchorSpring, BackwardEuler, Integrator, Particle, System};
/// let mut sys = System::new([Particle::free([1.0_f64], [0.0], 1.0)?], [AnchorSpring::new(0, [0.0], 1e4, 2.0)?])?
///     .with_scratch::<6>();
/// let mut be = BackwardEuler::default();
/// sys.step(&mut be, 0.1)?;
/// let stats = be.last_stats();
/// assert!(stats.newton >= 1 && stats.cg >= 1);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct SolveStats {
    /// Newton iterations.
    pub newton: u32,
    /// Conjugate-gradient iterations, all Newton iterations together.
    pub cg: u32,
}

/// The state at the start of the step, which the Newton iterations hold fixed.
#[derive(Clone, Copy)]
struct Frozen<'a, S, const D: usize> {
    position: &'a [[S; D]],
    velocity: &'a [[S; D]],
    mass: &'a [S],
    inv_mass: &'a [S],
}

/// Solves one backward-Euler step of length `h`: on success `vn` holds `v'` and `xn` holds
/// `x + h v'`. Uses four more buffers. Returns the Newton iterations used.
#[allow(clippy::too_many_arguments)]
fn solve<S: Scalar, const D: usize, F: Force<S, D> + ?Sized>(
    settings: &SolverSettings<S>,
    frozen: Frozen<'_, S, D>,
    forces: &F,
    h: S,
    [vn, xn, f, r, p, dv]: [&mut [[S; D]]; 6],
) -> Result<SolveStats, StepError> {
    let Frozen { velocity, mass, .. } = frozen;
    let mut cg_total: u32 = 0;
    let none = StepError::Overflow { particle: None };
    vn.copy_from_slice(velocity.get(..vn.len()).ok_or(none)?);
    let not_converged = StepError::NotConverged { iterations: settings.newton_iterations };
    // Residual at the last accepted iterate, and halvings of the current Newton step so far.
    let mut accepted: Option<S> = None;
    let mut halvings = 0;
    let mut search = Stretch { slope: None, stretched: None };
    // The last Newton correction was within the scalar's resolution of zero.
    let mut resolved = false;
    // Newton steps in a row that did not reduce the residual.
    let mut stalls = 0;
    // Fixed point: the accepted iterate is past a correction, and the last correction moved
    // no position by more than two units.
    let (mut corrected, mut placed) = (false, false);
    // The force's rounding floor (see `Acceptance`), computed when first asked.
    let mut floor: Option<S> = None;
    // The first iterate's residual (the load's) and the smallest of any iterate.
    let (mut initial, mut lowest): (Option<S>, Option<S>) = (None, None);
    let noise = |floor: &mut Option<S>, scratch: &mut [[S; D]]| {
        *floor.get_or_insert_with(|| force_noise(frozen, forces, h, scratch))
    };
    // Floats: the Newton tolerance in velocity units at this iterate, and the residual of the
    // last accepted iterate before the current one (for the forcing term).
    let (mut goal, mut previous): (S, Option<S>) = (S::ZERO, None);
    for iteration in 0..=settings.newton_iterations {
        let worst = match residual(frozen, forces, h, &*vn, [&mut *xn, &mut *f, &mut *r, &mut *p]) {
            Ok((worst, speed)) => {
                // Converged: within the residual's rounding floor, or after a correction at the
                // resolution; floats: within the tolerance; at the iteration cap, within the
                // tolerance.
                let last = iteration == settings.newton_iterations;
                goal = settings.tolerance.checked_mul(speed).ok_or(none)?;
                let load = *initial.get_or_insert(worst);
                lowest = Some(lowest.map_or(worst, |l| if worst < l { worst } else { l }));
                if resolved
                    || worst == S::ZERO
                    || worst <= goal
                    || (last && accepts(settings, [worst, speed], [lowest, Some(load)], || noise(&mut floor, &mut *p))?)
                {
                    return Ok(SolveStats { newton: iteration, cg: cg_total });
                }
                Some(worst)
            }
            // At a trial iterate (not the state the step starts from) an overflow belongs to
            // the iterate, not to the system: the Newton step is halved as one that
            // increased the residual.
            Err(StepError::Overflow { .. }) if accepted.is_some() => None,
            Err(e) => return Err(e),
        };
        if iteration == settings.newton_iterations {
            break;
        }
        // Backtracking: a Newton step that increased the residual is halved (up to 8 times)
        // before the next linear solve; far from the solution of a stiff nonlinear spring, full
        // steps can overshoot.
        let increased = worst.is_none_or(|w| accepted.is_some_and(|a| w > a));
        let reduced = worst.is_some_and(|w| accepted.is_none_or(|a| w < a));
        stalls = if reduced { 0 } else { stalls + 1 };
        if let (Some(best), false) = (accepted, reduced) {
            // Stagnation: four Newton steps in a row (halvings included) that do not reduce
            // the residual, or a correction halved down to one unit of resolution that does
            // not: the accepted iterate cannot be improved in this scalar (the residual's
            // floor is the rounding of the force itself, e.g. `l - L` of a stiff spring with
            // rest length). It is the solution when within the tolerance, and the step returns
            // it; a correction at the resolution that fails above the tolerance means the
            // solver cannot reach it here.
            let speed = speed_of(vn).ok_or(none)?;
            let resolution = largest(dv).is_some_and(|l| l <= S::EPSILON.checked_mul(speed).unwrap_or(l));
            // Fixed point: a solve past a correction, whose last full correction moves no
            // position by more than two units and which has not reduced the residual twice in
            // a row, has reached the positions' resolution: the residual left is the forces'
            // rounding, whatever its size. (Accepting at the first such iteration stopped
            // before the slow modes had settled, a cantilever 3.5e-4 further from f64; waiting
            // for four cost twice the iterations for no gain.)
            let placed = S::IS_FIXED && corrected && placed && stalls >= 2;
            let stagnant = stalls >= 4 || resolution;
            if placed
                || (stagnant && accepts(settings, [best, speed], [lowest, initial], || noise(&mut floor, &mut *p))?)
            {
                if worst.is_none_or(|w| w > best) {
                    // back to the accepted iterate (`vn` is it plus the current correction)
                    lengthen(vn, dv, S::ZERO.checked_sub(S::ONE).ok_or(none)?)?;
                    residual(frozen, forces, h, &*vn, [&mut *xn, &mut *f, &mut *r, &mut *p])?;
                }
                return Ok(SolveStats { newton: iteration, cg: cg_total });
            }
            if resolution {
                return Err(not_converged);
            }
        }
        // Floats: the slope of the merit along the correction at this trial, `dv . M R`
        // (`M R` is minus the gradient of the incremental potential `|v' - v|_M^2 / 2 + U(x')`
        // for forces that have one). A trial that increased the largest residual component
        // while the merit still falls at its end is kept, not halved, when the residual it
        // started from is above the force's rounding floor (below it the slope's sign is
        // noise): a corotated sheet in compression, whose Jacobian's definite part leaves that
        // component to later iterations, otherwise halves every step to 1/256 and stalls.
        // Fixed point: the largest component is the forces' rounding as soon as a unit of
        // position moves the force by more than the load (stiff elements), and the slope's
        // sign is read against the correction's own mass norm (see `kept_slope`).
        let descending = increased
            && worst.is_some()
            && if S::IS_FIXED {
                kept_slope(dv, r, mass)
            } else {
                dot_all(dv, r).is_ok_and(|g| g >= S::ZERO) && accepted.is_some_and(|a| a > noise(&mut floor, &mut *p))
            };
        // Floats: a full step that went less than half way to the merit's minimum is stretched
        if !S::IS_FIXED && search.moved(worst, accepted, vn, dv, r)? {
            continue;
        }
        if accepted.is_some() && increased && halvings < 8 && !descending {
            halvings += 1;
            retreat_half(vn, dv)?;
            continue;
        }
        // Eight halvings did not make the iterate computable: the solver cannot go on.
        let worst = worst.ok_or(not_converged)?;
        let target = if S::IS_FIXED { None } else { Some(forcing(settings, goal, worst, previous)?) };
        previous = Some(worst);
        corrected = accepted.is_some();
        accepted = Some(worst);
        halvings = 0;
        let state = State { position: &*xn, velocity: &*vn, mass };
        let solved = correction(settings, (frozen, state), forces, h, target, [&mut *r, &mut *p, &mut *f, &mut *dv]);
        // a correction beyond the format is a Newton step that cannot be taken
        let solved = solved.map_err(|e| if matches!(e, StepError::Overflow { .. }) { not_converged } else { e })?;
        cg_total = cg_total.saturating_add(solved.taken);
        // A correction of at most one unit of resolution (relative to the speed, in floats)
        // from a solve that settled: the iterate after it cannot be improved in this scalar,
        // whatever its residual's rounding floor is. (A solve that broke down, e.g. on an
        // inner product beyond the fixed-point format, leaves a small correction that says
        // nothing about the iterate.)
        let speed = speed_of(vn).ok_or(none)?;
        let unit = scaled(S::EPSILON, 4).and_then(|u| u.checked_mul(speed)).ok_or(none)?;
        resolved = solved.settled && largest(dv).is_some_and(|l| l <= unit);
        // fixed point: the correction moves positions (`h dv`) by at most two units
        placed = S::IS_FIXED
            && solved.settled
            && largest(dv).and_then(|l| h.checked_mul(l)).is_some_and(|l| l <= scaled(S::EPSILON, 2).unwrap_or(l));
        if !correct(vn, dv)? {
            return Err(not_converged);
        }
        search.slope = (!S::IS_FIXED && solved.curvature > S::ZERO).then_some(solved.curvature);
    }
    Err(StepError::NotConverged { iterations: settings.newton_iterations })
}

/// Fixed point: whether a trial that raised the largest residual component is kept, not
/// halved: the merit's slope at its end, `dv . M R`, is at least `-dv . M dv / 2`. The merit
/// falls along the correction from a slope of `dv . M R_0` (about `dv . A dv`, at least
/// `dv . M dv`), so such a trial has not overshot the merit's minimum by more than half the
/// way back; a stiff force's rounding, in every component of `R`, is summed with the
/// correction's smooth weights and cancels. `dv` and `R` are scaled by powers of two to a
/// largest magnitude in `[1/2, 1)` first (in 16 fraction bits their products round to zero);
/// the masses are not (a node light enough for its mass to keep few bits adds little to the
/// sums, and the test is coarse). `false` when a sum overflows.
#[inline(never)]
fn kept_slope<S: Scalar, const D: usize>(dv: &[[S; D]], r: &[[S; D]], mass: &[S]) -> bool {
    let (Some(kv), Some(kr)) = (largest(dv).map(exponent), largest(r).map(exponent)) else { return false };
    let (mut slope, mut norm) = (S::ZERO, S::ZERO);
    for (i, (&d, &c)) in dv.as_flattened().iter().zip(r.as_flattened()).enumerate() {
        let m = mass.get(i / D).copied().unwrap_or(S::ZERO);
        let Some((g, q)) = slope_terms(m, [d, c], [kv, kr]) else { return false };
        let (Some(g), Some(q)) = (slope.checked_add(g), norm.checked_add(q)) else { return false };
        (slope, norm) = (g, q);
    }
    if slope >= S::ZERO {
        return true;
    }
    // slope 2^-(kv+kr) >= -norm 2^-2kv / 2, i.e. |slope| 2^(kv-kr+1) <= norm
    let Some(magnitude) = slope.checked_abs().and_then(|g| shift(g, kv - kr + 1)) else { return false };
    magnitude <= norm
}

/// One component's `(m d c, m d d)` for [`kept_slope`], `d` and `c` first scaled by their
/// powers of two (out of line: one copy for every component).
#[inline(never)]
fn slope_terms<S: Scalar>(m: S, [d, c]: [S; 2], [kv, kr]: [i32; 2]) -> Option<(S, S)> {
    let d = shift(d, kv)?;
    let md = m.checked_mul(d)?;
    Some((md.checked_mul(shift(c, kr)?)?, md.checked_mul(d)?))
}

/// The power of two `k` that brings `|x|` into `[1/2, 1)` (`x 2^k`), 0 for zero.
#[inline(never)]
fn exponent<S: Scalar>(x: S) -> i32 {
    let (mut x, mut k) = (x.checked_abs().unwrap_or(S::ZERO), 0);
    let Some(half) = crate::vector::half(S::ONE) else { return 0 };
    while x >= S::ONE && k > -126 {
        let Some(y) = x.checked_mul(half) else { break };
        (x, k) = (y, k - 1);
    }
    while x < half && x > S::ZERO && k < 126 {
        let Some(y) = x.checked_add(x) else { break };
        (x, k) = (y, k + 1);
    }
    k
}

/// `x 2^k` by doubling or halving; `None` on overflow.
#[inline(never)]
fn shift<S: Scalar>(x: S, k: i32) -> Option<S> {
    let factor = if k > 0 { S::ONE.checked_add(S::ONE)? } else { crate::vector::half(S::ONE)? };
    let mut out = x;
    for _ in 0..k.unsigned_abs() {
        out = out.checked_mul(factor)?;
    }
    Some(out)
}

/// The Newton correction `dv` at the iterate `state` from its residual `r` (consumed): the
/// linear system `(M - h df/dv - h^2 df/dx) dv = M r` solved by [`conjugate_gradient`], with
/// the velocity-unit `target` in floats. Fixed point scales it as [`momentum`] says. (Inlined:
/// it is [`solve`]'s, out of its body for length; a frame of its own deepened the stack.)
#[inline(always)]
fn correction<S: Scalar, const D: usize, F: Force<S, D> + ?Sized>(
    settings: &SolverSettings<S>,
    (frozen, state): (Frozen<'_, S, D>, State<'_, S, D>),
    forces: &F,
    h: S,
    target: Option<S>,
    [r, p, f, dv]: [&mut [[S; D]]; 4],
) -> Result<Solved<S>, StepError> {
    let none = StepError::Overflow { particle: None };
    // fixed point: the velocity-unit residual to scaled momentum; floats: momentum
    let (exponent, factor) = if S::IS_FIXED { momentum(r, state.mass)? } else { (0, S::ONE) };
    // the operator scaled as the right-hand side, 2^s (M - h df/dv - h^2 df/dx), with h 2^s
    // formed first (exact) so that 2^s h^2 rounds once
    let hs = h.checked_mul(factor).ok_or(none)?;
    let cx = S::ZERO.checked_sub(hs.checked_mul(h).ok_or(none)?).ok_or(none)?;
    let cv = S::ZERO.checked_sub(hs).ok_or(none)?;
    let goal = target.map(|t| (t, frozen.inv_mass));
    let solved = conjugate_gradient(settings, state, forces, (cx, cv, factor), goal, [r, p, f, dv])?;
    rescale(dv, -exponent)?;
    Ok(solved)
}

/// Floats: the stretch of a full Newton step that reduced the residual but went less than half
/// way to the merit's minimum along it (its slope at the end above half that at the start,
/// `dv . A dv` from CG): by the power of two below the zero of the slope's linear model (at
/// most 4). The definite part of a corotated Jacobian is stiffer than the elements in
/// compression, and Newton then creeps (a sagging plate: steps a sixth of the way, 100
/// iterations not enough). The stretched trial is kept when its largest residual is below the
/// full step's, else the full step is.
struct Stretch<S> {
    /// The merit's slope at the start of the correction just made (`dv . A dv`).
    slope: Option<S>,
    /// A stretched trial's power of two and the full step's residual.
    stretched: Option<(i32, S)>,
}

impl<S: Scalar> Stretch<S> {
    /// Given the trial's residual `worst` (and `r`), and that of the iterate it started from,
    /// moves the trial (`vn`, `dv`) to the stretched one or back to the full step: `true` when
    /// it did (the trial is to be evaluated again).
    fn moved<const D: usize>(
        &mut self,
        worst: Option<S>,
        accepted: Option<S>,
        vn: &mut [[S; D]],
        dv: &mut [[S; D]],
        r: &[[S; D]],
    ) -> Result<bool, StepError> {
        let none = StepError::Overflow { particle: None };
        if let Some((k, full)) = self.stretched.take() {
            if worst.is_none_or(|w| w >= full) {
                lengthen(vn, dv, S::from_f64(libm::ldexp(1.0, -k) - 1.0).ok_or(none)?)?;
                return Ok(true);
            }
        } else if let (Some(start), Some(w), Some(a)) = (self.slope.take(), worst, accepted)
            && let Some(k) = stretch(start, dot_all(dv, r).unwrap_or(S::ZERO)).filter(|_| w < a)
        {
            lengthen(vn, dv, S::from_f64(libm::ldexp(1.0, k) - 1.0).ok_or(none)?)?;
            self.stretched = Some((k, w));
            return Ok(true);
        }
        Ok(false)
    }
}

/// The power of two `k` (1 or 2) by which a full Newton step is stretched when the merit's
/// slope along it at its end (`end`) is above half that at its start (`start`): the largest
/// `2^k` at most the zero of the slope's linear model, `start / (start - end)` (4 when the
/// slope does not fall). `None` when the step went at least half way.
fn stretch<S: Scalar>(start: S, end: S) -> Option<i32> {
    if end <= crate::vector::half(start)? {
        return None;
    }
    let zero = if end < start { start.to_f64() / (start.to_f64() - end.to_f64()) } else { 4.0 };
    Some(if zero >= 4.0 { 2 } else { 1 })
}

/// `dv` halved and `vn` moved back by the half: the trial half as far along its correction.
fn retreat_half<S: Scalar, const D: usize>(vn: &mut [[S; D]], dv: &mut [[S; D]]) -> Result<(), StepError> {
    for (i, (vn, dv)) in vn.iter_mut().zip(dv.iter_mut()).enumerate() {
        for (v, d) in vn.iter_mut().zip(dv.iter_mut()) {
            *d = crate::vector::half(*d).ok_or(overflow(i))?;
            *v = v.checked_sub(*d).ok_or(overflow(i))?;
        }
    }
    Ok(())
}

/// [`Acceptance::decide`] for `[best, speed]` and `[lowest, load]` (`lowest` defaults to `best`).
fn accepts<S: Scalar>(
    settings: &SolverSettings<S>,
    [best, speed]: [S; 2],
    [lowest, load]: [Option<S>; 2],
    noise: impl FnOnce() -> S,
) -> Result<bool, StepError> {
    Acceptance { settings, best, lowest: lowest.unwrap_or(best), speed, load }.decide(noise)
}

/// `vn += c dv` and `dv += c dv`: the trial moved along its correction.
fn lengthen<S: Scalar, const D: usize>(vn: &mut [[S; D]], dv: &mut [[S; D]], c: S) -> Result<(), StepError> {
    for (i, (vn, dv)) in vn.iter_mut().zip(dv.iter_mut()).enumerate() {
        let extra = scale(c, *dv).ok_or(overflow(i))?;
        *vn = crate::vector::add(*vn, extra).ok_or(overflow(i))?;
        *dv = crate::vector::add(*dv, extra).ok_or(overflow(i))?;
    }
    Ok(())
}

/// `v' + dv` into `vn`, with `dv` halved (up to 8 times) until the sum fits: a step that
/// overflows the format is no better than one that increases the residual. `false` when it
/// never fits (`vn` unchanged).
fn correct<S: Scalar, const D: usize>(vn: &mut [[S; D]], dv: &mut [[S; D]]) -> Result<bool, StepError> {
    for _ in 0..=8 {
        if vn.iter().zip(dv.iter()).all(|(vn, dv)| crate::vector::add(*vn, *dv).is_some()) {
            for (vn, dv) in vn.iter_mut().zip(dv.iter()) {
                *vn = crate::vector::add(*vn, *dv).unwrap_or(*vn);
            }
            return Ok(true);
        }
        for d in dv.iter_mut().flatten() {
            *d = crate::vector::half(*d).ok_or(StepError::Overflow { particle: None })?;
        }
    }
    Ok(false)
}

/// Whether a stagnated or capped Newton solve at residual `best` is the step: within
/// `stall_tolerance` (times `speed`), or within the force's own rounding floor (`noise`,
/// computed only when asked, with a scratch buffer free between linear solves: most steps
/// converge without it) when larger. The floor stands in for the tolerance only for a solve
/// that reduced the residual of its load (the first iterate's, `load`): otherwise the answer is
/// the old velocity, not the step, and the step fails with `Unresolvable` (f32 positions far
/// from the origin among stiff elements, whose force rounding is as large as the load).
struct Acceptance<'a, S> {
    settings: &'a SolverSettings<S>,
    best: S,
    /// The smallest residual of any iterate of the solve.
    lowest: S,
    speed: S,
    load: Option<S>,
}

impl<S: Scalar> Acceptance<'_, S> {
    fn decide(self, noise: impl FnOnce() -> S) -> Result<bool, StepError> {
        let Self { settings, best, lowest, speed, load } = self;
        if best <= settings.stall_tolerance.checked_mul(speed).ok_or(StepError::Overflow { particle: None })? {
            return Ok(true);
        }
        if best > noise() {
            return Ok(false);
        }
        if load.is_some_and(|l| lowest < l) {
            Ok(true)
        } else {
            Err(StepError::Unresolvable { iterations: settings.newton_iterations })
        }
    }
}

/// Floats: the velocity residual at which the linear solve of a Newton iteration stops,
/// `max(goal / 2, eta |R|)`, with the forcing term `eta` (Eisenstat and Walker's second choice)
/// `cg_tolerance` at the first iteration, then `0.9 (|R_k| / |R_k-1|)^2` capped by it: loose far
/// from the solution, tight where Newton converges fast (a linear force: one Newton iteration).
fn forcing<S: Scalar>(settings: &SolverSettings<S>, goal: S, worst: S, previous: Option<S>) -> Result<S, StepError> {
    let none = StepError::Overflow { particle: None };
    let ratio = previous.and_then(|p| worst.checked_div(p)).filter(|q| q.is_finite());
    let eta = match ratio.and_then(|q| S::from_f64(0.9 * q.to_f64() * q.to_f64())) {
        Some(e) if e < settings.cg_tolerance => e,
        _ => settings.cg_tolerance,
    };
    let half = crate::vector::half(goal).ok_or(none)?;
    let forced = eta.checked_mul(worst).ok_or(none)?;
    Ok(if forced > half { forced } else { half })
}

/// Floats: the rounding of the force itself in velocity units, `max_i h eps_x B_i / m_i`: the
/// start state's positions are known to `eps_x = eps max(1, max |x_j|)` (two half-units of
/// their largest magnitude), and that moves force row `i` by up to its [`Force::row_bounds`]
/// `B_i` (`sum_j |df_i/dx_j|`). A residual below it cannot be resolved in the scalar (a light
/// node among stiff elements in f32), so a stagnated solve accepts it as it accepts
/// `tolerance`. Zero when a bound overflows (then only `tolerance` counts), and in fixed point,
/// whose residual is corrected for that rounding ([`unrounded`]). Uses `rows` as scratch.
fn force_noise<S: Scalar, const D: usize, F: Force<S, D> + ?Sized>(
    frozen: Frozen<'_, S, D>,
    forces: &F,
    h: S,
    rows: &mut [[S; D]],
) -> S {
    let Frozen { position, velocity, mass, inv_mass } = frozen;
    // Fixed point corrects its residual for the positions' rounding ([`unrounded`]), the noise
    // this floor stands for: it has none (what rounding is left, its stalls handle).
    if S::IS_FIXED {
        return S::ZERO;
    }
    let Some(rows) = rows.as_flattened_mut().get_mut(..position.len()) else { return S::ZERO };
    rows.fill(S::ZERO);
    // a bound that overflows (a stiff force in a narrow format) leaves only `tolerance`; the
    // residual evaluation reports the force's own errors
    if forces.row_bounds(&State { position, velocity, mass }, Derivative::Position, rows).is_err() {
        return S::ZERO;
    }
    let eps = if S::IS_FIXED { Some(S::EPSILON) } else { speed_of(position).and_then(|x| S::EPSILON.checked_mul(x)) };
    let Some(eps) = eps else { return S::ZERO };
    let mut worst = S::ZERO;
    for (&b, &w) in rows.iter().zip(inv_mass) {
        // eps last, as in fixed point eps h alone can round to zero; where h b / m overflows
        // (stiff elements, light nodes), eps before the mass (then h b eps is at least half
        // a unit, so it keeps its precision); a row whose floor is beyond the format is left out
        let Some(hb) = h.checked_mul(b) else { continue };
        let n = hb.checked_mul(w).and_then(|x| x.checked_mul(eps)).or_else(|| hb.checked_mul(eps)?.checked_mul(w));
        if let Some(n) = n
            && n > worst
        {
            worst = n;
        }
    }
    worst
}

/// The Newton residual at the iterate `vn`: writes `xn = x + h vn`, `f = f(xn, vn)` and the
/// residual `r` (zero on pinned rows), and returns the largest residual in velocity units
/// beyond its own rounding floor, with the scale the tolerance applies to: `max(1, max |vn_i|)`
/// for floats (relative precision), 1 for fixed point (absolute resolution).
///
/// - Fixed point: `r = h f / m - (vn - v)` in velocity units, corrected for the rounding of
///   `xn` ([`unrounded`]), returning `max |r_i| - eps` (`h f / m` rounds to a unit, see
///   [`impulse`]). Not momentum: a light node's `m (vn - v)` rounds to `eps / m` in velocity,
///   and a step stopped at that floor leaves an error per step that does not shrink with `h`.
///   Uses `scratch` as a buffer.
/// - Floats: `r = h f - M (vn - v)` in momentum units (relative rounding loses nothing on light
///   nodes), returning `max (|r_i| - floor_i) / m_i` with
///   `floor_i = eps (|h f_i| + |m_i (vn_i - v_i)|)`.
fn residual<S: Scalar, const D: usize, F: Force<S, D> + ?Sized>(
    frozen: Frozen<'_, S, D>,
    forces: &F,
    h: S,
    vn: &[[S; D]],
    [xn, f, r, scratch]: [&mut [[S; D]]; 4],
) -> Result<(S, S), StepError> {
    let Frozen { position, velocity, mass, inv_mass } = frozen;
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
        if m == S::ZERO {
            *r = [S::ZERO; D];
            continue;
        }
        let dv = sub(*vn, *v).ok_or(e)?;
        for ((rc, vc), (&fc, &dvc)) in r.iter_mut().zip(vn).zip(f.iter().zip(&dv)) {
            let res = if S::IS_FIXED {
                *rc = impulse(h, w, fc).ok_or(e)?.checked_sub(dvc).ok_or(e)?;
                rc.checked_abs().ok_or(e)?.checked_sub(S::EPSILON).ok_or(e)?
            } else {
                let (hf, mdv) = (h.checked_mul(fc).ok_or(e)?, m.checked_mul(dvc).ok_or(e)?);
                *rc = hf.checked_sub(mdv).ok_or(e)?;
                // |r| less its rounding floor (half a unit of each magnitude), in velocity units
                let floor = hf.checked_abs().ok_or(e)?.checked_add(mdv.checked_abs().ok_or(e)?).ok_or(e)?;
                let excess =
                    rc.checked_abs().ok_or(e)?.checked_sub(S::EPSILON.checked_mul(floor).ok_or(e)?).ok_or(e)?;
                if excess > S::ZERO { excess.checked_mul(w).ok_or(e)? } else { S::ZERO }
            };
            finite &= rc.is_finite() && res.is_finite();
            if res > worst {
                worst = res;
            }
            let s = vc.checked_abs().ok_or(e)?;
            if !S::IS_FIXED && s > speed {
                speed = s;
            }
        }
    }
    if !finite {
        return Err(StepError::NonFinite {
            particle: r.iter().position(|r| !crate::vector::is_finite(r)).unwrap_or(0),
        });
    }
    if S::IS_FIXED
        && let Some(w) = unrounded(frozen, forces, h, [vn, &*xn], [scratch, f], r)
    {
        worst = w;
    }
    Ok((worst, speed))
}

/// Fixed point: corrects the residual `r` (velocity units) for the rounding of the positions
/// it was evaluated at, `xn = x + h vn` with `h vn` rounded to the format: adds
/// `h M^-1 (df/dx) d`, `d` the part of `h vn` rounded off (exact, [`Scalar::mul_rounding`]),
/// so that `r` is the residual at the unrounded positions to first order (`|d| <= eps / 2`).
/// Without it a stiff force moves `h f / m` by more than the load for a unit of position, and
/// that noise, not the step, decides where Newton stops: on a cantilever whose load is a tenth
/// of it (`fixed_point_stiff_cantilevers_keep_to_f64`), Q16.16 deviated from f64 by 3.9e-3 of
/// the displacement, and by 6.4e-4 with it. The product is formed with `d` in units of the
/// last place (`h (df/dx) d / eps`, at most `h B / 2` for the row bounds `B`), then scaled
/// as [`impulse`] scales a force. Returns the largest corrected residual beyond its rounding
/// floor (`eps`); `None`, and `r` as it was, when the product overflows (a force so stiff
/// that `h B` leaves the format). Uses `scratch` and `f` as buffers.
#[inline(never)]
fn unrounded<S: Scalar, const D: usize, F: Force<S, D> + ?Sized>(
    frozen: Frozen<'_, S, D>,
    forces: &F,
    h: S,
    [vn, xn]: [&[[S; D]]; 2],
    [w, out]: [&mut [[S; D]]; 2],
    r: &mut [[S; D]],
) -> Option<S> {
    let Frozen { mass, inv_mass, .. } = frozen;
    for (w, v) in w.iter_mut().zip(vn) {
        for (w, &v) in w.iter_mut().zip(v) {
            *w = h.mul_rounding(v);
        }
    }
    out.fill([S::ZERO; D]);
    let state = State { position: xn, velocity: vn, mass };
    forces.jacobian_product(&state, JacobianProduct { cx: h, cv: S::ZERO, w: &*w, out: &mut *out }).ok()?;
    // the correction `out eps / m` of every row before any is added (all or nothing)
    for (o, &iw) in out.iter_mut().zip(inv_mass) {
        for c in o.iter_mut() {
            *c = impulse(S::EPSILON, iw, *c)?;
        }
    }
    let mut worst = S::ZERO;
    for ((r, o), &m) in r.iter_mut().zip(out.iter()).zip(mass) {
        if m == S::ZERO {
            continue;
        }
        for (r, &o) in r.iter_mut().zip(o) {
            // (a residual at the format's end keeps its value: the iterate is then far off)
            *r = r.checked_add(o).unwrap_or(*r);
            let excess = r.checked_abs()?.checked_sub(S::EPSILON)?;
            if excess > worst {
                worst = excess;
            }
        }
    }
    Some(worst)
}

/// `h w f` (`w` the inverse mass) with the smaller of `h` and `w` multiplied last: in fixed
/// point the first product's rounding (half a unit) is then scaled by at most that factor, so
/// the result is within `(1 + min(h, w)) eps / 2` of the exact product of the three. `None` when
/// both orders overflow.
fn impulse<S: Scalar>(h: S, w: S, f: S) -> Option<S> {
    let (large, small) = if w > h { (w, h) } else { (h, w) };
    product(f, large, small).or_else(|| product(f, small, large))
}

/// `(a b) c`, out of line: [`impulse`] tries two orders through one copy of the code.
#[inline(never)]
fn product<S: Scalar>(a: S, b: S, c: S) -> Option<S> {
    a.checked_mul(b)?.checked_mul(c)
}

/// Turns the velocity-unit residual `r` into the right-hand side of the linear system scaled
/// by powers of two, `2^s M r 2^e`, and returns `e` and `2^s`: `r` is first scaled to a largest
/// component in `[1/2, 1)` (`2^e`) and the masses to a largest one in `[1/2, 1)` (`2^s`).
/// Solving `2^s A dv = 2^s M r 2^e` gives `dv 2^e`; in fixed point the scaled masses and
/// `2^s h^2` keep the bits that `m` and `h^2` themselves lose on light nodes and short steps
/// (the soft modes' `A p` is nearly `M p`).
fn momentum<S: Scalar, const D: usize>(r: &mut [[S; D]], mass: &[S]) -> Result<(i32, S), StepError> {
    let none = StepError::Overflow { particle: None };
    let exponent = normalise(r)?;
    let heaviest = mass.iter().fold(S::ZERO, |a, &m| if m > a { m } else { a });
    let (half, two) = (crate::vector::half(S::ONE).ok_or(none)?, S::ONE.checked_add(S::ONE).ok_or(none)?);
    let (mut top, mut factor, mut k) = (heaviest, S::ONE, 0);
    while top >= S::ONE && k < 126 {
        let (Some(t), Some(f)) = (crate::vector::half(top), crate::vector::half(factor)) else { break };
        (top, factor, k) = (t, f, k + 1);
    }
    while top < half && top > S::ZERO && k < 126 {
        let (Some(t), Some(f)) = (top.checked_mul(two), factor.checked_mul(two)) else { break };
        (top, factor, k) = (t, f, k + 1);
    }
    for (i, (r, &m)) in r.iter_mut().zip(mass).enumerate() {
        *r = scale(m.checked_mul(factor).ok_or(overflow(i))?, *r).ok_or(overflow(i))?;
    }
    Ok((exponent, factor))
}

/// Solves `(s M + cv df/dv + cx df/dx) dv = r` (`s` = `factor`, a power of two; `cx = -s h^2`,
/// `cv = -s h`) by conjugate gradients, pinned rows held at zero. `r` is consumed as the CG
/// residual, `ap` is scratch.
///
/// The right-hand side is first scaled by a power of two so that its largest component is in
/// `[1/2, 1)`; in fixed point, while it runs, a residual or direction grown to 2 halves the
/// residual, direction and iterate together. The iteration stops at the first of:
/// - the residual norm has fallen by `cg_tolerance` (`rr <= cg_tolerance^2 rr_0`);
/// - the largest residual component is at most `4 eps` (`eps` the scalar's resolution at 1):
///   in fixed point each component is rounded to half a unit, so the residual cannot get
///   smaller, and iterating on rounding noise makes it grow until an inner product overflows;
/// - an iteration would make the residual norm larger than the smallest it has been while the
///   residual is within `64 eps` of the resolution (stagnation: the iteration is not taken,
///   so the residual never grows out of the rounding floor), or more than 1024 times larger
///   (divergence);
/// - an operation of the iteration overflows, or `p . A p <= 0` (not positive definite
///   along `p`, or underflow): the iteration is not taken.
///
/// The iterate returned is therefore never one whose residual grew out of the rounding floor,
/// and an iteration never fails: a solve that stops early is an inexact Newton step, and the
/// Newton test decides. Returns the iterations taken, whether the solve settled (stopped at
/// one of the first two, or with its residual norm at most a quarter of its start) and, in
/// floats, `dv . A dv`.
fn conjugate_gradient<S: Scalar, const D: usize, F: Force<S, D> + ?Sized>(
    settings: &SolverSettings<S>,
    state: State<'_, S, D>,
    forces: &F,
    operator: (S, S, S),
    target: Option<(S, &[S])>,
    [r, p, ap, dv]: [&mut [[S; D]]; 4],
) -> Result<Solved<S>, StepError> {
    let none = StepError::Overflow { particle: None };
    dv.fill([S::ZERO; D]);
    let mut settled = false;
    let mut taken = 0;
    // floats: `dv . A dv` of the iterate, summed as `alpha rr` over the iterations taken
    let mut curvature = S::ZERO;
    // CG is linear in the right-hand side: scale it by 2^k so that its largest component is in
    // [1/2, 1), solve, and scale back. Exact for floats (powers of two); in fixed point it keeps
    // the inner products (sums of squares) from underflowing to zero, and in floats from
    // overflowing.
    let mut doublings = normalise(r)?;
    // (a zip, not `copy_from_slice`: that panics on a length mismatch the optimiser cannot
    // rule out here, and the panic-never link check in firmware/ would fail)
    for (p, r) in p.iter_mut().zip(r.iter()) {
        *p = *r;
    }
    let eps = S::EPSILON;
    let floor = scaled(eps, 4).ok_or(none)?;
    let noise = scaled(eps, 64).ok_or(none)?;
    let two = S::ONE.checked_add(S::ONE).ok_or(none)?;
    let half = |x: S| crate::vector::half(x).unwrap_or(x);
    let mut rr = dot_all(r, r)?;
    let mut start = rr;
    // Floats with a target: the residual in velocity units (`r_i / m_i`, scaled as `r`) is
    // what stops the solve, not its norm's reduction.
    let velocity_target = match target {
        Some((t, w)) => Some((t.checked_mul(S::from_f64(libm::ldexp(1.0, doublings)).ok_or(none)?).ok_or(none)?, w)),
        None => None,
    };
    let mut slowest = match velocity_target {
        Some((_, w)) => weighted_largest(r, w).ok_or(none)?,
        None => S::ZERO,
    };
    let relative = if velocity_target.is_some() { S::ZERO } else { settings.cg_tolerance };
    let mut stop = rr.checked_mul(relative.checked_mul(relative).ok_or(none)?).ok_or(none)?;
    let mut best = rr;
    let mut tracked: Option<S> = None;
    for _ in 0..settings.cg_iterations {
        // The residual norm of CG is not monotone: in fixed point, when the residual or the
        // direction has grown to 2, halve the residual, direction and iterate together (CG is
        // linear) so that the next products and inner products keep their headroom.
        while S::IS_FIXED
            && doublings > -126
            && (largest(r).is_none_or(|l| l >= two) || largest(p).is_none_or(|l| l >= two))
        {
            for v in [&mut *r, &mut *p, &mut *dv] {
                rescale(v, -1)?;
            }
            (rr, best, stop, start) = (half(half(rr)), half(half(best)), half(half(stop)), half(half(start)));
            doublings -= 1;
        }
        // floats with a target: the largest component as the last trial computed it
        let top = if tracked.is_some() { tracked } else { largest(r) };
        if rr <= stop
            || rr == S::ZERO
            || top.is_none_or(|l| l <= floor)
            || velocity_target.is_some_and(|(t, _)| slowest <= t)
        {
            settled = true;
            break;
        }
        let weights = velocity_target.map(|(_, w)| w);
        let Some((alpha, next, [worst, largest_next])) = cg_trial(
            state,
            forces,
            operator,
            rr,
            Trial { residual: r, direction: p, product: ap, iterate: dv, weights },
        ) else {
            break;
        };
        let stagnant = next > best && top.is_none_or(|l| l <= noise);
        let diverging = shrunk(next, 10).is_some_and(|n| n > best);
        if stagnant || diverging {
            break;
        }
        // Take the iteration: every operation below succeeded in the trial.
        let neg_alpha = S::ZERO.checked_sub(alpha).ok_or(none)?;
        for (i, ((dv, r), (p, ap))) in dv.iter_mut().zip(r.iter_mut()).zip(p.iter().zip(ap.iter())).enumerate() {
            *dv = add_scaled(*dv, alpha, *p).ok_or(overflow(i))?;
            *r = add_scaled(*r, neg_alpha, *ap).ok_or(overflow(i))?;
        }
        taken += 1;
        if !S::IS_FIXED {
            curvature = alpha.checked_mul(rr).and_then(|c| curvature.checked_add(c)).unwrap_or(curvature);
        }
        slowest = worst;
        if weights.is_some() {
            tracked = Some(largest_next);
        }
        let beta = if rr == S::ZERO { S::ZERO } else { next.checked_div(rr).unwrap_or(S::ZERO) };
        rr = next;
        if rr < best {
            best = rr;
        }
        // A direction that overflows ends the solve with the iterate so far.
        let mut ok = true;
        for (p, r) in p.iter_mut().zip(r.iter()) {
            let Some(q) = add_scaled(*r, beta, *p) else {
                ok = false;
                break;
            };
            *p = q;
        }
        if !ok {
            break;
        }
    }
    settled |= shrunk(start, 4).is_some_and(|s| rr <= s);
    rescale(dv, -doublings)?;
    if !S::IS_FIXED {
        curvature = S::from_f64(libm::ldexp(curvature.to_f64(), -2 * doublings)).unwrap_or(S::ZERO);
    }
    Ok(Solved { taken, settled, curvature })
}

/// What a linear solve did ([`conjugate_gradient`]).
struct Solved<S> {
    /// Iterations taken.
    taken: u32,
    /// It stopped at its tolerance or rounding floor, or with its residual norm at most a
    /// quarter of its start: its correction says where the solution is. Not so for one that
    /// broke down at once (an inner product beyond the fixed-point format).
    settled: bool,
    /// Floats: `dv . A dv`.
    curvature: S,
}

/// The CG residual, direction, product buffer and iterate of a trial iteration.
struct Trial<'a, S, const D: usize> {
    residual: &'a [[S; D]],
    direction: &'a [[S; D]],
    product: &'a mut [[S; D]],
    iterate: &'a [[S; D]],
    /// Inverse masses, for the largest velocity-unit residual (`None`: not computed).
    weights: Option<&'a [S]>,
}

/// One CG iteration computed without being taken: `ap = A p` (`A = s M + cv df/dv + cx df/dx`
/// for `(cx, cv, s)`), the step `alpha = rr / p.Ap` (`rr = r.r`) and the next residual's `r.r`,
/// or `None` when an operation overflows or `p.Ap <= 0`.
fn cg_trial<S: Scalar, const D: usize, F: Force<S, D> + ?Sized>(
    state: State<'_, S, D>,
    forces: &F,
    (cx, cv, factor): (S, S, S),
    rr: S,
    trial: Trial<'_, S, D>,
) -> Option<(S, S, [S; 2])> {
    let Trial { residual: r, direction: p, product: ap, iterate: dv, weights } = trial;
    for (ap, (p, &m)) in ap.iter_mut().zip(p.iter().zip(state.mass)) {
        *ap = scale(m.checked_mul(factor)?, *p)?;
    }
    forces.jacobian_product(&state, JacobianProduct { cx, cv, w: p, out: ap }).ok()?;
    for (ap, &m) in ap.iter_mut().zip(state.mass) {
        if m == S::ZERO {
            *ap = [S::ZERO; D];
        }
    }
    let pap = dot_all(p, ap).ok()?;
    if pap.partial_cmp(&S::ZERO) != Some(core::cmp::Ordering::Greater) {
        return None;
    }
    let alpha = rr.checked_div(pap)?;
    let neg_alpha = S::ZERO.checked_sub(alpha)?;
    let mut next = S::ZERO;
    let (mut worst, mut top) = (S::ZERO, S::ZERO);
    for (i, ((dv, r), (p, ap))) in dv.iter().zip(r.iter()).zip(p.iter().zip(ap.iter())).enumerate() {
        add_scaled(*dv, alpha, *p)?;
        let nr = add_scaled(*r, neg_alpha, *ap)?;
        next = next.checked_add(dot(nr, nr)?)?;
        if let Some(w) = weights {
            let w = w.get(i).copied().unwrap_or(S::ZERO);
            for c in nr {
                let a = c.checked_abs()?;
                let aw = a.checked_mul(w)?;
                if aw > worst {
                    worst = aw;
                }
                if a > top {
                    top = a;
                }
            }
        }
    }
    Some((alpha, next, [worst, top]))
}

/// The scale of the velocity-unit tolerances: `max(1, max |vn_i|)` for floats (relative
/// precision), 1 for fixed point (absolute resolution); `None` on overflow.
fn speed_of<S: Scalar, const D: usize>(vn: &[[S; D]]) -> Option<S> {
    let fastest = largest(vn)?;
    Some(if S::IS_FIXED || fastest < S::ONE { S::ONE } else { fastest })
}

/// The largest component magnitude of `r`; `None` on overflow.
#[inline(never)]
fn largest<S: Scalar, const D: usize>(r: &[[S; D]]) -> Option<S> {
    let mut out = S::ZERO;
    for c in r.iter().flatten() {
        let a = c.checked_abs()?;
        if a > out {
            out = a;
        }
    }
    Some(out)
}

/// The largest `|r_i| w_i` (a momentum residual in velocity units); `None` on overflow.
fn weighted_largest<S: Scalar, const D: usize>(r: &[[S; D]], w: &[S]) -> Option<S> {
    let mut out = S::ZERO;
    for (r, &w) in r.iter().zip(w) {
        for c in r {
            let a = c.checked_abs()?.checked_mul(w)?;
            if a > out {
                out = a;
            }
        }
    }
    Some(out)
}

/// `x / 2^k` by repeated halving (`None` on overflow, which halving never gives).
fn shrunk<S: Scalar>(x: S, k: u32) -> Option<S> {
    let mut out = x;
    for _ in 0..k {
        out = crate::vector::half(out)?;
    }
    Some(out)
}

/// `x * n` by repeated addition (exact; `None` on overflow).
fn scaled<S: Scalar>(x: S, n: u32) -> Option<S> {
    let mut out = S::ZERO;
    for _ in 0..n {
        out = out.checked_add(x)?;
    }
    Some(out)
}

/// Scales `r` by a power of two so that its largest component magnitude is in [1/2, 1)
/// (nothing for a zero `r`; at most 126 halvings or doublings); returns the exponent `e` of the
/// factor `2^e`.
#[inline(never)]
fn normalise<S: Scalar, const D: usize>(r: &mut [[S; D]]) -> Result<i32, StepError> {
    let none = StepError::Overflow { particle: None };
    let mut largest = largest(r).ok_or(none)?;
    let half = crate::vector::half(S::ONE).ok_or(none)?;
    let mut exponent = 0;
    while largest >= S::ONE && exponent > -126 {
        largest = crate::vector::half(largest).ok_or(none)?;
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
#[inline(never)]
fn rescale<S: Scalar, const D: usize>(r: &mut [[S; D]], exponent: i32) -> Result<(), StepError> {
    for _ in 0..exponent.unsigned_abs() {
        for (i, r) in r.iter_mut().enumerate() {
            for c in r {
                *c = if exponent > 0 { c.checked_add(*c) } else { crate::vector::half(*c) }.ok_or(overflow(i))?;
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
/// use motes::{AnchorSpring, BackwardEuler, Particle, System};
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
    /// Conjugate-gradient iterations of the last successful step (all its Newton iterations).
    pub last_cg_iterations: u32,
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
        Self { settings, last_iterations: 0, last_cg_iterations: 0 }
    }

    /// What the last successful step's solve took (zero before the first).
    #[must_use]
    pub const fn last_stats(&self) -> SolveStats {
        SolveStats { newton: self.last_iterations, cg: self.last_cg_iterations }
    }
}

impl<S> Scheme for BackwardEuler<S> {
    const NAME: &'static str = "backward-euler";
    const UNCONDITIONALLY_STABLE: bool = true;
}

impl<S: Scalar, const D: usize> Integrator<S, D> for BackwardEuler<S> {
    const SCRATCH: usize = 6;

    fn step<F: Force<S, D> + ?Sized>(&mut self, ws: Workspace<'_, S, D>, forces: &F, dt: S) -> Result<(), StepError> {
        let Workspace { position, velocity, mass, inv_mass, scratch } = ws;
        let [vn, xn, f, r, p, dv] = buffers::<S, D, 6>(scratch, position.len())?;
        let state = Frozen { position: &*position, velocity: &*velocity, mass, inv_mass };
        let stats = solve(&self.settings, state, forces, dt, [&mut *vn, &mut *xn, f, r, p, dv])?;
        // `solve` left v' in vn and x + dt v' in xn.
        commit(position, velocity, xn, vn)?;
        (self.last_iterations, self.last_cg_iterations) = (stats.newton, stats.cg);
        Ok(())
    }

    fn solve_stats(&self) -> Option<SolveStats> {
        Some(self.last_stats())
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
/// use motes::{AnchorSpring, ImplicitMidpoint, Particle, System};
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
    /// Conjugate-gradient iterations of the last successful step (all its Newton iterations).
    pub last_cg_iterations: u32,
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
        Self { settings, last_iterations: 0, last_cg_iterations: 0 }
    }

    /// What the last successful step's solve took (zero before the first).
    #[must_use]
    pub const fn last_stats(&self) -> SolveStats {
        SolveStats { newton: self.last_iterations, cg: self.last_cg_iterations }
    }
}

impl<S> Scheme for ImplicitMidpoint<S> {
    const NAME: &'static str = "implicit-midpoint";
    const UNCONDITIONALLY_STABLE: bool = true;
}

impl<S: Scalar, const D: usize> Integrator<S, D> for ImplicitMidpoint<S> {
    const SCRATCH: usize = 6;

    fn step<F: Force<S, D> + ?Sized>(&mut self, ws: Workspace<'_, S, D>, forces: &F, dt: S) -> Result<(), StepError> {
        let Workspace { position, velocity, mass, inv_mass, scratch } = ws;
        let [vm, xn, f, r, p, dv] = buffers::<S, D, 6>(scratch, position.len())?;
        let state = Frozen { position: &*position, velocity: &*velocity, mass, inv_mass };
        let stats = solve(&self.settings, state, forces, halve(dt)?, [&mut *vm, &mut *xn, f, r, p, dv])?;
        let two = S::ONE.checked_add(S::ONE).ok_or(StepError::Overflow { particle: None })?;
        for (i, ((vm, xn), (x, v))) in
            vm.iter_mut().zip(xn.iter_mut()).zip(position.iter().zip(velocity.iter())).enumerate()
        {
            *xn = axpy(*x, dt, *vm).ok_or(overflow(i))?;
            *vm = sub(scale(two, *vm).ok_or(overflow(i))?, *v).ok_or(overflow(i))?;
        }
        commit(position, velocity, xn, vm)?;
        (self.last_iterations, self.last_cg_iterations) = (stats.newton, stats.cg);
        Ok(())
    }

    fn solve_stats(&self) -> Option<SolveStats> {
        Some(self.last_stats())
    }
}
