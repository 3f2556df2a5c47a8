//! `pvtrack calibrate`: measures the range offset a model needs
//! (`PvTrackerConfig::range_offset`) by tracking on training folders.
//!
//! A LiDAR sees the near side of a person; the network's centre sits a few centimetres short
//! of the true one, toward the sensor. Success punishes a constant lean as hard as noise, and a
//! constant is one number to fit. Each round tracks every pedestrian of the folders with the
//! full loop at the current offset and takes the mean error toward the sensor over the frames
//! on target ([`CentreBias`]). The loop does not answer a shift one for one (the template is
//! cropped where the answer was, so a lean carries on into the next scan), so the rounds are
//! secant steps toward a zero lean. Fit it on training data only: the validation scenes judge
//! it.

use std::path::{Path, PathBuf};

use clap::Args;

use crate::eval::bias::CentreBias;
use crate::eval::{evaluate_model, open_tracking, tracklets_of, EvalArgs};
use pvtrack_std::kitti::{Category, SceneList, TrackingDir, Tracklet};
use pvtrack_std::model::ModelFile;

/// The slopes (metres of lean removed per metre of offset) a secant step may assume: outside
/// them a measurement is noise, and the step assumes one for one.
const SLOPES: core::ops::RangeInclusive<f32> = 0.25..=4.0;

/// Arguments of `pvtrack calibrate`.
#[derive(Args, Debug, Clone)]
pub struct CalibrateArgs {
    /// A KITTI tracking folder to measure on, every scene of it (repeatable; training data).
    #[arg(long, required = true)]
    pub data: Vec<PathBuf>,
    /// The model to calibrate.
    #[arg(long, default_value = pvtrack_std::model::SHIPPED_MODEL)]
    pub model: PathBuf,
    /// Measure-and-step rounds (the first assumes the loop answers one for one; the later
    /// ones take the slope the measurements show).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=10))]
    pub rounds: u32,
}

/// One round: the offset it ran with and the lean that left.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Round {
    /// `range_offset` of the round, metres.
    pub offset: f32,
    /// The centre bias the loop showed with it.
    pub bias: CentreBias,
}

/// One folder's pedestrian tracklets with the evaluation arguments that run them.
struct Folder {
    args: EvalArgs,
    dir: TrackingDir,
    tracklets: Vec<Tracklet>,
}

fn open_folder(data: &Path, model: &Path) -> Result<Folder, Box<dyn std::error::Error>> {
    let dir = open_tracking(data, "calibrate")?;
    let tracklets = tracklets_of(&dir, &dir.scenes()?, &Category::Pedestrian)?;
    // The scenes that hold a pedestrian (tracklets come scene by scene).
    let mut scenes: Vec<u32> = tracklets.iter().map(|t| t.scene).collect();
    scenes.dedup();
    let args = EvalArgs::pvtrack(data.to_path_buf(), SceneList(scenes), model.to_path_buf());
    Ok(Folder {
        args,
        dir,
        tracklets,
    })
}

/// The bias of `model` with `offset` over every folder, pooled by frames.
fn measure(
    folders: &[Folder],
    model: &ModelFile,
    offset: f32,
) -> Result<CentreBias, Box<dyn std::error::Error>> {
    let mut runs = Vec::new();
    for f in folders.iter().filter(|f| !f.tracklets.is_empty()) {
        let args = EvalArgs {
            range_offset: Some(offset),
            ..f.args.clone()
        };
        runs.extend(evaluate_model(&args, &f.dir, &f.tracklets, Some(model))?.0);
    }
    Ok(CentreBias::of_runs(&runs))
}

/// The next offset after `rounds` (at least one): the secant through the last two, or one for
/// one after the first or when the slope is not believable.
pub fn next_offset(rounds: &[Round]) -> f32 {
    let Some(last) = rounds.last() else {
        return 0.0;
    };
    let slope = match rounds.len().checked_sub(2).map(|i| &rounds[i]) {
        Some(before) if last.offset != before.offset => {
            (before.bias.toward_sensor - last.bias.toward_sensor) / (last.offset - before.offset)
        }
        _ => 1.0,
    };
    let slope = if SLOPES.contains(&slope) { slope } else { 1.0 };
    last.offset + last.bias.toward_sensor / slope
}

/// Calibrates `args.model` on `args.data`: every round, and the offset after the last.
pub fn calibrate(args: &CalibrateArgs) -> Result<(Vec<Round>, f32), Box<dyn std::error::Error>> {
    let folders = args
        .data
        .iter()
        .map(|d| open_folder(d, &args.model))
        .collect::<Result<Vec<_>, _>>()?;
    if folders.iter().all(|f| f.tracklets.is_empty()) {
        return Err("calibrate: no pedestrian tracklets in the --data folders".into());
    }
    let model = ModelFile::read(&args.model)?;
    model.network()?;
    let mut rounds: Vec<Round> = Vec::new();
    for _ in 0..args.rounds {
        let offset = next_offset(&rounds);
        let bias = measure(&folders, &model, offset)?;
        if bias.frames == 0 {
            return Err("calibrate: no frame on target to measure the lean on".into());
        }
        rounds.push(Round { offset, bias });
    }
    let offset = next_offset(&rounds);
    Ok((rounds, offset))
}

/// Runs `pvtrack calibrate`.
pub fn run_calibrate(args: &CalibrateArgs) -> Result<(), Box<dyn std::error::Error>> {
    let (rounds, offset) = calibrate(args)?;
    for (i, r) in rounds.iter().enumerate() {
        println!(
            "round {}: range offset {:+.2} cm: {:+.2} cm toward the sensor ({:+.2} cm along the \
             heading, {:+.2} cm left) over {} frames",
            i + 1,
            100.0 * r.offset,
            100.0 * r.bias.toward_sensor,
            100.0 * r.bias.along,
            100.0 * r.bias.across,
            r.bias.frames
        );
    }
    println!("range offset {offset:.3} m (PvTrackerConfig::range_offset, eval --range-offset)");
    Ok(())
}
