//! `pvtrack train`: reads the tracklets of KITTI-layout folders (simulated or real) into
//! memory, keeping only the points near each target, and trains the network with
//! `pvtrack_train::train` — progress bar with loss and ETA, one log line per epoch, the model
//! with the lowest validation loss exported as a weights container, a checkpoint after every
//! epoch (`--resume` continues from it).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use clap::Args;
use pvtrack_train::train::{
    keep_near, train, EpochReport, RgbImage, TrackFrame, Tracklet, TrainConfig,
};
use rayon::prelude::*;

use crate::eval::FRAME_PERIOD_US;
use pvtrack_std::kitti::read_odometry;
use pvtrack_std::kitti::{
    read_tracklets, Category, KittiDir, Rectification, SceneList, TrackingDir,
};

/// Arguments of `pvtrack train`.
#[derive(Args, Debug, Clone)]
pub struct TrainArgs {
    /// A KITTI tracking folder to train on (repeat for several: KITTI-resim, robot scenes, a
    /// real KITTI download).
    #[arg(long, required = true)]
    pub data: Vec<PathBuf>,
    /// Scenes of every `--data` folder to use (default: all of each).
    #[arg(long)]
    pub scenes: Option<SceneList>,
    /// A KITTI tracking folder to validate on after every epoch (repeatable).
    #[arg(long)]
    pub val: Vec<PathBuf>,
    /// Scenes of every `--val` folder (default: all of each).
    #[arg(long)]
    pub val_scenes: Option<SceneList>,
    /// The category to track.
    #[arg(long, default_value = "Pedestrian")]
    pub category: String,
    /// Where the model goes (weights container; the epoch with the lowest validation loss).
    #[arg(long)]
    pub out: PathBuf,
    /// The checkpoint written after every epoch (default: `<out>.ckpt`).
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// Continue from the checkpoint.
    #[arg(long)]
    pub resume: bool,
    /// Start from this model's weights instead of a random initialisation: a fine-tune, e.g. of
    /// the shipped model on your own robot's recordings.
    #[arg(long)]
    pub init: Option<PathBuf>,
    /// Train only the parameters whose names start with this (repeatable; `video.` is the
    /// video branch); the others keep the values they start with. Default: every parameter.
    #[arg(long = "train-only")]
    pub train_only: Vec<String>,
    /// Epochs.
    #[arg(long, default_value_t = 12)]
    pub epochs: usize,
    /// Samples per step.
    #[arg(long, default_value_t = 32)]
    pub batch: usize,
    /// Initial learning rate.
    #[arg(long, default_value_t = 1e-3)]
    pub lr: f64,
    /// Divide the learning rate by 10 every this many epochs.
    #[arg(long, default_value_t = 8)]
    pub decay_every: usize,
    /// Worker threads.
    #[arg(long, default_value_t = 2)]
    pub workers: usize,
    /// Seed of the initial weights, the shuffle and the perturbations.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Validation samples per epoch.
    #[arg(long, default_value_t = 256)]
    pub val_samples: usize,
    /// Probability that a training sample is mirrored left-right (points, boxes, odometry,
    /// the camera image and its calibration); 0 (the shipped model's recipe) draws nothing.
    #[arg(long, default_value_t = 0.0, value_parser = probability)]
    pub mirror: f32,
    /// Probability that a training sample gets a second person pasted 0.55–1.2 m beside the
    /// target (another tracklet's, seen with about as many points); 0 (the shipped model's
    /// recipe) draws nothing.
    #[arg(long, default_value_t = 0.0, value_parser = probability)]
    pub distractor: f32,
}

/// A probability in [0, 1].
fn probability(text: &str) -> Result<f32, String> {
    crate::flag_value::f32_where(
        text,
        |p| (0.0..=1.0).contains(&p),
        "a probability in [0, 1]",
    )
}

/// The scenes of a tracking folder: its `label_02/SSSS.txt` files.
fn scenes_of(dir: &TrackingDir) -> Result<Vec<u32>, Box<dyn std::error::Error>> {
    let labels = dir.root().join("label_02");
    let mut scenes = Vec::new();
    for entry in std::fs::read_dir(&labels).map_err(|e| format!("{}: {e}", labels.display()))? {
        let name = entry?.file_name();
        let name = name.to_string_lossy();
        if let Some(scene) = name
            .strip_suffix(".txt")
            .and_then(|s| s.parse::<u32>().ok())
        {
            scenes.push(scene);
        }
    }
    scenes.sort_unstable();
    Ok(scenes)
}

/// One frame of a scene, loaded once for every tracklet that sees it.
struct LoadedFrame {
    points: Vec<pvtrack_geometry::Point>,
    image: Option<Arc<RgbImage>>,
}

/// Every `category` tracklet with at least two frames in `path`'s `scenes` (all if `None`).
pub fn load_tracklets(
    path: &Path,
    scenes: Option<&[u32]>,
    category: &str,
) -> Result<Vec<Tracklet>, Box<dyn std::error::Error>> {
    let dir = match KittiDir::open(path)? {
        KittiDir::Tracking(d) => d,
        KittiDir::Object(_) => {
            return Err(format!("{}: training needs a tracking folder", path.display()).into())
        }
    };
    let scenes = match scenes {
        Some(s) => s.to_vec(),
        None => scenes_of(&dir)?,
    };
    let category = Category::from_name(category);
    let mut out = Vec::new();
    for &scene in &scenes {
        let tracklets: Vec<_> = read_tracklets(&dir, &[scene])?
            .into_iter()
            .filter(|t| t.category == category && t.frames.len() >= 2)
            .collect();
        if tracklets.is_empty() {
            continue;
        }
        let calib = dir.calib(scene)?;
        let odometry = read_odometry(&dir.odometry_path(scene))?;
        let mut needed: Vec<u32> = tracklets
            .iter()
            .flat_map(|t| t.frames.iter().map(|f| f.frame))
            .collect();
        needed.sort_unstable();
        needed.dedup();
        let loaded: BTreeMap<u32, LoadedFrame> = needed
            .par_iter()
            .map(|&frame| {
                let points = dir.points(scene, frame)?;
                let image = if dir.image_path(scene, frame).exists() {
                    let im = dir.image(scene, frame)?;
                    Some(Arc::new(RgbImage {
                        width: u16::try_from(im.width()).unwrap_or(0),
                        height: u16::try_from(im.height()).unwrap_or(0),
                        pixels: im.into_raw(),
                    }))
                } else {
                    None
                };
                Ok((frame, LoadedFrame { points, image }))
            })
            .collect::<Result<_, pvtrack_std::kitti::KittiError>>()?;
        for t in tracklets {
            let frames = t
                .frames
                .iter()
                .map(|label| {
                    let truth = label.label.to_lidar_box(&calib, Rectification::Ignore);
                    let f = &loaded[&label.frame];
                    TrackFrame {
                        points: keep_near(&f.points, &truth),
                        image: f.image.clone(),
                        calib: Some(calib),
                        odometry: odometry.get(&label.frame).copied(),
                        truth,
                        timestamp_us: u64::from(label.frame) * FRAME_PERIOD_US,
                    }
                })
                .collect();
            out.push(Tracklet {
                name: format!("{} {scene:04}/{}", path.display(), t.track_id),
                frames,
            });
        }
    }
    Ok(out)
}

fn load_all(
    folders: &[PathBuf],
    scenes: Option<&SceneList>,
    category: &str,
) -> Result<Vec<Tracklet>, Box<dyn std::error::Error>> {
    let mut all = Vec::new();
    for folder in folders {
        all.extend(load_tracklets(
            folder,
            scenes.map(|s| s.0.as_slice()),
            category,
        )?);
    }
    Ok(all)
}

fn epoch_line(r: &EpochReport) -> String {
    format!(
        "epoch {:>3}  lr {:.0e}  train {:.4} (seed {:.3} prop {:.3} vote {:.3} box {:.3})  \
         val {:.4} (seed {:.3} prop {:.3} vote {:.3} box {:.3})  val centre error {:.3} m  \
         {} samples  {:.0} s",
        r.epoch,
        r.learning_rate,
        r.train[0],
        r.train[1],
        r.train[2],
        r.train[3],
        r.train[4],
        r.validation[0],
        r.validation[1],
        r.validation[2],
        r.validation[3],
        r.validation[4],
        r.validation_centre_error,
        r.samples,
        r.seconds
    )
}

/// Runs `pvtrack train`.
pub fn run_train(args: &TrainArgs) -> Result<(), Box<dyn std::error::Error>> {
    let start = Instant::now();
    let train_set = load_all(&args.data, args.scenes.as_ref(), &args.category)?;
    let val_set = load_all(&args.val, args.val_scenes.as_ref(), &args.category)?;
    let frames = |set: &[Tracklet]| set.iter().map(|t| t.frames.len()).sum::<usize>();
    println!(
        "train: {} tracklets, {} frames; validation: {} tracklets, {} frames; loaded in {:.0} s",
        train_set.len(),
        frames(&train_set),
        val_set.len(),
        frames(&val_set),
        start.elapsed().as_secs_f32()
    );
    let config = TrainConfig {
        epochs: args.epochs,
        batch: args.batch,
        learning_rate: args.lr,
        decay_every: args.decay_every,
        workers: args.workers,
        seed: args.seed,
        validation_samples: args.val_samples,
        out: args.out.clone(),
        checkpoint: args
            .checkpoint
            .clone()
            .unwrap_or_else(|| args.out.with_extension("ckpt")),
        resume: args.resume,
        init: args.init.clone(),
        train_only: args.train_only.clone(),
        mirror: args.mirror,
        distractor: args.distractor,
    };
    let bar = indicatif::ProgressBar::new(0);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{prefix} [{bar:30}] {pos}/{len} samples, loss {msg}, ETA {eta}",
        )
        .expect("the template is valid")
        .progress_chars("=> "),
    );
    let epoch = std::cell::Cell::new(0);
    let mut progress = |done: usize, total: usize, loss: f32| {
        bar.set_prefix(format!("epoch {}", epoch.get()));
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        bar.set_message(format!("{loss:.4}"));
    };
    let mut report = |r: &EpochReport| {
        bar.suspend(|| println!("{}", epoch_line(r)));
        epoch.set(r.epoch + 1);
    };
    train(&train_set, &val_set, &config, &mut progress, &mut report)?;
    bar.finish_and_clear();
    println!(
        "wrote {} ({} bytes) in {:.1} min",
        config.out.display(),
        std::fs::metadata(&config.out).map_or(0, |m| m.len()),
        start.elapsed().as_secs_f32() / 60.0
    );
    Ok(())
}
