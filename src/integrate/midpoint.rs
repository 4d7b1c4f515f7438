//! The explicit midpoint rule (RK2).

use super::{Integrator, Scheme, Workspace, axpy, buffers, commit, evaluate, halve, kick, overflow};
use crate::{Force, Scalar, StepError};

/// Explicit midpoint (second-order Runge-Kutta): a half Euler step to the midpoint, then the
/// full step with the midpoint's derivative.
///
/// ```text
/// x_m = x_k + dt/2 v_k            v_m = v_k + dt/2 f(x_k, v_k) / m
/// x_{k+1} = x_k + dt v_m          v_{k+1} = v_k + dt f(x_m, v_m) / m
/// ```
///
/// - Order 2.
/// - Stability: `|1 + z + z^2/2| <= 1` for `z = dt mu` (`mu` an eigenvalue of the linearised
///   system); it excludes the imaginary axis, so undamped oscillations grow slowly (by
///   `1 + (w dt)^4 / 4` per step) and some damping is needed for stability.
/// - Cost: two force evaluations per step.
/// - Scratch: three buffers, `3 D * size_of::<S>()` bytes per particle.
///
/// # Examples
///
/// ```
/// use motes::{Gravity, Midpoint, Particle, System};
/// let mut sys = System::new([Particle::free([0.0_f64], [0.0], 1.0)?], Gravity::new([-2.0])?)?.with_scratch::<3>();
/// sys.step(&mut Midpoint, 1.0)?;
/// assert_eq!(sys.position(0), Some([-1.0])); // exact for constant acceleration
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Midpoint;

impl Scheme for Midpoint {
    const NAME: &'static str = "midpoint";

    fn amplification(h: f64, w2: f64, beta: f64) -> Option<[[f64; 2]; 2]> {
        let a = |x: f64, v: f64| -w2 * x - beta * v;
        Some(super::matrix_of(|x, v| {
            let (xm, vm) = (x + 0.5 * h * v, v + 0.5 * h * a(x, v));
            (x + h * vm, v + h * a(xm, vm))
        }))
    }
}

impl<S: Scalar, const D: usize> Integrator<S, D> for Midpoint {
    const SCRATCH: usize = 3;

    fn step<F: Force<S, D> + ?Sized>(&mut self, ws: Workspace<'_, S, D>, forces: &F, dt: S) -> Result<(), StepError> {
        let Workspace { position, velocity, mass, inv_mass, scratch } = ws;
        let [f, xm, vm] = buffers::<S, D, 3>(scratch, position.len())?;
        let half = halve(dt)?;
        evaluate(forces, position, velocity, mass, f)?;
        for (i, ((x, v), ((f, &w), (xm, vm)))) in position
            .iter()
            .zip(velocity.iter())
            .zip(f.iter().zip(inv_mass).zip(xm.iter_mut().zip(vm.iter_mut())))
            .enumerate()
        {
            *xm = axpy(*x, half, *v).ok_or(overflow(i))?;
            *vm = kick(*v, half, w, *f).ok_or(overflow(i))?;
        }
        evaluate(forces, xm, vm, mass, f)?;
        for (i, ((x, v), ((f, &w), (xm, vm)))) in position
            .iter()
            .zip(velocity.iter())
            .zip(f.iter_mut().zip(inv_mass).zip(xm.iter_mut().zip(vm.iter())))
            .enumerate()
        {
            *xm = axpy(*x, dt, *vm).ok_or(overflow(i))?;
            *f = kick(*v, dt, w, *f).ok_or(overflow(i))?;
        }
        commit(position, velocity, xm, f)
    }
}
