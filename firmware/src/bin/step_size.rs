//! The smallest program that steps the f32 8 x 8 lattice with Forward Euler: its `motes::`
//! symbols are the step code whose flash size the budget bounds (`budgets.sh`).
#![no_std]
#![no_main]

use motes_testkit::scenarios;

use core::hint::black_box;
use core::panic::PanicInfo;

use cortex_m_rt::entry;
use cortex_m_semihosting::debug;
use motes::{ForwardEuler, System};

#[panic_handler]
fn panic(_: &PanicInfo) -> ! {
    debug::exit(debug::EXIT_FAILURE);
    loop {}
}

/// Steps `sys` once (kept out of line so that its code is one symbol family).
#[inline(never)]
fn step(sys: &mut System<f32, scenarios::Springs<'_, f32>, { scenarios::NODES }, 3>) -> bool {
    sys.step(&mut ForwardEuler, black_box(0.01)).is_ok()
}

#[entry]
fn main() -> ! {
    let mut ok = false;
    if let Ok((spring, particle)) = scenarios::placeholders::<f32>() {
        let (mut springs, mut particles) = ([spring; scenarios::SPRINGS], [particle; scenarios::NODES]);
        if scenarios::lattice_parts(&mut springs, &mut particles).is_ok() {
            if let Ok(mut sys) = System::with_buffers(&particles, &springs[..]) {
                ok = step(black_box(&mut sys));
            }
        }
    }
    debug::exit(if ok { debug::EXIT_SUCCESS } else { debug::EXIT_FAILURE });
    loop {}
}
