//! The messages exchanged with the robot controller.
//!
//! Every type here is fixed-size (no strings, no slices) so a message can be
//! built, encoded and decoded without a heap. Times are microseconds on the
//! sender's monotonic clock; distances metres; angles radians; the LiDAR
//! frame is the tracker's frame (x forward, y left, z up).

use serde::{Deserialize, Serialize};

/// One message on the link, in either direction.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Message {
    /// Tracker → robot: where the person is.
    Target(TargetState),
    /// Robot → tracker: the robot's own motion and attitude.
    Odometry(Odometry),
    /// Robot → tracker: what to do.
    Command(Command),
    /// Either way: "I am alive".
    Heartbeat(Heartbeat),
    /// Either way: something went wrong.
    Fault(FaultReport),
}

/// An oriented 3D box on the wire: the fields of the tracker's box
/// (`pvtrack_geometry::Box3`), in its order.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct WireBox {
    /// Centre (middle of the box), metres.
    pub center: [f32; 3],
    /// Width, metres.
    pub w: f32,
    /// Length, metres.
    pub l: f32,
    /// Height, metres.
    pub h: f32,
    /// Heading about +z, radians.
    pub yaw: f32,
}

/// What the tracker believes about its target.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum TrackState {
    /// The network's response is normal.
    Tracking,
    /// The response dropped; the search region is growing (anti-shake).
    Compensating,
    /// The target is gone; the robot should stop following.
    Lost,
}

/// The tracker's answer for one scan.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct TargetState {
    /// Counts up by one per scan; the robot detects lost messages by gaps.
    pub seq: u32,
    /// Time of the scan the answer is for, microseconds.
    pub time_us: u64,
    /// The person's box in the LiDAR frame.
    pub bbox: WireBox,
    /// The person's velocity in the LiDAR frame, m/s.
    pub velocity: [f32; 3],
    /// The tracker's confidence, 0..=1.
    pub confidence: f32,
    /// Tracking, compensating or lost.
    pub state: TrackState,
}

/// The robot's motion, as its controller estimates it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Odometry {
    /// Time of the estimate, microseconds.
    pub time_us: u64,
    /// Linear velocity in the robot frame, m/s.
    pub velocity: [f32; 3],
    /// Turn rate about +z, rad/s.
    pub yaw_rate: f32,
    /// Roll from the IMU, radians.
    pub roll: f32,
    /// Pitch from the IMU, radians.
    pub pitch: f32,
}

/// What the robot asks of the tracker.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Command {
    /// Start (or restart) tracking the person in this box.
    StartTracking {
        /// The person's box in the LiDAR frame.
        bbox: WireBox,
    },
    /// Stop tracking; the tracker goes idle.
    Stop,
    /// Change one tracking parameter.
    SetParameter(Parameter),
}

/// One tunable tracking parameter and its new value.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Parameter {
    /// Search-region scale on the reference box (default 1.25).
    SearchScale(f32),
    /// Search-region offset added on every axis, metres (default 2).
    SearchOffset(f32),
    /// Anti-shake threshold Ω on the response ratio.
    CompensationThreshold(f32),
    /// Scans spent compensating before the state becomes Lost.
    LostAfterScans(u16),
    /// Whether IMU roll/pitch gravity-aligns the search region.
    GravityAlign(bool),
}

/// Which end of the link sent a heartbeat.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Node {
    /// The PVTrack tracker.
    Tracker,
    /// The robot controller.
    Robot,
}

/// A periodic sign of life.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Heartbeat {
    /// Who sent it.
    pub node: Node,
    /// Counts up by one per heartbeat.
    pub seq: u32,
    /// Sender's clock, microseconds.
    pub time_us: u64,
}

/// What kind of fault is reported.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum FaultCode {
    /// No LiDAR scan arrived in time.
    LidarTimeout,
    /// No camera frame arrived in time.
    CameraTimeout,
    /// No odometry arrived in time.
    OdometryTimeout,
    /// A frame took longer than its budget.
    Overrun,
    /// The link is losing or rejecting frames.
    LinkErrors,
    /// The model weights failed their checks.
    ModelInvalid,
    /// A command could not be carried out (e.g. an invalid box).
    BadCommand,
    /// A code this protocol version does not name.
    Other(u16),
}

/// A fault, with one number of detail whose meaning depends on the code.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct FaultReport {
    /// Sender's clock, microseconds.
    pub time_us: u64,
    /// What went wrong.
    pub code: FaultCode,
    /// A count or identifier qualifying the code.
    pub detail: u32,
}
