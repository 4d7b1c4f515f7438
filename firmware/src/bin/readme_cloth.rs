//! A 6 x 6 Q16.16 cloth hanging from its top row: the README's embedded example.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use motes::prelude::*;
use motes::{Cloth, Links, Pin};

const ROWS: usize = 6;
const COLS: usize = 6;
const N: usize = ROWS * COLS;
const M: usize = Cloth::<I16F16>::spring_count(ROWS, COLS, Links::STRUCTURAL_SHEAR);
type Forces = ([Spring<I16F16>; M], Gravity<I16F16, 3>, Drag<I16F16>);

// Parameters as constants: `I16F16::lit` in a `const` is parsed by the compiler (called at run
// time, it links a decimal parser of about 9 KB).
const SPACING: I16F16 = I16F16::lit("0.1");
const MASS: I16F16 = I16F16::lit("0.05");
const STIFFNESS: I16F16 = I16F16::lit("40");
const DAMPING: I16F16 = I16F16::lit("0.1");
const GRAVITY: [I16F16; 3] = [I16F16::ZERO, I16F16::lit("-9.81"), I16F16::ZERO];
const DRAG: I16F16 = I16F16::lit("0.02");
type Sim = System<I16F16, Forces, N, 3>;

#[entry]
fn main() -> ! {
    // cortex-m-rt turns this into a `&'static mut`: the system lives in RAM, not on the stack.
    static mut SIM: Sim = System::empty(([Spring::placeholder(); M], Gravity::zero(), Drag::zero()));
    let code = match run(SIM) {
        Ok(()) => debug::EXIT_SUCCESS,
        Err(e) => {
            hprintln!("error: {}", e);
            debug::EXIT_FAILURE
        }
    };
    debug::exit(code);
    loop {}
}

fn run(sim: &mut Sim) -> Result<(), Error> {
    let cloth = Cloth::new(ROWS, COLS, SPACING, MASS)?
        .with_springs(STIFFNESS, DAMPING, Links::STRUCTURAL_SHEAR)?
        .with_pinned(Pin::TopRow);
    let forces = sim.forces_mut();
    cloth.write_springs(&mut forces.0)?;
    forces.1 = Gravity::new(GRAVITY)?;
    forces.2 = Drag::new(DRAG)?;
    sim.fill(|i| cloth.particle(i))?;

    // Half the advisor's largest stable step for symplectic Euler.
    let limit = sim.stable_dt_as_scalar::<SymplecticEuler>()?.ok_or(StepError::InvalidTimeStep)?;
    let dt = limit / 2;
    for _ in 0..1000 {
        sim.step(&mut SymplecticEuler, dt)?;
    }
    let corner = sim.position(N - 1).ok_or(StepError::InvalidTimeStep)?;
    hprintln!("dt {} corner {} {} {}", dt, corner[0], corner[1], corner[2]);
    Ok(())
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    debug::exit(debug::EXIT_FAILURE);
    loop {}
}
