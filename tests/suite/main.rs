//! The library's integration tests in one binary: each module here was a test binary of its
//! own, and one binary builds in a fraction of their time. `no_alloc` (a counting global
//! allocator) and `micromath` (a feature that changes results) stay separate.
#![allow(clippy::excessive_precision, clippy::needless_range_loop, clippy::type_complexity)]

#[path = "../common/mod.rs"]
#[macro_use]
mod common;

mod analytic;
mod cloth;
mod contact;
mod errors;
mod fem;
mod firmware_digests;
mod forces;
mod forward_euler;
mod fuzz_regressions;
mod grid;
mod integrators;
mod lattice;
mod numerics;
mod properties;
mod readme_cloth;
mod stability;
