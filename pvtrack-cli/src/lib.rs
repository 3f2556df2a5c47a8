//! The `pvtrack` command line: every command's arguments and code, the
//! evaluation (One Pass Evaluation over KITTI-layout folders) and its
//! pictures. The binary (`src/main.rs`) only lists the commands.

pub mod bench;
pub mod calibrate;
pub mod data_dir;
pub mod decode_cmd;
pub mod demo;
pub mod eval;
mod flag_value;
pub mod kitti_info;
pub mod lidar_args;
pub mod link_test;
pub mod picture;
pub mod quantize;
pub mod replay;
pub mod show_frame;
pub mod sim_cli;
pub mod train_cli;
