// The program of the `membrane-size` and `membrane-build` binaries (included by both, `STEP`
// set before): build the Q16.16 6 x 6 membrane and, with `STEP`, take one backward-Euler step.
// The difference of their `.text` is the flash the membrane's step needs (`budgets.sh`).

use motes_testkit::scenarios;

use core::hint::black_box;
use core::panic::PanicInfo;

use cortex_m_rt::entry;
use cortex_m_semihosting::debug;
use fixed::types::I16F16;
use motes::{BackwardEuler, Simplex};

#[panic_handler]
fn panic(_: &PanicInfo) -> ! {
    debug::exit(debug::EXIT_FAILURE);
    loop {}
}

/// Steps `sys` once (out of line: the step's code is what `STEP` adds).
#[inline(never)]
fn step(sys: &mut scenarios::MembraneSystem<'_, I16F16>) -> bool {
    sys.step(&mut BackwardEuler::default(), black_box(I16F16::from_num(0.1))).is_ok()
}

#[entry]
fn main() -> ! {
    let mut ok = false;
    let unit = [[I16F16::ZERO; 2], [I16F16::ONE, I16F16::ZERO], [I16F16::ZERO, I16F16::ONE]];
    if let Ok(element) = Simplex::new(&[0, 1, 2], &unit) {
        let mut elements = [element; scenarios::MEMBRANE_TRIANGLES];
        let mut built = scenarios::membrane_system(&mut elements);
        if let Ok(sys) = &mut built {
            ok = !STEP || step(black_box(sys));
            black_box(sys);
        }
    }
    debug::exit(if ok { debug::EXIT_SUCCESS } else { debug::EXIT_FAILURE });
    loop {}
}
