//! The sequence the firmware replays: the first frames of a simulated robot
//! scene (`pvtrack sim robot`'s open-field scenario: a quadruped trotting
//! after a walking person, VLP-16, with shake, odometry and IMU), recorded in
//! the format `pvtrack_tracker::recording` reads on both targets.

use std::path::{Path, PathBuf};

use pvtrack_geometry::Point;
use pvtrack_sim::robot::TARGET_ID;
use pvtrack_sim::{RobotLidar, RobotSim, Scenario};
use pvtrack_tracker::recording;
use pvtrack_tracker::Odometry;

const SCENARIO: &str = "open-field";
const SEED: u64 = 7;
const FRAMES: usize = 24;
const PERIOD_US: u64 = 100_000;
/// The recording keeps points within this range of the sensor, metres: the
/// person is followed at 1.5–4 m, and flash is finite.
const KEEP_RANGE: f32 = 8.0;
/// At most this many points a scan (an even stride beyond it); the
/// firmware's scan buffer holds 16,384.
const MAX_POINTS: usize = 6000;

pub fn write_default_recording(dir: &Path) -> Result<PathBuf, String> {
    let scenario = Scenario::named(SCENARIO).map_err(|e| e.to_string())?;
    let sim =
        RobotSim::new(scenario, RobotLidar::Vlp16, FRAMES, SEED).map_err(|e| e.to_string())?;
    let mut frames: Vec<(u64, Option<Odometry>, Vec<Point>)> = Vec::new();
    let mut init = None;
    for k in 0..FRAMES {
        let f = sim.lidar_frame(k);
        // A dropped LiDAR frame is an empty scan: the tracker must cope.
        let near: Vec<Point> = f
            .scan
            .map(|s| s.points)
            .unwrap_or_default()
            .into_iter()
            .filter(|p| p.is_finite() && p.x * p.x + p.y * p.y < KEEP_RANGE * KEEP_RANGE)
            .collect();
        let stride = near.len().div_ceil(MAX_POINTS).max(1);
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
    let mut scratch = vec![0u8; MAX_POINTS * recording::POINT_BYTES];
    let iter = frames.iter().map(|(t, o, p)| (*t, *o, p.as_slice()));
    let n = recording::write(&init, iter, &mut out, &mut scratch)
        .ok_or("recording buffer too small")?;
    let path = dir.join("recording.bin");
    std::fs::write(&path, &out[..n]).map_err(|e| format!("{}: {e}", path.display()))?;
    eprintln!(
        "firmware: wrote {} ({n} bytes, {FRAMES} frames of sim robot {SCENARIO}, seed {SEED})",
        path.display()
    );
    Ok(path)
}
