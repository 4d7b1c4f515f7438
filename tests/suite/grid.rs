//! `GridSprings` against the equivalent list of `Spring`s, and fixed point against an
//! independent integer reference, bit for bit.

use crate::common::{s, to_f64};
use fixed::types::{I8F24, I16F16};
use motes::{
    ConfigError, Derivative, DynSystem, Evaluate, Force, ForwardEuler, GridSprings, JacobianProduct, Kernel, Particle,
    Scalar, SpeedPath, Spring, State, StepError, SymplecticEuler,
};
use motes_testkit::rng::Xorshift;

/// Grid shapes that cover every edge case: single nodes, chains both ways, rows of 2 and 3
/// (no or one interior column), and general rectangles.
const SHAPES: [(usize, usize); 10] = [(1, 1), (1, 2), (2, 1), (1, 5), (5, 1), (2, 2), (2, 3), (3, 2), (3, 4), (7, 5)];

/// Positions, velocities, masses, the grid and the equivalent spring list.
type Case<S, const D: usize> = (Vec<[S; D]>, Vec<[S; D]>, Vec<S>, GridSprings<S>, Vec<Spring<S>>);

/// `offset + rows * cols + 1` particles (some before, one after the grid), every other
/// particle pinned, random positions and velocities; the grid and the same springs as a list.
fn case<S: Scalar, const D: usize>(rows: usize, cols: usize, offset: usize, seed: u64) -> Case<S, D> {
    let n = offset + rows * cols + 1;
    // the seeds are small: spread them over the state
    let mut rng = Xorshift(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1);
    let mut vec =
        |scale: f64| -> Vec<[S; D]> { (0..n).map(|_| [(); D].map(|()| s((rng.unit() * 2.0 - 1.0) * scale))).collect() };
    let (x, v) = (vec(0.5), vec(0.5));
    let m: Vec<S> = (0..n).map(|i| if i % 3 == 1 { S::ZERO } else { S::ONE }).collect();
    let (k, b) = (s(1.5), s(0.25));
    let grid = GridSprings::new(rows, cols, k).unwrap().with_damping(b).unwrap().with_offset(offset);
    let mut list = Vec::new();
    for i in 0..rows {
        for j in 0..cols {
            let c = grid.node(i, j).unwrap();
            for nb in [grid.node(i, j + 1), grid.node(i + 1, j)].into_iter().flatten() {
                list.push(Spring::new(c, nb, k).unwrap().with_damping(b).unwrap());
            }
        }
    }
    assert_eq!(list.len(), grid.springs());
    (x, v, m, grid, list)
}

fn max_diff<const D: usize>(a: &[[f64; D]], b: &[[f64; D]]) -> f64 {
    a.iter().flatten().zip(b.iter().flatten()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
}

fn forces_agree<S: Scalar>(tol: f64) {
    for (rows, cols) in SHAPES {
        for offset in [0, 2] {
            let (x, v, m, grid, list) = case::<S, 3>(rows, cols, offset, 7 + rows as u64 * 31 + cols as u64);
            let state = State { position: &x, velocity: &v, mass: &m };
            let start: Vec<[S; 3]> = x.iter().map(|p| p.map(|c| c.checked_mul(s(0.5)).unwrap())).collect();
            let (mut fg, mut fl) = (start.clone(), start.clone());
            grid.accumulate(&state, &mut fg).unwrap();
            list.accumulate(&state, &mut fl).unwrap();
            let (fg, fl): (Vec<_>, Vec<_>) =
                (fg.into_iter().map(to_f64).collect(), fl.into_iter().map(to_f64).collect());
            assert!(max_diff(&fg, &fl) <= tol, "{rows}x{cols}+{offset}: force differs by {}", max_diff(&fg, &fl));
            // Particles outside the grid are untouched.
            if offset > 0 {
                assert_eq!(fg[0], to_f64(start[0]));
            }
            assert_eq!(fg.last(), Some(&to_f64(*start.last().unwrap())));

            let w: Vec<[S; 3]> = v.iter().rev().copied().collect();
            let (mut jg, mut jl) = (vec![[S::ZERO; 3]; x.len()], vec![[S::ZERO; 3]; x.len()]);
            grid.jacobian_product(&state, JacobianProduct { cx: s(0.5), cv: s(0.25), w: &w, out: &mut jg }).unwrap();
            list.jacobian_product(&state, JacobianProduct { cx: s(0.5), cv: s(0.25), w: &w, out: &mut jl }).unwrap();
            let (jg, jl): (Vec<_>, Vec<_>) =
                (jg.into_iter().map(to_f64).collect(), jl.into_iter().map(to_f64).collect());
            assert!(max_diff(&jg, &jl) <= tol, "{rows}x{cols}: Jacobian product differs");

            let (eg, el) = (grid.potential_energy(&state).unwrap(), list.potential_energy(&state).unwrap());
            assert!((eg.to_f64() - el.to_f64()).abs() <= tol * (1.0 + el.to_f64().abs()), "{rows}x{cols}: energy");

            for derivative in [Derivative::Position, Derivative::Velocity] {
                let (mut rg, mut rl) = (vec![S::ZERO; x.len()], vec![S::ZERO; x.len()]);
                grid.row_bounds(&state, derivative, &mut rg).unwrap();
                list.row_bounds(&state, derivative, &mut rl).unwrap();
                // Sums of k, 2k, b, 2b with dyadic k and b: exact in every scalar.
                assert_eq!(rg, rl, "{rows}x{cols}: row bounds");
            }
            assert_eq!(Force::<S, 3>::damping_profile(&grid), Force::<S, 3>::damping_profile(&list[..]));
        }
    }
}
per_scalar!(forces_agree {
    f64: f64 => 1e-14,
    f32: f32 => 2e-6,
    q16_16: I16F16 => 8.0 / 65536.0,
    q8_24: I8F24 => 8.0 / 16_777_216.0,
});

/// `assign` (what the integrators call; floats take a whole-span path for the inner rows) gives
/// the bits of `accumulate` into a zeroed buffer, also inside a tuple, whatever the buffer held.
fn assign_is_accumulate_into_zero<S: Scalar>((): ()) {
    let bits = |f: Vec<[S; 3]>| -> Vec<[u64; 3]> { f.into_iter().map(|p| to_f64(p).map(f64::to_bits)).collect() };
    for (rows, cols) in SHAPES.into_iter().chain([(41, 41), (3, 1), (4, 2)]) {
        for offset in [0, 2] {
            let (x, v, m, grid, _) = case::<S, 3>(rows, cols, offset, 11 + rows as u64 * 7 + cols as u64);
            let state = State { position: &x, velocity: &v, mass: &m };
            let garbage: Vec<[S; 3]> = x.iter().map(|p| p.map(|c| c.checked_add(S::ONE).unwrap())).collect();
            let mut zeroed = vec![[S::ZERO; 3]; x.len()];
            grid.accumulate(&state, &mut zeroed).unwrap();
            let mut assigned = garbage.clone();
            grid.assign(&state, &mut assigned).unwrap();
            assert_eq!(bits(assigned), bits(zeroed.clone()), "{rows}x{cols}+{offset}");

            let gravity = motes::Gravity::new([s(0.5), S::ZERO, s(-1.0)]).unwrap();
            gravity.accumulate(&state, &mut zeroed).unwrap();
            let mut assigned = garbage.clone();
            (grid, gravity).assign(&state, &mut assigned).unwrap();
            assert_eq!(bits(assigned), bits(zeroed), "{rows}x{cols}+{offset}: tuple");
        }
    }
}
per_scalar!(assign_is_accumulate_into_zero {
    f64: f64 => (),
    f32: f32 => (),
    q16_16: I16F16 => (),
    q8_24: I8F24 => (),
});

/// `assign_blocks` hands out the bits of `assign` in blocks that cover every particle in
/// order, for shapes that fit one block and shapes split into blocks of one or more rows,
/// alone and inside a tuple (one block).
fn assign_blocks_is_assign<S: Scalar>((): ()) {
    let bits = |f: &[[S; 3]]| -> Vec<[u64; 3]> { f.iter().map(|p| to_f64(*p).map(f64::to_bits)).collect() };
    let shapes = SHAPES.into_iter().chain([(41, 41), (3, 1000), (5, 700), (2050, 1), (50, 41), (1, 2049)]);
    for (rows, cols) in shapes {
        for offset in [0, 2] {
            let (x, v, m, grid, _) = case::<S, 3>(rows, cols, offset, 5 + rows as u64 * 3 + cols as u64);
            let state = State { position: &x, velocity: &v, mass: &m };
            let mut assigned = vec![[S::ONE; 3]; x.len()];
            grid.assign(&state, &mut assigned).unwrap();
            let check = |force: &dyn Force<S, 3>, blocks_at_least: usize| {
                let mut seen = Vec::new();
                let mut blocks = 0;
                let mut scratch = vec![[S::ONE; 3]; x.len()];
                force
                    .assign_blocks(&state, &mut scratch, &mut |range, block| {
                        assert_eq!(range.start, seen.len(), "{rows}x{cols}+{offset}: blocks in order");
                        assert_eq!(range.len(), block.len());
                        seen.extend_from_slice(block);
                        blocks += 1;
                        Ok(())
                    })
                    .unwrap();
                assert_eq!(bits(&seen), bits(&assigned), "{rows}x{cols}+{offset}");
                assert!(blocks >= blocks_at_least, "{rows}x{cols}+{offset}: {blocks} blocks");
            };
            // Rows of about 2048 particles per block, plus the particles before and after.
            let grid_blocks = (rows * cols).div_ceil((2048 / cols.max(1)).max(1) * cols);
            check(&grid, grid_blocks + usize::from(offset > 0) + 1);
            let gravity = motes::Gravity::new([S::ZERO; 3]).unwrap();
            check(&(grid, gravity), 1);
        }
    }
}
per_scalar!(assign_blocks_is_assign {
    f64: f64 => (),
    f32: f32 => (),
    q16_16: I16F16 => (),
    q8_24: I8F24 => (),
});

/// A visitor's error ends `assign_blocks` and is returned; a true fixed-point overflow in a
/// later block is the error of `assign`, with the blocks before it visited.
#[test]
fn assign_blocks_errors() {
    let (x, v, m, grid, _) = case::<f64, 3>(5, 700, 0, 3);
    let state = State { position: &x, velocity: &v, mass: &m };
    let mut f = vec![[0.0; 3]; x.len()];
    let mut calls = 0;
    let stop = StepError::NonFinite { particle: 9 };
    let result = grid.assign_blocks(&state, &mut f, &mut |_, _| {
        calls += 1;
        Err(stop)
    });
    assert_eq!((result, calls), (Err(stop), 1));

    let q = |x: f64| I16F16::from_num(x);
    let (rows, cols) = (6, 1000);
    let mut x: Vec<[I16F16; 1]> = (0..rows * cols).map(|p| [q((p % 7) as f64)]).collect();
    x[4 * cols + 5] = [q(30000.0)];
    x[4 * cols + 4] = [q(-5000.0)];
    let v = vec![[q(0.5)]; x.len()];
    let m = vec![I16F16::ONE; x.len()];
    let grid = GridSprings::new(rows, cols, I16F16::ONE).unwrap();
    let state = State { position: &x, velocity: &v, mass: &m };
    let mut f = vec![[I16F16::ZERO]; x.len()];
    let want = grid.assign(&state, &mut f);
    assert_eq!(want, Err(StepError::Overflow { particle: Some(4 * cols + 4) }));
    let mut visited = 0;
    let got = grid.assign_blocks(&state, &mut f, &mut |range, _| {
        visited = range.end;
        Ok(())
    });
    assert_eq!((got, visited), (want, 4 * cols));
}

/// `DynSystem` steps the Euler schemes through `step_into` (two copies of the state, forces in
/// blocks), `System` in place: the same states bit for bit, the same errors, and an error
/// leaves both unchanged.
fn dyn_system_steps_like_system<S: Scalar>((): ()) {
    let (_, _, _, grid, _) = case::<S, 1>(3, 700, 2, 99);
    steps_like_system(grid);
    let (gravity, drag) = (motes::Gravity::new([s(-9.75)]).unwrap(), motes::Drag::new(s(0.375)).unwrap());
    steps_like_system((grid, gravity, drag));
    steps_like_system((grid, drag, gravity));
}

/// Sets the gravity of a force that has one (the tuples of [`dyn_system_steps_like_system`]).
fn replace_gravity<S: Scalar, F: std::any::Any>(forces: &mut F, gravity: motes::Gravity<S, 1>) {
    let any: &mut dyn std::any::Any = forces;
    if let Some(f) = any.downcast_mut::<(GridSprings<S>, motes::Gravity<S, 1>, motes::Drag<S>)>() {
        f.1 = gravity;
    } else if let Some(f) = any.downcast_mut::<(GridSprings<S>, motes::Drag<S>, motes::Gravity<S, 1>)>() {
        f.2 = gravity;
    }
}

/// [`dyn_system_steps_like_system`] for one force on the 3 x 700 grid at offset 2.
fn steps_like_system<S: Scalar, F: Force<S, 1> + Clone + std::any::Any>(forces: F) {
    const ROWS: usize = 3;
    const COLS: usize = 700;
    const N: usize = 2 + ROWS * COLS + 1;
    let (x, v, m, _, _) = case::<S, 1>(ROWS, COLS, 2, 99);
    let particles: Vec<Particle<S, 1>> = (0..N)
        .map(|i| {
            if m[i] == S::ZERO {
                Particle::pinned(x[i], v[i])
            } else {
                Particle::free(x[i], v[i], s([1.0, 2.0, 0.5][i % 3]))
            }
        })
        .collect::<Result<_, _>>()
        .unwrap();
    let array: [Particle<S, 1>; N] = particles.clone().try_into().unwrap();
    let mut fixed = Box::new(motes::System::new(array, forces.clone()).unwrap());
    let mut dynamic = DynSystem::new(&particles, forces).unwrap();
    let bits = |p: &[[S; 1]]| -> Vec<u64> { p.iter().map(|c| c[0].to_f64().to_bits()).collect() };
    let dt = s::<S>(0.125);
    for step in 0..6 {
        let (a, b) = if step % 2 == 0 {
            (fixed.step(&mut ForwardEuler, dt), dynamic.step(&mut ForwardEuler, dt))
        } else {
            (fixed.step(&mut SymplecticEuler, dt), dynamic.step(&mut SymplecticEuler, dt))
        };
        assert_eq!(a, b, "step {step}");
        assert_eq!(bits(fixed.positions()), bits(dynamic.positions()), "step {step}");
        assert_eq!(bits(fixed.velocities()), bits(dynamic.velocities()), "step {step}");
    }
    // The forces changed between steps (gravity reversed, to -0 and back): still the same.
    for g in [s::<S>(9.75), -S::ZERO, S::ZERO, s(-9.75)] {
        let gravity = motes::Gravity::new([g]).unwrap();
        replace_gravity(fixed.forces_mut(), gravity);
        replace_gravity(dynamic.forces_mut(), gravity);
        let (a, b) = (fixed.step(&mut ForwardEuler, dt), dynamic.step(&mut ForwardEuler, dt));
        assert_eq!(a, b);
        assert_eq!(bits(fixed.positions()), bits(dynamic.positions()), "gravity {g:?}");
        assert_eq!(bits(fixed.velocities()), bits(dynamic.velocities()), "gravity {g:?}");
    }
    // A state that fails: a huge velocity in the last block (floats: infinite, fixed point:
    // overflow), with the same error and both states unchanged.
    let candidates = [f64::MAX, 3.4e38, 32767.0, 127.0];
    let huge = candidates.into_iter().find_map(|c| S::from_f64(c).filter(|h| h.is_finite())).unwrap();
    fixed.set_velocity(N - 3, [huge]).unwrap();
    dynamic.set_velocity(N - 3, [huge]).unwrap();
    let (px, vx) = (bits(fixed.positions()), bits(fixed.velocities()));
    let a = fixed.step(&mut ForwardEuler, s(4.0));
    let b = dynamic.step(&mut ForwardEuler, s(4.0));
    assert!(a.is_err(), "{a:?}");
    assert_eq!(a, b);
    assert_eq!((bits(fixed.positions()), bits(fixed.velocities())), (px.clone(), vx.clone()));
    assert_eq!((bits(dynamic.positions()), bits(dynamic.velocities())), (px, vx));
}
per_scalar!(dyn_system_steps_like_system {
    f64: f64 => (),
    f32: f32 => (),
    q16_16: I16F16 => (),
    q8_24: I8F24 => (),
});

/// Q16.16 bits of the grid force, computed with plain integers: the documented formula
/// `f_c -= k sum(x_c - x_nb) + b sum(v_c - v_nb)` with products rounded half to even.
fn reference_q16(rows: usize, cols: usize, k: i64, b: i64, x: &[[i32; 2]], v: &[[i32; 2]], f: &mut [[i32; 2]]) {
    let mul = |a: i64, c: i64| -> i64 {
        let p = a * c;
        let (q, r) = (p >> 16, p & 0xffff);
        if r > 0x8000 || (r == 0x8000 && q & 1 == 1) { q + 1 } else { q }
    };
    for i in 0..rows {
        for j in 0..cols {
            let c = i * cols + j;
            let nb = |di: isize, dj: isize| {
                let (ni, nj) = (i as isize + di, j as isize + dj);
                if ni < 0 || nj < 0 || ni >= rows as isize || nj >= cols as isize {
                    c
                } else {
                    ni as usize * cols + nj as usize
                }
            };
            for d in 0..2 {
                let (mut dx, mut dv) = (0i64, 0i64);
                for q in [nb(0, -1), nb(0, 1), nb(-1, 0), nb(1, 0)] {
                    dx += i64::from(x[c][d]) - i64::from(x[q][d]);
                    dv += i64::from(v[c][d]) - i64::from(v[q][d]);
                }
                f[c][d] = (i64::from(f[c][d]) - (mul(k, dx) + mul(b, dv))) as i32;
            }
        }
    }
}

#[test]
fn fixed_point_force_is_bit_exact() {
    for (rows, cols) in SHAPES {
        let (x, v, m, grid, _) = case::<I16F16, 2>(rows, cols, 0, 99 + rows as u64);
        let n = rows * cols;
        let bits = |a: &[[I16F16; 2]]| -> Vec<[i32; 2]> { a[..n].iter().map(|p| p.map(I16F16::to_bits)).collect() };
        let mut f = vec![[I16F16::from_bits(12345), I16F16::from_bits(-777)]; x.len()];
        let mut expected = bits(&f);
        reference_q16(
            rows,
            cols,
            grid.stiffness().to_bits().into(),
            grid.damping().to_bits().into(),
            &bits(&x),
            &bits(&v),
            &mut expected,
        );
        grid.accumulate(&State { position: &x, velocity: &v, mass: &m }, &mut f).unwrap();
        assert_eq!(bits(&f), expected, "{rows}x{cols}");
    }
}

#[test]
fn fixed_point_overflow_is_reported_and_the_state_kept() {
    let p = |x: f64| Particle::free([I16F16::from_num(x)], [I16F16::ZERO], I16F16::ONE).unwrap();
    let particles = [p(-30000.0), p(30000.0), p(-30000.0)];
    let grid = GridSprings::new(1, 3, I16F16::ONE).unwrap();
    let mut sys = DynSystem::new(&particles, grid).unwrap();
    let before = sys.positions().to_vec();
    assert_eq!(sys.step(&mut ForwardEuler, I16F16::from_num(0.01)), Err(StepError::Overflow { particle: Some(0) }));
    assert_eq!(sys.positions(), &before[..]);
}

/// Fixed point on a grid whose inner-row span sees a false overflow: the span's neighbours run
/// across the row ends, and there the far columns (+-20000) differ by more than Q16.16 holds.
/// The checked row loop then takes over and gives the true force, bit for bit; a true overflow
/// in an inner row is reported for the same particle by `assign` and by `accumulate`.
#[test]
fn fixed_point_span_false_alarm_and_true_overflow() {
    let q = |x: f64| I16F16::from_num(x);
    let (rows, cols) = (4, 3);
    let column = [20000.0, 0.0, -20000.0];
    let x: Vec<[I16F16; 1]> = (0..rows * cols).map(|p| [q(column[p % cols] + p as f64 * 0.25)]).collect();
    let v = vec![[q(0.5)]; x.len()];
    let m = vec![I16F16::ONE; x.len()];
    let grid = GridSprings::new(rows, cols, I16F16::ONE).unwrap().with_damping(q(0.25)).unwrap();
    let state = State { position: &x, velocity: &v, mass: &m };
    let mut zeroed = vec![[I16F16::ZERO]; x.len()];
    grid.accumulate(&state, &mut zeroed).unwrap();
    let mut assigned = vec![[I16F16::MAX]; x.len()];
    grid.assign(&state, &mut assigned).unwrap();
    assert_eq!(assigned, zeroed);
    // A true overflow at inner node (2, 1): 30000 - (-5000) does not fit.
    let mut x = x;
    x[2 * cols + 1] = [q(30000.0)];
    x[2 * cols] = [q(-5000.0)];
    x[2 * cols + 2] = [q(-5000.0)];
    let state = State { position: &x, velocity: &v, mass: &m };
    let mut zeroed = vec![[I16F16::ZERO]; x.len()];
    let want = grid.accumulate(&state, &mut zeroed);
    assert!(matches!(want, Err(StepError::Overflow { particle: Some(_) })), "{want:?}");
    let mut assigned = vec![[I16F16::ZERO]; x.len()];
    assert_eq!(grid.assign(&state, &mut assigned), want);
}

#[test]
fn grid_lattice_steps_like_the_spring_list() {
    // The seed lattice, 21 x 21, 300 Forward Euler and 300 symplectic Euler steps.
    let (particles, springs) = crate::common::seed_lattice::<f64>(21, 0.05, 1.0, 0.2, 0.3);
    let grid = GridSprings::new(21, 21, 1.0).unwrap().with_damping(0.2).unwrap();
    let mut with_list = DynSystem::new(&particles, springs).unwrap();
    let mut with_grid = DynSystem::new(&particles, grid).unwrap();
    for _ in 0..300 {
        with_list.step(&mut ForwardEuler, 0.01).unwrap();
        with_grid.step(&mut ForwardEuler, 0.01).unwrap();
    }
    for _ in 0..300 {
        with_list.step(&mut SymplecticEuler, 0.01).unwrap();
        with_grid.step(&mut SymplecticEuler, 0.01).unwrap();
    }
    assert!(max_diff(with_list.positions(), with_grid.positions()) < 1e-13);
    assert!(max_diff(with_list.velocities(), with_grid.velocities()) < 1e-13);
    let (el, eg) = (with_list.potential_energy().unwrap(), with_grid.potential_energy().unwrap());
    assert!((el - eg).abs() < 1e-13 * el);
    assert_eq!(with_list.stable_dt::<ForwardEuler>().unwrap(), with_grid.stable_dt::<ForwardEuler>().unwrap());
}

#[test]
fn validation() {
    let grid = GridSprings::new(3, 4, 1.0_f64).unwrap();
    let p = Particle::free([0.0], [0.0], 1.0).unwrap();
    assert!(DynSystem::new(&[p; 12], grid).is_ok());
    assert_eq!(DynSystem::new(&[p; 11], grid).err(), Some(ConfigError::ParticleOutOfRange { particle: 11, len: 11 }));
    assert_eq!(
        DynSystem::new(&[p; 13], grid.with_offset(2)).err(),
        Some(ConfigError::ParticleOutOfRange { particle: 13, len: 13 })
    );
    let huge = GridSprings::new(usize::MAX, 2, 1.0_f64).unwrap();
    assert_eq!(
        DynSystem::new(&[p; 4], huge).err(),
        Some(ConfigError::ParticleOutOfRange { particle: usize::MAX, len: 4 })
    );
    assert!(GridSprings::new(2, 2, -1.0_f64).is_err());
    assert!(GridSprings::new(2, 2, 1.0_f64).unwrap().with_damping(f64::NAN).is_err());
    // An empty grid is no force.
    let empty = GridSprings::new(0, 5, 1.0_f64).unwrap();
    assert_eq!(empty.springs(), 0);
    assert_eq!(Force::<f64, 1>::damping_profile(&empty), None);
    // A state shorter than the grid (only possible when bypassing validation) is an error.
    let (x, m) = ([[0.0]; 3], [1.0; 3]);
    let mut f = [[0.0]; 3];
    assert_eq!(
        grid.accumulate(&State { position: &x, velocity: &x, mass: &m }, &mut f),
        Err(StepError::ParticleOutOfRange { particle: 11 })
    );
}

mod properties {
    use super::*;
    use proptest::prelude::*;

    /// Any grid shape and offset on any state, in Q16.16 (where overflow is reachable) and f32:
    /// a step never panics, an `Ok` step leaves a finite state, an error leaves it unchanged.
    fn check<S: Scalar + std::fmt::Debug>(rows: usize, cols: usize, offset: usize, values: &[f64], k: f64, dt: f64) {
        let n = offset + rows * cols + values.len() % 3;
        let value = |i: usize| values.get(i % values.len().max(1)).copied().unwrap_or(0.0);
        let particles: Vec<Particle<S, 2>> = (0..n)
            .map(|i| {
                let x = [value(2 * i), value(2 * i + 1)].map(|c| S::from_f64(c).unwrap_or(S::ZERO));
                let v = [value(3 * i + 1), value(5 * i)].map(|c| S::from_f64(c / 4.0).unwrap_or(S::ZERO));
                if i % 4 == 3 { Particle::pinned(x, v) } else { Particle::free(x, v, S::ONE) }.unwrap()
            })
            .collect();
        let (Some(k), Some(dt)) = (S::from_f64(k), S::from_f64(dt)) else { return };
        let Ok(grid) = GridSprings::new(rows, cols, k).and_then(|g| g.with_damping(k)) else { return };
        let Ok(mut sys) = DynSystem::new(&particles, grid.with_offset(offset)) else {
            assert!(offset + rows * cols > n);
            return;
        };
        for _ in 0..4 {
            let (x, v) = (sys.positions().to_vec(), sys.velocities().to_vec());
            match sys.step(&mut SymplecticEuler, dt) {
                Ok(()) => assert!(sys.positions().iter().chain(sys.velocities()).flatten().all(|c| c.is_finite())),
                Err(_) => {
                    assert_eq!((sys.positions(), sys.velocities()), (&x[..], &v[..]));
                    return;
                }
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 512, rng_seed: proptest::test_runner::RngSeed::Fixed(7), ..ProptestConfig::default() })]
        #[test]
        fn steps_never_panic_and_stay_atomic(
            rows in 0usize..6, cols in 0usize..6, offset in 0usize..3,
            values in proptest::collection::vec(-40000.0f64..40000.0, 0..40),
            k in 0.0f64..300.0, dt in 0.0f64..2.0,
        ) {
            check::<I16F16>(rows, cols, offset, &values, k, dt);
            check::<f32>(rows, cols, offset, &values, k * 1e30, dt);
        }
    }
}

/// The default `step_into` (copy, then step in place) gives the bits of `step`, and reports
/// short `next_*` buffers.
#[test]
fn default_step_into_is_step() {
    use motes::{Integrator, NextState, Rk4, Workspace};
    let (x, v, m, grid, _) = case::<f64, 3>(7, 5, 2, 17);
    let w: Vec<f64> = m.iter().map(|&m| if m == 0.0 { 0.0 } else { 1.0 / m }).collect();
    let wc: Vec<[f64; 3]> = w.iter().map(|&w| [w; 3]).collect();
    let (mut px, mut pv, mut scratch) = (x.clone(), v.clone(), vec![[0.0; 3]; 5 * x.len()]);
    let ws = Workspace { position: &mut px, velocity: &mut pv, mass: &m, inv_mass: &w, scratch: &mut scratch };
    Rk4.step(ws, &grid, 0.05).unwrap();
    let (mut nx, mut nv) = (vec![[9.0; 3]; x.len()], vec![[9.0; 3]; x.len()]);
    macro_rules! next {
        ($nx:expr, $nv:expr, $scratch:expr) => {
            NextState {
                position: &x,
                velocity: &v,
                mass: &m,
                inv_mass: &w,
                inv_mass_components: &wc,
                gravity_force: &[],
                next_position: $nx,
                next_velocity: $nv,
                scratch: $scratch,
            }
        };
    }
    Rk4.step_into(next!(&mut nx, &mut nv, &mut scratch), &grid, 0.05).unwrap();
    assert_eq!((nx.clone(), nv.clone()), (px, pv));
    let mut short = vec![[0.0; 3]; x.len() - 1];
    let err = Rk4.step_into(next!(&mut short, &mut nv, &mut scratch), &grid, 0.05);
    assert_eq!(err, Err(StepError::ScratchTooSmall { needed: 2, available: 1 }));
    let err = ForwardEuler.step_into(next!(&mut nx, &mut short, &mut scratch), &grid, 0.05);
    assert_eq!(err, Err(StepError::ScratchTooSmall { needed: 2, available: 1 }));
}

/// A force whose `assign_blocks` skips particles cannot leave stale values in the new state:
/// the Euler step into separate buffers fails, and the system keeps its state.
#[test]
fn blocks_that_skip_particles_are_an_error() {
    struct Skipping;
    impl Force<f64, 1> for Skipping {
        fn accumulate(&self, _: &State<'_, f64, 1>, _: &mut [[f64; 1]]) -> Result<(), StepError> {
            Ok(())
        }
        fn kernel(&self) -> Kernel<'_, f64, 1> {
            Kernel::Custom(self)
        }
    }
    impl SpeedPath<f64, 1> for Skipping {
        fn write(&self, _: &State<'_, f64, 1>, force: &mut [[f64; 1]]) -> Result<(), StepError> {
            force.fill([0.0]);
            Ok(())
        }
        fn write_blocks(
            &self,
            state: &State<'_, f64, 1>,
            force: &mut [[f64; 1]],
            visit: &mut motes::BlockVisitor<'_, f64, 1>,
        ) -> Result<(), StepError> {
            self.write(state, force)?;
            let n = force.len();
            visit(0..1, &force[..1])?;
            visit(2..n, &force[2..])
        }
    }
    struct Short;
    impl Force<f64, 1> for Short {
        fn accumulate(&self, _: &State<'_, f64, 1>, _: &mut [[f64; 1]]) -> Result<(), StepError> {
            Ok(())
        }
        fn kernel(&self) -> Kernel<'_, f64, 1> {
            Kernel::Custom(self)
        }
    }
    impl SpeedPath<f64, 1> for Short {
        fn write(&self, _: &State<'_, f64, 1>, force: &mut [[f64; 1]]) -> Result<(), StepError> {
            force.fill([0.0]);
            Ok(())
        }
        fn write_blocks(
            &self,
            state: &State<'_, f64, 1>,
            force: &mut [[f64; 1]],
            visit: &mut motes::BlockVisitor<'_, f64, 1>,
        ) -> Result<(), StepError> {
            self.write(state, force)?;
            visit(0..2, &force[..2])
        }
    }
    let particles = [Particle::free([1.0], [2.0], 1.0).unwrap(); 4];
    let mut sys = DynSystem::new(&particles, Skipping).unwrap();
    assert_eq!(sys.step(&mut ForwardEuler, 0.5), Err(StepError::ParticleOutOfRange { particle: 1 }));
    assert_eq!(sys.positions(), &[[1.0]; 4]);
    let mut sys = DynSystem::new(&particles, Short).unwrap();
    assert_eq!(sys.step(&mut SymplecticEuler, 0.5), Err(StepError::ParticleOutOfRange { particle: 2 }));
    assert_eq!(sys.velocities(), &[[2.0]; 4]);
}

/// Per-particle 3D vectors.
type Vectors<S> = Vec<[S; 3]>;

/// The Euler step from forces `f` and per-component inverse masses `w`, component by
/// component: `v + dt (w f)` (the acceleration first in fixed point, `(dt w) f` in floats),
/// `x + dt v` (symplectic: with the new `v`).
fn euler_reference<S: Scalar>(
    x: &[[S; 3]],
    v: &[[S; 3]],
    w: &[[S; 3]],
    f: &[[S; 3]],
    dt: S,
    symplectic: bool,
) -> (Vectors<S>, Vectors<S>) {
    let (mut want_x, mut want_v) = (x.to_vec(), v.to_vec());
    for i in 0..x.len() {
        for d in 0..3 {
            let p = if S::IS_FIXED {
                dt.checked_mul(w[i][d].checked_mul(f[i][d]).unwrap()).unwrap()
            } else {
                dt.checked_mul(w[i][d]).unwrap().checked_mul(f[i][d]).unwrap()
            };
            want_v[i][d] = v[i][d].checked_add(p).unwrap();
            let s = if symplectic { want_v[i][d] } else { v[i][d] };
            want_x[i][d] = x[i][d].checked_add(dt.checked_mul(s).unwrap()).unwrap();
        }
    }
    (want_x, want_v)
}

/// The grid's fused Euler step returns `true` on ordinary states and writes the bits of the
/// step from `assign`'s forces, for every shape (one column has no fused step) and offset, both
/// schemes; on a state where an operation overflows it returns `false`.
fn fused_euler_is_the_step<S: Scalar>((): ()) {
    let bits = |f: &[[S; 3]]| -> Vec<[u64; 3]> { f.iter().map(|p| to_f64(*p).map(f64::to_bits)).collect() };
    let dt = s::<S>(0.0625);
    for (rows, cols) in SHAPES.into_iter().chain([(41, 41), (3, 1000), (4, 2)]) {
        for offset in [0, 2] {
            for symplectic in [false, true] {
                let (x, v, m, grid, _) = case::<S, 3>(rows, cols, offset, 21 + rows as u64 * 5 + cols as u64);
                let state = State { position: &x, velocity: &v, mass: &m };
                // Inverse masses 0 (pinned), 2, 1 and 0.5, so that `w f` takes several values.
                let w: Vec<[S; 3]> = m
                    .iter()
                    .enumerate()
                    .map(|(i, &m)| [if m == S::ZERO { S::ZERO } else { s([2.0, 1.0, 0.5][i % 3]) }; 3])
                    .collect();
                let mut f = vec![[S::ZERO; 3]; x.len()];
                grid.assign(&state, &mut f).unwrap();
                let (want_x, want_v) = euler_reference(&x, &v, &w, &f, dt, symplectic);
                let (mut nx, mut nv, mut scratch) = (vec![[S::ONE; 3]; x.len()], vec![[S::ONE; 3]; x.len()], f.clone());
                let step = motes::EulerStep {
                    inv_mass: &w,
                    gravity_force: &[],
                    dt,
                    symplectic,
                    next_position: &mut nx,
                    next_velocity: &mut nv,
                    scratch: &mut scratch,
                };
                let fused = grid.fused_euler(&state, step);
                let case = format!("{rows}x{cols}+{offset} symplectic {symplectic}");
                assert_eq!(fused, cols >= 2, "{case}");
                if fused {
                    assert_eq!((bits(&nx), bits(&nv)), (bits(&want_x), bits(&want_v)), "{case}");
                }
            }
        }
    }
    // Q16.16 and Q8.24: a velocity at the top of the range overflows x + dt v: `false`.
    let (x, mut v, m, grid, _) = case::<S, 3>(5, 5, 0, 1);
    v[12][0] = [32767.0, 127.0].into_iter().find_map(S::from_f64).unwrap_or(S::ONE);
    if S::from_f64(1e6).is_none() {
        let state = State { position: &x, velocity: &v, mass: &m };
        let w = vec![[S::ONE; 3]; x.len()];
        let (mut nx, mut nv, mut f) = (x.clone(), v.clone(), x.clone());
        let step = motes::EulerStep {
            inv_mass: &w,
            gravity_force: &[],
            dt: s(1.5),
            symplectic: false,
            next_position: &mut nx,
            next_velocity: &mut nv,
            scratch: &mut f,
        };
        let fits = v[12][0].checked_mul(s(1.5)).and_then(|p| x[12][0].checked_add(p)).is_some();
        assert!(!fits);
        assert_eq!(grid.fused_euler(&state, step), fits);
    }
}
per_scalar!(fused_euler_is_the_step {
    f64: f64 => (),
    f32: f32 => (),
    q16_16: I16F16 => (),
    q8_24: I8F24 => (),
});

/// The lattice followed by gravity, drag, or gravity then drag is fused into one pass
/// (`Kernel::Grid`), and that pass writes the bits of the Euler step from the forces
/// `accumulate` gives into a zeroed buffer, for every shape and offset, both schemes, masses
/// 0 (pinned), 1, 2 and 0.5; drag then gravity is described but not fused; a lattice after
/// another force is not described (`Kernel::None`) or only as the tuple's own path.
fn fused_terms_are_the_step<S: Scalar>((): ()) {
    use motes::{Drag, Gravity, Kernel};
    fn check<S: Scalar, F: Force<S, 3>>(
        forces: &F,
        (rows, cols, offset): (usize, usize, usize),
        seed: u64,
        fusable: bool,
    ) {
        let bits = |f: &[[S; 3]]| -> Vec<[u64; 3]> { f.iter().map(|p| to_f64(*p).map(f64::to_bits)).collect() };
        assert!(matches!(forces.kernel(), Kernel::Grid(..)));
        let dt = s::<S>(0.0625);
        let (x, v, m, _, _) = case::<S, 3>(rows, cols, offset, seed);
        let m: Vec<S> =
            m.iter().enumerate().map(|(i, &m)| if m == S::ZERO { m } else { s([1.0, 2.0, 0.5][i % 3]) }).collect();
        let w: Vec<[S; 3]> =
            m.iter().map(|&m| [if m == S::ZERO { S::ZERO } else { S::ONE.checked_div(m).unwrap() }; 3]).collect();
        let state = State { position: &x, velocity: &v, mass: &m };
        let mut f = vec![[S::ZERO; 3]; x.len()];
        forces.accumulate(&state, &mut f).unwrap();
        let Kernel::Grid(_, then) = forces.kernel() else { unreachable!() };
        // each particle's `m g`, `g = 0` without a gravity term
        let g = then.gravity_vector().unwrap_or([S::ZERO; 3]);
        let gravity_force: Vec<[S; 3]> = m.iter().map(|&m| g.map(|g| m.checked_mul(g).unwrap())).collect();
        if cols >= 2 {
            // terms without each particle's `m g`: not fused
            let (mut nx, mut nv, mut scratch) = (x.clone(), v.clone(), f.clone());
            let step = motes::EulerStep {
                inv_mass: &w,
                gravity_force: &gravity_force[1..],
                dt,
                symplectic: false,
                next_position: &mut nx,
                next_velocity: &mut nv,
                scratch: &mut scratch,
            };
            assert!(!forces.fused_euler(&state, step));
        }
        for symplectic in [false, true] {
            let (want_x, want_v) = euler_reference(&x, &v, &w, &f, dt, symplectic);
            let (mut nx, mut nv, mut scratch) = (vec![[S::ONE; 3]; x.len()], vec![[S::ONE; 3]; x.len()], f.clone());
            let step = motes::EulerStep {
                inv_mass: &w,
                gravity_force: &gravity_force,
                dt,
                symplectic,
                next_position: &mut nx,
                next_velocity: &mut nv,
                scratch: &mut scratch,
            };
            let fused = forces.fused_euler(&state, step);
            let case = format!("{rows}x{cols}+{offset} symplectic {symplectic}");
            assert_eq!(fused, fusable && cols >= 2, "{case}");
            if fused {
                assert_eq!((bits(&nx), bits(&nv)), (bits(&want_x), bits(&want_v)), "{case}");
            }
        }
    }
    let (gravity, drag) = (Gravity::new([s(0.5), S::ZERO, s(-9.75)]).unwrap(), Drag::new(s(0.375)).unwrap());
    for (rows, cols) in SHAPES.into_iter().chain([(41, 41), (3, 1000), (4, 2)]) {
        for offset in [0, 2] {
            let seed = 31 + rows as u64 * 5 + cols as u64;
            let (_, _, _, grid, _) = case::<S, 3>(rows, cols, offset, seed);
            let shape = (rows, cols, offset);
            check(&(grid, gravity), shape, seed, true);
            check(&(grid, drag), shape, seed, true);
            check(&(grid, gravity, drag), shape, seed, true);
            check(&(grid, (gravity, drag)), shape, seed, true);
            // drag before gravity: described, but not fused (its blocks are, tested below)
            check(&(grid, drag, gravity), shape, seed, false);
            check(&(grid, (drag, gravity)), shape, seed, false);
        }
    }
    let (_, _, _, grid, _) = case::<S, 3>(3, 3, 0, 1);
    assert!(matches!(Force::<S, 3>::kernel(&(gravity, grid)), Kernel::None));
    assert!(matches!(Force::<S, 3>::kernel(&(grid, gravity, gravity)), Kernel::Custom(_)));
}
per_scalar!(fused_terms_are_the_step {
    f64: f64 => (),
    f32: f32 => (),
    q16_16: I16F16 => (),
    q8_24: I8F24 => (),
});

/// A zero gravity and a zero drag (components `-0` too) are no terms: the lattice with them
/// fuses without each particle's `m g` and writes the bits of the lattice's own step.
fn zero_terms_fuse_as_none<S: Scalar>((): ()) {
    use motes::{Drag, Gravity};
    let bits = |f: &[[S; 3]]| -> Vec<[u64; 3]> { f.iter().map(|p| to_f64(*p).map(f64::to_bits)).collect() };
    let zero = (Gravity::new([s::<S>(-0.0), S::ZERO, S::ZERO]).unwrap(), Drag::new(s::<S>(-0.0)).unwrap());
    for (rows, cols) in SHAPES.into_iter().chain([(41, 41), (4, 2)]) {
        let (x, v, m, grid, _) = case::<S, 3>(rows, cols, 2, 7 + rows as u64 * 3 + cols as u64);
        let state = State { position: &x, velocity: &v, mass: &m };
        let w: Vec<[S; 3]> = m.iter().map(|&m| [if m == S::ZERO { S::ZERO } else { S::ONE }; 3]).collect();
        let (mut alone, mut with) = (vec![[S::ZERO; 3]; x.len()], vec![[S::ZERO; 3]; x.len()]);
        grid.accumulate(&state, &mut alone).unwrap();
        (grid, zero.0, zero.1).accumulate(&state, &mut with).unwrap();
        assert_eq!(bits(&alone), bits(&with));
        let (want_x, want_v) = euler_reference(&x, &v, &w, &alone, s(0.0625), false);
        let (mut nx, mut nv, mut scratch) = (vec![[S::ONE; 3]; x.len()], vec![[S::ONE; 3]; x.len()], alone.clone());
        let step = motes::EulerStep {
            inv_mass: &w,
            gravity_force: &[],
            dt: s(0.0625),
            symplectic: false,
            next_position: &mut nx,
            next_velocity: &mut nv,
            scratch: &mut scratch,
        };
        assert_eq!((grid, zero.0, zero.1).fused_euler(&state, step), cols >= 2, "{rows}x{cols}");
        if cols >= 2 {
            assert_eq!((bits(&nx), bits(&nv)), (bits(&want_x), bits(&want_v)), "{rows}x{cols}");
        }
    }
}
per_scalar!(zero_terms_fuse_as_none { f64: f64 => (), f32: f32 => (), q16_16: I16F16 => (), q8_24: I8F24 => () });

/// Why the grid sums differences: on the seed's 41 x 41 lattice placed at (1, 1) (positions
/// of order 1, neighbours 0.025 apart) with small random displacements, the f32 force
/// `-k sum (x_c - x_nb)` is far closer to the exact force (f64 from the same f32 inputs) than
/// the cheaper `-k (4 x_c - sum x_nb)` that the C++ kernels compute, whose error is that of
/// rounding `4 x_c` and the neighbour sum at the magnitude of the positions.
#[test]
fn difference_form_is_more_accurate_than_four_x_minus_sum() {
    let n = 41;
    let mut rng = Xorshift(41_u64.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1);
    let x: Vec<[f32; 3]> = (0..n * n)
        .map(|p| {
            let (i, j) = ((p / n) as f64, (p % n) as f64);
            [1.0 + i * 0.025, 1.0 + j * 0.025, 0.0].map(|c| (c + (rng.unit() * 2.0 - 1.0) * 1e-3) as f32)
        })
        .collect();
    let v = vec![[0.0_f32; 3]; x.len()];
    let m = vec![1.0_f32; x.len()];
    let grid = GridSprings::new(n, n, 1.0_f32).unwrap();
    let mut f = vec![[0.0_f32; 3]; x.len()];
    grid.assign(&State { position: &x, velocity: &v, mass: &m }, &mut f).unwrap();
    let (mut err_diff, mut err_naive, mut scale) = (0.0_f64, 0.0_f64, 0.0_f64);
    for i in 1..n - 1 {
        for j in 1..n - 1 {
            let c = i * n + j;
            let nbs = [c - 1, c + 1, c - n, c + n];
            for d in 0..3 {
                let exact = -nbs.iter().map(|&b| f64::from(x[c][d]) - f64::from(x[b][d])).sum::<f64>();
                let sum = nbs.iter().fold(0.0_f32, |s, &b| s + x[b][d]);
                let naive = -(4.0 * x[c][d] - sum);
                err_diff = err_diff.max((f64::from(f[c][d]) - exact).abs());
                err_naive = err_naive.max((f64::from(naive) - exact).abs());
                scale = scale.max(exact.abs());
            }
        }
    }
    println!("max |f| {scale:.3e}: error of the difference form {err_diff:.3e}, of 4x - sum {err_naive:.3e}");
    assert!(err_diff * 100.0 < err_naive, "{err_diff:e} vs {err_naive:e}");
    assert!(err_diff < 1e-6 * scale.max(1e-3), "{err_diff:e}");
}
