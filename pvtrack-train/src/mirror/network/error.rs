//! The candle network's one error type.

use std::fmt;

use pvtrack_geometry::GeometryError;
use pvtrack_tracker::network::NetworkError;

/// What can go wrong loading or running the candle network.
#[derive(Debug)]
#[non_exhaustive]
pub enum MirrorError {
    /// A candle op failed (a shape bug, or an allocation failure).
    Candle(candle_core::Error),
    /// The weights container is not one this model can load (the same checks as
    /// `pvtrack_tracker::network::Network::load`).
    Weights(NetworkError),
    /// A host-side discrete step (FPS, kNN, IDW, ball query) refused its input, as the no_std
    /// forward would.
    Geometry(GeometryError),
    /// A branch input has the wrong number of points, cells or pixels.
    InputLength {
        /// Which input.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Given length.
        actual: usize,
    },
}

impl fmt::Display for MirrorError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Candle(e) => write!(f, "candle: {e}"),
            Self::Weights(e) => write!(f, "weights: {e}"),
            Self::Geometry(e) => write!(f, "host-side index step: {e}"),
            Self::InputLength {
                what,
                expected,
                actual,
            } => write!(f, "{what}: expected {expected} values, got {actual}"),
        }
    }
}

impl std::error::Error for MirrorError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Candle(e) => Some(e),
            Self::Weights(e) => Some(e),
            Self::Geometry(e) => Some(e),
            Self::InputLength { .. } => None,
        }
    }
}

impl From<candle_core::Error> for MirrorError {
    fn from(e: candle_core::Error) -> Self {
        Self::Candle(e)
    }
}

impl From<NetworkError> for MirrorError {
    fn from(e: NetworkError) -> Self {
        Self::Weights(e)
    }
}

impl From<GeometryError> for MirrorError {
    fn from(e: GeometryError) -> Self {
        Self::Geometry(e)
    }
}
