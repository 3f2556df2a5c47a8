//! Hostile input, many times over: random scans mixing a person with NaN, infinite, huge and
//! duplicate points, broken odometry, clocks that jump back, degenerate calibrations, images
//! that come and go. The tracker must never panic and never answer NaN.

#[path = "network_support.rs"]
mod network_support;

use nalgebra::{Matrix3, Matrix3x4};
use network_support::seeded_weights;
use pvtrack_geometry::{Box3, Calib, Point};
use pvtrack_nn::Weights;
use pvtrack_tracker::network::{ModelConfig, Network};
use pvtrack_tracker::pvtrack::{Ablation, PvStorage, PvTracker, PvTrackerConfig};
use pvtrack_tracker::{Frame, ImageView, Odometry, SingleTracker};

struct Rng(u64);
impl Rng {
    fn unit(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
    fn below(&mut self, n: usize) -> usize {
        ((self.unit() * n as f32) as usize).min(n - 1)
    }
    /// A float that is usually ordinary and sometimes hostile.
    fn wild(&mut self, scale: f32) -> f32 {
        match self.below(20) {
            0 => f32::NAN,
            1 => f32::INFINITY,
            2 => f32::NEG_INFINITY,
            3 => 1e30,
            4 => -3e38,
            5 => 0.0,
            _ => (self.unit() - 0.5) * 2.0 * scale,
        }
    }
}

fn calib(rng: &mut Rng) -> Calib {
    let good = Calib {
        p2: Matrix3x4::new(
            200.0, 0.0, 160.0, 0.0, 0.0, 200.0, 120.0, 0.0, 0.0, 0.0, 1.0, 0.0,
        ),
        r0_rect: Matrix3::identity(),
        tr_velo_to_cam: Matrix3x4::new(
            0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0,
        ),
    };
    match rng.below(4) {
        0 => Calib {
            p2: Matrix3x4::from_fn(|_, _| rng.wild(500.0)),
            ..good
        },
        1 => Calib {
            tr_velo_to_cam: Matrix3x4::zeros(),
            ..good
        },
        _ => good,
    }
}

fn scan(rng: &mut Rng, x: f32, y: f32) -> Vec<Point> {
    let n = [0, 1, 3, 200, 2000, 6000][rng.below(6)];
    (0..n)
        .map(|i| match rng.below(10) {
            0 => Point::new(rng.wild(50.0), rng.wild(50.0), rng.wild(5.0), rng.wild(1.0)),
            1 => Point::new(x, y, -1.0, 0.5), // many copies of one point
            2..=5 => {
                let a = i as f32 * 0.7;
                let z = -1.7 + 1.6 * rng.unit();
                Point::new(x + 0.2 * a.cos(), y + 0.15 * a.sin(), z, 0.3)
            }
            _ => Point::new(
                x + 8.0 * (rng.unit() - 0.5),
                y + 8.0 * (rng.unit() - 0.5),
                -1.75 + 0.1 * rng.unit(),
                0.1,
            ),
        })
        .collect()
}

#[test]
fn hostile_scans_never_panic_or_give_nan() {
    let (buf, len) = seeded_weights(41);
    let weights = Weights::<ModelConfig>::open(&buf.0[..len]).unwrap();
    let rgb = vec![90u8; 320 * 240 * 3];
    let mut rng = Rng(0x5EED_1234_ABCD_0001);
    let configs = [
        PvTrackerConfig::DEFAULT,
        PvTrackerConfig {
            ablation: Ablation {
                anti_shake: false,
                priors: false,
                ..Ablation::NONE
            },
            ..PvTrackerConfig::DEFAULT
        },
    ];
    for config in configs {
        let network = Network::load(&weights).unwrap();
        let mut storage = Box::new(PvStorage::new());
        let mut tracker = PvTracker::new(network, &mut storage, config);
        let start = Box3::new([5.0, 0.0, -0.9], 0.5, 0.6, 1.7, 0.3);
        let first = scan(&mut rng, 5.0, 0.0);
        let cal = calib(&mut rng);
        let init = Frame {
            points: &first,
            image: Some(ImageView::new(320, 240, &rgb).unwrap()),
            calib: Some(&cal),
            timestamp_us: 0,
        };
        tracker.init(&init, start).unwrap();
        let mut time = 0u64;
        for k in 0..120 {
            let (x, y) = (5.0 + 0.05 * k as f32, 0.03 * k as f32);
            let points = scan(&mut rng, x, y);
            let cal = calib(&mut rng);
            time = match rng.below(5) {
                0 => time.saturating_sub(300_000),
                1 => time + 5_000_000,
                _ => time + 100_000,
            };
            let with_camera = rng.below(3) != 0;
            let frame = Frame {
                points: &points,
                image: with_camera.then(|| ImageView::new(320, 240, &rgb).unwrap()),
                calib: (rng.below(4) != 0).then_some(&cal),
                timestamp_us: time,
            };
            let odometry = Odometry {
                vx: rng.wild(2.0),
                vy: rng.wild(1.0),
                yaw_rate: rng.wild(1.0),
                roll: rng.wild(0.3),
                pitch: rng.wild(0.3),
            };
            let out = tracker.update(&frame, (rng.below(3) != 0).then_some(&odometry));
            let b = out.bbox;
            let fields = [b.center[0], b.center[1], b.center[2], b.w, b.l, b.h, b.yaw];
            assert!(fields.iter().all(|v| v.is_finite()), "scan {k}: {out:?}");
            assert!((0.0..=1.0).contains(&out.confidence), "scan {k}: {out:?}");
            assert!(b.w > 0.0 && b.l > 0.0 && b.h > 0.0);
        }
    }
}
