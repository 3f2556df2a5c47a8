//! PVTrack's sensor simulator.
//!
//! It re-senses real KITTI tracking labels (every labelled object stays where
//! its label says, frame by frame), generates procedural street scenes
//! ([`street`]) and robot-follow scenes, with any of five spinning LiDARs
//! ([`LidarKind`]) and a colour camera ray-cast against one shared scene so
//! occlusion is real in both. All randomness is hashed from (seed, what,
//! where), so output is byte-identical for the same input and seed, whatever
//! the thread count.

#[macro_use]
mod names;

pub mod actors;
pub mod rng;
pub mod scene;
pub mod shapes;
pub mod vehicles;

pub use actors::{Appearance, Gait, ObjectClass};
pub use scene::{FrameScene, Ground, Owner};
pub use shapes::{Material, Pose2, Primitive, Ray, Shape};
pub mod lidar;
pub use lidar::{LidarKind, LidarModel, Mount, Scan};
pub mod camera;
pub use camera::{CameraKind, Exposure, PinholeCamera};
pub mod ego;
mod error;
pub mod odometry;
pub mod resim;
pub mod world;
pub use error::SimError;
pub use odometry::{Odometry, OdometryMode, OdometryNoise};
pub use resim::{KittiResim, LabelledObject, SceneInput, Setup, SimFrame};
pub mod robot;
mod robot_world;
pub mod scenario;
pub use robot::{RobotFrame, RobotLidar, RobotSim};
pub use scenario::{Scenario, SCENARIOS};
pub mod street;
pub use street::{StreetOptions, StreetParams, StreetSim};
