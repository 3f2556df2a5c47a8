//! PVTrack's sensor simulator.
//!
//! It re-senses real KITTI tracking labels (every labelled object stays where
//! its label says, frame by frame) and generates robot-follow scenes, with a
//! 64- or 16-beam LiDAR and a colour camera ray-cast against one shared scene
//! so occlusion is real in both. All randomness is hashed from
//! (seed, what, where), so output is byte-identical for the same input and
//! seed, whatever the thread count.

pub mod actors;
pub mod rng;
pub mod scene;
pub mod shapes;
pub mod vehicles;

pub use actors::{Appearance, Gait, ObjectClass};
pub use scene::{FrameScene, Ground, Owner};
pub use shapes::{Material, Pose2, Primitive, Ray, Shape};
pub mod lidar;
pub use lidar::{LidarModel, Mount, Scan};
pub mod camera;
pub use camera::{Exposure, PinholeCamera};
pub mod ego;
mod error;
pub mod resim;
pub mod world;
pub use error::SimError;
pub use resim::{KittiResim, LabelledObject, SceneInput, SimFrame};
pub mod robot;
mod robot_world;
pub mod scenario;
pub use robot::{RobotFrame, RobotLidar, RobotSim};
pub use scenario::{Scenario, SCENARIOS};
