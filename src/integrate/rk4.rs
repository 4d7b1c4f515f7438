//! The classic fourth-order Runge-Kutta method.

use super::{Integrator, Scheme, Workspace, axpy, buffers, commit, evaluate, halve, overflow};
use crate::vector::{add, scale};
use crate::{Force, Scalar, StepError};

/// Classic fourth-order Runge-Kutta on `Y = (x, v)`, `Y' = (v, f(x, v) / m)`:
///
/// ```text
/// k1 = F(Y_k)   k2 = F(Y_k + dt/2 k1)   k3 = F(Y_k + dt/2 k2)   k4 = F(Y_k + dt k3)
/// Y_{k+1} = Y_k + dt/6 (k1 + 2 k2 + 2 k3 + k4)
/// ```
///
/// - Order 4.
/// - Stability: `|1 + z + z^2/2 + z^3/6 + z^4/24| <= 1`, which reaches -2.79 on the real axis
///   and +-2.83 i on the imaginary axis: undamped oscillations are stable (slowly damped,
///   numerically) for `w dt < 2.83`.
/// - Cost: four force evaluations per step.
/// - Scratch: five buffers, `5 D * size_of::<S>()` bytes per particle.
///
/// # Examples
///
/// ```
/// use motes::{AnchorSpring, DampedOscillator, Particle, Rk4, System};
/// let mut sys = System::new([Particle::free([1.0_f64], [0.0], 1.0)?], [AnchorSpring::new(0, [0.0], 4.0, 0.4)?])?.with_scratch::<5>();
/// sys.advance(&mut Rk4, 1.0, 100)?;
/// let exact = DampedOscillator::new(1.0, 4.0, 0.4)?.state_at(1.0, 0.0, 1.0);
/// assert!((sys.position(0).unwrap()[0] - exact.position).abs() < 1e-8);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Rk4;

impl Scheme for Rk4 {
    const NAME: &'static str = "rk4";

    fn amplification(h: f64, w2: f64, beta: f64) -> Option<[[f64; 2]; 2]> {
        let a = |x: f64, v: f64| -w2 * x - beta * v;
        Some(super::matrix_of(|x, v| {
            let (k1x, k1v) = (v, a(x, v));
            let (k2x, k2v) = (v + 0.5 * h * k1v, a(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
            let (k3x, k3v) = (v + 0.5 * h * k2v, a(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
            let (k4x, k4v) = (v + h * k3v, a(x + h * k3x, v + h * k3v));
            (x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x), v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v))
        }))
    }
}

impl<S: Scalar, const D: usize> Integrator<S, D> for Rk4 {
    const SCRATCH: usize = 5;

    fn step<F: Force<S, D> + ?Sized>(&mut self, ws: Workspace<'_, S, D>, forces: &F, dt: S) -> Result<(), StepError> {
        let Workspace { position, velocity, mass, inv_mass, scratch } = ws;
        let [sx, sv, xs, vs, f] = buffers::<S, D, 5>(scratch, position.len())?;
        let half = halve(dt)?;
        let two = S::ONE.checked_add(S::ONE).ok_or(StepError::Overflow { particle: None })?;
        let six = two
            .checked_add(two)
            .and_then(|four| four.checked_add(two))
            .ok_or(StepError::Overflow { particle: None })?;
        // The sums hold increments, dt k1 + 2 dt k2 + 2 dt k3 + dt k4, not the derivatives
        // k1 + 2 k2 + 2 k3 + k4: they are as large as the state's change over the step, not six
        // times its derivative (which overflows a small-range format such as Q8.24 under an
        // acceleration of 22), and no coefficient dt / 6 is rounded (in fixed point its error,
        // up to half a step of the format, is large relative to dt). The division by six
        // rounds once at the end.
        let sixth = |a: [S; D]| -> Option<[S; D]> {
            let mut out = a;
            for c in &mut out {
                *c = c.checked_div(six)?;
            }
            Some(out)
        };

        // Stage 1: the sums start with dt k1; stage state Y + dt/2 k1.
        evaluate(forces, position, velocity, mass, f)?;
        for (i, ((x, v), ((f, &w), ((sx, sv), (xs, vs))))) in position
            .iter()
            .zip(velocity.iter())
            .zip(f.iter().zip(inv_mass).zip(sx.iter_mut().zip(sv.iter_mut()).zip(xs.iter_mut().zip(vs.iter_mut()))))
            .enumerate()
        {
            let e = overflow(i);
            let a = scale(w, *f).ok_or(e)?;
            *sx = scale(dt, *v).ok_or(e)?;
            *sv = scale(dt, a).ok_or(e)?;
            *xs = axpy(*x, half, *v).ok_or(e)?;
            *vs = axpy(*v, half, a).ok_or(e)?;
        }
        // Stages 2 and 3: the sums += 2 dt k; next stage state at dt/2 (after 2) and dt (after 3).
        for h in [half, dt] {
            evaluate(forces, xs, vs, mass, f)?;
            for (i, ((x, v), ((f, &w), ((sx, sv), (xs, vs))))) in position
                .iter()
                .zip(velocity.iter())
                .zip(f.iter().zip(inv_mass).zip(sx.iter_mut().zip(sv.iter_mut()).zip(xs.iter_mut().zip(vs.iter_mut()))))
                .enumerate()
            {
                let e = overflow(i);
                let a = scale(w, *f).ok_or(e)?;
                *sx = axpy(*sx, two, scale(dt, *vs).ok_or(e)?).ok_or(e)?;
                *sv = axpy(*sv, two, scale(dt, a).ok_or(e)?).ok_or(e)?;
                *xs = axpy(*x, h, *vs).ok_or(e)?;
                *vs = axpy(*v, h, a).ok_or(e)?;
            }
        }
        // Stage 4 and the update Y + (sum + dt k4) / 6.
        evaluate(forces, xs, vs, mass, f)?;
        for (i, ((x, v), ((f, &w), ((sx, sv), (xs, vs))))) in position
            .iter()
            .zip(velocity.iter())
            .zip(f.iter().zip(inv_mass).zip(sx.iter().zip(sv.iter()).zip(xs.iter_mut().zip(vs.iter_mut()))))
            .enumerate()
        {
            let e = overflow(i);
            let a = scale(w, *f).ok_or(e)?;
            let dx = axpy(*sx, dt, *vs).ok_or(e)?;
            let dv = axpy(*sv, dt, a).ok_or(e)?;
            *xs = add(*x, sixth(dx).ok_or(e)?).ok_or(e)?;
            *vs = add(*v, sixth(dv).ok_or(e)?).ok_or(e)?;
        }
        commit(position, velocity, xs, vs)
    }
}
