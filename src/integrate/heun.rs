//! Heun's method, the explicit trapezoid rule.

use super::{Integrator, Scheme, Workspace, axpy, buffers, commit, evaluate, halve, overflow};
use crate::vector::{add, scale};
use crate::{Force, Scalar, StepError};

/// Heun's method (explicit trapezoid): an Euler predictor, then the average of the derivatives
/// at both ends.
///
/// ```text
/// x_p = x_k + dt v_k                        v_p = v_k + dt f(x_k, v_k) / m
/// x_{k+1} = x_k + dt/2 (v_k + v_p)          v_{k+1} = v_k + dt/2 (f(x_k, v_k) + f(x_p, v_p)) / m
/// ```
///
/// - Order 2.
/// - Stability: the same region as [`Midpoint`](crate::Midpoint), `|1 + z + z^2/2| <= 1`
///   (both are two-stage, second-order Runge-Kutta methods and agree on linear systems).
/// - Cost: two force evaluations per step.
/// - Scratch: four buffers, `4 D * size_of::<S>()` bytes per particle.
///
/// # Examples
///
/// ```
/// use motes::{Gravity, Heun, Particle, System};
/// let mut sys = System::new([Particle::free([0.0_f64], [1.0], 1.0)?], Gravity::new([-2.0])?)?.with_scratch::<4>();
/// sys.step(&mut Heun, 1.0)?;
/// assert_eq!((sys.position(0), sys.velocity(0)), (Some([0.0]), Some([-1.0])));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Heun;

impl Scheme for Heun {
    const NAME: &'static str = "heun";

    fn amplification(h: f64, w2: f64, beta: f64) -> Option<[[f64; 2]; 2]> {
        let a = |x: f64, v: f64| -w2 * x - beta * v;
        Some(super::matrix_of(|x, v| {
            let (xp, vp) = (x + h * v, v + h * a(x, v));
            (x + 0.5 * h * (v + vp), v + 0.5 * h * (a(x, v) + a(xp, vp)))
        }))
    }
}

impl<S: Scalar, const D: usize> Integrator<S, D> for Heun {
    const SCRATCH: usize = 4;

    fn step<F: Force<S, D> + ?Sized>(&mut self, ws: Workspace<'_, S, D>, forces: &F, dt: S) -> Result<(), StepError> {
        let Workspace { position, velocity, mass, inv_mass, scratch } = ws;
        let [f0, xp, vp, f1] = buffers::<S, D, 4>(scratch, position.len())?;
        let half = halve(dt)?;
        evaluate(forces, position, velocity, mass, f0)?;
        // predictor; f0 becomes the acceleration a_k = f0 / m
        for (i, ((x, v), ((f0, &w), (xp, vp)))) in position
            .iter()
            .zip(velocity.iter())
            .zip(f0.iter_mut().zip(inv_mass).zip(xp.iter_mut().zip(vp.iter_mut())))
            .enumerate()
        {
            let e = overflow(i);
            *f0 = scale(w, *f0).ok_or(e)?;
            *xp = axpy(*x, dt, *v).ok_or(e)?;
            *vp = axpy(*v, dt, *f0).ok_or(e)?;
        }
        evaluate(forces, xp, vp, mass, f1)?;
        // corrector: each sum (of two velocities, of two accelerations) rounds once
        for (i, ((x, v), ((f1, &w), (xp, (vp, a0))))) in position
            .iter()
            .zip(velocity.iter())
            .zip(f1.iter().zip(inv_mass).zip(xp.iter_mut().zip(vp.iter_mut().zip(f0.iter()))))
            .enumerate()
        {
            let e = overflow(i);
            let a = add(*a0, scale(w, *f1).ok_or(e)?).ok_or(e)?;
            *xp = axpy(*x, half, add(*v, *vp).ok_or(e)?).ok_or(e)?;
            *vp = axpy(*v, half, a).ok_or(e)?;
        }
        commit(position, velocity, xp, vp)
    }
}
