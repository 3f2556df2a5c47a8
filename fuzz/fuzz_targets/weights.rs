//! Opens arbitrary bytes as a weights container: never a panic, and whatever opens must give
//! back every tensor it lists (in place, f32 or int8, or copied) without reading out of bounds.
//! Each input is tried twice: as it is, and with a correct CRC patched in, so mutations reach
//! the header and table checks behind the CRC.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pvtrack_nn::crc32::crc32;
use pvtrack_nn::weights::CRC_LEN;
use pvtrack_nn::{Shape, Weights};

/// A small config, so random headers decode often enough to reach the table checks.
#[derive(serde::Deserialize)]
struct FuzzConfig {
    _channels: u32,
    _heads: u8,
}

fn exercise(bytes: &[u8]) {
    let Ok(weights) = Weights::<FuzzConfig>::open(bytes) else {
        return;
    };
    let mut buf = [0.0f32; 256];
    for entry in weights.entries() {
        let shape: Shape = entry.shape();
        if let Ok(t) = weights.tensor(entry.name, shape) {
            assert_eq!(t.data().len(), shape.checked_len().unwrap_or(0));
        }
        if let Ok(m) = weights.quantized(entry.name, shape) {
            assert_eq!(m.values().len(), shape.checked_len().unwrap_or(0));
            assert_eq!(m.scales().len(), shape.dims()[0]);
        }
        let _ = weights.copy_tensor(entry.name, shape, &mut buf);
    }
    let _ = weights.check(&[("a", Shape::of([2]))]);
}

fuzz_target!(|data: &[u8]| {
    exercise(data);
    if data.len() >= CRC_LEN {
        // Copied into u32 storage so the in-place (aligned) path runs too.
        let mut words = vec![0u32; data.len().div_ceil(4)];
        let bytes: &mut [u8] = words_as_bytes_mut(&mut words, data.len());
        bytes.copy_from_slice(data);
        let body = bytes.len() - CRC_LEN;
        let crc = crc32(&bytes[..body]);
        bytes[body..].copy_from_slice(&crc.to_le_bytes());
        exercise(bytes);
    }
});

/// The first `len` bytes of `words`, writable.
fn words_as_bytes_mut(words: &mut [u32], len: usize) -> &mut [u8] {
    // SAFETY: `len <= words.len() * 4`, u8 has alignment 1 and every byte value is valid for
    // both u8 and (as part of) u32; the borrow is exclusive for the returned lifetime.
    unsafe { std::slice::from_raw_parts_mut(words.as_mut_ptr().cast::<u8>(), len) }
}
