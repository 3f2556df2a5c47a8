//! PVTrack on Linux: datasets, sensor drivers, link transports, evaluation.
#![deny(missing_docs)]

pub mod bench;
pub mod calibrate;
pub mod camera;
pub mod data_dir;
pub mod demo;
pub mod eval;
mod flag_value;
pub mod kitti;
pub mod lidar;
pub mod link;
pub mod model;
pub mod pcd;
pub mod picture;
pub mod quantize;
pub mod replay;
pub mod show_frame;
pub mod sim_cli;
pub mod start;
pub mod sync;
pub mod train_cli;
