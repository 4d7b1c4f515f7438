#![no_main]
//! Arbitrary systems with a projection collider and particle collisions (f32 and Q16.16, 2D
//! and 3D): no panic, typed errors with the state unchanged, nobody inside the collider after Ok.
use libfuzzer_sys::fuzz_target;
use motes_fuzz::{contact::contact_steps, step::run};

fuzz_target!(|data: &[u8]| run(data, |u| match (u.int_in_range(2..=3u8)?, u.arbitrary::<bool>()?) {
    (2, false) => contact_steps::<f32, 2>(u),
    (2, true) => contact_steps::<fixed::types::I16F16, 2>(u),
    (_, false) => contact_steps::<f32, 3>(u),
    (_, true) => contact_steps::<fixed::types::I16F16, 3>(u),
}));
