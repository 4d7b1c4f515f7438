#![no_main]
//! Arbitrary `GridSprings` lattices in f32 and Q16.16: no panic, typed errors with the state
//! unchanged, finite after Ok (the grid's flagged fast path and its checked fallback; for the
//! bare grid, the fused Euler step and its fallback to the blocked path).
use fixed::types::I16F16;
use libfuzzer_sys::fuzz_target;
use motes_fuzz::{
    by_dimension,
    step::{grid_steps, run},
};

fuzz_target!(|data: &[u8]| run(data, |u| if u.arbitrary()? {
    by_dimension!(u, grid_steps::<I16F16>)
} else {
    by_dimension!(u, grid_steps::<f32>)
}));
