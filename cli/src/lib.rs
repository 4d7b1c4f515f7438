//! The `motes` host tool as a library: scenario parsing, running, outputs. The binary is a thin
//! command-line front end; the fuzz targets and tests call these modules directly.

pub mod lattice;
pub mod output;
pub mod run;
pub mod scenario;
