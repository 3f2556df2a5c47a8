//! Opens arbitrary bytes as a weights container: never a panic, and whatever opens must give
//! back every tensor it lists (in place or copied) without reading out of bounds.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pvtrack_nn::{Shape, Weights};

/// A small config, so random headers decode often enough to reach the table checks.
#[derive(serde::Deserialize)]
struct FuzzConfig {
    _channels: u32,
    _heads: u8,
}

fuzz_target!(|data: &[u8]| {
    let Ok(weights) = Weights::<FuzzConfig>::open(data) else {
        return;
    };
    let mut buf = [0.0f32; 256];
    for entry in weights.entries() {
        let shape: Shape = entry.shape();
        let _ = weights.tensor(entry.name, shape);
        let _ = weights.copy_tensor(entry.name, shape, &mut buf);
    }
    let _ = weights.check(&[("a", Shape::of([2]))]);
});
