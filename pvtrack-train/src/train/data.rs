//! Training data in memory: tracklets of frames (points near the target, the camera image,
//! calibration, attitude) with their true boxes, from any source — the std crate fills them
//! from KITTI-layout folders, simulated or real.

use std::sync::Arc;

use pvtrack_geometry::{Box3, Calib, Point};
use pvtrack_tracker::Odometry;

/// An RGB8 camera image, shared by every tracklet seen in that frame.
#[derive(Clone, Debug)]
pub struct RgbImage {
    /// Width in pixels.
    pub width: u16,
    /// Height in pixels.
    pub height: u16,
    /// Row-major RGB8.
    pub pixels: Vec<u8>,
}

/// One labelled frame of a tracklet.
#[derive(Clone, Debug)]
pub struct TrackFrame {
    /// The scan's points near the target (see [`keep_near`]), sensor frame.
    pub points: Vec<Point>,
    /// The camera frame, if the folder has one.
    pub image: Option<Arc<RgbImage>>,
    /// The scene's calibration, if any.
    pub calib: Option<Calib>,
    /// The robot's odometry and attitude for this scan, if recorded.
    pub odometry: Option<Odometry>,
    /// The target's true box, sensor frame.
    pub truth: Box3,
    /// Scan time.
    pub timestamp_us: u64,
}

/// One target followed over consecutive frames.
#[derive(Clone, Debug)]
pub struct Tracklet {
    /// Where it came from, for messages (`folder scene/track`).
    pub name: String,
    /// Its frames, in order.
    pub frames: Vec<TrackFrame>,
}

/// How far from the target a training sample can look: the search region around a perturbed
/// box is at most this far (horizontally) from the truth, so points farther away never matter.
pub const KEEP_RADIUS: f32 = 5.0;

/// The points of `scan` within [`KEEP_RADIUS`] (horizontally) of `truth`'s centre and 3 m of
/// its height, finite only: what a tracklet frame keeps of a full scan.
pub fn keep_near(scan: &[Point], truth: &Box3) -> Vec<Point> {
    let [cx, cy, cz] = truth.center;
    scan.iter()
        .filter(|p| {
            p.is_finite()
                && (p.x - cx) * (p.x - cx) + (p.y - cy) * (p.y - cy) <= KEEP_RADIUS * KEEP_RADIUS
                && (p.z - cz).abs() <= 3.0
        })
        .copied()
        .collect()
}
