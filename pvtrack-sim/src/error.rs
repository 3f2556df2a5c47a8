//! The simulator's errors.

use core::fmt;

/// Everything that can go wrong building or running a simulation.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum SimError {
    /// A label box with a non-finite or non-positive field.
    InvalidBox {
        /// Frame of the label.
        frame: usize,
        /// Track id of the label.
        track_id: i32,
    },
    /// The camera calibration cannot be inverted.
    BadCalibration,
    /// No robot scenario has this name.
    UnknownScenario {
        /// The name asked for.
        name: String,
        /// The names that exist.
        known: &'static [&'static str],
    },
    /// A parameter outside its meaningful range.
    BadParameter {
        /// Which parameter.
        name: &'static str,
        /// Why it is wrong.
        reason: String,
    },
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidBox { frame, track_id } => {
                write!(
                    f,
                    "label of track {track_id} in frame {frame} has an invalid box"
                )
            }
            Self::BadCalibration => f.write_str("camera calibration matrix is not invertible"),
            Self::UnknownScenario { name, known } => {
                write!(f, "unknown scenario {name:?} (known: {})", known.join(", "))
            }
            Self::BadParameter { name, reason } => write!(f, "bad {name}: {reason}"),
        }
    }
}

impl std::error::Error for SimError {}
