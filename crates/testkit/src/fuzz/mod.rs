//! Harnesses of the fuzz targets (see `fuzz/README.md`), shared with the regression tests.

pub mod contact;
#[cfg(feature = "cli")]
pub mod scenario;
pub mod step;
