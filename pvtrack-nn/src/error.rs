//! The engine's error type: what went wrong with a shape, a buffer or an argument.

/// Why a tensor or kernel call was refused. Nothing in the engine panics on shapes or data.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum NnError {
    /// A shape has more dimensions than [`MAX_RANK`](crate::config::MAX_RANK).
    RankTooLarge {
        /// The rank asked for.
        rank: usize,
    },
    /// The product of a shape's dimensions does not fit in `usize`.
    ShapeOverflow,
    /// A slice's length is not the element count of the shape it was given.
    LengthMismatch {
        /// Elements the shape needs.
        expected: usize,
        /// Elements in the slice.
        found: usize,
    },
    /// A tensor's dimension disagrees with what the kernel needs.
    DimensionMismatch {
        /// Which operand and axis, e.g. `"linear input features"`.
        what: &'static str,
        /// What the kernel needs.
        expected: usize,
        /// What it was given.
        found: usize,
    },
    /// A tensor has the wrong rank for the kernel.
    RankMismatch {
        /// Which operand.
        what: &'static str,
        /// Rank the kernel needs.
        expected: usize,
        /// Rank it was given.
        found: usize,
    },
    /// The arena has fewer free elements than requested.
    ArenaExhausted {
        /// Elements requested.
        requested: usize,
        /// Elements left.
        available: usize,
    },
    /// A scratch slice is shorter than the kernel needs.
    ScratchTooSmall {
        /// Elements needed.
        needed: usize,
        /// Elements given.
        found: usize,
    },
    /// A parameter is out of its domain (zero heads, a non-positive temperature, stride 3, …).
    InvalidParameter {
        /// Which parameter.
        what: &'static str,
    },
}

impl core::fmt::Display for NnError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            Self::RankTooLarge { rank } => write!(
                f,
                "rank {rank} exceeds the maximum {}",
                crate::config::MAX_RANK
            ),
            Self::ShapeOverflow => f.write_str("shape element count overflows usize"),
            Self::LengthMismatch { expected, found } => {
                write!(f, "slice holds {found} elements, shape needs {expected}")
            }
            Self::DimensionMismatch {
                what,
                expected,
                found,
            } => write!(f, "{what}: expected {expected}, found {found}"),
            Self::RankMismatch {
                what,
                expected,
                found,
            } => write!(f, "{what}: expected rank {expected}, found rank {found}"),
            Self::ArenaExhausted {
                requested,
                available,
            } => write!(
                f,
                "arena exhausted: {requested} elements requested, {available} left"
            ),
            Self::ScratchTooSmall { needed, found } => {
                write!(
                    f,
                    "scratch too small: {needed} elements needed, {found} given"
                )
            }
            Self::InvalidParameter { what } => write!(f, "invalid parameter: {what}"),
        }
    }
}

impl core::error::Error for NnError {}

/// Fails with [`NnError::DimensionMismatch`] unless `found == expected`.
pub(crate) fn expect_dim(what: &'static str, expected: usize, found: usize) -> Result<(), NnError> {
    if expected == found {
        Ok(())
    } else {
        Err(NnError::DimensionMismatch {
            what,
            expected,
            found,
        })
    }
}
