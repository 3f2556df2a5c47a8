//! The trackers themselves over arbitrary input: the shipped model (every ablation the bytes
//! pick) and the classical baseline, given a start box, then a few scans whose points,
//! camera image, calibration, clock and odometry all come from the fuzzer. Never a panic,
//! and every answer is a finite box of positive size with a confidence in [0, 1] — whatever
//! `init` said about the start box.
//!
//! `tests/pvtracker_hostile.rs` draws hostile scans at random; this lets coverage steer them.
#![no_main]

use std::path::Path;
use std::sync::OnceLock;

use libfuzzer_sys::arbitrary::{Result, Unstructured};
use libfuzzer_sys::fuzz_target;
use nalgebra::{Matrix3, Matrix3x4};
use pvtrack_geometry::{Box3, Calib, Point};
use pvtrack_std::model::ModelFile;
use pvtrack_tracker::baseline::{BaselineConfig, BaselineTracker};
use pvtrack_tracker::pvtrack::{Ablation, PvStorage, PvTracker, PvTrackerConfig};
use pvtrack_tracker::{Frame, ImageView, Odometry, SingleTracker, TrackOutput};

/// Scans after the start, at most: each costs a network forward.
const MAX_SCANS: usize = 5;
/// Points in one scan, at most.
const MAX_POINTS: usize = 600;
/// Camera side, pixels, at most.
const MAX_SIDE: u16 = 48;

fn model() -> &'static ModelFile {
    static MODEL: OnceLock<ModelFile> = OnceLock::new();
    MODEL.get_or_init(|| {
        let bytes = include_bytes!("../../models/pvtrack.pvw");
        ModelFile::from_bytes(Path::new("models/pvtrack.pvw"), bytes)
    })
}

/// A float that is mostly in `±scale` and sometimes any bit pattern at all.
fn float(u: &mut Unstructured, scale: f32) -> Result<f32> {
    Ok(match u.int_in_range(0u8..=7)? {
        0 => f32::from_bits(u.arbitrary()?),
        _ => f32::from(u.arbitrary::<i16>()?) / f32::from(i16::MAX) * scale,
    })
}

fn start_box(u: &mut Unstructured) -> Result<Box3> {
    let x = 2.0 + float(u, 20.0)?;
    let y = float(u, 10.0)?;
    let z = float(u, 2.0)?;
    let size = |u: &mut Unstructured, typical: f32| Ok(typical + float(u, typical)?);
    let (w, l, h) = (size(u, 0.6)?, size(u, 0.8)?, size(u, 1.7)?);
    Ok(Box3::new([x, y, z], w, l, h, float(u, 4.0)?))
}

/// Points around `near` (a person-sized column and ground), raw floats and repeats.
fn scan(u: &mut Unstructured, near: [f32; 3]) -> Result<Vec<Point>> {
    let n = u.int_in_range(0..=MAX_POINTS)?;
    let mut points = Vec::with_capacity(n);
    for _ in 0..n {
        let p = match u.int_in_range(0u8..=9)? {
            0 => Point::new(
                float(u, 50.0)?,
                float(u, 50.0)?,
                float(u, 5.0)?,
                float(u, 1.0)?,
            ),
            1 => points
                .last()
                .copied()
                .unwrap_or(Point::new(near[0], near[1], near[2], 0.2)),
            _ => Point::new(
                near[0] + float(u, 1.5)?,
                near[1] + float(u, 1.5)?,
                near[2] + float(u, 1.2)?,
                0.3,
            ),
        };
        points.push(p);
    }
    Ok(points)
}

/// A camera looking along the LiDAR's x axis onto a `side`-pixel image; sometimes broken.
fn calib(u: &mut Unstructured, width: u16, height: u16) -> Result<Calib> {
    let f = 4.0 + f32::from(u.arbitrary::<u8>()?);
    let (cx, cy) = (f32::from(width) / 2.0, f32::from(height) / 2.0);
    let good = Calib {
        p2: Matrix3x4::new(f, 0.0, cx, 0.0, 0.0, f, cy, 0.0, 0.0, 0.0, 1.0, 0.0),
        r0_rect: Matrix3::identity(),
        tr_velo_to_cam: Matrix3x4::new(
            0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0,
        ),
    };
    Ok(match u.int_in_range(0u8..=5)? {
        0 => Calib {
            p2: Matrix3x4::from_fn(|_, _| float(u, 500.0).unwrap_or(0.0)),
            ..good
        },
        1 => Calib {
            r0_rect: Matrix3::from_fn(|_, _| float(u, 2.0).unwrap_or(0.0)),
            ..good
        },
        2 => Calib {
            tr_velo_to_cam: Matrix3x4::zeros(),
            ..good
        },
        _ => good,
    })
}

/// What one scan is made of; the frame borrows it.
struct Scan {
    points: Vec<Point>,
    image: Option<(u16, u16, Vec<u8>)>,
    calib: Option<Calib>,
    timestamp_us: u64,
    odometry: Option<Odometry>,
}

impl Scan {
    fn draw(u: &mut Unstructured, near: [f32; 3], timestamp_us: u64) -> Result<Self> {
        let points = scan(u, near)?;
        let image = if u.arbitrary::<bool>()? {
            let width = u.int_in_range(1..=MAX_SIDE)?;
            let height = u.int_in_range(1..=MAX_SIDE)?;
            let fill = u.arbitrary::<u8>()?;
            let mut rgb = vec![fill; usize::from(width) * usize::from(height) * 3];
            let patterned = rgb.len().min(u.len());
            u.fill_buffer(&mut rgb[..patterned])?;
            Some((width, height, rgb))
        } else {
            None
        };
        let (width, height) = image.as_ref().map_or((32, 24), |(w, h, _)| (*w, *h));
        let calib = if u.int_in_range(0u8..=3)? != 0 {
            Some(calib(u, width, height)?)
        } else {
            None
        };
        let odometry = if u.arbitrary::<bool>()? {
            Some(Odometry {
                vx: float(u, 3.0)?,
                vy: float(u, 1.0)?,
                yaw_rate: float(u, 2.0)?,
                roll: float(u, 0.5)?,
                pitch: float(u, 0.5)?,
            })
        } else {
            None
        };
        Ok(Self {
            points,
            image,
            calib,
            timestamp_us,
            odometry,
        })
    }

    fn frame(&self) -> Frame<'_> {
        Frame {
            points: &self.points,
            image: self
                .image
                .as_ref()
                .and_then(|(w, h, rgb)| ImageView::new(*w, *h, rgb).ok()),
            calib: self.calib.as_ref(),
            timestamp_us: self.timestamp_us,
        }
    }
}

fn check(out: &TrackOutput, scan: usize) {
    let b = out.bbox;
    let fields = [b.center[0], b.center[1], b.center[2], b.w, b.l, b.h, b.yaw];
    assert!(fields.iter().all(|v| v.is_finite()), "scan {scan}: {out:?}");
    assert!(b.w > 0.0 && b.l > 0.0 && b.h > 0.0, "scan {scan}: {out:?}");
    assert!(
        (0.0..=1.0).contains(&out.confidence),
        "scan {scan}: {out:?}"
    );
}

fn run(u: &mut Unstructured, tracker: &mut dyn SingleTracker) -> Result<()> {
    let start = start_box(u)?;
    let near = start.center;
    let mut time = u64::from(u.arbitrary::<u32>()?);
    let first = Scan::draw(u, near, time)?;
    // An invalid start box is refused; the tracker must still answer sanely afterwards.
    let _ = tracker.init(&first.frame(), start);
    for k in 0..u.int_in_range(1..=MAX_SCANS)? {
        // Mostly 10 Hz; sometimes a stall, a jump back or a repeat.
        time = match u.int_in_range(0u8..=7)? {
            0 => time.saturating_sub(u64::from(u.arbitrary::<u32>()?)),
            1 => time.saturating_add(u64::from(u.arbitrary::<u32>()?) * 1000),
            2 => time,
            _ => time + 100_000,
        };
        let next = Scan::draw(u, near, time)?;
        check(&tracker.update(&next.frame(), next.odometry.as_ref()), k);
    }
    Ok(())
}

fuzz_target!(|data: &[u8]| {
    let mut u = Unstructured::new(data);
    let Ok(pick) = u.arbitrary::<u8>() else {
        return;
    };
    if pick & 1 == 1 {
        let mut tracker = Box::new(BaselineTracker::new(BaselineConfig::default()));
        let _ = run(&mut u, tracker.as_mut());
        return;
    }
    let ablation = Ablation {
        image: pick & 2 == 0,
        points: pick & 4 == 0 || pick & 2 == 0, // never both off
        spvt: pick & 8 == 0,
        priors: pick & 16 == 0,
        anti_shake: pick & 32 == 0,
    };
    let config = PvTrackerConfig {
        ablation,
        ..PvTrackerConfig::DEFAULT
    };
    let Ok(network) = model().network() else {
        panic!("the shipped model loads")
    };
    let mut storage = Box::new(PvStorage::new());
    let mut tracker = PvTracker::new(network, &mut storage, config);
    let _ = run(&mut u, &mut tracker);
});
