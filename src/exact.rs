//! The exact stability limit of a linearised `f64` system (feature `alloc`), behind
//! [`DynSystem::stable_dt_exact`](crate::DynSystem::stable_dt_exact): the linearised force,
//! the spectral radius of a dense matrix, and the search in `h`.

use crate::{Force, JacobianProduct, State, StepError};

/// A force replaced by its Jacobian at a base state: `f(x, v) = K x + C v` with
/// `K = df/dx` and `C = df/dv` at (`position`, `velocity`), through
/// [`Force::jacobian_product`]; the state it acts on is a perturbation of the base state.
pub(crate) struct Linearised<'a, F, const D: usize> {
    pub(crate) forces: &'a F,
    pub(crate) position: &'a [[f64; D]],
    pub(crate) velocity: &'a [[f64; D]],
    pub(crate) mass: &'a [f64],
}

impl<F: Force<f64, D>, const D: usize> Force<f64, D> for Linearised<'_, F, D> {
    fn accumulate(&self, state: &State<'_, f64, D>, force: &mut [[f64; D]]) -> Result<(), StepError> {
        let base = State { position: self.position, velocity: self.velocity, mass: self.mass };
        let by_position = JacobianProduct { cx: 1.0, cv: 0.0, w: state.position, out: &mut *force };
        self.forces.jacobian_product(&base, by_position)?;
        self.forces.jacobian_product(&base, JacobianProduct { cx: 0.0, cv: 1.0, w: state.velocity, out: force })
    }
}

/// Squarings in [`spectral_radius`]: `||G^(2^48)||^(2^-48)` is the radius to about
/// `ln(cond) / 2^48`, far below the `1e-12` the search resolves.
const SQUARINGS: u32 = 48;

/// The spectral radius of the dense `n x n` row-major matrix `g` (overwritten; `scratch` the
/// same size), by Gelfand's formula on repeated squares, each normalised by its largest entry
/// (whose logarithms add up): no eigenvalue solver, and exact for complex pairs and Jordan
/// blocks alike in the limit. Rounding adds about `n eps` relative per squaring, weighted by
/// `2^-k`: about `2 n eps` in all.
pub(crate) fn spectral_radius(g: &mut [f64], scratch: &mut [f64], n: usize) -> f64 {
    let mut log = 0.0_f64;
    for k in 0..=SQUARINGS {
        let largest = g.iter().fold(0.0_f64, |m, e| m.max(e.abs()));
        if largest == 0.0 || !largest.is_finite() {
            return if largest == 0.0 { 0.0 } else { f64::INFINITY };
        }
        for e in g.iter_mut() {
            *e /= largest;
        }
        // g now is G^(2^k) / exp(log2 ...): log accumulates ln of the factors, at power 2^k
        log += libm::log(largest) / libm::pow(2.0, f64::from(k));
        if k == SQUARINGS {
            break;
        }
        scratch.fill(0.0);
        for (out, row) in scratch.chunks_exact_mut(n).zip(g.chunks_exact(n)) {
            for (&a, other) in row.iter().zip(g.chunks_exact(n)) {
                if a != 0.0 {
                    out.iter_mut().zip(other).for_each(|(o, &b)| *o += a * b);
                }
            }
        }
        g.swap_with_slice(scratch);
    }
    libm::exp(log)
}

/// The largest `h` at which `radius(h) <= 1 + 1e-12`, searched upwards from `start` (stable
/// `dt` assumed to form an interval from 0; halved first until stable when it is not), by
/// factors of 1.25 and 50 bisections ([`crate::stability::crossing`]).
pub(crate) fn limit(start: f64, radius: &mut dyn FnMut(f64) -> Result<f64, StepError>) -> Result<f64, StepError> {
    let mut lo = if start.is_finite() && start > 0.0 { start } else { 1e-6 };
    let mut tries = 0;
    while radius(lo)? > 1.0 + 1e-12 {
        lo *= 0.5;
        tries += 1;
        if tries > 60 {
            return Ok(0.0);
        }
    }
    crate::stability::crossing(lo, 1.25, lo * 1e6, 50, radius)
}
