//! One fixed block of activations, handed out as disjoint sub-slices.

use crate::error::NnError;
use crate::tensor::{Shape, TensorMut};

/// `N` floats of activation memory, sized at compile time.
///
/// Put it in a `static` (through `static_cell` or a linker section) on firmware: `Arena::new` is
/// `const`, and an arena of the design's budget is too large for most stacks.
pub struct Arena<const N: usize> {
    buf: [f32; N],
}

impl<const N: usize> Arena<N> {
    /// Capacity in floats.
    pub const CAPACITY: usize = N;

    /// A zeroed arena.
    pub const fn new() -> Self {
        Self { buf: [0.0; N] }
    }

    /// Starts handing out slices from the beginning; every slice lives as long as this borrow.
    /// A new call (after the previous slices are dropped) reuses the whole block.
    pub fn bump(&mut self) -> Bump<'_> {
        Bump::new(&mut self.buf)
    }
}

impl<const N: usize> Default for Arena<N> {
    fn default() -> Self {
        Self::new()
    }
}

/// A bump allocator over a borrowed slice: each `take` splits off the front, so the slices it
/// returns never overlap, and the borrow checker proves it without `unsafe`.
pub struct Bump<'a> {
    rest: &'a mut [f32],
    used: usize,
}

impl<'a> Bump<'a> {
    /// Hands out `buf` piece by piece.
    pub fn new(buf: &'a mut [f32]) -> Self {
        Self { rest: buf, used: 0 }
    }

    /// The next `len` floats. Their contents are whatever the block last held: kernels write
    /// every element of their outputs.
    pub fn take(&mut self, len: usize) -> Result<&'a mut [f32], NnError> {
        let available = self.rest.len();
        if len > available {
            return Err(NnError::ArenaExhausted {
                requested: len,
                available,
            });
        }
        let (head, tail) = core::mem::take(&mut self.rest).split_at_mut(len);
        self.rest = tail;
        self.used += len;
        Ok(head)
    }

    /// The next `shape`-sized tensor.
    pub fn tensor(&mut self, shape: Shape) -> Result<TensorMut<'a>, NnError> {
        let len = shape.checked_len().ok_or(NnError::ShapeOverflow)?;
        TensorMut::new(self.take(len)?, shape)
    }

    /// Floats handed out so far.
    pub fn used(&self) -> usize {
        self.used
    }

    /// Floats still free.
    pub fn remaining(&self) -> usize {
        self.rest.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slices_are_disjoint_and_bounded() {
        let mut arena = Arena::<10>::new();
        let mut bump = arena.bump();
        let a = bump.take(4).unwrap();
        let b = bump.tensor(Shape::of([2, 3])).unwrap();
        a.fill(1.0);
        assert_eq!(b.data().len(), 6);
        assert_eq!(bump.remaining(), 0);
        assert_eq!(bump.used(), 10);
        assert_eq!(
            bump.take(1).unwrap_err(),
            NnError::ArenaExhausted {
                requested: 1,
                available: 0
            }
        );
        assert!(a.iter().all(|&v| v == 1.0));
    }
}
