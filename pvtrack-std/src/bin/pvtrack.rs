//! The `pvtrack` command line. Each subcommand's arguments and code live in
//! the library module that owns the job; this file only lists them.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "pvtrack",
    version,
    about = "3D person tracking from LiDAR + camera"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate sensors: re-sense KITTI labels (`sim kitti`) or a robot following a person (`sim robot`).
    Sim(pvtrack_std::sim_cli::SimArgs),
    /// Tracklets and frames per category of a KITTI tracking folder (labels only).
    KittiInfo(pvtrack_std::kitti::KittiInfoArgs),
    /// The product in one minute: simulate a robot scene, track the person with the shipped model, score it, draw it.
    Demo(pvtrack_std::demo::DemoArgs),
    /// Draw a real KITTI frame: points and boxes on the camera image, and a bird's-eye view.
    ShowFrame(pvtrack_std::show_frame::ShowFrameArgs),
    /// One Pass Evaluation (Success / Precision) over the tracklets of a KITTI tracking folder.
    Eval(pvtrack_std::eval::EvalArgs),
    /// Time PvTracker on a simulated robot scene: frames per second, prepare / network / conclude.
    Bench(pvtrack_std::bench::BenchArgs),
    /// Train the network on KITTI-layout folders and export the weights container.
    Train(pvtrack_std::train_cli::TrainArgs),
    /// Measure the range offset a model needs (its centre short of the person), tracking on training folders.
    Calibrate(pvtrack_std::calibrate::CalibrateArgs),
    /// Quantize a model's linear weights to int8 (a scale per output channel): a quarter of the bytes.
    Quantize(pvtrack_std::quantize::QuantizeArgs),
    /// Replay a LiDAR capture: decode, pair with camera frames, track, report on the link.
    Replay(pvtrack_std::replay::ReplayArgs),
    /// Track from live sensors: LiDAR packets on UDP, camera frames, report on the link.
    Live(pvtrack_std::replay::LiveArgs),
    /// Decode a LiDAR capture: every assembled scan as a binary PCD file.
    Decode(pvtrack_std::lidar::decode_cmd::DecodeArgs),
    /// Loopback self-test of a robot link: send target states, read them back, time them.
    LinkTest(pvtrack_std::link::test_cmd::LinkTestArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result: Result<(), Box<dyn std::error::Error>> = match cli.command {
        Command::Sim(args) => pvtrack_std::sim_cli::run_sim(&args),
        Command::KittiInfo(args) => pvtrack_std::kitti::run_kitti_info(&args),
        Command::Demo(args) => pvtrack_std::demo::run_demo(&args),
        Command::ShowFrame(args) => pvtrack_std::show_frame::run_show_frame(&args),
        Command::Eval(args) => pvtrack_std::eval::run_eval(&args),
        Command::Bench(args) => pvtrack_std::bench::run_bench(&args),
        Command::Train(args) => pvtrack_std::train_cli::run_train(&args),
        Command::Calibrate(args) => pvtrack_std::calibrate::run_calibrate(&args),
        Command::Quantize(args) => pvtrack_std::quantize::run_quantize(&args),
        Command::Replay(args) => pvtrack_std::replay::run_replay(&args),
        Command::Live(args) => pvtrack_std::replay::run_live(&args),
        Command::Decode(args) => pvtrack_std::lidar::decode_cmd::run(&args),
        Command::LinkTest(args) => pvtrack_std::link::test_cmd::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("pvtrack: {e}");
            ExitCode::FAILURE
        }
    }
}
