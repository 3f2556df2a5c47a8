//! Training the network: samples as Open3DSOT makes them (built by the tracker's own input
//! preparation), the losses of eq. 7–8, Adam with step decay, checkpoints, and export to the
//! weights container the tracker loads.

mod adam;
pub mod data;
pub mod distractor;
pub mod flip;
pub mod loss;
pub mod sample;
mod trainer;

pub use adam::{Adam, AdamState};
pub use data::{keep_near, RgbImage, TrackFrame, Tracklet, KEEP_RADIUS};
pub use sample::{with_sample_maker, Augment, Sample, SampleMaker, Target};
pub use trainer::{train, EpochReport, TrainConfig};

use std::path::Path;

use crate::network::MirrorError;

/// Everything training can fail on.
#[derive(Debug)]
#[non_exhaustive]
pub enum TrainError {
    /// The candle network refused an input or an op failed.
    Network(String),
    /// A checkpoint could not be read or does not fit the model.
    Checkpoint(String),
    /// Reading or writing a file failed.
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// The loss became NaN or infinite (names the sample).
    Diverged(String),
    /// No tracklet has two frames.
    NoSamples,
}

impl TrainError {
    pub(crate) fn network(e: impl core::fmt::Debug) -> Self {
        Self::Network(format!("{e:?}"))
    }

    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        Self::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

impl core::fmt::Display for TrainError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Network(e) => write!(f, "network: {e}"),
            Self::Checkpoint(e) => write!(f, "checkpoint: {e}"),
            Self::Io { path, source } => write!(f, "{}: {source}", path.display()),
            Self::Diverged(e) => write!(f, "training diverged: {e}"),
            Self::NoSamples => write!(f, "no tracklet has two frames to train on"),
        }
    }
}

impl std::error::Error for TrainError {}

impl From<MirrorError> for TrainError {
    fn from(e: MirrorError) -> Self {
        Self::network(e)
    }
}

impl From<candle_core::Error> for TrainError {
    fn from(e: candle_core::Error) -> Self {
        Self::Network(e.to_string())
    }
}
