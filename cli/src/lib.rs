//! The `motes` host tool as a library: scenario parsing, building, running, outputs. The
//! binary is a thin command-line front end; the fuzz targets and tests call these modules
//! directly.

pub mod advise;
pub mod budget;
pub mod build;
pub mod contact;
pub mod exit;
pub mod integrators;
pub mod lattice;
pub mod mesh;
pub mod meshfile;
pub mod output;
pub mod scenario;
pub mod simulate;
