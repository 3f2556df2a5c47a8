//! Tensor views: a caller-owned slice plus its shape, row-major (last axis contiguous).

use crate::config::MAX_RANK;
use crate::error::NnError;

/// The dimensions of a row-major tensor, rank 0 to [`MAX_RANK`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Shape {
    dims: [usize; MAX_RANK],
    rank: usize,
}

impl Shape {
    /// A shape whose rank is checked at compile time: `Shape::of([64, 64])`.
    pub const fn of<const R: usize>(dims: [usize; R]) -> Self {
        const { assert!(R <= MAX_RANK, "rank exceeds MAX_RANK") };
        let mut all = [1; MAX_RANK];
        let mut i = 0;
        while i < R {
            all[i] = dims[i];
            i += 1;
        }
        Self { dims: all, rank: R }
    }

    /// A shape from dimensions known only at run time (e.g. read from a weights file).
    pub fn new(dims: &[usize]) -> Result<Self, NnError> {
        if dims.len() > MAX_RANK {
            return Err(NnError::RankTooLarge { rank: dims.len() });
        }
        let mut all = [1; MAX_RANK];
        all[..dims.len()].copy_from_slice(dims);
        let shape = Self {
            dims: all,
            rank: dims.len(),
        };
        shape.checked_len().ok_or(NnError::ShapeOverflow)?;
        Ok(shape)
    }

    /// The dimensions, outermost first.
    pub fn dims(&self) -> &[usize] {
        &self.dims[..self.rank]
    }

    /// Number of dimensions.
    pub const fn rank(&self) -> usize {
        self.rank
    }

    /// Element count, or `None` if it overflows `usize`.
    pub fn checked_len(&self) -> Option<usize> {
        self.dims()
            .iter()
            .try_fold(1usize, |n, &d| n.checked_mul(d))
    }
}

/// Checks that `len` elements fit `shape` exactly.
fn check_len(shape: &Shape, len: usize) -> Result<(), NnError> {
    let expected = shape.checked_len().ok_or(NnError::ShapeOverflow)?;
    if expected == len {
        Ok(())
    } else {
        Err(NnError::LengthMismatch {
            expected,
            found: len,
        })
    }
}

/// Fails unless `shape` has exactly `R` axes; returns them.
pub(crate) fn dims_of<const R: usize>(
    what: &'static str,
    shape: &Shape,
) -> Result<[usize; R], NnError> {
    if shape.rank == R {
        let mut dims = [0; R];
        dims.copy_from_slice(shape.dims());
        Ok(dims)
    } else {
        Err(NnError::RankMismatch {
            what,
            expected: R,
            found: shape.rank,
        })
    }
}

/// A read-only tensor: a borrowed slice whose length always equals its shape's element count.
#[derive(Debug, Clone, Copy)]
pub struct Tensor<'a> {
    data: &'a [f32],
    shape: Shape,
}

impl<'a> Tensor<'a> {
    /// Views `data` as `shape`; fails unless the lengths agree.
    pub fn new(data: &'a [f32], shape: Shape) -> Result<Self, NnError> {
        check_len(&shape, data.len())?;
        Ok(Self { data, shape })
    }

    /// The elements, row-major.
    pub fn data(&self) -> &'a [f32] {
        self.data
    }

    /// The shape.
    pub fn shape(&self) -> &Shape {
        &self.shape
    }

    /// The same elements under another shape of equal element count.
    pub fn reshape(&self, shape: Shape) -> Result<Self, NnError> {
        Self::new(self.data, shape)
    }
}

/// A writable tensor over a borrowed slice (often one taken from an [`Arena`](crate::Arena)).
#[derive(Debug)]
pub struct TensorMut<'a> {
    data: &'a mut [f32],
    shape: Shape,
}

impl<'a> TensorMut<'a> {
    /// Views `data` as `shape`; fails unless the lengths agree.
    pub fn new(data: &'a mut [f32], shape: Shape) -> Result<Self, NnError> {
        check_len(&shape, data.len())?;
        Ok(Self { data, shape })
    }

    /// The elements, row-major.
    pub fn data(&self) -> &[f32] {
        self.data
    }

    /// The elements, writable.
    pub fn data_mut(&mut self) -> &mut [f32] {
        self.data
    }

    /// The shape.
    pub fn shape(&self) -> &Shape {
        &self.shape
    }

    /// A read-only view of the same elements.
    pub fn view(&self) -> Tensor<'_> {
        Tensor {
            data: self.data,
            shape: self.shape,
        }
    }

    /// Gives the slice back, e.g. to re-view it under another shape.
    pub fn into_data(self) -> &'a mut [f32] {
        self.data
    }

    /// The same elements under another shape of equal element count.
    pub fn reshape(self, shape: Shape) -> Result<Self, NnError> {
        Self::new(self.data, shape)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn length_is_checked() {
        let data = [0.0f32; 6];
        assert!(Tensor::new(&data, Shape::of([2, 3])).is_ok());
        assert_eq!(
            Tensor::new(&data, Shape::of([2, 4])).unwrap_err(),
            NnError::LengthMismatch {
                expected: 8,
                found: 6
            }
        );
    }

    #[test]
    fn runtime_shapes_are_checked() {
        assert_eq!(
            Shape::new(&[1, 2, 3, 4, 5]).unwrap_err(),
            NnError::RankTooLarge { rank: 5 }
        );
        assert_eq!(
            Shape::new(&[usize::MAX, 2]).unwrap_err(),
            NnError::ShapeOverflow
        );
        assert_eq!(Shape::new(&[4, 5]).unwrap(), Shape::of([4, 5]));
        assert_eq!(Shape::of([]).checked_len(), Some(1));
    }

    #[test]
    fn reshape_keeps_elements() {
        let mut data = [1.0f32; 12];
        let t = TensorMut::new(&mut data, Shape::of([3, 4])).unwrap();
        let t = t.reshape(Shape::of([2, 2, 3])).unwrap();
        assert_eq!(t.shape().dims(), &[2, 2, 3]);
        assert!(t.reshape(Shape::of([5])).is_err());
    }
}
