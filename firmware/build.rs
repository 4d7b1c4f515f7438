//! Writes the memory map of the selected board as `memory.x` (cortex-m-rt's `link.x` includes it).
use std::{env, fs, path::PathBuf};

fn main() {
    let boards = [
        // (feature, FLASH length, RAM length) - origins 0x0 and 0x2000_0000 on all three
        ("CARGO_FEATURE_BOARD_MPS2_AN386", "4M", "4M"),
        ("CARGO_FEATURE_BOARD_LM3S6965", "256K", "64K"),
        ("CARGO_FEATURE_BOARD_MICROBIT", "256K", "16K"),
    ];
    let chosen: Vec<_> = boards.iter().filter(|(f, _, _)| env::var_os(f).is_some()).collect();
    let (flash, ram) = match chosen.as_slice() {
        [(_, flash, ram)] => (*flash, *ram),
        _ => panic!("select exactly one board feature: board-mps2-an386, board-lm3s6965 or board-microbit"),
    };
    let out = PathBuf::from(env::var_os("OUT_DIR").unwrap());
    fs::write(
        out.join("memory.x"),
        format!("MEMORY\n{{\n  FLASH : ORIGIN = 0x00000000, LENGTH = {flash}\n  RAM : ORIGIN = 0x20000000, LENGTH = {ram}\n}}\n"),
    )
    .unwrap();
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=build.rs");
}
