//! What the tests, fuzz targets, firmware and benchmarks of `motes` share; not published.
//!
//! - [`rng`]: the tests' fixed-seed generator.
//! - [`scenarios`] (`no_std`): the firmware's scenarios, which the host test runs too.
//! - `lattice` (feature `std`): the lattice of the C++ reference kernels and the naive Rust
//!   baseline, for the benchmarks and timing examples.
//! - `fuzz` (feature `std`; `fuzz::scenario` with `cli`): the fuzz harnesses, which the stable
//!   regression tests replay.
#![cfg_attr(not(feature = "std"), no_std)]

#[cfg(feature = "std")]
pub mod fuzz;
#[cfg(feature = "std")]
pub mod lattice;
pub mod rng;
pub mod scenarios;
