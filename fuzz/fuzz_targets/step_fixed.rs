#![no_main]
//! Arbitrary Q16.16 and Q8.24 systems: no panic, overflow reported (never wrapped), state
//! unchanged on error.
use fixed::types::{I8F24, I16F16};
use libfuzzer_sys::fuzz_target;
use motes_fuzz::{
    by_dimension,
    step::{run, steps},
};

fuzz_target!(|data: &[u8]| run(data, |u| if u.arbitrary()? {
    by_dimension!(u, steps::<I16F16>)
} else {
    by_dimension!(u, steps::<I8F24>)
}));
