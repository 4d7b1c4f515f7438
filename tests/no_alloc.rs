//! A counting global allocator proves that building and stepping fixed-size systems allocates
//! nothing.

mod common;

use std::alloc::{GlobalAlloc, Layout, System as Heap};
use std::cell::Cell;

use fixed::types::I16F16;
use motes::{
    AnchorSpring, BackwardEuler, Drag, ForwardEuler, Gravity, Heun, ImplicitMidpoint, Integrator, Midpoint, Particle,
    Rk4, Scalar, Spring, SymplecticEuler, System, VelocityVerlet,
};

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

struct Counting;

// SAFETY: forwards to the system allocator unchanged; only counts calls on this thread.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { Heap.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { Heap.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { Heap.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_during(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.with(Cell::get);
    f();
    ALLOCATIONS.with(Cell::get) - before
}

fn build_and_step<S: Scalar, I: Integrator<S, 2>>(mut integrator: I) {
    const SIDE: usize = 6;
    let dt = S::from_f64(0.01).unwrap();
    let one = S::ONE;
    let mut springs: heapless::Vec<Spring<S>, 64> = heapless::Vec::new();
    let particles: [Particle<S, 2>; SIDE * SIDE] = core::array::from_fn(|id| {
        let (i, j) = (id / SIDE, id % SIDE);
        let x = [S::from_f64(i as f64 * 0.1).unwrap(), S::from_f64(j as f64 * 0.1).unwrap()];
        if i + 1 < SIDE {
            springs
                .push(Spring::new(id, id + SIDE, one).unwrap().with_rest_length(S::from_f64(0.1).unwrap()).unwrap())
                .unwrap();
        }
        if j + 1 < SIDE {
            springs
                .push(Spring::new(id, id + 1, one).unwrap().with_damping(S::from_f64(0.2).unwrap()).unwrap())
                .unwrap();
        }
        if i == 0 { Particle::pinned(x, [S::ZERO; 2]).unwrap() } else { Particle::free(x, [S::ZERO; 2], one).unwrap() }
    });
    let anchors = [AnchorSpring::new(SIDE * SIDE - 1, [S::ZERO; 2], one, S::ZERO).unwrap()];
    let gravity = Gravity::new([S::ZERO, S::from_f64(-1.0).unwrap()]).unwrap();
    let forces = (springs, anchors, gravity, Drag::new(S::from_f64(0.01).unwrap()).unwrap());
    let mut sys = System::new(particles, forces).unwrap().with_scratch::<6>();
    for _ in 0..100 {
        sys.step(&mut integrator, dt).unwrap();
    }
    sys.advance(&mut integrator, S::from_f64(0.1).unwrap(), 10).unwrap();
    // the advisor runs in f64 on a fixed-size probe: no allocation either
    assert!(sys.stable_dt::<ForwardEuler>().unwrap() > 0.0);
    let d = sys.diagnostics().unwrap();
    assert!(d.total.is_finite());
    // errors allocate nothing either
    assert!(sys.step(&mut integrator, S::ZERO).is_err());
}

fn every_integrator<S: Scalar>() {
    build_and_step::<S, _>(ForwardEuler);
    build_and_step::<S, _>(SymplecticEuler);
    build_and_step::<S, _>(VelocityVerlet);
    build_and_step::<S, _>(Midpoint);
    build_and_step::<S, _>(Heun);
    build_and_step::<S, _>(Rk4);
    build_and_step::<S, _>(BackwardEuler::default());
    build_and_step::<S, _>(ImplicitMidpoint::default());
}

#[test]
fn fixed_size_systems_allocate_nothing() {
    assert_eq!(allocations_during(every_integrator::<f32>), 0);
    assert_eq!(allocations_during(every_integrator::<f64>), 0);
    assert_eq!(allocations_during(every_integrator::<I16F16>), 0);
    let sys =
        System::new([Particle::free([1.0_f64], [0.0], 1.0).unwrap()], [AnchorSpring::new(0, [0.0], 4.0, 0.4).unwrap()])
            .unwrap();
    assert_eq!(allocations_during(|| assert!(sys.stable_dt::<Rk4>().unwrap() > 1.0)), 0);
}

#[test]
fn the_counter_counts() {
    assert_eq!(allocations_during(|| drop(std::hint::black_box(vec![1u8; 10]))), 1);
}

/// `DynSystem::reserve` allocates what an integrator's steps need (for the Euler schemes, the
/// second copy of the state), so that no later step allocates; without it, only the first
/// step does.
#[test]
fn reserved_dyn_systems_allocate_nothing_when_stepping() {
    fn steps<I: Integrator<f32, 3>>(mut integrator: I, reserve: bool) -> (usize, usize) {
        let particles: Vec<Particle<f32, 3>> =
            (0..64).map(|i| Particle::free([i as f32 * 0.1, 0.0, 0.0], [0.0; 3], 1.0).unwrap()).collect();
        let grid = motes::GridSprings::new(8, 8, 1.0_f32).unwrap().with_damping(0.2).unwrap();
        let mut sys = motes::DynSystem::new(&particles, grid).unwrap();
        if reserve {
            sys.reserve::<I>();
        }
        let first = allocations_during(|| sys.step(&mut integrator, 0.01).unwrap());
        let later = allocations_during(|| {
            for _ in 0..20 {
                sys.step(&mut integrator, 0.01).unwrap();
            }
        });
        (first, later)
    }
    assert_eq!(steps(ForwardEuler, true), (0, 0));
    assert_eq!(steps(SymplecticEuler, true), (0, 0));
    assert_eq!(steps(Rk4, true), (0, 0));
    // Scratch and the two state copies, each one over-aligned `Vec`, on the first step.
    let (first, later) = steps(ForwardEuler, false);
    assert!(first >= 3 && later == 0, "{first} {later}");
    let (first, later) = steps(Rk4, false);
    assert!(first >= 1 && later == 0, "{first} {later}");
}
