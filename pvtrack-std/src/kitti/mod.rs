//! KITTI datasets: reading and writing both folder layouts.
//!
//! Boxes come out in the LiDAR frame as Open3DSOT builds them (see
//! [`Label::to_lidar_box`]); tracklets as Open3DSOT groups them (see
//! [`scene_tracklets`]). The writers produce tracking folders that these
//! readers and Open3DSOT's loader read back (tracking-style calibration keys,
//! 17-field labels).
//!
//! Every error names the file, and the line when it is about one
//! ([`KittiError`]).

mod calib;
mod error;
mod info;
mod io;
mod label;
mod layout;
mod odometry;
mod tracklets;
mod velodyne;

pub use calib::{format_calib, parse_calib, read_calib, write_calib};
pub use error::KittiError;
pub use info::{kitti_info, SceneList};
pub use label::{
    format_label_02, format_label_2, parse_label_02, parse_label_2, read_label_02, read_label_2,
    write_label_02, write_label_2, Category, Label, Rectification, TrackLabel,
};
pub use layout::{read_image, write_image, KittiDir, ObjectDir, TrackingDir};
pub use odometry::{parse_odometry, read_odometry, OdometryLog};
pub use tracklets::{count_by_category, read_tracklets, scene_tracklets, Tracklet, TrackletCount};
pub use velodyne::{encode_velodyne, parse_velodyne, read_velodyne, write_velodyne, POINT_BYTES};
