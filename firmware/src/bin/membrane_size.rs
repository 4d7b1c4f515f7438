//! The Q16.16 membrane built and stepped once with backward Euler: with `membrane-build` (the
//! same without the step), the flash of the membrane's step (`budgets.sh`).
#![no_std]
#![no_main]

const STEP: bool = true;

include!("../membrane_program.rs");
