//! The `pvtrack` command line. Each subcommand's arguments and code live in
//! the `pvtrack_cli` module that owns the job; this file only lists them.
//! (The end-to-end tests build this same file as their own binary.)

use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "pvtrack",
    // Not argv[0]: the end-to-end tests run this program under another file name.
    bin_name = "pvtrack",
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
    Sim(pvtrack_cli::sim_cli::SimArgs),
    /// Tracklets and frames per category of a KITTI tracking folder (labels only).
    KittiInfo(pvtrack_cli::kitti_info::KittiInfoArgs),
    /// The product in one minute: simulate a robot scene, track the person with the shipped model, score it, draw it.
    Demo(pvtrack_cli::demo::DemoArgs),
    /// Draw a real KITTI frame: points and boxes on the camera image, and a bird's-eye view.
    ShowFrame(pvtrack_cli::show_frame::ShowFrameArgs),
    /// One Pass Evaluation (Success / Precision) over the tracklets of a KITTI tracking folder.
    Eval(pvtrack_cli::eval::EvalArgs),
    /// Time PvTracker on a simulated robot scene: frames per second, prepare / network / conclude.
    Bench(pvtrack_cli::bench::BenchArgs),
    /// Train the network on KITTI-layout folders and export the weights container.
    Train(pvtrack_cli::train_cli::TrainArgs),
    /// Measure the range offset a model needs (its centre short of the person), tracking on training folders.
    Calibrate(pvtrack_cli::calibrate::CalibrateArgs),
    /// Quantize a model's linear weights to int8 (a scale per output channel): a quarter of the bytes.
    Quantize(pvtrack_cli::quantize::QuantizeArgs),
    /// Replay a LiDAR capture: decode, pair with camera frames, track, report on the link.
    Replay(pvtrack_cli::replay::ReplayArgs),
    /// Track from live sensors: LiDAR packets on UDP, camera frames, report on the link.
    Live(pvtrack_cli::replay::LiveArgs),
    /// Decode a LiDAR capture: every assembled scan as a binary PCD file.
    Decode(pvtrack_cli::decode_cmd::DecodeArgs),
    /// Loopback self-test of a robot link: send target states, read them back, time them.
    LinkTest(pvtrack_cli::link_test::LinkTestArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result: Result<(), Box<dyn std::error::Error>> = match cli.command {
        Command::Sim(args) => pvtrack_cli::sim_cli::run_sim(&args),
        Command::KittiInfo(args) => pvtrack_cli::kitti_info::run_kitti_info(&args),
        Command::Demo(args) => pvtrack_cli::demo::run_demo(&args),
        Command::ShowFrame(args) => pvtrack_cli::show_frame::run_show_frame(&args),
        Command::Eval(args) => pvtrack_cli::eval::run_eval(&args),
        Command::Bench(args) => pvtrack_cli::bench::run_bench(&args),
        Command::Train(args) => pvtrack_cli::train_cli::run_train(&args),
        Command::Calibrate(args) => pvtrack_cli::calibrate::run_calibrate(&args),
        Command::Quantize(args) => pvtrack_cli::quantize::run_quantize(&args),
        Command::Replay(args) => pvtrack_cli::replay::run_replay(&args),
        Command::Live(args) => pvtrack_cli::replay::run_live(&args),
        Command::Decode(args) => pvtrack_cli::decode_cmd::run(&args),
        Command::LinkTest(args) => pvtrack_cli::link_test::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("pvtrack: {e}");
            ExitCode::FAILURE
        }
    }
}
