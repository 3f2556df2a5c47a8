//! Shared by the network and tracker tests: a container of seeded random weights, 4-byte
//! aligned so the tensors are read in place, and the ground and scans of the tracker tests'
//! scenes.
//! (Also built alone as a test crate with no tests.)
#![allow(dead_code)]

use pvtrack_geometry::Point;
use pvtrack_nn::Weights;
use pvtrack_tracker::network::{container_len, random_init, write_container, ModelConfig, Network};
use pvtrack_tracker::pvtrack::{PvStorage, PvTracker, PvTrackerConfig};
use pvtrack_tracker::Frame;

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

/// Runs `run` on a fresh PvTracker over `random_init(seed)` weights with `config` (the tracker
/// borrows its weights and storage, so it lives only inside this call).
pub fn with_tracker<R>(
    seed: u64,
    config: PvTrackerConfig,
    run: impl FnOnce(&mut PvTracker<'_, '_>) -> R,
) -> R {
    let (buf, len) = seeded_weights(seed);
    let weights = Weights::<ModelConfig>::open(&buf.0[..len]).unwrap();
    let mut storage = Box::new(PvStorage::new());
    let mut tracker = PvTracker::new(Network::load(&weights).unwrap(), &mut storage, config);
    run(&mut tracker)
}

/// Scan number `scan` of a 10 Hz LiDAR over `points`, with no camera and no calibration.
pub fn lidar_frame(points: &[Point], scan: u64) -> Frame<'_> {
    Frame {
        points,
        image: None,
        calib: None,
        timestamp_us: scan * 100_000,
    }
}

/// Columns of 40 points from the ground (−1.7) to 0 at `x` (three points 0.1 m apart along x
/// in turn), one per `ys`: a person's body as the tracker tests draw it.
pub fn columns(points: &mut Vec<Point>, x: f32, ys: &[f32]) {
    for &y in ys {
        for i in 0..40 {
            let z = -1.7 + 1.7 * i as f32 / 39.0;
            points.push(Point::new(x + 0.1 * (i % 3) as f32, y, z, 0.4));
        }
    }
}

/// Flat ground 1.75 m below the sensor: a 0.3 m grid over x 2–14 m, y ±3 m.
pub fn flat_ground() -> impl Iterator<Item = Point> {
    (0..40).flat_map(|i| {
        (0..20).map(move |j| Point::new(2.0 + 0.3 * i as f32, -3.0 + 0.3 * j as f32, -1.75, 0.1))
    })
}

/// Height of the LiDAR over the ground in [`vlp16_scan`] (a robot's mast), metres.
pub const MAST: f32 = 0.65;

/// A VLP-16's rings (±15°, 2° apart) from the origin, [`MAST`] over flat ground: hitting a
/// column 0.4 m wide, standing on the ground `range` metres ahead and `top` metres tall, the
/// ground beside it (from 2.43 m, where the lowest ring meets it), and a tree 4 m behind,
/// taller than the rings reach.
pub fn vlp16_scan(range: f32, top: f32) -> Vec<Point> {
    let mut points = Vec::new();
    for ring in 0..16 {
        let tan = libm::tanf((-15.0 + 2.0 * ring as f32).to_radians());
        for step in -10..=10 {
            let y = 0.02 * step as f32;
            let z = range * tan;
            if z + MAST <= top {
                points.push(Point::new(range, y, z, 0.3));
            }
            if tan < 0.0 {
                points.push(Point::new(MAST / -tan, y + 1.0, -MAST, 0.1));
            }
            points.push(Point::new(-4.0, y, 4.0 * tan, 0.2));
        }
    }
    points
}
