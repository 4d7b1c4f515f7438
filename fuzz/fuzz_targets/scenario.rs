#![no_main]
//! The host tool's scenario parser and validator on arbitrary bytes and structured TOML.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| motes_fuzz::scenario::scenario(data));
