//! `Vec` storage whose elements start on a cache line (feature `alloc`).

use alloc::vec::Vec;
use core::ops::{Deref, DerefMut};

/// The cache-line size the storage aligns to.
const LINE: usize = 64;

/// Values in a `Vec` over-allocated by `64 / gcd(size, 64)` elements (16 for a 12-byte
/// `[f32; 3]`: up to 144 bytes of padding in front) and used from its first element that starts
/// on a 64-byte boundary, without `unsafe` (only the address is read).
///
/// A `Vec<[f32; 3]>` starts wherever the allocator puts it, often 16 or 48 bytes past a line;
/// the native 41 x 41 f32 lattice step then takes 14 to 20 % longer than with its arrays at 0
/// or 32 bytes (`examples/placement.rs`). When no element within one line of the start is
/// aligned (an element size that does not allow it), the values start at element 0.
pub(crate) struct LineAligned<T> {
    storage: Vec<T>,
    start: usize,
}

impl<T: Clone> LineAligned<T> {
    /// `values`, copied into aligned storage.
    pub(crate) fn new(values: &[T]) -> Self {
        let size = core::mem::size_of::<T>().max(1);
        // Element `i` starts at `base + i size`; its offset within a line repeats after
        // `LINE / gcd(size, LINE)` elements, so an aligned one, if any, is among these.
        let extra = LINE >> size.trailing_zeros().min(LINE.trailing_zeros());
        let mut storage = Vec::with_capacity(values.len() + extra);
        let base = storage.as_ptr() as usize;
        let start = (0..extra).find(|i| base.wrapping_add(i * size).is_multiple_of(LINE)).unwrap_or(0);
        if let Some(first) = values.first() {
            storage.resize(start, first.clone());
        }
        storage.extend_from_slice(values);
        Self { storage, start }
    }

    /// Resized to `len` values, new ones `value`, in storage aligned again.
    pub(crate) fn resize(&mut self, len: usize, value: T) {
        let mut values = Vec::with_capacity(len);
        values.extend_from_slice(self);
        values.resize(len, value);
        *self = Self::new(&values);
    }
}

impl<T: Clone> FromIterator<T> for LineAligned<T> {
    fn from_iter<I: IntoIterator<Item = T>>(values: I) -> Self {
        Self::new(&values.into_iter().collect::<Vec<T>>())
    }
}

impl<T> LineAligned<T> {
    /// The first used element, clamped to the storage (an empty one has no padding), so that
    /// slicing from it cannot panic. One plain index: a slice built with `get(..)` and a
    /// fallback kept the compiler from vectorising the kernels over it.
    fn first(&self) -> usize {
        self.start.min(self.storage.len())
    }
}

impl<T> Deref for LineAligned<T> {
    type Target = [T];
    fn deref(&self) -> &[T] {
        &self.storage[self.first()..]
    }
}

impl<T> DerefMut for LineAligned<T> {
    fn deref_mut(&mut self) -> &mut [T] {
        let first = self.first();
        &mut self.storage[first..]
    }
}

impl<T: Clone> Clone for LineAligned<T> {
    /// A copy in its own aligned storage.
    fn clone(&self) -> Self {
        Self::new(self)
    }
}

impl<T: core::fmt::Debug> core::fmt::Debug for LineAligned<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        (**self).fmt(f)
    }
}

#[cfg(test)]
#[allow(clippy::cast_precision_loss, clippy::cast_possible_truncation, clippy::cast_possible_wrap)]
mod tests {
    use super::{LINE, LineAligned};
    use alloc::vec::Vec;

    fn check<T: Clone + PartialEq + core::fmt::Debug>(values: &[T], aligned_expected: bool) {
        let a = LineAligned::new(values);
        assert_eq!(&*a, values);
        if aligned_expected && !values.is_empty() {
            assert_eq!(a.as_ptr() as usize % LINE, 0, "{} B elements", core::mem::size_of::<T>());
        }
        let b = a.clone();
        assert_eq!(&*b, values);
        let mut c = a;
        let fill = values.first().cloned();
        if let Some(fill) = fill {
            c.resize(values.len() + 7, fill.clone());
            assert_eq!(c.get(..values.len()), Some(values));
            assert!(c.get(values.len()..).is_some_and(|rest| rest.iter().all(|x| *x == fill)));
            if aligned_expected {
                assert_eq!(c.as_ptr() as usize % LINE, 0);
            }
        }
    }

    #[test]
    fn values_start_on_a_line() {
        for n in [0_usize, 1, 2, 3, 17, 1681] {
            let f32s: Vec<[f32; 3]> = (0..n).map(|i| [i as f32, -(i as f32), 0.5]).collect();
            check(&f32s, true);
            let f64s: Vec<[f64; 3]> = (0..n).map(|i| [i as f64; 3]).collect();
            check(&f64s, true);
            let bytes: Vec<u8> = (0..n).map(|i| i as u8).collect();
            check(&bytes, true);
            let words: Vec<i32> = (0..n).map(|i| i as i32 - 5).collect();
            check(&words, true);
            // 7-byte elements cannot all sit on lines; values must survive all the same.
            let odd: Vec<[u8; 7]> = (0..n).map(|i| [i as u8; 7]).collect();
            check(&odd, false);
        }
    }
}
