//! [`System`]: `N` particles in fixed arrays ([`ArrayStorage`]).

use core::marker::PhantomData;

use super::SystemInner;
use super::sealed::Buffers;
use crate::integrate::{Integrator, Workspace};
use crate::particle::{at_index, check_state, inverse_mass};
use crate::state::ArrayStorage;
use crate::{ConfigError, Force, Particle, Scalar, State, StepError};

/// `N` particles in `D` dimensions acted on by the force `F`, in fixed arrays.
///
/// `K` is the number of scratch buffers (one `[S; D]` per particle each) kept for integrators;
/// it must be at least the integrator's [`Integrator::SCRATCH`] (checked at compile time by
/// [`step`](SystemInner::step)). [`ForwardEuler`](crate::ForwardEuler) needs 1, the default.
///
/// Memory: `(2 + K) * N * D * size_of::<S>() + 2 * N * size_of::<S>() + size_of::<F>()` bytes.
///
/// A step with an integrator that needs more buffers than `K` does not build, and the error
/// says the numbers and the fix (`cargo build` reports it; `cargo check`, which does not
/// instantiate generic code, cannot):
///
/// ```compile_fail
/// use motes::{Drag, Particle, Rk4, System};
/// let mut sys = System::new([Particle::free([0.0_f32], [1.0], 1.0)?], Drag::new(0.1)?)?;
/// // error: this System has K = 1 scratch buffers, fewer than the 5 that the integrator rk4
/// // needs: build it with `.with_scratch::<5>()` or as `System<S, F, N, D, 5>`
/// sys.step(&mut Rk4, 0.1)?;
/// # Ok::<(), motes::Error>(())
/// ```
///
/// # Examples
///
/// ```
/// use motes::{AnchorSpring, DampedOscillator, ForwardEuler, Particle, System};
/// // m x'' = -k x - b x', from x = 1 at rest
/// let (m, k, b) = (1.0_f64, 4.0, 0.4);
/// let mut sys = System::new([Particle::free([1.0], [0.0], m)?], [AnchorSpring::new(0, [0.0], k, b)?])?;
/// sys.advance(&mut ForwardEuler, 1.0, 1000)?;
/// let exact = DampedOscillator::new(m, k, b)?.state_at(1.0, 0.0, 1.0);
/// assert!((sys.position(0).unwrap()[0] - exact.position).abs() < 5e-3);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub type System<S, F, const N: usize, const D: usize, const K: usize = 1> =
    SystemInner<S, F, D, ArrayStorage<S, N, D, K>>;

impl<S: Scalar, F: Force<S, D>, const N: usize, const D: usize> System<S, F, N, D> {
    /// Builds a system from its particles and forces, validating everything a step relies on,
    /// with one scratch buffer (enough for [`ForwardEuler`](crate::ForwardEuler) and
    /// [`SymplecticEuler`](crate::SymplecticEuler); see [`with_buffers`](System::with_buffers)
    /// and [`with_scratch`](System::with_scratch) for more).
    ///
    /// # Errors
    ///
    /// The particle's [`ConfigError`] with its index, [`ConfigError::Overflow`] when `1 / mass`
    /// does not fit a fixed-point format, or the force's validation error (e.g. a spring index
    /// out of range).
    pub fn new(particles: [Particle<S, D>; N], forces: F) -> Result<Self, ConfigError> {
        Self::with_buffers(&particles, forces)
    }
}

impl<S: Scalar, F, const N: usize, const D: usize, const K: usize> System<S, F, N, D, K> {
    /// A system whose particles are all pinned at the origin, at rest, with the forces `forces`
    /// (not yet validated): a `const` to place in a `static` and fill in place with
    /// [`fill`](Self::fill), so that no copy of the system is ever on the stack (a system
    /// returned through `Result` is: a 4 KB system gave `main` a 20 KB frame on a Cortex-M0).
    ///
    /// # Examples
    ///
    /// ```
    /// use motes::{Gravity, Particle, System};
    /// let mut sys: System<f32, Gravity<f32, 2>, 3, 2> = System::empty(Gravity::zero());
    /// assert!(sys.is_pinned(2));
    /// sys.fill(|i| Particle::free([i as f32, 0.0], [0.0; 2], 1.0))?;
    /// *sys.forces_mut() = Gravity::new([0.0, -9.75])?;
    /// assert_eq!(sys.position(2), Some([2.0, 0.0]));
    /// # Ok::<(), motes::ConfigError>(())
    /// ```
    #[must_use]
    pub const fn empty(forces: F) -> Self {
        const { assert!(D >= 1, "a system needs at least one dimension") };
        const { assert!(K >= 1, "a system needs at least one scratch buffer") };
        Self { storage: ArrayStorage::zeroed(), forces, scalar: PhantomData }
    }
}

impl<S: Scalar, F: Force<S, D>, const N: usize, const D: usize, const K: usize> System<S, F, N, D, K> {
    /// Sets every particle in place, `particle(i)` for `i` in `0..N`, after validating them
    /// and the forces as [`new`](System::new) does: the in-place counterpart of `new` for a
    /// system made with [`empty`](Self::empty) (or any system). `particle` is called twice per
    /// index (once to validate, once to write) and must return the same particle both times.
    /// The scratch buffers are left as they are.
    ///
    /// # Errors
    ///
    /// The first error of `particle`, of a particle's validation (with its index) or of the
    /// forces' validation; nothing changes then.
    ///
    /// # Examples
    ///
    /// ```
    /// use motes::{ConfigError, Particle, Spring, System};
    /// let mut sys: System<f32, [Spring<f32>; 1], 2, 1> = System::empty([Spring::placeholder()]);
    /// let at = |i: usize| Particle::free([i as f32], [0.0], 1.0);
    /// // the placeholder spring is still there: rejected, nothing changes
    /// assert_eq!(sys.fill(at), Err(ConfigError::SelfSpring { particle: 0 }));
    /// assert!(sys.is_pinned(1));
    /// sys.forces_mut()[0] = Spring::new(0, 1, 2.0)?;
    /// sys.fill(at)?;
    /// assert_eq!(sys.mass(1), Some(1.0));
    /// # Ok::<(), ConfigError>(())
    /// ```
    pub fn fill(
        &mut self,
        mut particle: impl FnMut(usize) -> Result<Particle<S, D>, ConfigError>,
    ) -> Result<(), ConfigError> {
        self.forces.validate(N)?;
        for i in 0..N {
            let p = particle(i)?;
            check_state(&p.position, &p.velocity).map_err(|e| at_index(e, i))?;
            inverse_mass(p.mass, i)?;
        }
        let st = &mut self.storage;
        let slots = st.position.iter_mut().zip(st.velocity.iter_mut()).zip(st.mass.iter_mut());
        for (i, (((x, v), m), w)) in slots.zip(st.inv_mass.iter_mut()).enumerate() {
            let p = particle(i)?;
            *w = inverse_mass(p.mass, i)?;
            (*x, *v, *m) = (p.position, p.velocity, p.mass);
        }
        Ok(())
    }

    /// Builds a system with `K` scratch buffers directly, from borrowed particles (no
    /// intermediate copies of the particles or of the system: what a small-RAM target wants),
    /// validating as [`new`](System::new) does.
    ///
    /// # Examples
    ///
    /// ```
    /// use motes::{Drag, Particle, Rk4, System};
    /// let particles = [Particle::free([0.0], [1.0], 1.0)?];
    /// let mut sys: System<f32, _, 1, 1, 5> = System::with_buffers(&particles, Drag::new(0.1)?)?;
    /// sys.step(&mut Rk4, 0.1)?;
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    ///
    /// # Errors
    ///
    /// As [`new`](System::new).
    pub fn with_buffers(particles: &[Particle<S, D>; N], forces: F) -> Result<Self, ConfigError> {
        const { assert!(D >= 1, "a system needs at least one dimension") };
        const { assert!(K >= 1, "a system needs at least one scratch buffer") };
        let mut inv_mass = [S::ZERO; N];
        for (i, (p, w)) in particles.iter().zip(inv_mass.iter_mut()).enumerate() {
            check_state(&p.position, &p.velocity).map_err(|e| at_index(e, i))?;
            *w = inverse_mass(p.mass, i)?;
        }
        forces.validate(N)?;
        Ok(Self { storage: ArrayStorage::new(particles, inv_mass), forces, scalar: PhantomData })
    }

    /// The same system with `K2` scratch buffers, for integrators that need more than one
    /// (their [`Integrator::SCRATCH`]). Extra buffers are zeroed; the state is unchanged.
    ///
    /// # Examples
    ///
    /// ```
    /// use motes::{Drag, Particle, System};
    /// let sys = System::new([Particle::free([0.0_f32], [1.0], 1.0)?], Drag::new(0.1)?)?.with_scratch::<4>();
    /// assert_eq!(core::mem::size_of_val(&sys), 4 * (2 + 2 + 4) + 4);
    /// # Ok::<(), motes::ConfigError>(())
    /// ```
    #[must_use]
    pub fn with_scratch<const K2: usize>(self) -> System<S, F, N, D, K2> {
        const { assert!(K2 >= 1, "a system needs at least one scratch buffer") };
        let ArrayStorage { position, velocity, mass, inv_mass, .. } = self.storage;
        let storage = ArrayStorage { position, velocity, mass, inv_mass, scratch: [[[S::ZERO; D]; N]; K2] };
        SystemInner { storage, forces: self.forces, scalar: PhantomData }
    }
}

impl<S: Scalar, const N: usize, const D: usize, const K: usize> Buffers<S, D> for ArrayStorage<S, N, D, K> {
    type Row = [S; N];

    fn state(&self) -> State<'_, S, D> {
        State { position: &self.position, velocity: &self.velocity, mass: &self.mass }
    }

    fn inv_mass(&self) -> &[S] {
        &self.inv_mass
    }

    fn position_velocity_mut(&mut self) -> (&mut [[S; D]], &mut [[S; D]]) {
        (&mut self.position, &mut self.velocity)
    }

    fn row_buffer(&self) -> [S; N] {
        [S::ZERO; N]
    }

    fn step<F: Force<S, D>, I: Integrator<S, D>>(
        &mut self,
        forces: &F,
        integrator: &mut I,
        dt: S,
    ) -> Result<(), StepError> {
        const {
            if K < I::SCRATCH {
                let message = CompileMessage::new()
                    .text("this System has K = ")
                    .number(K)
                    .text(" scratch buffers, fewer than the ")
                    .number(I::SCRATCH)
                    .text(" that the integrator ")
                    .text(I::NAME)
                    .text(" needs: build it with `.with_scratch::<")
                    .number(I::SCRATCH)
                    .text(">()` or as `System<S, F, N, D, ")
                    .number(I::SCRATCH)
                    .text(">`");
                panic!("{}", message.as_str());
            }
        };
        let ws = Workspace {
            position: &mut self.position,
            velocity: &mut self.velocity,
            mass: &self.mass,
            inv_mass: &self.inv_mass,
            scratch: self.scratch.as_flattened_mut(),
        };
        integrator.step(ws, forces, dt)
    }
}

/// A compile-time error message with numbers in it (a `const` panic cannot format them):
/// text and decimal numbers appended into a fixed buffer, cut at its end.
struct CompileMessage {
    bytes: [u8; 256],
    len: usize,
}

impl CompileMessage {
    const fn new() -> Self {
        Self { bytes: [0; 256], len: 0 }
    }

    const fn text(mut self, text: &str) -> Self {
        let text = text.as_bytes();
        let mut i = 0;
        while i < text.len() && self.len < self.bytes.len() {
            self.bytes[self.len] = text[i];
            (self.len, i) = (self.len + 1, i + 1);
        }
        self
    }

    const fn number(mut self, mut value: usize) -> Self {
        let (mut digits, mut count) = ([0_u8; 20], 0);
        loop {
            digits[count] = b"0123456789"[value % 10];
            (value, count) = (value / 10, count + 1);
            if value == 0 {
                break;
            }
        }
        while count > 0 && self.len < self.bytes.len() {
            count -= 1;
            self.bytes[self.len] = digits[count];
            self.len += 1;
        }
        self
    }

    const fn as_str(&self) -> &str {
        // cut at a character boundary if the buffer filled up inside one
        let mut len = self.len;
        loop {
            match core::str::from_utf8(self.bytes.split_at(len).0) {
                Ok(text) => return text,
                Err(_) => len -= 1,
            }
        }
    }
}
