//! Symplectic (semi-implicit) Euler.

use super::forward_euler::{euler, euler_into};
use super::{Integrator, NextState, Scheme, Workspace};
use crate::{Force, Scalar, StepError};

/// Symplectic Euler: the velocity first, then the position with the new velocity.
///
/// ```text
/// v_{k+1} = v_k + (dt / m) f(x_k, v_k)
/// x_{k+1} = x_k + dt v_{k+1}
/// ```
///
/// - Order 1. Symplectic: for conservative forces it keeps a modified energy exactly, so an
///   undamped oscillator's energy oscillates within `O(dt)` and never drifts.
/// - Stability: an oscillator `x'' = -w^2 x - beta x'` is stable for
///   `dt < min((sqrt(beta^2 + 4 w^2) - beta) / w^2, 2 / beta)`; undamped, `dt < 2 / w`.
/// - Cost: one force evaluation per step.
/// - Scratch: one buffer, `D * size_of::<S>()` bytes per particle.
///
/// # Examples
///
/// ```
/// use motes::{AnchorSpring, Particle, SymplecticEuler, System};
/// let mut sys = System::new([Particle::free([1.0_f64], [0.0], 1.0)?], [AnchorSpring::new(0, [0.0], 1.0, 0.0)?])?;
/// sys.step(&mut SymplecticEuler, 0.5)?;
/// assert_eq!(sys.velocity(0), Some([-0.5]));
/// assert_eq!(sys.position(0), Some([1.0 - 0.25])); // moved with the new velocity
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct SymplecticEuler;

impl Scheme for SymplecticEuler {
    const NAME: &'static str = "symplectic-euler";

    fn amplification(h: f64, w2: f64, beta: f64) -> Option<[[f64; 2]; 2]> {
        Some(super::matrix_of(|x, v| {
            let nv = v + h * (-w2 * x - beta * v);
            (x + h * nv, nv)
        }))
    }
}

impl<S: Scalar, const D: usize> Integrator<S, D> for SymplecticEuler {
    const SCRATCH: usize = 1;

    fn step<F: Force<S, D> + ?Sized>(&mut self, ws: Workspace<'_, S, D>, forces: &F, dt: S) -> Result<(), StepError> {
        euler::<S, D, F, true>(ws, forces, dt)
    }

    const WRITES_NEXT: bool = true;

    fn step_into<F: Force<S, D> + ?Sized>(
        &mut self,
        next: NextState<'_, S, D>,
        forces: &F,
        dt: S,
    ) -> Result<(), StepError> {
        euler_into::<S, D, F, true>(next, forces, dt)
    }
}
