//! Camera sources: frames with capture times, for pairing with LiDAR scans
//! (see [`crate::sync`]).
//!
//! - [`ImageFolder::open`]: a folder of PNG/JPEG files listed with their
//!   times in `timestamps.txt`;
//! - [`ImageFolder::kitti`]: a KITTI tracking folder as the simulator writes
//!   it (`image_02/SSSS/NNNNNN.png` with `image_02/SSSS/timestamps.txt`);
//! - `V4l2Camera` (cargo feature `v4l2`): a live Linux camera.
//!
//! # `timestamps.txt`
//!
//! In an image folder, one frame per line: the file name (relative to the
//! folder, no spaces), whitespace, then its capture time. In a KITTI scene
//! folder, one time per line, line k being frame `k` (`k:06.png`), as in
//! KITTI raw. A time is seconds as a decimal number (any epoch, one clock
//! with the LiDAR), or a KITTI-raw date-time `YYYY-MM-DD HH:MM:SS.fffffffff`
//! (UTC, read as seconds since 1970). Blank lines and lines starting with
//! `#` are ignored. Times must not decrease.

mod folder;
#[cfg(feature = "v4l2")]
mod v4l2;

use std::fmt;
use std::path::PathBuf;

pub use folder::{parse_time, ImageFolder, TIMESTAMPS_FILE};
#[cfg(feature = "v4l2")]
pub use v4l2::V4l2Camera;

/// One camera frame.
#[derive(Clone, Debug)]
pub struct CameraFrame {
    /// Position in its source, from 0.
    pub index: usize,
    /// Capture time, seconds.
    pub time_s: f64,
    /// The picture, 8-bit RGB.
    pub image: image::RgbImage,
}

/// Anything that yields frames in time order.
pub trait CameraSource {
    /// The next frame; `None` at the end of a recording.
    fn next_frame(&mut self) -> Option<Result<CameraFrame, CameraError>>;
}

/// Why a camera source failed.
#[derive(Debug)]
#[non_exhaustive]
pub enum CameraError {
    /// A file or device could not be read.
    Io {
        /// The path.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A line of a timestamps file is wrong.
    Timestamps {
        /// The timestamps file.
        path: PathBuf,
        /// Line number, from 1.
        line: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// A listed image file does not exist.
    MissingImage(PathBuf),
    /// An image could not be decoded.
    Image {
        /// The file (or device).
        path: PathBuf,
        /// The decoder's error.
        source: image::ImageError,
    },
    /// The device delivered a frame it cannot be decoded from (format, size).
    Device {
        /// The device.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
}

impl fmt::Display for CameraError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Io { path, source } => write!(f, "{}: {source}", path.display()),
            Self::Timestamps { path, line, reason } => {
                write!(f, "{}:{line}: {reason}", path.display())
            }
            Self::MissingImage(p) => write!(f, "{}: listed image does not exist", p.display()),
            Self::Image { path, source } => write!(f, "{}: {source}", path.display()),
            Self::Device { path, reason } => write!(f, "{}: {reason}", path.display()),
        }
    }
}

impl std::error::Error for CameraError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Io { source, .. } => Some(source),
            Self::Image { source, .. } => Some(source),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests;
