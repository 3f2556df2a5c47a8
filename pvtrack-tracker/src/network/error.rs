//! Why the network refused its weights or its input.

use core::fmt;

use pvtrack_geometry::GeometryError;
use pvtrack_nn::{NnError, WeightsError};

/// What can go wrong loading or running the network.
#[derive(Clone, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum NetworkError {
    /// The weights container is malformed, or a tensor is missing, extra or mis-shaped.
    Weights(WeightsError),
    /// The container's model configuration is not the one this build was compiled for.
    ConfigMismatch,
    /// A kernel refused its shapes (an internal inconsistency, or the arena ran out).
    Nn(NnError),
    /// A geometry routine refused its input.
    Geometry(GeometryError),
    /// The code asked the layer table for a name it does not hold (an internal inconsistency).
    UnknownLayer,
    /// An input buffer does not have the length the compiled model needs.
    InputLength,
    /// A buffer given to the weights writer is too small.
    BufferTooSmall {
        /// Bytes needed.
        needed: usize,
    },
    /// The weights writer was asked to quantize a weight that is not finite.
    NotQuantizable,
}

impl From<WeightsError> for NetworkError {
    fn from(e: WeightsError) -> Self {
        Self::Weights(e)
    }
}

impl From<NnError> for NetworkError {
    fn from(e: NnError) -> Self {
        Self::Nn(e)
    }
}

impl From<GeometryError> for NetworkError {
    fn from(e: GeometryError) -> Self {
        Self::Geometry(e)
    }
}

impl fmt::Display for NetworkError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Weights(e) => write!(f, "weights: {e}"),
            Self::ConfigMismatch => {
                f.write_str("weights were made for another model configuration")
            }
            Self::Nn(e) => write!(f, "kernel: {e}"),
            Self::Geometry(e) => write!(f, "geometry: {e}"),
            Self::InputLength => f.write_str("network input has the wrong length"),
            Self::UnknownLayer => f.write_str("layer name not in the layer table"),
            Self::BufferTooSmall { needed } => {
                write!(f, "weights buffer too small: {needed} bytes needed")
            }
            Self::NotQuantizable => f.write_str("a linear weight to quantize is not finite"),
        }
    }
}

impl core::error::Error for NetworkError {}
