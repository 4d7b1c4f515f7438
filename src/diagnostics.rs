//! Energy and momentum.

use crate::vector::{add_scaled, dot, zero};
use crate::{Scalar, StepError};

/// Energies and momentum of a system at one instant.
///
/// Pinned particles carry no kinetic energy or momentum (they have no mass); potential energy
/// is that of the system's forces (springs `k (l - L)^2 / 2`, gravity `-m g . x`; drag and
/// damping have none).
///
/// # Examples
///
/// ```
/// use motes::{AnchorSpring, Particle, System};
/// let sys = System::new([Particle::free([2.0_f64], [3.0], 2.0)?], [AnchorSpring::new(0, [0.0], 5.0, 0.0)?])?;
/// let d = sys.diagnostics()?;
/// assert_eq!((d.kinetic, d.potential, d.total, d.momentum), (9.0, 10.0, 19.0, [6.0]));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub struct Diagnostics<S, const D: usize> {
    /// Kinetic energy.
    pub kinetic: S,
    /// Potential energy.
    pub potential: S,
    /// `kinetic + potential`.
    pub total: S,
    /// Total momentum.
    pub momentum: [S; D],
}

impl<S: Scalar, const D: usize> Diagnostics<S, D> {
    pub(crate) fn new(kinetic: S, potential: S, momentum: [S; D]) -> Result<Self, StepError> {
        let total = kinetic.checked_add(potential).ok_or(StepError::Overflow { particle: None })?;
        Ok(Self { kinetic, potential, total, momentum })
    }
}

/// `sum m |v|^2 / 2`.
pub(crate) fn kinetic_energy<S: Scalar, const D: usize>(velocity: &[[S; D]], mass: &[S]) -> Result<S, StepError> {
    let mut twice = S::ZERO;
    for (i, (v, &m)) in velocity.iter().zip(mass).enumerate() {
        let e = StepError::Overflow { particle: Some(i) };
        twice = twice.checked_add(m.checked_mul(dot(*v, *v).ok_or(e)?).ok_or(e)?).ok_or(e)?;
    }
    crate::vector::half(twice).ok_or(StepError::Overflow { particle: None })
}

/// `sum m v`.
pub(crate) fn momentum<S: Scalar, const D: usize>(velocity: &[[S; D]], mass: &[S]) -> Result<[S; D], StepError> {
    let mut p = zero();
    for (i, (v, &m)) in velocity.iter().zip(mass).enumerate() {
        p = add_scaled(p, m, *v).ok_or(StepError::Overflow { particle: Some(i) })?;
    }
    Ok(p)
}
