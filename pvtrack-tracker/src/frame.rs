//! What the tracker is given each scan, and what it answers.

use pvtrack_geometry::{Box3, Calib, Isometry, Point, Vec3};

use crate::TrackError;

/// A borrowed RGB8 camera image (row-major, 3 bytes a pixel).
#[derive(Clone, Copy, Debug)]
pub struct ImageView<'a> {
    width: u16,
    height: u16,
    rgb: &'a [u8],
}

impl<'a> ImageView<'a> {
    /// Wraps `rgb`, checking that it holds exactly `width × height × 3` bytes.
    pub fn new(width: u16, height: u16, rgb: &'a [u8]) -> Result<Self, TrackError> {
        if width == 0 || height == 0 || rgb.len() != width as usize * height as usize * 3 {
            return Err(TrackError::ImageSize);
        }
        Ok(Self { width, height, rgb })
    }

    /// Width, pixels.
    pub fn width(&self) -> u16 {
        self.width
    }

    /// Height, pixels.
    pub fn height(&self) -> u16 {
        self.height
    }

    /// The pixel at column `x`, row `y`, or `None` outside the image.
    pub fn pixel(&self, x: i32, y: i32) -> Option<[u8; 3]> {
        if x < 0 || y < 0 || x >= self.width as i32 || y >= self.height as i32 {
            return None;
        }
        let i = (y as usize * self.width as usize + x as usize) * 3;
        Some([self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]])
    }

    /// The raw bytes.
    pub fn bytes(&self) -> &'a [u8] {
        self.rgb
    }
}

/// Whether a tracker can follow `b`: a valid box within
/// [`MAX_TARGET_RANGE`](crate::config::MAX_TARGET_RANGE) of the sensor on every axis, with no
/// edge longer than [`MAX_TARGET_SIZE`](crate::config::MAX_TARGET_SIZE).
pub(crate) fn reachable(b: &Box3) -> bool {
    use crate::config::{MAX_TARGET_RANGE, MAX_TARGET_SIZE};
    b.validate().is_ok()
        && b.center.iter().all(|c| c.abs() <= MAX_TARGET_RANGE)
        && [b.w, b.l, b.h].iter().all(|&s| s <= MAX_TARGET_SIZE)
}

/// The start box `target` checked as both trackers' `init` refuse it.
pub(crate) fn check_start(target: &Box3) -> Result<(), TrackError> {
    target.validate().map_err(|_| TrackError::InvalidBox)?;
    if reachable(target) {
        Ok(())
    } else {
        Err(TrackError::OutOfReach)
    }
}

/// One time-synchronised input: a LiDAR scan and, when there is one, the
/// nearest camera frame with the calibration that relates them.
#[derive(Clone, Copy, Debug)]
pub struct Frame<'a> {
    /// The scan, in the LiDAR frame. NaN points are allowed and ignored.
    pub points: &'a [Point],
    /// The camera frame paired with the scan, if any.
    pub image: Option<ImageView<'a>>,
    /// LiDAR ↔ camera calibration; needed to use `image`.
    pub calib: Option<&'a Calib>,
    /// Scan time, microseconds (any epoch, monotonic).
    pub timestamp_us: u64,
}

/// The robot's motion since the previous scan, as its odometry and IMU report it.
///
/// Velocities are in the LiDAR frame at the previous scan (x forward, y left).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Odometry {
    /// Forward velocity, m/s.
    pub vx: f32,
    /// Leftward velocity, m/s.
    pub vy: f32,
    /// Yaw rate about +z, rad/s.
    pub yaw_rate: f32,
    /// IMU roll of the sensor against gravity, radians.
    pub roll: f32,
    /// IMU pitch of the sensor against gravity, radians.
    pub pitch: f32,
}

impl Odometry {
    /// Whether every field is finite.
    pub fn is_finite(&self) -> bool {
        [self.vx, self.vy, self.yaw_rate, self.roll, self.pitch]
            .iter()
            .all(|v| v.is_finite())
    }

    /// Maps coordinates in the previous scan's frame to the current scan's
    /// frame, after the robot moved for `dt` seconds (constant velocity and
    /// yaw rate over the interval).
    pub fn previous_to_current(&self, dt: f32) -> Isometry {
        if !self.is_finite() || !dt.is_finite() {
            return Isometry::identity();
        }
        let dyaw = self.yaw_rate * dt;
        // The robot's pose at the current scan, seen from the previous one.
        let motion = Isometry::new(Vec3::new(self.vx * dt, self.vy * dt, 0.0), Vec3::z() * dyaw);
        motion.inverse()
    }

    /// The rotation that levels the sensor frame (undoes roll and pitch).
    pub fn gravity_alignment(&self) -> Isometry {
        if !self.is_finite() {
            return Isometry::identity();
        }
        let tilt = nalgebra::UnitQuaternion::from_euler_angles(self.roll, self.pitch, 0.0);
        Isometry::from_parts(nalgebra::Translation3::identity(), tilt)
    }
}

/// The tracker's state after a scan.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum TrackState {
    /// The target was found with a confident response.
    Tracking,
    /// The response dropped; the search region is widening around the last position.
    Compensating,
    /// Compensation ran out; the box is the last estimate, moved by odometry.
    Lost,
}

/// The tracker's answer for one scan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackOutput {
    /// The target's box in the current LiDAR frame.
    pub bbox: Box3,
    /// Confidence in [0, 1].
    pub confidence: f32,
    /// Tracking state.
    pub state: TrackState,
}

/// What every tracker (the network, the classical baseline) offers.
pub trait SingleTracker {
    /// Starts tracking `target` (a box in `frame`'s LiDAR frame).
    fn init(&mut self, frame: &Frame<'_>, target: Box3) -> Result<(), TrackError>;

    /// [`SingleTracker::init`], answered as the sequence's first output:
    /// the given box itself, Tracking, confidence 1 (how OPE counts frame 0).
    fn start(&mut self, frame: &Frame<'_>, target: Box3) -> Result<TrackOutput, TrackError> {
        self.init(frame, target)?;
        Ok(TrackOutput {
            bbox: target,
            confidence: 1.0,
            state: TrackState::Tracking,
        })
    }

    /// Processes the next scan. `odometry` is the robot's motion since the
    /// previous scan, when known. Never panics and never answers NaN: with
    /// no usable data the state goes [`TrackState::Lost`] and the box is the
    /// last estimate.
    fn update(&mut self, frame: &Frame<'_>, odometry: Option<&Odometry>) -> TrackOutput;
}
