//! A counting global allocator proves that building and stepping fixed-size systems allocates
//! nothing.

mod common;

use std::alloc::{GlobalAlloc, Layout, System as Heap};
use std::cell::Cell;

use fixed::types::I16F16;
use mote::{AnchorSpring, Drag, ForwardEuler, Gravity, Particle, Scalar, Spring, System};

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

fn build_and_step<S: Scalar>() {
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
    let mut sys =
        System::new(particles, (springs, anchors, gravity, Drag::new(S::from_f64(0.01).unwrap()).unwrap())).unwrap();
    for _ in 0..100 {
        sys.step(&mut ForwardEuler, dt).unwrap();
    }
    sys.advance(&mut ForwardEuler, S::from_f64(0.1).unwrap(), 10).unwrap();
    let d = sys.diagnostics().unwrap();
    assert!(d.total.is_finite());
    // errors allocate nothing either
    assert!(sys.step(&mut ForwardEuler, S::ZERO).is_err());
}

#[test]
fn fixed_size_systems_allocate_nothing() {
    assert_eq!(allocations_during(build_and_step::<f32>), 0);
    assert_eq!(allocations_during(build_and_step::<f64>), 0);
    assert_eq!(allocations_during(build_and_step::<I16F16>), 0);
}

#[test]
fn the_counter_counts() {
    assert_eq!(allocations_during(|| drop(std::hint::black_box(vec![1u8; 10]))), 1);
}
