//! The state layer: what a system's state looks like to the layers above it.

/// A read-only view of a system's state, as forces see it.
///
/// All three slices have the system's particle count as length. Pinned particles have mass zero.
#[derive(Clone, Copy, Debug)]
pub struct State<'a, S, const D: usize> {
    /// Positions.
    pub position: &'a [[S; D]],
    /// Velocities.
    pub velocity: &'a [[S; D]],
    /// Masses; zero for pinned particles.
    pub mass: &'a [S],
}

mod storage;

pub use storage::ArrayStorage;
#[cfg(feature = "alloc")]
pub use storage::VecStorage;
