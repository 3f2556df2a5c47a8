//! The sequence the firmware replays: the first frames of a simulated robot
//! scene (`pvtrack sim robot`'s open-field scenario: a quadruped trotting
//! after a walking person, VLP-16, with shake, odometry and IMU), recorded in
//! the format `pvtrack_tracker::recording` reads on both targets, and beside
//! it the camera frame nearest each scan with the calibration (`crate::camera`).

use std::path::{Path, PathBuf};

use pvtrack_geometry::Point;
use pvtrack_sim::robot::TARGET_ID;
use pvtrack_sim::{RobotLidar, RobotSim, Scenario};
use pvtrack_tracker::recording;
use pvtrack_tracker::Odometry;

use crate::camera;

const SCENARIO: &str = "open-field";
const SEED: u64 = 7;
const FRAMES: usize = 24;
const PERIOD_US: u64 = 100_000;
/// Which points of each scan are recorded: within `range` metres of the
/// sensor and ahead of `behind` (x, metres), at most `max_points` (an even
/// stride beyond it). The person is followed 1.5–4 m ahead (2.5–2.7 m in
/// these frames), and flash and RAM are finite.
#[derive(Clone, Copy, Debug)]
pub struct Selection {
    pub range: f32,
    pub behind: f32,
    /// The firmware's scan buffer (`MAX_POINTS` in its main.rs) holds this many.
    pub max_points: usize,
}

/// For the baseline: its 4,096-point crop and small statics leave room for a
/// 6,000-point scan buffer (every other return within 8 m).
pub const BASELINE: Selection = Selection {
    range: 8.0,
    behind: f32::NEG_INFINITY,
    max_points: 6000,
};

/// For PvTracker: the 256 KiB arena and the tracker's 187 KiB leave ~70 KiB
/// of the 512 KiB budget, so the scan buffer holds 2,800 points (44 KiB):
/// every other return within 6 m and ahead of x = −1 m (about 2,700 of the
/// 5,500 there).
pub const PVTRACK: Selection = Selection {
    range: 6.0,
    behind: -1.0,
    max_points: 2800,
};

/// The recording and the camera file written.
pub struct Written {
    pub recording: PathBuf,
    pub camera: PathBuf,
}

pub fn write_default_recording(dir: &Path, keep: Selection) -> Result<Written, String> {
    let scenario = Scenario::named(SCENARIO).map_err(|e| e.to_string())?;
    let sim =
        RobotSim::new(scenario, RobotLidar::Vlp16, FRAMES, SEED).map_err(|e| e.to_string())?;
    let mut frames: Vec<(u64, Option<Odometry>, Vec<Point>)> = Vec::new();
    let mut images = Vec::new();
    let mut size = (0, 0);
    let mut init = None;
    for k in 0..FRAMES {
        let image = sim.camera_image(sim.camera_frame_near(k));
        let (w, h, rgb) = camera::downscale(
            image.as_raw(),
            image.width(),
            image.height(),
            camera::DOWNSCALE,
        );
        size = (w, h);
        images.push(rgb);
        let f = sim.lidar_frame(k);
        // A dropped LiDAR frame is an empty scan: the tracker must cope.
        let near: Vec<Point> = f
            .scan
            .map(|s| s.points)
            .unwrap_or_default()
            .into_iter()
            .filter(|p| {
                p.is_finite()
                    && p.x > keep.behind
                    && p.x * p.x + p.y * p.y < keep.range * keep.range
            })
            .collect();
        let stride = near.len().div_ceil(keep.max_points).max(1);
        let points: Vec<Point> = near.into_iter().step_by(stride).collect();
        if k == 0 {
            let target = f
                .objects
                .iter()
                .find(|o| o.track_id == TARGET_ID)
                .ok_or("no target in frame 0")?;
            init = Some(target.bbox);
        }
        let o = f.odometry;
        let odometry = Odometry {
            vx: o.vx,
            vy: o.vy,
            yaw_rate: o.yaw_rate,
            roll: o.roll,
            pitch: o.pitch,
        };
        frames.push((k as u64 * PERIOD_US, (k > 0).then_some(odometry), points));
    }
    let init = init.ok_or("no frames")?;
    let mut out = vec![0u8; 64 << 20];
    let mut scratch = vec![0u8; keep.max_points * recording::POINT_BYTES];
    let iter = frames.iter().map(|(t, o, p)| (*t, *o, p.as_slice()));
    let n = recording::write(&init, iter, &mut out, &mut scratch)
        .ok_or("recording buffer too small")?;
    let path = dir.join("recording.bin");
    std::fs::write(&path, &out[..n]).map_err(|e| format!("{}: {e}", path.display()))?;
    let calib = camera::downscaled_calib(&sim.calib(), camera::DOWNSCALE);
    let camera_bytes = camera::encode(&calib, size.0, size.1, &images);
    let camera_path = dir.join("camera.bin");
    std::fs::write(&camera_path, &camera_bytes)
        .map_err(|e| format!("{}: {e}", camera_path.display()))?;
    eprintln!(
        "firmware: wrote {} ({n} bytes, {FRAMES} frames of sim robot {SCENARIO}, seed {SEED}) and {} ({} bytes, {FRAMES} camera frames {}×{})",
        path.display(),
        camera_path.display(),
        camera_bytes.len(),
        size.0,
        size.1
    );
    Ok(Written {
        recording: path,
        camera: camera_path,
    })
}
