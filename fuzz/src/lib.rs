//! Harnesses of the fuzz targets (see README.md).
pub mod scenario;
pub mod step;
