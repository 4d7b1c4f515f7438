//! Link-time proof that the step paths cannot panic: the panic handler calls a symbol that is
//! defined nowhere, so this release build links only if the optimiser removed every panic from
//! what `main` reaches: Forward Euler on the f32 lattice, backward Euler on a Q16.16 oscillator
//! and on the f32 lattice, with inputs the compiler cannot see (`black_box`).
#![no_std]
#![no_main]

use motes_testkit::scenarios;

use core::hint::black_box;
use core::panic::PanicInfo;

use cortex_m_rt::entry;
use cortex_m_semihosting::debug;
use fixed::types::I16F16;
use motes::{AnchorSpring, BackwardEuler, ForwardEuler, Particle, System};

unsafe extern "C" {
    /// Never defined: referencing it from a reachable panic makes the link fail.
    fn motes_step_paths_can_panic() -> !;
}

#[panic_handler]
fn panic(_: &PanicInfo) -> ! {
    // SAFETY: never executed; the call exists only to fail the link if a panic is reachable.
    unsafe { motes_step_paths_can_panic() }
}

#[entry]
fn main() -> ! {
    let mut ok = true;
    match scenarios::placeholders::<f32>() {
        Ok((spring, particle)) => {
            let (mut springs, mut particles) = ([spring; scenarios::SPRINGS], [particle; scenarios::NODES]);
            ok &= scenarios::lattice_parts(&mut springs, &mut particles).is_ok();
            match System::<f32, _, { scenarios::NODES }, 3, 6>::with_buffers(&particles, &springs[..]) {
                Ok(mut sys) => {
                    ok &= sys.step(&mut ForwardEuler, black_box(0.01)).is_ok();
                    ok &= sys.step(&mut BackwardEuler::default(), black_box(0.01)).is_ok();
                    ok &= sys.step(&mut ForwardEuler, black_box(f32::NAN)).is_err();
                }
                Err(_) => ok = false,
            }
        }
        _ => ok = false,
    }
    let q = |x: i32| I16F16::from_bits(black_box(x));
    match (Particle::free([q(1 << 16)], [q(0)], q(1 << 16)), AnchorSpring::new(0, [q(0)], q(4 << 16), q(1 << 14))) {
        (Ok(p), Ok(a)) => match System::new([p], [a]) {
            Ok(sys) => {
                let mut sys = sys.with_scratch::<6>();
                ok &= sys.step(&mut BackwardEuler::default(), q(655)).is_ok();
                ok &= sys.step(&mut ForwardEuler, q(655)).is_ok();
            }
            Err(_) => ok = false,
        },
        _ => ok = false,
    }
    debug::exit(if black_box(ok) { debug::EXIT_SUCCESS } else { debug::EXIT_FAILURE });
    loop {}
}
