//! `pvtrack demo`: the product in one minute, needing nothing outside the repository. It
//! simulates a short robot scene (fixed seed), tracks every person in it with the shipped
//! model from the first box on, prints Success / Precision / fps, and writes the curves and an
//! overlay of the robot's target (camera with the boxes, bird's-eye view).

use std::path::PathBuf;

use pvtrack_sim::robot::TARGET_ID;

use crate::eval::render::render_frame;
use crate::eval::{evaluate, plot, EvalArgs};
use crate::sim_cli::{sim_robot, SimRobotArgs};
use pvtrack_std::kitti::{write_image, TrackingDir};
use pvtrack_std::model::SHIPPED_MODEL;

/// Arguments of `pvtrack demo`.
#[derive(Clone, Debug, clap::Args)]
pub struct DemoArgs {
    /// The weights container (default: the shipped model).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// The robot scenario.
    #[arg(long, default_value = "corridor")]
    pub scenario: String,
    /// LiDAR frames (10 Hz) to simulate.
    #[arg(long, default_value_t = 80)]
    pub frames: usize,
    /// Seed of the scene.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// Where the scene, the curves and the overlay go.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
}

/// Runs `pvtrack demo`.
pub fn run_demo(args: &DemoArgs) -> Result<(), Box<dyn std::error::Error>> {
    let started = std::time::Instant::now();
    let model = args
        .model
        .clone()
        .unwrap_or_else(|| PathBuf::from(SHIPPED_MODEL));
    if !model.exists() {
        return Err(format!("{}: no model (pass --model FILE)", model.display()).into());
    }
    let scene = args.out.join("demo-scene");
    if scene.exists() {
        std::fs::remove_dir_all(&scene).map_err(|e| format!("{}: {e}", scene.display()))?;
    }
    let sim = sim_robot(
        &SimRobotArgs {
            scenario: args.scenario.clone(),
            seed: args.seed,
            out: scene.clone(),
            lidar: pvtrack_sim::robot::RobotLidar::Vlp16,
            frames: args.frames,
            preview: false,
            shake_deg: None,
            shake_hz: None,
            odometry: crate::sim_cli::RobotOdometry::Exact,
        },
        true,
    )?;
    println!(
        "simulated {} scans of a robot following a person ({}, seed {}) into {}",
        sim.frames,
        args.scenario,
        args.seed,
        scene.display()
    );
    let eval = EvalArgs {
        plot: true,
        out: args.out.clone(),
        ..EvalArgs::pvtrack(scene.clone(), "0".parse()?, model.clone())
    };
    let (runs, report) = evaluate(&eval)?;
    print!("{}", report.table());
    for p in plot::write_curves(&args.out, &report)? {
        println!("wrote {}", p.display());
    }
    let dir = TrackingDir::new(&scene);
    if let Some(run) = runs.iter().find(|r| r.tracklet.track_id == TARGET_ID) {
        let calib = dir.calib(0)?;
        let (first, last) = (run.truth.len() / 2, run.truth.len().saturating_sub(1));
        for (i, name) in [
            (first, "demo_track_middle.png"),
            (last, "demo_track_last.png"),
        ] {
            let frame = run.tracklet.frames[i].frame;
            let image = render_frame(&dir, 0, frame, &calib, &run.truth[i], &run.outputs[i])?;
            let path = args.out.join(name);
            write_image(&path, &image)?;
            println!("wrote {} (frame {frame})", path.display());
        }
    }
    println!(
        "model {}: Success {:.1} / Precision {:.1}, {:.0} frames/s; demo took {:.1} s",
        model.display(),
        report.success,
        report.precision,
        report.fps,
        started.elapsed().as_secs_f32()
    );
    Ok(())
}
