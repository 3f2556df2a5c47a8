//! Shared by the network and tracker tests: a container of seeded random weights, 4-byte
//! aligned so the tensors are read in place, and the ground of the tracker tests' scenes.
//! (Also built alone as a test crate with no tests.)
#![allow(dead_code)]

use pvtrack_geometry::Point;
use pvtrack_tracker::network::{container_len, random_init, write_container};

/// Bytes that always hold the model's container.
pub const CAPACITY: usize = container_len();

/// 16-byte aligned storage for a container.
#[repr(C, align(16))]
pub struct Aligned(pub [u8; CAPACITY]);

/// A container of `random_init(seed)` weights, boxed, and its length.
pub fn seeded_weights(seed: u64) -> (Box<Aligned>, usize) {
    let mut buf = Box::new(Aligned([0; CAPACITY]));
    let len = write_container(&mut buf.0, random_init(seed)).expect("container fits");
    (buf, len)
}

/// Flat ground 1.75 m below the sensor: a 0.3 m grid over x 2–14 m, y ±3 m.
pub fn flat_ground() -> impl Iterator<Item = Point> {
    (0..40).flat_map(|i| {
        (0..20).map(move |j| Point::new(2.0 + 0.3 * i as f32, -3.0 + 0.3 * j as f32, -1.75, 0.1))
    })
}
