//! Writes a weights container for this model into a caller-owned buffer (no allocation), in the
//! layout `pvtrack_nn::weights` reads. The trainer has its own std writer; this one serves
//! firmware self-tests, benches and tests with generated weights.

use pvtrack_nn::crc32::crc32;
use pvtrack_nn::weights::{
    data_start, Header, TensorEntry, CRC_LEN, FORMAT_VERSION, MAGIC, PRELUDE_LEN,
};

use super::layers::{for_each_tensor, TensorName, MAX_TENSOR_NAME};
use super::{parameter_count, ModelConfig, NetworkError};
use pvtrack_nn::config::{MAX_RANK, MAX_TENSORS};
use pvtrack_nn::Shape;

/// Upper bound of the encoded header: the config and, per tensor, a name, a shape and an offset
/// (postcard varints of at most 5 bytes).
const HEADER_CAPACITY: usize = 128 + MAX_TENSORS * (MAX_TENSOR_NAME + 1 + 1 + 5 * MAX_RANK + 5);

/// Bytes that always suffice for [`write_container`].
pub const fn container_len() -> usize {
    PRELUDE_LEN + HEADER_CAPACITY + 4 + 4 * parameter_count() + CRC_LEN
}

/// Writes the container into `out` with `value(name, shape, i)` as element `i` (row-major) of
/// tensor `name`, and answers its length.
pub fn write_container(
    out: &mut [u8],
    mut value: impl FnMut(&str, &Shape, usize) -> f32,
) -> Result<usize, NetworkError> {
    let mut names: heapless::Vec<(TensorName, heapless::Vec<u32, MAX_RANK>), MAX_TENSORS> =
        heapless::Vec::new();
    let mut overflow = false;
    for_each_tensor(|name, shape| {
        let mut dims = heapless::Vec::new();
        for &d in shape.dims() {
            overflow |= dims.push(d as u32).is_err();
        }
        let mut owned = TensorName::new();
        overflow |= owned.push_str(name).is_err();
        overflow |= names.push((owned, dims)).is_err();
    });
    if overflow {
        return Err(NetworkError::UnknownLayer);
    }
    let mut header = Header {
        config: ModelConfig::COMPILED,
        tensors: heapless::Vec::<TensorEntry<'_>, MAX_TENSORS>::new(),
    };
    let mut offset = 0u32;
    for (name, dims) in &names {
        let len: u32 = dims.iter().product();
        let _ = header.tensors.push(TensorEntry {
            name,
            shape: dims.clone(),
            offset,
        });
        offset += 4 * len;
    }
    let data_len = offset as usize;
    let too_small = NetworkError::BufferTooSmall {
        needed: container_len(),
    };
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
    for entry in &header.tensors {
        let shape = entry.shape();
        let len = shape.checked_len().unwrap_or(0);
        let at = start + entry.offset as usize;
        for (i, word) in out[at..at + 4 * len].chunks_exact_mut(4).enumerate() {
            word.copy_from_slice(&value(entry.name, &shape, i).to_le_bytes());
        }
    }
    let crc = crc32(&out[..start + data_len]);
    out[start + data_len..total].copy_from_slice(&crc.to_le_bytes());
    Ok(total)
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
