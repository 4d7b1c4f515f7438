//! The 4-neighbour lattice as a force: its physics (energy, Jacobian, the advisor's bounds);
//! its stencil is in the kernel layer.

use super::{DampingProfile, Derivative, Force, JacobianProduct, State, half, overflow};
use crate::kernel::{GridSprings, Kernel, Pointwise};
use crate::{ConfigError, Scalar, StepError};

impl<S: Scalar, const D: usize> Force<S, D> for GridSprings<S> {
    fn validate(&self, particles: usize) -> Result<(), ConfigError> {
        match self.range() {
            Ok(range) if range.end <= particles => Ok(()),
            Ok(range) => Err(ConfigError::ParticleOutOfRange { particle: range.end - 1, len: particles }),
            Err(_) => Err(ConfigError::ParticleOutOfRange { particle: usize::MAX, len: particles }),
        }
    }

    fn accumulate(&self, state: &State<'_, S, D>, force: &mut [[S; D]]) -> Result<(), StepError> {
        self.apply::<D, false>(self.stiffness, self.damping, state.position, state.velocity, force)
    }

    fn kernel(&self) -> Kernel<'_, S, D> {
        Kernel::Grid(self, Pointwise::NONE)
    }

    fn potential_energy(&self, state: &State<'_, S, D>) -> Result<S, StepError> {
        let range = self.range()?;
        let x = state.position.get(range).ok_or(StepError::ParticleOutOfRange { particle: usize::MAX })?;
        let mut total = S::ZERO;
        for (p, a) in x.iter().enumerate() {
            let (row, col) = (p / self.cols.max(1), p % self.cols.max(1));
            let right = if col + 1 < self.cols { x.get(p + 1) } else { None };
            let below = if row + 1 < self.rows { x.get(p + self.cols) } else { None };
            for b in [right, below].into_iter().flatten() {
                let e = overflow(self.offset + p);
                let d = crate::vector::sub(*a, *b).ok_or(e)?;
                let dd = crate::vector::dot(d, d).ok_or(e)?;
                let energy = half(self.stiffness.checked_mul(dd).ok_or(e)?).ok_or(e)?;
                total = total.checked_add(energy).ok_or(e)?;
            }
        }
        Ok(total)
    }

    fn jacobian_product(&self, _state: &State<'_, S, D>, product: JacobianProduct<'_, S, D>) -> Result<(), StepError> {
        let JacobianProduct { cx, cv, w, out } = product;
        let e = StepError::Overflow { particle: None };
        let kx = cx.checked_mul(self.stiffness).ok_or(e)?;
        let bv = cv.checked_mul(self.damping).ok_or(e)?;
        self.apply::<D, false>(kx, bv, w, w, out)
    }

    fn row_bounds(&self, state: &State<'_, S, D>, derivative: Derivative, rows: &mut [S]) -> Result<(), StepError> {
        let value = match derivative {
            Derivative::Position => self.stiffness,
            Derivative::Velocity => self.damping,
        };
        let twice = value.checked_add(value).ok_or(StepError::Overflow { particle: None })?;
        let free = |i: usize| state.mass.get(i).is_some_and(|&m| m != S::ZERO);
        for row in 0..self.rows {
            for col in 0..self.cols {
                let Some(c) = self.node(row, col) else { continue };
                if !free(c) {
                    continue;
                }
                let neighbours = [
                    col.checked_sub(1).and_then(|l| self.node(row, l)),
                    self.node(row, col + 1),
                    row.checked_sub(1).and_then(|u| self.node(u, col)),
                    self.node(row + 1, col),
                ];
                let slot = rows.get_mut(c).ok_or(StepError::ParticleOutOfRange { particle: c })?;
                for nb in neighbours.into_iter().flatten() {
                    let add = if free(nb) { twice } else { value };
                    *slot = slot.checked_add(add).ok_or(overflow(c))?;
                }
            }
        }
        Ok(())
    }

    fn damping_profile(&self) -> Option<DampingProfile> {
        if self.springs() == 0 {
            return None;
        }
        DampingProfile::element(self.stiffness.to_f64(), self.damping.to_f64())
    }
}
