//! The weights container: one byte slice, read in place.
//!
//! ```text
//! offset 0       magic  b"PVTW"
//! offset 4       format version, u32 little-endian (FORMAT_VERSION; 1 is read too)
//! offset 8       header length H, u32 little-endian
//! offset 12      header: postcard-encoded `Header { config, tensors: [TensorEntry] }`
//! 12 + H         zero padding up to a multiple of 4: the data section starts here
//! data section   each tensor at its `offset` (bytes, from the section start, a multiple of 4),
//!                tensors never overlap; by its `dtype`:
//!                  F32       f32 little-endian, `4 · Π shape` bytes
//!                  I8PerRow  one f32 scale per row (outermost index), then the int8 codes
//!                            row-major: `4 · shape[0] + Π shape` bytes
//! last 4 bytes   CRC-32 of every byte before it, u32 little-endian
//! ```
//! Version 1 is version 2 without the `dtype` in the table rows (every tensor f32). The model's
//! configuration is any serde type `C`, so this module knows no network.

use serde::{Deserialize, Serialize};

use crate::config::{MAX_NAME_LEN, MAX_RANK, MAX_TENSORS};
use crate::crc32::crc32;
use crate::quant::QuantizedMatrix;
use crate::tensor::{Shape, Tensor};

#[cfg(target_endian = "big")]
compile_error!("the weights container stores little-endian f32 and is read in place");

/// The first four bytes of every container.
pub const MAGIC: [u8; 4] = *b"PVTW";
/// The format version this build writes (and the newest it reads).
pub const FORMAT_VERSION: u32 = 2;
/// The oldest format version this build reads: every tensor f32, no `dtype` in the table.
pub const OLDEST_FORMAT_VERSION: u32 = 1;
/// Bytes before the header: magic, version, header length.
pub const PRELUDE_LEN: usize = 12;
/// Bytes of the trailing CRC.
pub const CRC_LEN: usize = 4;

/// A tensor name as kept in an error (truncated to [`MAX_NAME_LEN`] bytes).
pub type TensorName = heapless::String<MAX_NAME_LEN>;

/// The postcard-encoded header.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(bound(deserialize = "C: Deserialize<'de>, 'de: 'a"))]
pub struct Header<'a, C> {
    /// The model's configuration (every dimension).
    pub config: C,
    /// The tensor table.
    #[serde(borrow)]
    pub tensors: heapless::Vec<TensorEntry<'a>, MAX_TENSORS>,
}

/// How a tensor's elements are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Dtype {
    /// `f32` little-endian, 4 bytes an element.
    F32,
    /// Int8 codes with one `f32` scale per row (see [`crate::quant`]): the scales of the
    /// `shape[0]` rows first, then the codes row-major, one byte each.
    I8PerRow,
}

impl Dtype {
    /// Bytes of the scales a tensor of `dims` stores before its elements: one f32 per row (the
    /// outermost index; a scalar is one row) for int8, none for f32. `None` on overflow.
    pub fn scales_len(self, dims: &[u32]) -> Option<usize> {
        match self {
            Self::F32 => Some(0),
            Self::I8PerRow => dims.first().map_or(1, |&r| r as usize).checked_mul(4),
        }
    }

    /// Bytes a tensor of `dims` takes in the data section (scales included). `None` on overflow.
    pub fn stored_len(self, dims: &[u32]) -> Option<usize> {
        let elements = dims
            .iter()
            .try_fold(1usize, |n, &d| n.checked_mul(d as usize))?;
        let element_len = match self {
            Self::F32 => 4,
            Self::I8PerRow => 1,
        };
        elements
            .checked_mul(element_len)?
            .checked_add(self.scales_len(dims)?)
    }
}

/// One row of the tensor table.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TensorEntry<'a> {
    /// Unique name, e.g. `"spvt.0.sa.query.weight"`.
    pub name: &'a str,
    /// Dimensions, outermost first.
    pub shape: heapless::Vec<u32, MAX_RANK>,
    /// Byte offset from the start of the data section.
    pub offset: u32,
    /// How the elements are stored.
    pub dtype: Dtype,
}

/// A table row of format version 1: every tensor f32.
#[derive(Deserialize)]
struct TensorEntryV1<'a> {
    name: &'a str,
    shape: heapless::Vec<u32, MAX_RANK>,
    offset: u32,
}

impl TensorEntry<'_> {
    /// The shape as a [`Shape`].
    pub fn shape(&self) -> Shape {
        let mut dims = [0usize; MAX_RANK];
        for (d, &s) in dims.iter_mut().zip(&self.shape) {
            *d = s as usize;
        }
        // The rank is bounded by the Vec's capacity, so this cannot fail; fall back to empty.
        Shape::new(&dims[..self.shape.len()]).unwrap_or(Shape::of([0]))
    }

    /// Byte range in the data section, or `None` if it overflows.
    fn byte_range(&self) -> Option<core::ops::Range<usize>> {
        let len = self.dtype.stored_len(&self.shape)?;
        let start = self.offset as usize;
        Some(start..start.checked_add(len)?)
    }
}

/// Why a container was refused.
#[derive(Debug, Clone, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum WeightsError {
    /// The bytes end before the prelude, the header or the CRC.
    Truncated {
        /// Bytes needed.
        needed: usize,
        /// Bytes present.
        found: usize,
    },
    /// The first four bytes are not [`MAGIC`].
    BadMagic {
        /// What was there instead.
        found: [u8; 4],
    },
    /// A format version this build does not read.
    UnsupportedVersion {
        /// The version in the file.
        found: u32,
    },
    /// The CRC does not match the contents.
    BadCrc {
        /// CRC stored in the file.
        stored: u32,
        /// CRC of the bytes.
        computed: u32,
    },
    /// The header does not decode (or has trailing bytes, or more than [`MAX_TENSORS`] tensors
    /// or a rank above [`MAX_RANK`]).
    BadHeader,
    /// Two table rows share a name.
    DuplicateTensor {
        /// Index of the second row.
        index: usize,
    },
    /// A tensor's offset is not a multiple of 4.
    MisalignedTensor {
        /// Table index.
        index: usize,
        /// Its offset.
        offset: u32,
    },
    /// A tensor reaches past the data section.
    TensorOutOfBounds {
        /// Table index.
        index: usize,
    },
    /// Two tensors share bytes.
    OverlappingTensors {
        /// Table index of one.
        first: usize,
        /// Table index of the other.
        second: usize,
    },
    /// The model needs a tensor the file lacks.
    MissingTensor {
        /// Its name.
        name: TensorName,
    },
    /// The file holds a tensor the model does not use.
    UnexpectedTensor {
        /// Table index.
        index: usize,
    },
    /// A tensor's shape is not the one the model expects (which the caller passed).
    ShapeMismatch {
        /// Its name.
        name: TensorName,
        /// The file's shape.
        found: Shape,
    },
    /// A tensor is stored as another [`Dtype`] than the reader asked for (e.g. int8 where the
    /// layer only takes f32).
    WrongDtype {
        /// Its name.
        name: TensorName,
        /// How the file stores it.
        found: Dtype,
    },
    /// An int8 tensor is not a matrix, or one of its scales is negative or not finite.
    BadQuantization {
        /// Its name.
        name: TensorName,
    },
    /// The byte slice is not 4-byte aligned in memory, so it cannot be viewed as `f32` in
    /// place: use [`Weights::copy_tensor`] (or align the bytes, e.g. `#[repr(align(4))]`).
    MisalignedBuffer,
    /// A copy target is too short.
    BufferTooSmall {
        /// Floats needed.
        needed: usize,
        /// Floats given.
        found: usize,
    },
}

impl core::fmt::Display for WeightsError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Truncated { needed, found } => {
                write!(f, "truncated: {needed} bytes needed, {found} present")
            }
            Self::BadMagic { found } => write!(f, "bad magic {found:02x?}, expected \"PVTW\""),
            Self::UnsupportedVersion { found } => write!(
                f,
                "format version {found} unsupported (this build reads \
                 {OLDEST_FORMAT_VERSION} to {FORMAT_VERSION})"
            ),
            Self::BadCrc { stored, computed } => write!(
                f,
                "CRC mismatch: stored {stored:#010x}, computed {computed:#010x}"
            ),
            Self::BadHeader => f.write_str("header does not decode"),
            Self::DuplicateTensor { index } => write!(f, "tensor #{index} repeats a name"),
            Self::MisalignedTensor { index, offset } => {
                write!(
                    f,
                    "tensor #{index} at offset {offset} is not 4-byte aligned"
                )
            }
            Self::TensorOutOfBounds { index } => {
                write!(f, "tensor #{index} reaches past the data section")
            }
            Self::OverlappingTensors { first, second } => {
                write!(f, "tensors #{first} and #{second} overlap")
            }
            Self::MissingTensor { name } => write!(f, "tensor {name:?} missing"),
            Self::UnexpectedTensor { index } => {
                write!(f, "tensor #{index} is not used by the model")
            }
            Self::ShapeMismatch { name, found } => write!(
                f,
                "tensor {name:?} has shape {:?}, not the model's",
                found.dims()
            ),
            Self::WrongDtype { name, found } => {
                write!(
                    f,
                    "tensor {name:?} is stored as {found:?}, which this layer cannot use"
                )
            }
            Self::BadQuantization { name } => write!(
                f,
                "int8 tensor {name:?} is not a matrix or has a negative or non-finite scale"
            ),
            Self::MisalignedBuffer => f.write_str("weights bytes are not 4-byte aligned in memory"),
            Self::BufferTooSmall { needed, found } => {
                write!(f, "copy buffer holds {found} floats, {needed} needed")
            }
        }
    }
}

impl core::error::Error for WeightsError {}

/// Copies as much of `name` as fits, on a character boundary.
fn truncated_name(name: &str) -> TensorName {
    let mut out = TensorName::new();
    for ch in name.chars() {
        if out.push(ch).is_err() {
            break;
        }
    }
    out
}

fn read_u32(bytes: &[u8], at: usize) -> u32 {
    let mut word = [0u8; 4];
    word.copy_from_slice(&bytes[at..at + 4]);
    u32::from_le_bytes(word)
}

/// `bytes` viewed as little-endian f32 in place, if they are 4-byte aligned in memory.
fn floats_in_place(bytes: &[u8]) -> Result<&[f32], WeightsError> {
    if bytes.as_ptr().align_offset(core::mem::align_of::<f32>()) != 0 {
        return Err(WeightsError::MisalignedBuffer);
    }
    // SAFETY: the pointer is aligned for f32 (checked above), `bytes` spans at least
    // `bytes.len() / 4` floats inside one live borrow, every bit pattern is a valid f32, and
    // the bytes are little-endian like the target (compile_error above).
    Ok(unsafe { core::slice::from_raw_parts(bytes.as_ptr().cast::<f32>(), bytes.len() / 4) })
}

/// Where the data section starts after a header of `header_len` bytes.
pub const fn data_start(header_len: usize) -> usize {
    (PRELUDE_LEN + header_len).div_ceil(4) * 4
}

/// An opened, validated container. Tensors are borrowed from the original bytes.
#[derive(Debug)]
pub struct Weights<'a, C> {
    config: C,
    tensors: heapless::Vec<TensorEntry<'a>, MAX_TENSORS>,
    data: &'a [u8],
}

impl<'a, C: Deserialize<'a>> Weights<'a, C> {
    /// Checks the magic, version, lengths, CRC, header and tensor table.
    pub fn open(bytes: &'a [u8]) -> Result<Self, WeightsError> {
        let mut slot = None;
        Self::open_into(bytes, &mut slot)?;
        slot.ok_or(WeightsError::BadHeader)
    }

    /// [`Self::open`], built in `slot` (left `None` on error): a `static` slot keeps the
    /// ~12 KiB tensor table off a small stack. The table's rows are decoded one at a time
    /// straight into the slot, so no copy of it passes through the stack either.
    pub fn open_into<'s>(
        bytes: &'a [u8],
        slot: &'s mut Option<Self>,
    ) -> Result<&'s Self, WeightsError> {
        *slot = None;
        let truncated = |needed: usize| WeightsError::Truncated {
            needed,
            found: bytes.len(),
        };
        if bytes.len() < PRELUDE_LEN {
            return Err(truncated(PRELUDE_LEN + CRC_LEN));
        }
        let mut magic = [0u8; 4];
        magic.copy_from_slice(&bytes[..4]);
        if magic != MAGIC {
            return Err(WeightsError::BadMagic { found: magic });
        }
        let version = read_u32(bytes, 4);
        if !(OLDEST_FORMAT_VERSION..=FORMAT_VERSION).contains(&version) {
            return Err(WeightsError::UnsupportedVersion { found: version });
        }
        let header_len = read_u32(bytes, 8) as usize;
        let start = PRELUDE_LEN
            .checked_add(header_len)
            .map(|end| end.div_ceil(4) * 4)
            .ok_or(truncated(usize::MAX))?;
        let body_len = bytes.len().checked_sub(CRC_LEN).filter(|&b| b >= start);
        let Some(body_len) = body_len else {
            return Err(truncated(start.saturating_add(CRC_LEN)));
        };
        let (body, crc) = bytes.split_at(body_len);
        let stored = read_u32(crc, 0);
        let computed = crc32(body);
        if stored != computed {
            return Err(WeightsError::BadCrc { stored, computed });
        }
        let header_bytes = &body[PRELUDE_LEN..PRELUDE_LEN + header_len];
        // The header is `Header { config, tensors }` in postcard: the config, then the
        // table as a varint row count followed by the rows.
        let bad = |_| WeightsError::BadHeader;
        let (config, rest) = postcard::take_from_bytes::<C>(header_bytes).map_err(bad)?;
        let (rows, mut rest) = postcard::take_from_bytes::<usize>(rest).map_err(bad)?;
        if rows > MAX_TENSORS {
            return Err(WeightsError::BadHeader);
        }
        let data = &body[start..];
        let weights = slot.insert(Self {
            config,
            tensors: heapless::Vec::new(),
            data,
        });
        for _ in 0..rows {
            let decoded = if version == OLDEST_FORMAT_VERSION {
                postcard::take_from_bytes::<TensorEntryV1<'a>>(rest).map(|(row, after)| {
                    let entry = TensorEntry {
                        name: row.name,
                        shape: row.shape,
                        offset: row.offset,
                        dtype: Dtype::F32,
                    };
                    (entry, after)
                })
            } else {
                postcard::take_from_bytes::<TensorEntry<'a>>(rest)
            };
            let Ok((entry, after)) = decoded else {
                *slot = None;
                return Err(WeightsError::BadHeader);
            };
            // Cannot overflow: rows ≤ MAX_TENSORS was checked above.
            let _ = weights.tensors.push(entry);
            rest = after;
        }
        if !rest.is_empty() {
            *slot = None;
            return Err(WeightsError::BadHeader);
        }
        if let Err(e) = check_table(&weights.tensors, data.len()) {
            *slot = None;
            return Err(e);
        }
        slot.as_ref().ok_or(WeightsError::BadHeader)
    }
}

/// Alignment, bounds, uniqueness and overlap of every table row.
fn check_table(tensors: &[TensorEntry<'_>], data_len: usize) -> Result<(), WeightsError> {
    for (index, entry) in tensors.iter().enumerate() {
        if entry.offset % 4 != 0 {
            return Err(WeightsError::MisalignedTensor {
                index,
                offset: entry.offset,
            });
        }
        match entry.byte_range() {
            Some(range) if range.end <= data_len => {}
            _ => return Err(WeightsError::TensorOutOfBounds { index }),
        }
    }
    // Quadratic, but over at most MAX_TENSORS rows and only once at start-up.
    for (second, b) in tensors.iter().enumerate() {
        for (first, a) in tensors[..second].iter().enumerate() {
            if a.name == b.name {
                return Err(WeightsError::DuplicateTensor { index: second });
            }
            let (ra, rb) = (a.byte_range(), b.byte_range());
            if let (Some(ra), Some(rb)) = (ra, rb) {
                let empty = ra.is_empty() || rb.is_empty();
                if !empty && ra.start < rb.end && rb.start < ra.end {
                    return Err(WeightsError::OverlappingTensors { first, second });
                }
            }
        }
    }
    Ok(())
}

impl<'a, C> Weights<'a, C> {
    /// The model configuration from the header.
    pub fn config(&self) -> &C {
        &self.config
    }

    /// The tensor table, in file order.
    pub fn entries(&self) -> &[TensorEntry<'a>] {
        &self.tensors
    }

    /// Checks the file holds exactly the `expected` tensors with these shapes.
    pub fn check(&self, expected: &[(&str, Shape)]) -> Result<(), WeightsError> {
        for (name, shape) in expected {
            self.entry(name, shape)?;
        }
        for (index, entry) in self.tensors.iter().enumerate() {
            if !expected.iter().any(|(name, _)| *name == entry.name) {
                return Err(WeightsError::UnexpectedTensor { index });
            }
        }
        Ok(())
    }

    /// The table index and row of `name`, after checking its shape.
    fn entry(&self, name: &str, shape: &Shape) -> Result<(usize, &TensorEntry<'a>), WeightsError> {
        let (index, entry) = self
            .tensors
            .iter()
            .enumerate()
            .find(|(_, e)| e.name == name)
            .ok_or_else(|| WeightsError::MissingTensor {
                name: truncated_name(name),
            })?;
        let found = entry.shape();
        if found.dims() != shape.dims() {
            return Err(WeightsError::ShapeMismatch {
                name: truncated_name(name),
                found,
            });
        }
        Ok((index, entry))
    }

    fn bytes_of(&self, entry: &TensorEntry<'a>) -> &'a [u8] {
        // `open` checked every range against the data section.
        let range = entry.byte_range().unwrap_or(0..0);
        self.data.get(range).unwrap_or(&[])
    }

    /// How `name` is stored, after checking its shape.
    pub fn dtype(&self, name: &str, shape: Shape) -> Result<Dtype, WeightsError> {
        Ok(self.entry(name, &shape)?.1.dtype)
    }

    /// The f32 tensor `name`, read in place, after checking its shape and [`Dtype`]. Fails with
    /// [`WeightsError::MisalignedBuffer`] if the bytes are not 4-byte aligned in memory.
    pub fn tensor(&self, name: &str, shape: Shape) -> Result<Tensor<'a>, WeightsError> {
        let (index, entry) = self.typed_entry(name, &shape, Dtype::F32)?;
        let floats = floats_in_place(self.bytes_of(entry))?;
        Tensor::new(floats, shape).map_err(|_| WeightsError::TensorOutOfBounds { index })
    }

    /// The int8 matrix `name` ([`Dtype::I8PerRow`], `shape` `[rows, cols]`), read in place,
    /// after checking its shape, its dtype and its scales. Fails with
    /// [`WeightsError::MisalignedBuffer`] if the bytes are not 4-byte aligned in memory.
    pub fn quantized(&self, name: &str, shape: Shape) -> Result<QuantizedMatrix<'a>, WeightsError> {
        let (_, entry) = self.typed_entry(name, &shape, Dtype::I8PerRow)?;
        let bad = || WeightsError::BadQuantization {
            name: truncated_name(name),
        };
        let scales_len = entry.dtype.scales_len(&entry.shape).ok_or_else(bad)?;
        let (scales, codes) = self
            .bytes_of(entry)
            .split_at_checked(scales_len)
            .ok_or_else(bad)?;
        let scales = floats_in_place(scales)?;
        // SAFETY: i8 and u8 have the same size and alignment and every bit pattern is a valid
        // i8; the slice stays inside the same live borrow of lifetime 'a.
        let codes: &'a [i8] =
            unsafe { core::slice::from_raw_parts(codes.as_ptr().cast::<i8>(), codes.len()) };
        QuantizedMatrix::new(codes, scales, shape).map_err(|_| bad())
    }

    /// [`Self::entry`], failing unless the tensor is stored as `dtype`.
    fn typed_entry(
        &self,
        name: &str,
        shape: &Shape,
        dtype: Dtype,
    ) -> Result<(usize, &TensorEntry<'a>), WeightsError> {
        let (index, entry) = self.entry(name, shape)?;
        if entry.dtype != dtype {
            return Err(WeightsError::WrongDtype {
                name: truncated_name(name),
                found: entry.dtype,
            });
        }
        Ok((index, entry))
    }

    /// The tensor `name` as f32 values copied into the front of `buf`: for bytes that are not
    /// aligned, and for int8 tensors, which come out dequantized (exactly the values the
    /// kernels compute with).
    pub fn copy_tensor<'b>(
        &self,
        name: &str,
        shape: Shape,
        buf: &'b mut [f32],
    ) -> Result<Tensor<'b>, WeightsError> {
        let (index, entry) = self.entry(name, &shape)?;
        let bytes = self.bytes_of(entry);
        let needed = shape.checked_len().unwrap_or(usize::MAX);
        let found = buf.len();
        let Some(target) = buf.get_mut(..needed) else {
            return Err(WeightsError::BufferTooSmall { needed, found });
        };
        let word = |w: &[u8]| f32::from_le_bytes([w[0], w[1], w[2], w[3]]);
        match entry.dtype {
            Dtype::F32 => {
                for (v, w) in target.iter_mut().zip(bytes.chunks_exact(4)) {
                    *v = word(w);
                }
            }
            Dtype::I8PerRow => {
                let out_of_bounds = || WeightsError::TensorOutOfBounds { index };
                let scales_len = entry
                    .dtype
                    .scales_len(&entry.shape)
                    .ok_or_else(out_of_bounds)?;
                let split = bytes.split_at_checked(scales_len);
                let (scales, codes) = split.ok_or_else(out_of_bounds)?;
                let cols = needed.checked_div(scales_len / 4).unwrap_or(0).max(1);
                let rows = target.chunks_exact_mut(cols).zip(codes.chunks(cols));
                for ((row, codes), scale) in rows.zip(scales.chunks_exact(4)) {
                    for (v, &q) in row.iter_mut().zip(codes) {
                        *v = crate::quant::dequantize(q as i8, word(scale));
                    }
                }
            }
        }
        Tensor::new(target, shape).map_err(|_| WeightsError::TensorOutOfBounds { index })
    }
}
