//! An integrator wrapper that refuses time steps above a stability limit.

use super::{Integrator, NextState, Scheme, Workspace};
use crate::{Force, Scalar, StepError};

/// Wraps an integrator and rejects any step with `dt > max_dt` with
/// [`StepError::TimeStepTooLarge`] (state unchanged), typically with `max_dt` from the stability
/// advisor ([`System::stable_dt`](crate::System::stable_dt)).
///
/// # Examples
///
/// ```
/// use motes::{AnchorSpring, ForwardEuler, Guarded, Particle, StepError, System};
/// let mut sys = System::new([Particle::free([1.0_f64], [0.0], 1.0)?], [AnchorSpring::new(0, [0.0], 4.0, 0.4)?])?;
/// let limit = sys.stable_dt::<ForwardEuler>()?; // b / k = 0.1
/// let mut guarded = Guarded::new(ForwardEuler, 0.99 * limit);
/// assert!(sys.step(&mut guarded, 0.05).is_ok());
/// assert_eq!(sys.step(&mut guarded, 0.2), Err(StepError::TimeStepTooLarge));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Guarded<I, S> {
    /// The wrapped integrator.
    pub integrator: I,
    /// The largest accepted time step.
    pub max_dt: S,
}

impl<I, S> Guarded<I, S> {
    /// `integrator`, accepting steps up to `max_dt`.
    #[must_use]
    pub const fn new(integrator: I, max_dt: S) -> Self {
        Self { integrator, max_dt }
    }
}

impl<I: Scheme, S> Scheme for Guarded<I, S> {
    const NAME: &'static str = I::NAME;
    const UNCONDITIONALLY_STABLE: bool = I::UNCONDITIONALLY_STABLE;

    fn amplification(h: f64, w2: f64, beta: f64) -> Option<[[f64; 2]; 2]> {
        I::amplification(h, w2, beta)
    }
}

impl<S: Scalar, const D: usize, I: Integrator<S, D>> Integrator<S, D> for Guarded<I, S> {
    const SCRATCH: usize = I::SCRATCH;

    fn step<F: Force<S, D> + ?Sized>(&mut self, ws: Workspace<'_, S, D>, forces: &F, dt: S) -> Result<(), StepError> {
        if dt > self.max_dt {
            return Err(StepError::TimeStepTooLarge);
        }
        self.integrator.step(ws, forces, dt)
    }

    const WRITES_NEXT: bool = I::WRITES_NEXT;

    fn step_into<F: Force<S, D> + ?Sized>(
        &mut self,
        next: NextState<'_, S, D>,
        forces: &F,
        dt: S,
    ) -> Result<(), StepError> {
        if dt > self.max_dt {
            return Err(StepError::TimeStepTooLarge);
        }
        self.integrator.step_into(next, forces, dt)
    }
    fn solve_stats(&self) -> Option<crate::integrate::SolveStats> {
        self.integrator.solve_stats()
    }
}
