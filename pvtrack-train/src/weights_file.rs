//! Writing and loading the weights container on the std side.

use std::fmt;
use std::path::{Path, PathBuf};

use pvtrack_nn::config::{MAX_RANK, MAX_TENSORS};
use pvtrack_nn::crc32::crc32;
use pvtrack_nn::quant::quantize_row;
use pvtrack_nn::weights::{data_start, Dtype, Header, TensorEntry, CRC_LEN, FORMAT_VERSION, MAGIC};
use pvtrack_nn::{Weights, WeightsError};
use serde::{Deserialize, Serialize};

/// Why a container could not be written or read.
#[derive(Debug)]
#[non_exhaustive]
pub enum WeightsFileError {
    /// A tensor's data length is not its shape's element count.
    LengthMismatch {
        /// The tensor.
        name: String,
        /// Elements the shape needs.
        expected: usize,
        /// Elements given.
        found: usize,
    },
    /// More tensors than the reader's table holds, a rank above its limit, or a name twice.
    TableLimit {
        /// What limit.
        what: &'static str,
    },
    /// The header or data is too large for the format's u32 fields.
    TooLarge,
    /// A tensor cannot be quantized: not a matrix, or a weight that is not finite.
    NotQuantizable {
        /// The tensor.
        name: String,
    },
    /// Postcard could not encode the header.
    Encode(postcard::Error),
    /// Reading or writing the file failed.
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file's contents were refused.
    Invalid {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: Box<WeightsError>,
    },
}

impl fmt::Display for WeightsFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::LengthMismatch {
                name,
                expected,
                found,
            } => write!(
                f,
                "tensor {name:?}: {found} values for a shape of {expected}"
            ),
            Self::TableLimit { what } => write!(f, "tensor table limit: {what}"),
            Self::TooLarge => f.write_str("container exceeds 4 GiB"),
            Self::NotQuantizable { name } => write!(
                f,
                "tensor {name:?} cannot be quantized (not a matrix, or a weight not finite)"
            ),
            Self::Encode(e) => write!(f, "header encoding failed: {e}"),
            Self::Io { path, source } => write!(f, "{}: {source}", path.display()),
            Self::Invalid { path, source } => write!(f, "{}: {source}", path.display()),
        }
    }
}

impl std::error::Error for WeightsFileError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Encode(e) => Some(e),
            Self::Io { source, .. } => Some(source),
            Self::Invalid { source, .. } => Some(source.as_ref()),
            _ => None,
        }
    }
}

/// One tensor as it will be stored.
#[derive(Debug, Clone)]
enum Stored {
    F32(Vec<f32>),
    /// One scale per row, then the codes row-major.
    I8PerRow(Vec<f32>, Vec<i8>),
}

/// Collects named tensors and a configuration, then emits one container.
#[derive(Debug, Clone)]
pub struct WeightsWriter<C> {
    config: C,
    tensors: Vec<(String, Vec<usize>, Stored)>,
}

impl<C: Serialize> WeightsWriter<C> {
    /// An empty container for a model described by `config`.
    pub fn new(config: C) -> Self {
        Self {
            config,
            tensors: Vec::new(),
        }
    }

    /// Adds `data` (row-major) as tensor `name` of `shape`.
    pub fn add(
        &mut self,
        name: &str,
        shape: &[usize],
        data: &[f32],
    ) -> Result<&mut Self, WeightsFileError> {
        self.check_new(name, shape, data)?;
        self.tensors
            .push((name.to_owned(), shape.to_vec(), Stored::F32(data.to_vec())));
        Ok(self)
    }

    /// Adds the matrix `data` (`shape` `[rows, cols]`, row-major) as tensor `name`, quantized
    /// to int8 with one scale per row ([`Dtype::I8PerRow`]).
    pub fn add_quantized(
        &mut self,
        name: &str,
        shape: &[usize],
        data: &[f32],
    ) -> Result<&mut Self, WeightsFileError> {
        self.check_new(name, shape, data)?;
        let not_quantizable = || WeightsFileError::NotQuantizable {
            name: name.to_owned(),
        };
        let &[rows, cols] = shape else {
            return Err(not_quantizable());
        };
        let mut codes = vec![0i8; rows * cols];
        let mut scales = Vec::with_capacity(rows);
        if cols > 0 {
            for (row, out) in data.chunks_exact(cols).zip(codes.chunks_exact_mut(cols)) {
                scales.push(quantize_row(row, out).map_err(|_| not_quantizable())?);
            }
        }
        scales.resize(rows, 0.0);
        let stored = Stored::I8PerRow(scales, codes);
        self.tensors.push((name.to_owned(), shape.to_vec(), stored));
        Ok(self)
    }

    /// The checks every new tensor passes: its length, its rank, the table's room, its name.
    fn check_new(&self, name: &str, shape: &[usize], data: &[f32]) -> Result<(), WeightsFileError> {
        let expected: usize = shape.iter().product();
        if expected != data.len() {
            return Err(WeightsFileError::LengthMismatch {
                name: name.to_owned(),
                expected,
                found: data.len(),
            });
        }
        if shape.len() > MAX_RANK {
            return Err(WeightsFileError::TableLimit {
                what: "rank above MAX_RANK",
            });
        }
        if self.tensors.len() == MAX_TENSORS {
            return Err(WeightsFileError::TableLimit {
                what: "more than MAX_TENSORS tensors",
            });
        }
        if self.tensors.iter().any(|(n, _, _)| n == name) {
            return Err(WeightsFileError::TableLimit {
                what: "duplicate tensor name",
            });
        }
        Ok(())
    }

    /// The container's bytes: tensors packed in insertion order.
    pub fn to_bytes(&self) -> Result<Vec<u8>, WeightsFileError> {
        let mut entries = heapless::Vec::<TensorEntry<'_>, MAX_TENSORS>::new();
        let mut data = Vec::new();
        for (name, shape, stored) in &self.tensors {
            let mut dims = heapless::Vec::new();
            for &d in shape {
                let d = u32::try_from(d).map_err(|_| WeightsFileError::TooLarge)?;
                dims.push(d).map_err(|_| WeightsFileError::TableLimit {
                    what: "rank above MAX_RANK",
                })?;
            }
            let offset = u32::try_from(data.len()).map_err(|_| WeightsFileError::TooLarge)?;
            let dtype = match stored {
                Stored::F32(values) => {
                    for v in values {
                        data.extend_from_slice(&v.to_le_bytes());
                    }
                    Dtype::F32
                }
                Stored::I8PerRow(scales, codes) => {
                    for s in scales {
                        data.extend_from_slice(&s.to_le_bytes());
                    }
                    data.extend(codes.iter().map(|&q| q as u8));
                    // The next tensor starts 4-byte aligned.
                    data.resize(data.len().div_ceil(4) * 4, 0);
                    Dtype::I8PerRow
                }
            };
            entries
                .push(TensorEntry {
                    name,
                    shape: dims,
                    offset,
                    dtype,
                })
                .map_err(|_| WeightsFileError::TableLimit {
                    what: "more than MAX_TENSORS tensors",
                })?;
        }
        let header = Header {
            config: &self.config,
            tensors: entries,
        };
        let header = postcard::to_stdvec(&header).map_err(WeightsFileError::Encode)?;
        assemble(&header, &data)
    }

    /// Writes the container to `path`.
    pub fn write_file(&self, path: &Path) -> Result<(), WeightsFileError> {
        let bytes = self.to_bytes()?;
        std::fs::write(path, bytes).map_err(|source| WeightsFileError::Io {
            path: path.to_owned(),
            source,
        })
    }
}

/// Lays out prelude, an already-encoded `header`, padding, `data` and the CRC. Tests use it to
/// build containers with deliberately wrong tables.
pub fn assemble(header: &[u8], data: &[u8]) -> Result<Vec<u8>, WeightsFileError> {
    let header_len = u32::try_from(header.len()).map_err(|_| WeightsFileError::TooLarge)?;
    let start = data_start(header.len());
    let mut bytes = Vec::with_capacity(start + data.len() + CRC_LEN);
    bytes.extend_from_slice(&MAGIC);
    bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    bytes.extend_from_slice(&header_len.to_le_bytes());
    bytes.extend_from_slice(header);
    bytes.resize(start, 0);
    bytes.extend_from_slice(data);
    bytes.extend_from_slice(&[0; CRC_LEN]);
    reseal(&mut bytes);
    Ok(bytes)
}

/// Recomputes the trailing CRC after `bytes` were edited (no-op if too short to hold one).
pub fn reseal(bytes: &mut [u8]) {
    if let Some(body_len) = bytes.len().checked_sub(CRC_LEN) {
        let crc = crc32(&bytes[..body_len]);
        bytes[body_len..].copy_from_slice(&crc.to_le_bytes());
    }
}

/// Container bytes in a buffer aligned for `f32`, so tensors can be read in place.
#[derive(Debug, Clone)]
pub struct AlignedBytes {
    words: Vec<u32>,
    len: usize,
}

impl AlignedBytes {
    /// Copies `bytes` into aligned storage.
    pub fn new(bytes: &[u8]) -> Self {
        let mut words = vec![0u32; bytes.len().div_ceil(4)];
        for (w, chunk) in words.iter_mut().zip(bytes.chunks(4)) {
            let mut word = [0u8; 4];
            word[..chunk.len()].copy_from_slice(chunk);
            *w = u32::from_ne_bytes(word);
        }
        Self {
            words,
            len: bytes.len(),
        }
    }

    /// Reads the file at `path`.
    pub fn read(path: &Path) -> Result<Self, WeightsFileError> {
        let bytes = std::fs::read(path).map_err(|source| WeightsFileError::Io {
            path: path.to_owned(),
            source,
        })?;
        Ok(Self::new(&bytes))
    }

    /// The bytes (4-byte aligned).
    pub fn as_bytes(&self) -> &[u8] {
        let all: &[u8] = words_as_bytes(&self.words);
        &all[..self.len]
    }
}

/// Views `u32`s as bytes: always sound (u8 has alignment 1, any byte is a valid u8).
fn words_as_bytes(words: &[u32]) -> &[u8] {
    // SAFETY: the pointer and length describe exactly the memory of `words`, u8 needs no
    // alignment, and the borrow keeps `words` alive and unmodified.
    unsafe { std::slice::from_raw_parts(words.as_ptr().cast::<u8>(), words.len() * 4) }
}

/// Opens `bytes` (from `path`, named in the error) as a container with configuration `C`.
pub fn open<'a, C: Deserialize<'a>>(
    path: &Path,
    bytes: &'a AlignedBytes,
) -> Result<Weights<'a, C>, WeightsFileError> {
    Weights::open(bytes.as_bytes()).map_err(|e| WeightsFileError::Invalid {
        path: path.to_owned(),
        source: Box::new(e),
    })
}
