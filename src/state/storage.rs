//! Where a system keeps its particles: fixed arrays ([`ArrayStorage`]) or, with `alloc`,
//! vectors (`VecStorage`). The systems are one type over either
//! ([`SystemInner`](crate::SystemInner)), which drives them through
//! [`Storage`](crate::Storage).

#[cfg(feature = "alloc")]
use crate::aligned::LineAligned;
use crate::{Particle, Scalar};

/// `N` particles in fixed arrays, with `K` scratch buffers (one `[S; D]` per particle each):
/// the storage of [`System`](crate::System).
///
/// Memory: `(2 + K) * N * D * size_of::<S>() + 2 * N * size_of::<S>()` bytes.
#[derive(Clone, Debug)]
pub struct ArrayStorage<S, const N: usize, const D: usize, const K: usize> {
    pub(crate) position: [[S; D]; N],
    pub(crate) velocity: [[S; D]; N],
    pub(crate) mass: [S; N],
    pub(crate) inv_mass: [S; N],
    pub(crate) scratch: [[[S; D]; N]; K],
}

impl<S: Scalar, const N: usize, const D: usize, const K: usize> ArrayStorage<S, N, D, K> {
    /// The particles' state, their inverse masses and zeroed scratch. Not inlined: the
    /// storage is then built where the caller's system goes (inlined, the compiler assembles
    /// it in a temporary first and copies it, which doubled the stack frame of
    /// `System::with_buffers`).
    #[inline(never)]
    pub(crate) fn new(particles: &[Particle<S, D>; N], inv_mass: [S; N]) -> Self {
        Self {
            position: core::array::from_fn(|i| particles[i].position),
            velocity: core::array::from_fn(|i| particles[i].velocity),
            mass: core::array::from_fn(|i| particles[i].mass),
            inv_mass,
            scratch: [[[S::ZERO; D]; N]; K],
        }
    }

    /// Every particle pinned at the origin, at rest; zeroed scratch.
    pub(crate) const fn zeroed() -> Self {
        Self {
            position: [[S::ZERO; D]; N],
            velocity: [[S::ZERO; D]; N],
            mass: [S::ZERO; N],
            inv_mass: [S::ZERO; N],
            scratch: [[[S::ZERO; D]; N]; K],
        }
    }
}

/// Particles in vectors, their number chosen at run time (feature `alloc`): the storage of
/// `DynSystem`. Each vector starts on a cache line. Besides the state it keeps what the Euler
/// schemes' step into a second copy of the state needs (that copy, the inverse masses per
/// component, each particle's `m g`), allocated on the first step that needs it.
#[cfg(feature = "alloc")]
#[derive(Clone, Debug)]
pub struct VecStorage<S, const D: usize> {
    pub(crate) position: LineAligned<[S; D]>,
    pub(crate) velocity: LineAligned<[S; D]>,
    pub(crate) mass: LineAligned<S>,
    pub(crate) inv_mass: LineAligned<S>,
    /// `inv_mass`, each repeated `D` times (for [`Evaluate::fused_euler`](crate::Evaluate::fused_euler)).
    pub(crate) inv_mass_components: LineAligned<[S; D]>,
    /// Every particle's `m g` for the gravity term of the force's fused step
    /// ([`EulerStep::gravity_force`](crate::EulerStep::gravity_force)), and the `g` it was
    /// computed for (bits of each component as `f64`); empty and `None` until a fused step
    /// with gravity needs it.
    pub(crate) gravity_force: LineAligned<[S; D]>,
    pub(crate) gravity_for: Option<[u64; D]>,
    pub(crate) scratch: LineAligned<[S; D]>,
    /// The second copy of the state, which integrators with
    /// [`WRITES_NEXT`](crate::Integrator::WRITES_NEXT) write into (allocated on their first
    /// step); swapped with the state when a step succeeds.
    pub(crate) next_position: LineAligned<[S; D]>,
    pub(crate) next_velocity: LineAligned<[S; D]>,
}
