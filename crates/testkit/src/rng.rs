//! The tests' generator: Marsaglia's xorshift64 (shifts 13, 7, 17), fixed seeds, so that every
//! random case is the same on every run and machine.

/// A xorshift64 generator. The state must not be zero (it would stay zero).
#[derive(Clone, Debug)]
pub struct Xorshift(pub u64);

impl Xorshift {
    /// The next state, which is also the output.
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    /// A value in `[0, 1)` with 53 random bits.
    #[allow(clippy::cast_precision_loss)]
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A value in `[0, 1)` rounded to a multiple of `2^-10` (exact in every scalar of the
    /// tests).
    #[allow(clippy::cast_precision_loss)]
    pub fn unit_1024(&mut self) -> f64 {
        ((self.next_u64() >> 11) % 1024) as f64 / 1024.0
    }
}
