//! The one error type of the KITTI module: every variant names the file it
//! comes from, and the line when the problem is on one.

use std::fmt;
use std::path::{Path, PathBuf};

/// Everything that can go wrong reading or writing a KITTI folder.
#[derive(Debug)]
#[non_exhaustive]
pub enum KittiError {
    /// The file could not be opened, read or written.
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// A line holds the wrong number of whitespace-separated fields.
    FieldCount {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What the format allows, e.g. "15 or 16".
        expected: &'static str,
        /// How many fields the line has.
        found: usize,
    },
    /// A field that must be a number is not one.
    BadNumber {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// Which field (its KITTI name).
        field: &'static str,
        /// The text found there.
        text: String,
    },
    /// A calibration file lacks a matrix the camera model needs.
    MissingKey {
        /// The file.
        path: PathBuf,
        /// The key, in object style (its tracking-style alias is accepted too).
        key: &'static str,
    },
    /// A velodyne `.bin` whose length is not a whole number of 16-byte points.
    VelodyneLength {
        /// The file.
        path: PathBuf,
        /// Its length, bytes.
        len: u64,
    },
    /// An image that could not be decoded or encoded.
    Image {
        /// The file.
        path: PathBuf,
        /// What the decoder said.
        source: image::ImageError,
    },
    /// A folder that is neither a KITTI tracking nor an object layout.
    NotKitti {
        /// The folder.
        path: PathBuf,
    },
}

impl KittiError {
    /// The file or folder the error is about.
    pub fn path(&self) -> &Path {
        match self {
            Self::Io { path, .. }
            | Self::FieldCount { path, .. }
            | Self::BadNumber { path, .. }
            | Self::MissingKey { path, .. }
            | Self::VelodyneLength { path, .. }
            | Self::Image { path, .. }
            | Self::NotKitti { path } => path,
        }
    }

    /// The 1-based line the error is on, when it is about one line.
    pub fn line(&self) -> Option<usize> {
        match self {
            Self::FieldCount { line, .. } | Self::BadNumber { line, .. } => Some(*line),
            _ => None,
        }
    }

    /// The I/O error `source` on `path`.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Self::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

impl fmt::Display for KittiError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let path = self.path().display();
        match self {
            Self::Io { source, .. } => write!(f, "{path}: {source}"),
            Self::FieldCount {
                line,
                expected,
                found,
                ..
            } => write!(f, "{path}:{line}: expected {expected} fields, found {found}"),
            Self::BadNumber {
                line, field, text, ..
            } => write!(f, "{path}:{line}: field `{field}` is not a number: {text:?}"),
            Self::MissingKey { key, .. } => write!(f, "{path}: calibration has no `{key}`"),
            Self::VelodyneLength { len, .. } => write!(
                f,
                "{path}: length {len} bytes is not a multiple of 16 (x, y, z, reflectance as f32)"
            ),
            Self::Image { source, .. } => write!(f, "{path}: {source}"),
            Self::NotKitti { .. } => write!(
                f,
                "{path}: not a KITTI folder (no label_02/velodyne/calib for tracking, no label_2/velodyne/calib for object)"
            ),
        }
    }
}

impl std::error::Error for KittiError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Io { source, .. } => Some(source),
            Self::Image { source, .. } => Some(source),
            _ => None,
        }
    }
}

/// Parses one whitespace-separated field as `T`, naming file, line and field on failure.
pub(crate) fn parse_field<T: std::str::FromStr>(
    text: &str,
    path: &Path,
    line: usize,
    field: &'static str,
) -> Result<T, KittiError> {
    text.parse().map_err(|_| KittiError::BadNumber {
        path: path.to_path_buf(),
        line,
        field,
        text: text.to_string(),
    })
}

/// Parses a finite `f32`: "nan" and "inf" parse as floats but are no measurement.
pub(crate) fn parse_finite(
    text: &str,
    path: &Path,
    line: usize,
    field: &'static str,
) -> Result<f32, KittiError> {
    let v: f32 = parse_field(text, path, line, field)?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(KittiError::BadNumber {
            path: path.to_path_buf(),
            line,
            field,
            text: text.to_string(),
        })
    }
}
