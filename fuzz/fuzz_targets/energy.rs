#![no_main]
//! Passive systems: energy never rises beyond the stated tolerance under symplectic Euler (at
//! the advisor's dt) and backward Euler.
use libfuzzer_sys::fuzz_target;
use motes_fuzz::step::{energy, run};

fuzz_target!(|data: &[u8]| run(data, |u| match u.int_in_range(1..=3u8)? {
    1 => energy::<1>(u),
    2 => energy::<2>(u),
    _ => energy::<3>(u),
}));
