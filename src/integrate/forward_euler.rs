//! Forward (explicit) Euler, the left-rectangle rule.

use super::{Integrator, NextState, Scheme, Workspace, buffers, evaluate, kick, kick_flagged, matrix_of, next_buffers};
use crate::vector::{add_scaled, add_scaled_flagged, all_finite, finiteness_key, is_finite};
use crate::{EulerStep, Evaluate, Force, Scalar, StepError};

/// Forward Euler, the left-rectangle rule: both updates use the state at step `k`.
///
/// ```text
/// x_{k+1} = x_k + dt v_k
/// v_{k+1} = v_k + dt (f(x_k, v_k) / m)
/// ```
///
/// - Order 1 (global error proportional to `dt`).
/// - Stability: the eigenvalues `mu` of the linearised system must satisfy `|1 + dt mu| < 1`, a
///   disc of radius 1 around -1; undamped oscillations are never stable (energy grows by the
///   factor `1 + dt^2 k / m` per step), and a damped oscillator `m x'' = -k x - b x'` is stable
///   exactly when `dt < b / k` (underdamped case).
/// - Cost: one force evaluation per step.
/// - Scratch: one buffer, `D * size_of::<S>()` bytes per particle.
///
/// # Examples
///
/// ```
/// use motes::{AnchorSpring, ForwardEuler, Particle, System};
/// let (k, m, dt) = (4.0_f64, 2.0, 0.1);
/// let mut sys = System::new([Particle::free([1.0], [0.5], m)?], [AnchorSpring::new(0, [0.0], k, 0.0)?])?;
/// sys.step(&mut ForwardEuler, dt)?;
/// assert_eq!(sys.position(0), Some([1.0 + dt * 0.5]));
/// assert_eq!(sys.velocity(0), Some([0.5 + dt * (-k * 1.0 / m)]));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ForwardEuler;

impl Scheme for ForwardEuler {
    const NAME: &'static str = "forward-euler";

    fn amplification(h: f64, w2: f64, beta: f64) -> Option<[[f64; 2]; 2]> {
        Some(matrix_of(|x, v| (x + h * v, v + h * (-w2 * x - beta * v))))
    }
}

impl<S: Scalar, const D: usize> Integrator<S, D> for ForwardEuler {
    const SCRATCH: usize = 1;

    fn step<F: Force<S, D> + ?Sized>(&mut self, ws: Workspace<'_, S, D>, forces: &F, dt: S) -> Result<(), StepError> {
        euler::<S, D, F, false>(ws, forces, dt)
    }

    const WRITES_NEXT: bool = true;

    fn step_into<F: Force<S, D> + ?Sized>(
        &mut self,
        next: NextState<'_, S, D>,
        forces: &F,
        dt: S,
    ) -> Result<(), StepError> {
        euler_into::<S, D, F, false>(next, forces, dt)
    }
}

/// One Euler step with one scratch buffer: `v' = v + dt (f(x, v) / m)` (as [`kick`]), then
/// `x' = x + dt v` (Forward Euler) or `x' = x + dt v'` (`SYMPLECTIC`).
///
/// Two passes after the force, both free of branches (so that the compiler can vectorise
/// them): new velocities into the force buffer, with the new positions computed and every new
/// value checked (overflow flags and a finiteness reduction) and nothing written; then the
/// commit over flat components, which recomputes `x + dt v` (the same operation on the same
/// values, so the value checked). On an overflow the force is evaluated again to name the
/// first particle whose checked update overflows.
pub(crate) fn euler<S: Scalar, const D: usize, F: Force<S, D> + ?Sized, const SYMPLECTIC: bool>(
    ws: Workspace<'_, S, D>,
    forces: &F,
    dt: S,
) -> Result<(), StepError> {
    let Workspace { position, velocity, mass, inv_mass, scratch } = ws;
    let n = position.len();
    let [f] = buffers::<S, D, 1>(scratch, n)?;
    evaluate(forces, position, velocity, mass, f)?;

    // Pass 1: new velocities into `f` (scratch only), new positions computed and every new
    // value checked; the state is not written.
    let (mut finite, mut key, mut overflow) = (true, 0, false);
    let state = position.iter().zip(velocity.iter()).zip(inv_mass);
    for (i, (fi, ((x, v), &w))) in f.iter_mut().zip(state).enumerate() {
        let (nv, nx) = if EARLY_EXIT {
            let nv = kick(*v, dt, w, *fi).ok_or(overflow_at(i))?;
            (nv, add_scaled(*x, dt, if SYMPLECTIC { nv } else { *v }).ok_or(overflow_at(i))?)
        } else {
            let (nv, kick_overflowed) = kick_flagged(*v, dt, w, *fi);
            let (nx, drift_overflowed) = add_scaled_flagged(*x, dt, if SYMPLECTIC { nv } else { *v });
            overflow |= kick_overflowed | drift_overflowed;
            (nv, nx)
        };
        if EARLY_EXIT {
            finite &= all_finite(&nv) & all_finite(&nx);
        } else {
            key = key.max(finiteness_key(&nv)).max(finiteness_key(&nx));
        }
        *fi = nv;
    }
    if overflow {
        return Err(overflow_error::<S, D, F, SYMPLECTIC>(forces, position, velocity, mass, inv_mass, f, dt));
    }
    if !finite || key >= S::NON_FINITE_KEY {
        let particle = first_bad::<S, D, SYMPLECTIC>(f, position, velocity, dt).unwrap_or(0);
        return Err(StepError::NonFinite { particle });
    }

    // Pass 2: commit. Every operation succeeded in pass 1, so no flag is set here.
    let state = position.as_flattened_mut().iter_mut().zip(velocity.as_flattened_mut());
    for ((x, v), &nv) in state.zip(f.as_flattened()) {
        let s = if SYMPLECTIC { nv } else { *v };
        *x = x.overflowing_add(dt.overflowing_mul(s).0).0;
        *v = nv;
    }
    Ok(())
}

/// [`euler`] into separate buffers: block by block as the force hands them out
/// ([`Evaluate::assign_blocks`](crate::Evaluate::assign_blocks)), one pass computes, checks and writes the new state into
/// `next_position` and `next_velocity` while the block's forces are in cache (the same
/// operations on the same values, so bit-identical results), and nothing is copied back: the
/// system swaps the buffers. On an error the current state has not been written.
pub(crate) fn euler_into<S: Scalar, const D: usize, F: Force<S, D> + ?Sized, const SYMPLECTIC: bool>(
    next: NextState<'_, S, D>,
    forces: &F,
    dt: S,
) -> Result<(), StepError> {
    let NextState {
        position,
        velocity,
        mass,
        inv_mass,
        inv_mass_components,
        gravity_force,
        next_position,
        next_velocity,
        scratch,
    } = next;
    let n = position.len();
    let [f] = buffers::<S, D, 1>(scratch, n)?;
    let [next_position, next_velocity] = next_buffers(n, next_position, next_velocity)?;
    let state = crate::State { position, velocity, mass };
    // The force's fused step, when it has one and every check passes; otherwise the general
    // path below computes the same values again and finds the exact error.
    if inv_mass_components.len() == n {
        let step = EulerStep {
            inv_mass: inv_mass_components,
            gravity_force,
            dt,
            symplectic: SYMPLECTIC,
            next_position: &mut *next_position,
            next_velocity: &mut *next_velocity,
            scratch: &mut *f,
        };
        if crate::force::fused_euler::<S, D, F, SYMPLECTIC>(forces, &state, step) {
            return Ok(());
        }
    }
    let (mut finite, mut key, mut overflow, mut done) = (true, 0, false, 0);
    forces.assign_blocks(&state, f, &mut |range, block| {
        // The blocks must cover 0..n in order, each with its forces.
        let gap = StepError::ParticleOutOfRange { particle: done };
        if range.start != done || range.len() != block.len() {
            return Err(gap);
        }
        let part = Block {
            position: position.get(range.clone()).ok_or(gap)?,
            velocity: velocity.get(range.clone()).ok_or(gap)?,
            inv_mass: inv_mass.get(range.clone()).ok_or(gap)?,
            force: block,
        };
        let to_x = next_position.get_mut(range.clone()).ok_or(gap)?;
        let to_v = next_velocity.get_mut(range.clone()).ok_or(gap)?;
        // Local flags (the captured ones are written once per block), so that the loop
        // keeps them in registers and vectorises.
        let (ok, k, o) = update_block::<S, D, SYMPLECTIC>(range.start, part, (to_x, to_v), dt)?;
        finite &= ok;
        key = key.max(k);
        overflow |= o;
        done = range.end;
        Ok(())
    })?;
    if done != n {
        return Err(StepError::ParticleOutOfRange { particle: done });
    }
    if overflow {
        return Err(overflow_error::<S, D, F, SYMPLECTIC>(forces, position, velocity, mass, inv_mass, f, dt));
    }
    if !finite || key >= S::NON_FINITE_KEY {
        let particle = first_bad::<S, D, SYMPLECTIC>(next_velocity, position, velocity, dt).unwrap_or(0);
        return Err(StepError::NonFinite { particle });
    }
    Ok(())
}

/// The new state of one block of particles (from `first`) into `to_x` and `to_v`: the
/// operations of [`euler`]'s pass 1 and commit, with the block's finiteness, finiteness key and
/// overflow flag (or, on 32-bit Arm, the first overflow). The loop body repeats pass 1's on
/// purpose: one `#[inline(always)]` helper for both, returning the checks or folding them
/// through references, compiled the spring-list step into 175 instead of 144 x86-64-v3
/// instructions per particle-sub-step.
#[inline(always)]
fn update_block<S: Scalar, const D: usize, const SYMPLECTIC: bool>(
    first: usize,
    block: Block<'_, S, D>,
    (to_x, to_v): (&mut [[S; D]], &mut [[S; D]]),
    dt: S,
) -> Result<(bool, u32, bool), StepError> {
    let Block { position: x, velocity: v, inv_mass: w, force: f } = block;
    let (mut finite, mut key, mut overflow) = (true, 0, false);
    let out = to_x.iter_mut().zip(to_v.iter_mut());
    for (i, ((to_x, to_v), (((x, v), &w), fi))) in (first..).zip(out.zip(x.iter().zip(v).zip(w).zip(f))) {
        let (nv, nx) = if EARLY_EXIT {
            let nv = kick(*v, dt, w, *fi).ok_or(overflow_at(i))?;
            (nv, add_scaled(*x, dt, if SYMPLECTIC { nv } else { *v }).ok_or(overflow_at(i))?)
        } else {
            let (nv, kick_overflowed) = kick_flagged(*v, dt, w, *fi);
            let (nx, drift_overflowed) = add_scaled_flagged(*x, dt, if SYMPLECTIC { nv } else { *v });
            overflow |= kick_overflowed | drift_overflowed;
            (nv, nx)
        };
        if EARLY_EXIT {
            finite &= all_finite(&nv) & all_finite(&nx);
        } else {
            key = key.max(finiteness_key(&nv)).max(finiteness_key(&nx));
        }
        *to_x = nx;
        *to_v = nv;
    }
    Ok((finite, key, overflow))
}

/// One block's positions, velocities, inverse masses and forces.
#[derive(Clone, Copy)]
struct Block<'a, S, const D: usize> {
    position: &'a [[S; D]],
    velocity: &'a [[S; D]],
    inv_mass: &'a [S],
    force: &'a [[S; D]],
}

/// Whether pass 1 returns at the first overflow (checked operations) instead of carrying
/// overflow flags, and checks finiteness with a boolean instead of the maximum of
/// [`Scalar::finiteness_key`]. Flags and the maximum keep the loop free of branches and short
/// in vector instructions, which the host's vector units need (x86-64, 41 x 41 grid:
/// Q16.16 189 -> 129 instructions per particle-sub-step with the flags, f32 29.7 -> 28.3 with
/// the maximum); 32-bit Arm (Cortex-M) has no such unit but tests an overflow flag for free,
/// and there the early exit and the boolean cost fewer instructions and less stack and code
/// (`firmware/budgets.sh`: flags cost the M4F 562.6 -> 617 Q16.16 instructions and pushed the
/// Q16.16 step stacks over budget; the maximum grew the M0 and M3 step code by 200 B and the
/// M0 f32 stack over budget). Floats never overflow: for them the flags compile to nothing.
const EARLY_EXIT: bool = cfg!(target_arch = "arm");

/// The overflow error of particle `i`.
const fn overflow_at(i: usize) -> StepError {
    StepError::Overflow { particle: Some(i) }
}

/// The error of an overflowing step: the force evaluated again (the state is unchanged; the
/// buffer `f` holds partial new velocities), then the first particle whose checked update
/// overflows. Out of line, so that the step's own frame stays small.
#[cold]
#[inline(never)]
fn overflow_error<S: Scalar, const D: usize, F: Force<S, D> + ?Sized, const SYMPLECTIC: bool>(
    forces: &F,
    x: &[[S; D]],
    v: &[[S; D]],
    mass: &[S],
    inv_mass: &[S],
    f: &mut [[S; D]],
    dt: S,
) -> StepError {
    if let Err(e) = evaluate(forces, x, v, mass, f) {
        return e;
    }
    let particle = f.iter().zip(x).zip(v).zip(inv_mass).position(|(((f, x), v), &w)| {
        let nv = kick(*v, dt, w, *f);
        nv.and_then(|nv| add_scaled(*x, dt, if SYMPLECTIC { nv } else { *v })).is_none()
    });
    StepError::Overflow { particle }
}

/// The first particle with a non-finite new velocity or position.
fn first_bad<S: Scalar, const D: usize, const SYMPLECTIC: bool>(
    nv: &[[S; D]],
    x: &[[S; D]],
    v: &[[S; D]],
    dt: S,
) -> Option<usize> {
    nv.iter().zip(x).zip(v).position(|((nv, x), v)| {
        !is_finite(nv) || add_scaled(*x, dt, if SYMPLECTIC { *nv } else { *v }).is_none_or(|nx| !is_finite(&nx))
    })
}
