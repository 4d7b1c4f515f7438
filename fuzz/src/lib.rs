//! Harnesses of the fuzz targets (see README.md): those of `motes-testkit`, which the stable
//! regression tests replay too.
pub use motes_testkit::by_dimension;
pub use motes_testkit::fuzz::{contact, scenario, step};
