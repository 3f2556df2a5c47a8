//! PVTrack on Linux, the library: LiDAR sources (pcap files, UDP), camera
//! frames, LiDAR–camera sync, KITTI and PCD I/O, model files, and the robot
//! link's serial and CAN transports.
//!
//! The `pvtrack` command line that uses all this is the `pvtrack-cli` crate;
//! this one carries no CLI, no training and no simulator.

pub mod camera;
pub mod kitti;
pub mod lidar;
pub mod link;
pub mod model;
pub mod pcd;
pub mod start;
pub mod sync;
