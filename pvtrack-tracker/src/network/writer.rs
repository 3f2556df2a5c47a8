//! Writes a weights container for this model into a caller-owned buffer (no allocation), in the
//! layout `pvtrack_nn::weights` reads: the trainer's export, `pvtrack quantize`, and generated
//! weights for firmware self-tests, benches and tests. (pvtrack-train's `WeightsWriter` writes
//! containers of arbitrary tensors, for the format's own tests.)

use pvtrack_nn::crc32::crc32;
use pvtrack_nn::weights::{
    data_start, Dtype, Header, TensorEntry, CRC_LEN, FORMAT_VERSION, MAGIC, PRELUDE_LEN,
};

use super::layers::{for_each_tensor_with_role, TensorName, TensorRole, MAX_TENSOR_NAME};
use super::{parameter_count, ModelConfig, NetworkError};
use pvtrack_nn::config::{MAX_RANK, MAX_TENSORS};
use pvtrack_nn::quant::quantize_row;
use pvtrack_nn::{Shape, Weights};

/// The widest linear layer input: a row quantized at once fits a stack buffer this long.
const MAX_LINEAR_INPUT: usize = 128;
const _: () = assert!(
    super::layers::widest_linear_input() <= MAX_LINEAR_INPUT,
    "a linear layer's input row must fit MAX_LINEAR_INPUT"
);

/// Upper bound of the encoded header: the config and, per tensor, a name, a shape, an offset
/// (postcard varints of at most 5 bytes) and a dtype (one byte).
const HEADER_CAPACITY: usize = 128 + MAX_TENSORS * (MAX_TENSOR_NAME + 1 + 1 + 5 * MAX_RANK + 5 + 1);

/// Bytes that always suffice for [`write_container`].
pub const fn container_len() -> usize {
    PRELUDE_LEN + HEADER_CAPACITY + 4 + 4 * parameter_count() + CRC_LEN
}

/// Writes the f32 container into `out` with `value(name, shape, i)` as element `i` (row-major)
/// of tensor `name`, and answers its length.
pub fn write_container(
    out: &mut [u8],
    value: impl FnMut(&str, &Shape, usize) -> f32,
) -> Result<usize, NetworkError> {
    write_container_as(out, |_| false, value)
}

/// [`write_container`] with the weights of the linear layers ([`TensorRole::LinearWeight`])
/// named by `int8` stored as int8, a scale per output channel (quantized row by row with
/// `pvtrack_nn::quant::quantize_row`); every other tensor stays f32. Fails with
/// [`NetworkError::NotQuantizable`] on a weight to quantize that is not finite.
pub fn write_container_as(
    out: &mut [u8],
    int8: impl Fn(&str) -> bool,
    mut value: impl FnMut(&str, &Shape, usize) -> f32,
) -> Result<usize, NetworkError> {
    type Row = (TensorName, heapless::Vec<u32, MAX_RANK>, Dtype);
    let mut names: heapless::Vec<Row, MAX_TENSORS> = heapless::Vec::new();
    let mut overflow = false;
    for_each_tensor_with_role(|name, shape, role| {
        let mut dims = heapless::Vec::new();
        for &d in shape.dims() {
            overflow |= dims.push(d as u32).is_err();
        }
        let mut owned = TensorName::new();
        overflow |= owned.push_str(name).is_err();
        let dtype = match role {
            TensorRole::LinearWeight if int8(name) => Dtype::I8PerRow,
            _ => Dtype::F32,
        };
        overflow |= names.push((owned, dims, dtype)).is_err();
    });
    if overflow {
        return Err(NetworkError::UnknownLayer);
    }
    let mut header = Header {
        config: ModelConfig::COMPILED,
        tensors: heapless::Vec::<TensorEntry<'_>, MAX_TENSORS>::new(),
    };
    let too_small = NetworkError::BufferTooSmall {
        needed: container_len(),
    };
    let mut offset = 0usize;
    for (name, dims, dtype) in &names {
        let _ = header.tensors.push(TensorEntry {
            name,
            shape: dims.clone(),
            offset: u32::try_from(offset).map_err(|_| too_small.clone())?,
            dtype: *dtype,
        });
        // Padded so the next tensor is 4-byte aligned (int8 codes may end anywhere).
        let stored = dtype.stored_len(dims).ok_or(too_small.clone())?;
        offset = offset.saturating_add(stored.div_ceil(4) * 4);
    }
    let data_len = offset;
    let header_len = {
        let slot = out.get_mut(PRELUDE_LEN..).ok_or(too_small.clone())?;
        postcard::to_slice(&header, slot)
            .map_err(|_| too_small.clone())?
            .len()
    };
    let start = data_start(header_len);
    let total = start + data_len + CRC_LEN;
    if out.len() < total {
        return Err(too_small);
    }
    out[..4].copy_from_slice(&MAGIC);
    out[4..8].copy_from_slice(&FORMAT_VERSION.to_le_bytes());
    out[8..12].copy_from_slice(&(header_len as u32).to_le_bytes());
    out[PRELUDE_LEN + header_len..start].fill(0);
    // Padding after int8 tensors stays zero.
    out[start..start + data_len].fill(0);
    for entry in &header.tensors {
        let shape = entry.shape();
        let len = shape.checked_len().unwrap_or(0);
        let at = start + entry.offset as usize;
        match entry.dtype {
            Dtype::F32 => {
                for (i, word) in out[at..at + 4 * len].chunks_exact_mut(4).enumerate() {
                    word.copy_from_slice(&value(entry.name, &shape, i).to_le_bytes());
                }
            }
            Dtype::I8PerRow => {
                let scales_len = entry.dtype.scales_len(&entry.shape).unwrap_or(0);
                let (scales, codes) = out[at..].split_at_mut(scales_len);
                write_quantized(entry.name, &shape, &mut value, scales, &mut codes[..len])?;
            }
        }
    }
    let crc = crc32(&out[..start + data_len]);
    out[start + data_len..total].copy_from_slice(&crc.to_le_bytes());
    Ok(total)
}

/// Name prefixes of the linear layers a quantized model keeps f32 (`pvtrack quantize`'s
/// default): the HPN, 5 % of the weights, the layers whose quantization costs the most
/// (measured: `docs/results-log.md`, section 20).
pub const KEEP_F32: &[&str] = &["hpn."];

/// The largest tensor of the model, in floats: what [`quantize_container`]'s scratch must hold.
pub const fn largest_tensor() -> usize {
    let mut largest = 0;
    let mut i = 0;
    while i < super::layers::LAYERS.len() {
        let len = super::layers::largest_tensor_of(super::layers::LAYERS[i].1);
        if len > largest {
            largest = len;
        }
        i += 1;
    }
    largest
}

/// Rewrites the container `weights` into `out` with every linear layer's weights int8 except
/// those `keep_f32` names (already int8 ones are read dequantized, so quantizing twice moves no
/// weight). `scratch` holds one tensor at a time: [`largest_tensor`] floats.
pub fn quantize_container(
    weights: &Weights<'_, ModelConfig>,
    keep_f32: impl Fn(&str) -> bool,
    scratch: &mut [f32],
    out: &mut [u8],
) -> Result<usize, NetworkError> {
    rewrite_container(weights, |name| !keep_f32(name), |_, _, w| w, scratch, out)
}

/// Rewrites the container `weights` into `out`: element `i` of tensor `name`, of value `w` (int8
/// ones read dequantized), becomes `map(name, i, w)`, and the linear weights `int8` names are
/// stored as int8. `scratch` holds one tensor at a time: [`largest_tensor`] floats.
pub fn rewrite_container(
    weights: &Weights<'_, ModelConfig>,
    int8: impl Fn(&str) -> bool,
    mut map: impl FnMut(&str, usize, f32) -> f32,
    scratch: &mut [f32],
    out: &mut [u8],
) -> Result<usize, NetworkError> {
    let mut current: Option<TensorName> = None;
    let mut failure = None;
    let len = write_container_as(out, int8, |name, shape, i| {
        if current.as_deref() != Some(name) {
            let mut owned = TensorName::new();
            let _ = owned.push_str(name);
            current = Some(owned);
            if let Err(e) = weights.copy_tensor(name, *shape, scratch) {
                failure.get_or_insert(e);
            }
        }
        map(name, i, scratch.get(i).copied().unwrap_or(f32::NAN))
    });
    match failure {
        Some(e) => Err(e.into()),
        None => len,
    }
}

/// Quantizes the `[rows, cols]` tensor `name` row by row: `scales` gets one f32 (little-endian)
/// per row, `codes` the int8 codes row-major.
fn write_quantized(
    name: &str,
    shape: &Shape,
    value: &mut impl FnMut(&str, &Shape, usize) -> f32,
    scales: &mut [u8],
    codes: &mut [u8],
) -> Result<(), NetworkError> {
    let cols = shape.dims().get(1).copied().unwrap_or(0);
    if cols == 0 || cols > MAX_LINEAR_INPUT {
        return Err(NetworkError::NotQuantizable);
    }
    let mut row = [0.0f32; MAX_LINEAR_INPUT];
    let mut row_codes = [0i8; MAX_LINEAR_INPUT];
    let rows = codes.chunks_exact_mut(cols).zip(scales.chunks_exact_mut(4));
    for (r, (codes, scale)) in rows.enumerate() {
        for (c, w) in row[..cols].iter_mut().enumerate() {
            *w = value(name, shape, r * cols + c);
        }
        let s = quantize_row(&row[..cols], &mut row_codes[..cols])
            .map_err(|_| NetworkError::NotQuantizable)?;
        scale.copy_from_slice(&s.to_le_bytes());
        for (byte, &q) in codes.iter_mut().zip(&row_codes[..cols]) {
            *byte = q as u8;
        }
    }
    Ok(())
}

/// A deterministic initialisation as torch's defaults: weights uniform in `±1/√fan_in`, biases
/// in `±0.1`, LayerNorm scale 1 and shift 0, embeddings in `±0.1`; `seed` picks the draw. The
/// value of an element depends only on `(seed, name, i)`.
pub fn random_init(seed: u64) -> impl FnMut(&str, &Shape, usize) -> f32 {
    move |name, shape, i| {
        let dims = shape.dims();
        let fan_in = match dims {
            [_, inp] => *inp,
            [3, 3, inp, _] => 9 * inp,
            [3, 3, _] => 9,
            _ => 0,
        };
        let scale = if name.ends_with(".gamma") {
            return 1.0;
        } else if name.ends_with(".beta") {
            return 0.0;
        } else if name.ends_with(".bias") || fan_in == 0 || dims.len() == 2 && dims[0] == 1 {
            0.1
        } else {
            1.0 / libm::sqrtf(fan_in as f32)
        };
        let mut h = seed ^ 0x9E37_79B9_7F4A_7C15;
        for b in name.bytes() {
            h = (h ^ b as u64).wrapping_mul(0x0100_0000_01B3);
        }
        h ^= (i as u64).wrapping_mul(0xD1B5_4A32_D192_ED03);
        // SplitMix64 finaliser.
        h = (h ^ (h >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        h = (h ^ (h >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        h ^= h >> 31;
        let unit = (h >> 40) as f32 / (1u64 << 24) as f32;
        (2.0 * unit - 1.0) * scale
    }
}
