//! A rectangular cloth: its particles and springs, computed from the layout and written in
//! place, with the spring count known at compile time.

use crate::vector::non_negative;
use crate::{ConfigError, Parameter, Particle, Scalar, Spring};

/// Which springs a [`Cloth`] has: structural (to the right and lower neighbour), shear (both
/// diagonals of every cell) and bend (to the neighbour two nodes to the right and below).
///
/// # Examples
///
/// ```
/// use motes::Links;
/// assert_eq!(Links::STRUCTURAL_SHEAR, Links { structural: true, shear: true, bend: false });
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[allow(clippy::struct_excessive_bools)] // three independent choices, as a user names them
pub struct Links {
    /// Springs between 4-neighbours.
    pub structural: bool,
    /// Springs along both diagonals of every cell.
    pub shear: bool,
    /// Springs between nodes two apart along a row or a column.
    pub bend: bool,
}

impl Links {
    /// Structural springs only.
    pub const STRUCTURAL: Self = Self { structural: true, shear: false, bend: false };
    /// Structural and shear springs.
    pub const STRUCTURAL_SHEAR: Self = Self { structural: true, shear: true, bend: false };
    /// All three kinds.
    pub const ALL: Self = Self { structural: true, shear: true, bend: true };
}

/// Which nodes of a [`Cloth`] are pinned (kinematic: zero inverse mass).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum Pin {
    /// None: the cloth falls freely.
    None,
    /// Every node of row 0.
    TopRow,
    /// The two ends of row 0.
    TopCorners,
    /// Every node on the cloth's boundary.
    Boundary,
}

/// A `rows` x `cols` cloth in the `x`-`y` plane: node `(r, c)` is particle `r * cols + c` at
/// `(c h, -r h, 0)` (row 0 on top, `h` the spacing), at rest, of mass `mass` unless pinned.
/// Springs of stiffness `k` and isotropic relative-velocity damping `b` join the nodes the
/// [`Links`] name, each with its rest length from the layout (`h`, `h sqrt 2`, `2 h`; in fixed
/// point `h sqrt 2` is rounded to the format), so that the cloth starts at rest.
///
/// [`spring_count`](Self::spring_count) is a `const fn`, so that the spring array is sized
/// at compile time; [`write_springs`](Self::write_springs) and [`particle`](Self::particle)
/// fill a system in place ([`System::empty`](crate::System::empty) and
/// [`System::fill`](crate::System::fill)).
///
/// # Examples
///
/// A 6 x 6 Q16.16 cloth hanging from its top row, built in place:
///
/// ```
/// use motes::prelude::*;
/// use motes::{Cloth, Links, Pin};
///
/// const ROWS: usize = 6;
/// const COLS: usize = 6;
/// const M: usize = Cloth::<I16F16>::spring_count(ROWS, COLS, Links::STRUCTURAL_SHEAR);
/// type Forces = ([Spring<I16F16>; M], Gravity<I16F16, 3>, Drag<I16F16>);
///
/// let empty = ([Spring::placeholder(); M], Gravity::zero(), Drag::zero());
/// let mut sys: System<I16F16, Forces, { ROWS * COLS }, 3> = System::empty(empty);
/// let cloth = Cloth::new(ROWS, COLS, I16F16::lit("0.1"), I16F16::lit("0.05"))?
///     .with_springs(I16F16::lit("40"), I16F16::lit("0.1"), Links::STRUCTURAL_SHEAR)?
///     .with_pinned(Pin::TopRow);
/// let forces = sys.forces_mut();
/// cloth.write_springs(&mut forces.0)?;
/// forces.1 = Gravity::new([I16F16::ZERO, I16F16::lit("-9.81"), I16F16::ZERO])?;
/// forces.2 = Drag::new(I16F16::lit("0.01"))?;
/// sys.fill(|i| cloth.particle(i))?;
/// assert_eq!(M, 2 * 6 * 5 + 2 * 5 * 5);
/// assert!(sys.is_pinned(5) && !sys.is_pinned(6));
/// sys.step(&mut ForwardEuler, I16F16::lit("0.001"))?;
/// # Ok::<(), Error>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Cloth<S> {
    rows: usize,
    cols: usize,
    spacing: S,
    mass: S,
    stiffness: S,
    damping: S,
    links: Links,
    pin: Pin,
}

impl<S: Scalar> Cloth<S> {
    /// The number of springs of a `rows` x `cols` cloth with `links`.
    #[must_use]
    pub const fn spring_count(rows: usize, cols: usize, links: Links) -> usize {
        let (r1, c1) = (rows.saturating_sub(1), cols.saturating_sub(1));
        let (r2, c2) = (rows.saturating_sub(2), cols.saturating_sub(2));
        let structural = if links.structural { rows * c1 + cols * r1 } else { 0 };
        let shear = if links.shear { 2 * r1 * c1 } else { 0 };
        let bend = if links.bend { rows * c2 + cols * r2 } else { 0 };
        structural + shear + bend
    }

    /// A cloth of `rows` x `cols` nodes `spacing` apart, each of mass `mass`, with structural
    /// springs of stiffness 1 and no damping, nothing pinned.
    ///
    /// # Errors
    ///
    /// [`ConfigError::InvalidParameter`] for a spacing that is negative or not finite, or a
    /// mass that is not finite and positive.
    pub fn new(rows: usize, cols: usize, spacing: S, mass: S) -> Result<Self, ConfigError> {
        let spacing = non_negative(spacing, Parameter::RestLength, None)?;
        if !(mass.is_finite() && mass > S::ZERO) {
            return Err(ConfigError::InvalidParameter { parameter: Parameter::Mass, index: None });
        }
        let links = Links::STRUCTURAL;
        Ok(Self { rows, cols, spacing, mass, stiffness: S::ONE, damping: S::ZERO, links, pin: Pin::None })
    }

    /// Springs of stiffness `k` and damping `b` of the kinds `links`.
    ///
    /// # Errors
    ///
    /// [`ConfigError::InvalidParameter`] if `k` or `b` is negative or not finite.
    pub fn with_springs(mut self, k: S, b: S, links: Links) -> Result<Self, ConfigError> {
        self.stiffness = non_negative(k, Parameter::Stiffness, None)?;
        self.damping = non_negative(b, Parameter::Damping, None)?;
        self.links = links;
        Ok(self)
    }

    /// Pins the nodes `pin` names.
    #[must_use]
    pub const fn with_pinned(mut self, pin: Pin) -> Self {
        self.pin = pin;
        self
    }

    /// The number of nodes, `rows * cols`.
    #[must_use]
    pub const fn nodes(&self) -> usize {
        self.rows * self.cols
    }

    /// The number of springs ([`spring_count`](Self::spring_count) of this cloth).
    #[must_use]
    pub const fn springs(&self) -> usize {
        Self::spring_count(self.rows, self.cols, self.links)
    }

    /// Particle `i` (node `(i / cols, i % cols)`).
    ///
    /// # Errors
    ///
    /// [`ConfigError::ParticleOutOfRange`] for `i >= rows * cols`;
    /// [`ConfigError::Unrepresentable`] when a position does not fit the scalar.
    pub fn particle(&self, i: usize) -> Result<Particle<S, 3>, ConfigError> {
        let len = self.nodes();
        if i >= len {
            return Err(ConfigError::ParticleOutOfRange { particle: i, len });
        }
        let (r, c) = (i / self.cols, i % self.cols);
        let far = ConfigError::Unrepresentable { parameter: Parameter::Position };
        let along = |n: usize| {
            let n = u32::try_from(n).map_err(|_| far)?;
            S::from_f64(f64::from(n)).and_then(|n| n.checked_mul(self.spacing)).ok_or(far)
        };
        let position = [along(c)?, along(r)?.checked_neg().ok_or(far)?, S::ZERO];
        let (last_r, last_c) = (self.rows - 1, self.cols - 1);
        let pinned = match self.pin {
            Pin::None => false,
            Pin::TopRow => r == 0,
            Pin::TopCorners => r == 0 && (c == 0 || c == last_c),
            Pin::Boundary => r == 0 || c == 0 || r == last_r || c == last_c,
        };
        if pinned {
            Particle::pinned(position, [S::ZERO; 3])
        } else {
            Particle::free(position, [S::ZERO; 3], self.mass)
        }
    }

    /// Writes the cloth's springs into `out` (structural, then shear, then bend, each row by
    /// row) and returns how many it wrote; the rest of `out` is left as it was.
    ///
    /// # Errors
    ///
    /// [`ConfigError::ParticleOutOfRange`] when `out` is shorter than
    /// [`springs`](Self::springs) (`particle` is then the count needed, `len` the length);
    /// [`ConfigError::Unrepresentable`] when a rest length does not fit the scalar. Nothing is
    /// written on error.
    pub fn write_springs(&self, out: &mut [Spring<S>]) -> Result<usize, ConfigError> {
        let needed = self.springs();
        if out.len() < needed {
            return Err(ConfigError::ParticleOutOfRange { particle: needed, len: out.len() });
        }
        let far = ConfigError::Unrepresentable { parameter: Parameter::RestLength };
        let two = S::ONE.checked_add(S::ONE).ok_or(far)?;
        let diagonal = two.checked_sqrt().and_then(|r| r.checked_mul(self.spacing)).ok_or(far)?;
        let double = two.checked_mul(self.spacing).ok_or(far)?;
        let (rows, cols) = (self.rows, self.cols);
        let node = |r: usize, c: usize| r * cols + c;
        let mut written = 0;
        let mut put = |a: usize, b: usize, length: S| -> Result<(), ConfigError> {
            let spring = Spring::new(a, b, self.stiffness)?.with_rest_length(length)?.with_damping(self.damping)?;
            if let Some(slot) = out.get_mut(written) {
                *slot = spring;
            }
            written += 1;
            Ok(())
        };
        if self.links.structural {
            for r in 0..rows {
                for c in 0..cols {
                    if c + 1 < cols {
                        put(node(r, c), node(r, c + 1), self.spacing)?;
                    }
                    if r + 1 < rows {
                        put(node(r, c), node(r + 1, c), self.spacing)?;
                    }
                }
            }
        }
        if self.links.shear {
            for r in 0..rows.saturating_sub(1) {
                for c in 0..cols.saturating_sub(1) {
                    put(node(r, c), node(r + 1, c + 1), diagonal)?;
                    put(node(r, c + 1), node(r + 1, c), diagonal)?;
                }
            }
        }
        if self.links.bend {
            for r in 0..rows {
                for c in 0..cols {
                    if c + 2 < cols {
                        put(node(r, c), node(r, c + 2), double)?;
                    }
                    if r + 2 < rows {
                        put(node(r, c), node(r + 2, c), double)?;
                    }
                }
            }
        }
        Ok(written)
    }
}
