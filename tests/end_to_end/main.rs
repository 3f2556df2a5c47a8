//! End-to-end tests across crates: the `pvtrack` program (as `pvtrack-e2e`), replay over
//! a pty, the simulator against real KITTI, evaluation on simulated folders.

use pvtrack_testkit::cli::Program;

/// The `pvtrack` program under test.
fn pvtrack() -> Program {
    Program::new(env!("CARGO_BIN_EXE_pvtrack-e2e"))
}

mod architecture;
mod bench_cli;
mod calibrate_cli;
mod demo_cli;
mod eval_no_odometry;
mod eval_sim;
mod kitti_cli;
mod latch;
mod latch_measure;
mod lidar_decode_cli;
mod link_cli;
mod quantize_cli;
mod replay_cli;
mod sim_calibration;
mod sim_ego;
mod sim_kitti_cli;
mod sim_robot_cli;
mod sim_street_cli;
