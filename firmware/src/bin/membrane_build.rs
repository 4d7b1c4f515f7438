//! The Q16.16 membrane built, not stepped: the baseline of `membrane-size`.
#![no_std]
#![no_main]

const STEP: bool = false;

include!("../membrane_program.rs");
