//! motes on an emulated Cortex-M board: runs the shared scenarios, prints their digests over
//! semihosting, measures the stack high-water mark of a lattice step, brackets a timed lattice
//! loop with marker functions for the instruction-count plugin, and exits non-zero if anything
//! failed.
#![no_std]
#![no_main]

use motes_testkit::scenarios;

#[cfg(feature = "defmt")]
use defmt_semihosting as _;

use core::panic::PanicInfo;

use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use fixed::types::I16F16;
use motes::{ForwardEuler, System};

#[panic_handler]
fn panic(info: &PanicInfo) -> ! {
    hprintln!("panic: {}", info);
    debug::exit(debug::EXIT_FAILURE);
    loop {}
}

/// Start of the instruction-count window.
#[unsafe(no_mangle)]
#[inline(never)]
pub extern "C" fn bench_begin() {
    cortex_m::asm::nop();
}

/// End of the instruction-count window.
#[unsafe(no_mangle)]
#[inline(never)]
pub extern "C" fn bench_end() {
    cortex_m::asm::nop();
    cortex_m::asm::nop();
}

/// Start of the Q16.16 instruction-count window.
#[unsafe(no_mangle)]
#[inline(never)]
pub extern "C" fn bench_q_begin() {
    // distinct bodies: identical functions would be folded into one address by the linker
    cortex_m::asm::nop();
    cortex_m::asm::nop();
    cortex_m::asm::nop();
}

/// End of the Q16.16 instruction-count window.
#[unsafe(no_mangle)]
#[inline(never)]
pub extern "C" fn bench_q_end() {
    cortex_m::asm::nop();
    cortex_m::asm::nop();
    cortex_m::asm::nop();
    cortex_m::asm::nop();
}

/// Sub-steps inside the instruction-count window.
const BENCH_STEPS: usize = 10;

/// Words painted below the stack pointer for a lattice step.
const PAINT_WORDS: usize = 384;
/// Words painted for the membrane's backward Euler step.
const MEMBRANE_PAINT_WORDS: usize = 1024;
const PAINT: u32 = 0xA5A5_5A5A;

/// Runs `f` with the stack below the current pointer painted, and returns the deepest use in
/// bytes below the caller's frame.
#[inline(never)]
fn stack_high_water(words: usize, f: &mut dyn FnMut()) -> usize {
    let sp = cortex_m::register::msp::read() as usize;
    let top = sp - 64; // leave this frame's red zone alone
    let bottom = top - words * 4;
    for addr in (bottom..top).step_by(4) {
        // SAFETY: [bottom, top) is unused stack below the current frame (the board has at least
        // 16 KiB of RAM and the firmware uses well under that); volatile so it is not elided.
        unsafe { core::ptr::write_volatile(addr as *mut u32, PAINT) };
    }
    f();
    let mut deepest = top;
    for addr in (bottom..top).step_by(4) {
        // SAFETY: as above, reading back the same words.
        if unsafe { core::ptr::read_volatile(addr as *const u32) } != PAINT {
            deepest = addr;
            break;
        }
    }
    sp - deepest
}

#[inline(never)]
fn budgets_f32() -> bool {
    let Ok((spring, particle)) = scenarios::placeholders::<f32>() else { return false };
    let (mut springs, mut particles) = ([spring; scenarios::SPRINGS], [particle; scenarios::NODES]);
    if scenarios::lattice_parts(&mut springs, &mut particles).is_err() {
        return false;
    }
    // Borrowed out of the `Result`, not moved (a move copies the system on the stack).
    let mut built = System::<f32, _, { scenarios::NODES }, 3>::with_buffers(&particles, &springs[..]);
    let Ok(sys) = &mut built else { return false };
    let mut ok = true;
    let high = stack_high_water(PAINT_WORDS, &mut || ok &= sys.step(&mut ForwardEuler, 0.01).is_ok());
    hprintln!("stack lattice-f32-forward-euler-step {}", high);
    bench_begin();
    for _ in 0..BENCH_STEPS {
        ok &= core::hint::black_box(&mut *sys).step(&mut ForwardEuler, 0.01).is_ok();
    }
    bench_end();
    hprintln!("bench lattice-f32-forward-euler steps {} particles {}", BENCH_STEPS, scenarios::NODES);
    ok
}

#[inline(never)]
fn budgets_q16() -> bool {
    let Ok((spring, particle)) = scenarios::placeholders::<I16F16>() else { return false };
    let (mut springs, mut particles) = ([spring; scenarios::SPRINGS], [particle; scenarios::NODES]);
    if scenarios::lattice_parts(&mut springs, &mut particles).is_err() {
        return false;
    }
    // Borrowed out of the `Result`, not moved (a move copies the system on the stack).
    let mut built = System::<I16F16, _, { scenarios::NODES }, 3>::with_buffers(&particles, &springs[..]);
    let Ok(sys) = &mut built else { return false };
    let dt = I16F16::from_bits(655);
    let mut ok = true;
    let high = stack_high_water(PAINT_WORDS, &mut || ok &= sys.step(&mut ForwardEuler, dt).is_ok());
    hprintln!("stack lattice-q16.16-forward-euler-step {}", high);
    bench_q_begin();
    for _ in 0..BENCH_STEPS {
        ok &= core::hint::black_box(&mut *sys).step(&mut ForwardEuler, dt).is_ok();
    }
    bench_q_end();
    ok
}

#[inline(never)]
fn budgets_membrane() -> bool {
    let unit = [[I16F16::ZERO; 2], [I16F16::ONE, I16F16::ZERO], [I16F16::ZERO, I16F16::ONE]];
    let Ok(element) = motes::Simplex::new(&[0, 1, 2], &unit) else { return false };
    let mut elements = [element; scenarios::MEMBRANE_TRIANGLES];
    // Borrowed out of the `Result`, not moved (a move copies the system on the stack).
    let mut built = scenarios::membrane_system(&mut elements);
    let Ok(sys) = &mut built else { return false };
    let mut integrator = motes::BackwardEuler::default();
    let dt = I16F16::from_bits(6554);
    let mut ok = true;
    let high = stack_high_water(MEMBRANE_PAINT_WORDS, &mut || ok &= sys.step(&mut integrator, dt).is_ok());
    hprintln!("stack membrane-q16.16-backward-euler-step {}", high);
    ok
}

#[entry]
fn main() -> ! {
    #[cfg(feature = "defmt")]
    defmt::info!("motes firmware: {=str}", "start");
    let mut ok = true;
    scenarios::all::<{ !cfg!(feature = "board-microbit") }>(&mut |name, result| match result {
        Ok(d) => hprintln!("digest {} {:08x}", name, d),
        Err(e) => {
            ok = false;
            hprintln!("digest {} error {}", name, e);
        }
    });
    ok &= budgets_q16();
    ok &= budgets_f32();
    ok &= budgets_membrane();
    hprintln!("result {}", if ok { "ok" } else { "FAILED" });
    debug::exit(if ok { debug::EXIT_SUCCESS } else { debug::EXIT_FAILURE });
    loop {}
}
