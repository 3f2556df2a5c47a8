use core::fmt;

/// Everything that can go wrong in this crate. Library code answers one of
/// these instead of panicking on data.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum GeometryError {
    /// The input held no usable (finite) point.
    EmptyInput,
    /// A caller-provided output buffer is smaller than the result needs.
    OutputTooSmall {
        /// Elements the result needs.
        needed: usize,
        /// Elements the buffer has.
        capacity: usize,
    },
    /// A box with a non-finite or non-positive dimension, or a non-finite centre or yaw.
    InvalidBox,
    /// A value that must be finite was NaN or infinite.
    NonFinite,
    /// A matrix that must be invertible was not.
    Singular,
    /// A point or box corner lies on or behind the camera's image plane.
    BehindCamera,
    /// Two slices that must agree in length do not (for example a feature
    /// table shorter than the indices into it need).
    LengthMismatch {
        /// Elements needed.
        expected: usize,
        /// Elements given.
        actual: usize,
    },
}

impl fmt::Display for GeometryError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::EmptyInput => f.write_str("no finite point in the input"),
            Self::OutputTooSmall { needed, capacity } => {
                write!(
                    f,
                    "output buffer holds {capacity} elements, {needed} needed"
                )
            }
            Self::InvalidBox => f.write_str("box has a non-finite or non-positive dimension"),
            Self::NonFinite => f.write_str("value is NaN or infinite"),
            Self::Singular => f.write_str("matrix is not invertible"),
            Self::BehindCamera => f.write_str("point is behind the camera"),
            Self::LengthMismatch { expected, actual } => {
                write!(f, "slice holds {actual} elements, {expected} expected")
            }
        }
    }
}

impl core::error::Error for GeometryError {}
