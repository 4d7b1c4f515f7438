#![no_main]
//! Arbitrary f32 systems: no panic, typed errors with the state unchanged, finite after Ok.
use libfuzzer_sys::fuzz_target;
use motes_fuzz::{
    by_dimension,
    step::{run, steps},
};

fuzz_target!(|data: &[u8]| run(data, |u| by_dimension!(u, steps::<f32>)));
