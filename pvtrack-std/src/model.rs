//! Loading a weights container (`.pvw`) from a file, aligned so its
//! tensors can be read in place as `f32`.

use std::path::{Path, PathBuf};

use pvtrack_nn::weights::Weights;
use pvtrack_tracker::network::{
    container_len, largest_tensor, random_init, rewrite_container, write_container, ModelConfig,
    Network, NetworkError,
};

/// The model the repository ships (`models/pvtrack.pvw` of the source tree this binary was
/// built from): the default of every command that reads a model.
pub const SHIPPED_MODEL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/pvtrack.pvw");

/// The bytes of a model file holding `random_init(seed)` weights: the same seed, the same
/// bytes. It runs at a trained model's cost but is NOT one (for benchmarks and tests).
pub fn seeded_container(seed: u64) -> Result<Vec<u8>, NetworkError> {
    let mut bytes = vec![0u8; container_len()];
    let len = write_container(&mut bytes, random_init(seed))?;
    bytes.truncate(len);
    Ok(bytes)
}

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
    /// A perturbation outside [0, 1) (or NaN) was asked for.
    BadPerturbation {
        /// The fraction asked for.
        relative: f32,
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
            Self::BadPerturbation { relative } => {
                write!(f, "perturbation {relative} is not a fraction in [0, 1)")
            }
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

    /// The same model with every weight scaled by `1 + relative · u`, `u` uniform in ±1 and a
    /// function of `(seed, tensor, index)` only (int8 weights dequantized first; the result is
    /// f32). A perturbation far below int8's rounding shows how much of an evaluation's figure
    /// is chance (README, "int8").
    pub fn perturbed(&self, relative: f32, seed: u64) -> Result<Self, ModelError> {
        if !(0.0..1.0).contains(&relative) {
            return Err(ModelError::BadPerturbation { relative });
        }
        let weights = self.weights()?;
        let mut out = vec![0u8; container_len()];
        let mut scratch = vec![0.0; largest_tensor()];
        let noise = |name: &str, i, w: f32| w * (1.0 + relative * unit_noise(seed, name, i));
        let len = rewrite_container(&weights, |_| false, noise, &mut scratch, &mut out)
            .map_err(|e| self.invalid(e))?;
        let perturbed = Self::from_bytes(&self.path, &out[..len]);
        perturbed.network()?;
        Ok(perturbed)
    }

    /// `source` as this file's [`ModelError::Invalid`].
    pub fn invalid(&self, source: NetworkError) -> ModelError {
        ModelError::Invalid {
            path: self.path.clone(),
            source: Box::new(source),
        }
    }
}

/// A number uniform in [-1, 1) that depends only on `(seed, name, i)` (FNV-1a of the name, then
/// SplitMix64's finaliser).
fn unit_noise(seed: u64, name: &str, i: usize) -> f32 {
    let mut h = seed ^ 0xCBF2_9CE4_8422_2325;
    for b in name.bytes() {
        h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01B3);
    }
    h ^= (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    h = (h ^ (h >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h = (h ^ (h >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    h ^= h >> 31;
    (h >> 40) as f32 / (1u64 << 23) as f32 - 1.0
}
