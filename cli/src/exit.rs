//! The tool's exit codes, one table for every command (also in `--help` and the README).

/// Success; also when the reader of standard output closes it early.
pub const OK: u8 = 0;
/// Usage error, or a scenario, limit or output path rejected before the run: nothing was run
/// and no file written.
pub const USAGE: u8 = 2;
/// The simulation failed (diverged, fixed-point overflow, no convergence, or a value an output
/// cannot hold): the outputs end at the last good frame.
pub const FAILED: u8 = 3;
/// An output could not be written during the run: incomplete files are removed.
pub const IO: u8 = 4;
/// Interrupted (Ctrl-C): the outputs end at the last complete frame.
pub const INTERRUPTED: u8 = 130;

/// The table, as `--help` prints it.
pub const TABLE: &str = "\
Exit status:
    0    success (also when the reader of standard output closes it)
    2    usage error, or a scenario, limit or output path rejected: nothing was run
    3    the simulation failed (diverged, overflow, no convergence, or a value an output
         cannot hold); the outputs end at the last good frame
    4    an output could not be written; incomplete files are removed
    130  interrupted (Ctrl-C); the outputs end at the last complete frame";
