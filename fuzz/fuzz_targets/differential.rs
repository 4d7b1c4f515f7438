#![no_main]
//! Well-conditioned systems agree in f32, Q16.16 and f64 within tolerances scaled by steps,
//! with every integrator; a Q16.16 overflow while f64 stays far inside the range fails.
use libfuzzer_sys::fuzz_target;
use motes_fuzz::step::{differential, run};

fuzz_target!(|data: &[u8]| run(data, |u| match u.int_in_range(1..=3u8)? {
    1 => differential::<1>(u),
    2 => differential::<2>(u),
    _ => differential::<3>(u),
}));
