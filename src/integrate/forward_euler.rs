//! Forward (explicit) Euler, the left-rectangle rule.

use super::{Integrator, Workspace, buffers, evaluate, overflow};
use crate::vector::{add_scaled, all_finite, is_finite};
use crate::{Force, Scalar, StepError};

/// Forward Euler, exactly as the seed writes it: both updates use the state at step `k`.
///
/// ```text
/// x_{k+1} = x_k + dt v_k
/// v_{k+1} = v_k + (dt / m) f(x_k, v_k)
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
/// use mote::{AnchorSpring, ForwardEuler, Particle, System};
/// let (k, m, dt) = (4.0_f64, 2.0, 0.1);
/// let mut sys = System::new([Particle::free([1.0], [0.5], m)?], [AnchorSpring::new(0, [0.0], k, 0.0)?])?;
/// sys.step(&mut ForwardEuler, dt)?;
/// assert_eq!(sys.position(0), Some([1.0 + dt * 0.5]));
/// assert_eq!(sys.velocity(0), Some([0.5 + dt / m * (-k * 1.0)]));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ForwardEuler;

impl<S: Scalar, const D: usize> Integrator<S, D> for ForwardEuler {
    const NAME: &'static str = "forward-euler";
    const SCRATCH: usize = 1;

    fn step<F: Force<S, D> + ?Sized>(&mut self, ws: Workspace<'_, S, D>, forces: &F, dt: S) -> Result<(), StepError> {
        euler::<S, D, F, false>(ws, forces, dt)
    }
}

/// One Euler step with one scratch buffer: `v' = v + dt f(x, v) / m`, then
/// `x' = x + dt v` (Forward Euler) or `x' = x + dt v'` (`SYMPLECTIC`).
///
/// Two passes after the force, both free of branches for floats (so that the compiler
/// vectorises them): new velocities into the force buffer, with the new positions computed and
/// every new value checked (a branch-free reduction) and nothing written; then the commit over
/// flat components, which recomputes `x + dt v` (the same operation on the same values, so the
/// value checked).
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
    let mut finite = true;
    for (i, (((fi, x), v), &w)) in f.iter_mut().zip(position.iter()).zip(velocity.iter()).zip(inv_mass).enumerate() {
        let h = dt.checked_mul(w).ok_or(overflow(i))?;
        let nv = add_scaled(*v, h, *fi).ok_or(overflow(i))?;
        let nx = add_scaled(*x, dt, if SYMPLECTIC { nv } else { *v }).ok_or(overflow(i))?;
        finite &= all_finite(&nv) & all_finite(&nx);
        *fi = nv;
    }
    if !finite {
        let particle = first_bad::<S, D, SYMPLECTIC>(f, position, velocity, dt).unwrap_or(0);
        return Err(StepError::NonFinite { particle });
    }

    // Pass 2: commit. Every operation succeeded in pass 1, so the fallbacks are never taken.
    let state = position.as_flattened_mut().iter_mut().zip(velocity.as_flattened_mut());
    for ((x, v), &nv) in state.zip(f.as_flattened()) {
        let s = if SYMPLECTIC { nv } else { *v };
        *x = dt.checked_mul(s).and_then(|d| x.checked_add(d)).unwrap_or(*x);
        *v = nv;
    }
    Ok(())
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
