//! Velocity Verlet.

use super::{Integrator, Scheme, Workspace, axpy, buffers, commit, evaluate, halve, overflow};
use crate::vector::{add, scale};
use crate::{Force, Scalar, StepError};

/// Velocity Verlet: the position from a Taylor step, the velocity from the average of the
/// accelerations at both ends.
///
/// ```text
/// a_k = f(x_k, v_k) / m
/// x_{k+1} = x_k + dt (v_k + dt/2 a_k)        (= x_k + dt v_k + dt^2/2 a_k)
/// a_{k+1} = f(x_{k+1}, v_k + dt a_k) / m
/// v_{k+1} = v_k + dt/2 (a_k + a_{k+1})
/// ```
///
/// For forces that do not depend on velocity this is the classic scheme: symplectic and
/// time-reversible, energy bounded for all time. With damping, the new acceleration is taken at
/// the Euler-predicted velocity `v_k + dt a_k`, which keeps the method second order (the common
/// half-step velocity `v_k + dt/2 a_k` would make it first order).
///
/// - Order 2.
/// - Stability: undamped oscillations are stable for `dt < 2 / w` (the stiffest angular
///   frequency `w`); damping moves the limit (the stability advisor computes it).
/// - Cost: two force evaluations per step.
/// - Scratch: four buffers, `4 D * size_of::<S>()` bytes per particle.
///
/// # Examples
///
/// ```
/// use motes::{Gravity, Particle, System, VelocityVerlet};
/// let mut sys = System::new([Particle::free([0.0_f64], [1.0], 1.0)?], Gravity::new([-2.0])?)?.with_scratch::<4>();
/// sys.step(&mut VelocityVerlet, 1.0)?;
/// assert_eq!((sys.position(0), sys.velocity(0)), (Some([0.0]), Some([-1.0])));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct VelocityVerlet;

impl Scheme for VelocityVerlet {
    const NAME: &'static str = "velocity-verlet";

    fn amplification(h: f64, w2: f64, beta: f64) -> Option<[[f64; 2]; 2]> {
        let a = |x: f64, v: f64| -w2 * x - beta * v;
        Some(super::matrix_of(|x, v| {
            let a0 = a(x, v);
            let nx = x + h * v + 0.5 * h * h * a0;
            (nx, v + 0.5 * h * (a0 + a(nx, v + h * a0)))
        }))
    }
}

impl<S: Scalar, const D: usize> Integrator<S, D> for VelocityVerlet {
    const SCRATCH: usize = 4;

    fn step<F: Force<S, D> + ?Sized>(&mut self, ws: Workspace<'_, S, D>, forces: &F, dt: S) -> Result<(), StepError> {
        let Workspace { position, velocity, mass, inv_mass, scratch } = ws;
        let [f0, nx, vp, f1] = buffers::<S, D, 4>(scratch, position.len())?;
        let half = halve(dt)?;
        evaluate(forces, position, velocity, mass, f0)?;
        // f0 becomes the acceleration a_k = f0 / m
        for (i, ((x, v), ((f0, &w), (nx, vp)))) in position
            .iter()
            .zip(velocity.iter())
            .zip(f0.iter_mut().zip(inv_mass).zip(nx.iter_mut().zip(vp.iter_mut())))
            .enumerate()
        {
            let e = overflow(i);
            *f0 = scale(w, *f0).ok_or(e)?;
            // x + dt (v + dt/2 a_k): the half-step velocity keeps the dt^2/2 a_k term at the
            // velocity's resolution; rounded on its own, in fixed point that term falls below
            // one unit at small dt and the scheme loses it (and with it, energy conservation)
            *nx = axpy(*x, dt, axpy(*v, half, *f0).ok_or(e)?).ok_or(e)?;
            *vp = axpy(*v, dt, *f0).ok_or(e)?;
        }
        evaluate(forces, nx, vp, mass, f1)?;
        // v + dt/2 (a_k + a_{k+1}): the sum of the accelerations rounds once
        for (i, ((f1, &w), (vp, (v, a0)))) in
            f1.iter().zip(inv_mass).zip(vp.iter_mut().zip(velocity.iter().zip(f0.iter()))).enumerate()
        {
            let e = overflow(i);
            let a = add(*a0, scale(w, *f1).ok_or(e)?).ok_or(e)?;
            *vp = axpy(*v, half, a).ok_or(e)?;
        }
        commit(position, velocity, nx, vp)
    }
}
