use core::fmt;

use pvtrack_geometry::GeometryError;

/// What can go wrong when starting or feeding a tracker.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum TrackError {
    /// The initial box has a NaN or non-positive field.
    InvalidBox,
    /// The initial box is farther from the sensor than
    /// [`MAX_TARGET_RANGE`](crate::config::MAX_TARGET_RANGE) on some axis, or has an edge
    /// longer than [`MAX_TARGET_SIZE`](crate::config::MAX_TARGET_SIZE): no sensor sees it.
    OutOfReach,
    /// An image buffer's length does not match its width × height × 3.
    ImageSize,
    /// A geometry routine refused its input.
    Geometry(GeometryError),
}

impl From<GeometryError> for TrackError {
    fn from(e: GeometryError) -> Self {
        Self::Geometry(e)
    }
}

impl fmt::Display for TrackError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidBox => f.write_str("initial box has a NaN or non-positive field"),
            Self::OutOfReach => f.write_str("initial box is beyond any sensor's reach or too big"),
            Self::ImageSize => f.write_str("image buffer length is not width × height × 3"),
            Self::Geometry(e) => write!(f, "geometry: {e}"),
        }
    }
}

impl core::error::Error for TrackError {}
