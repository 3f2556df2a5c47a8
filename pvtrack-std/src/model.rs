//! Loading a weights container (`.pvw`) from a file, aligned so its
//! tensors can be read in place as `f32`.

use std::path::{Path, PathBuf};

use pvtrack_nn::weights::Weights;
use pvtrack_tracker::network::{ModelConfig, Network, NetworkError};

/// A model file's bytes, 4-byte aligned in memory.
pub struct ModelFile {
    path: PathBuf,
    buf: Vec<u8>,
    start: usize,
    len: usize,
}

/// Why a model could not be loaded.
#[derive(Debug)]
#[non_exhaustive]
pub enum ModelError {
    /// The file could not be read.
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The bytes are not a model this build can run.
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong with it (boxed: the network's error is large).
        source: Box<NetworkError>,
    },
}

impl std::fmt::Display for ModelError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Io { path, source } => write!(f, "{}: {source}", path.display()),
            Self::Invalid { path, source } => write!(
                f,
                "{}: not a usable PVTrack model: {source}",
                path.display()
            ),
        }
    }
}

impl std::error::Error for ModelError {}

impl ModelFile {
    /// Reads `path` into an aligned buffer (nothing is checked yet).
    pub fn read(path: &Path) -> Result<Self, ModelError> {
        let bytes = std::fs::read(path).map_err(|source| ModelError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Ok(Self::from_bytes(path, &bytes))
    }

    /// Copies `bytes` into an aligned buffer; `path` names them in errors.
    pub fn from_bytes(path: &Path, bytes: &[u8]) -> Self {
        // A u8 buffer 3 bytes longer always holds a 4-aligned window of the right size.
        let mut buf = vec![0u8; bytes.len() + 3];
        let start = buf.as_ptr().align_offset(4);
        buf[start..start + bytes.len()].copy_from_slice(bytes);
        Self {
            path: path.to_path_buf(),
            buf,
            start,
            len: bytes.len(),
        }
    }

    /// The aligned bytes.
    pub fn bytes(&self) -> &[u8] {
        &self.buf[self.start..self.start + self.len]
    }

    /// The file the bytes came from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Opens and checks the container (magic, version, CRC, tensor table).
    pub fn weights(&self) -> Result<Weights<'_, ModelConfig>, ModelError> {
        Weights::open(self.bytes()).map_err(|e| self.invalid(e.into()))
    }

    /// Opens and checks the container and builds the network over it.
    pub fn network(&self) -> Result<Network<'_>, ModelError> {
        Network::load(&self.weights()?).map_err(|e| self.invalid(e))
    }

    /// `source` as this file's [`ModelError::Invalid`].
    pub fn invalid(&self, source: NetworkError) -> ModelError {
        ModelError::Invalid {
            path: self.path.clone(),
            source: Box::new(source),
        }
    }
}
