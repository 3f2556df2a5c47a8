//! `pvtrack eval`: One Pass Evaluation over every tracklet of a KITTI
//! tracking folder, exactly on Open3DSOT's protocol (see DESIGN.md): the
//! tracker is given the first labelled box of each tracklet and then each
//! following labelled scan; every frame, the first included, is scored by
//! 3D IoU and centre distance against the label; frames are pooled.

mod plot;
mod report;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use pvtrack_geometry::{center_distance, iou_3d, Box3, Calib};
use pvtrack_tracker::baseline::{BaselineConfig, BaselineTracker};
use pvtrack_tracker::metrics::Ope;
use pvtrack_tracker::{Frame, SingleTracker, TrackOutput, TrackState};

use crate::kitti::{
    read_tracklets, Category, KittiDir, KittiError, Rectification, SceneList, TrackingDir, Tracklet,
};

pub use report::{EvalReport, TrackletReport};

/// Scan period of a KITTI tracking sequence (10 Hz), microseconds.
const FRAME_PERIOD_US: u64 = 100_000;

/// Which tracker to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum TrackerKind {
    /// The classical baseline: clustering + nearest association + Kalman filter.
    Baseline,
}

/// Arguments of `pvtrack eval`.
#[derive(Clone, Debug, clap::Args)]
pub struct EvalArgs {
    /// A KITTI tracking folder with `velodyne/`, `label_02/`, `calib/` (real or simulated).
    #[arg(long)]
    pub data: PathBuf,
    /// Scenes to evaluate, e.g. `17-18`.
    #[arg(long, default_value = "17-18")]
    pub scenes: SceneList,
    /// Object category whose tracklets are evaluated.
    #[arg(long, default_value = "Pedestrian")]
    pub category: String,
    /// Tracker to evaluate.
    #[arg(long, value_enum, default_value = "baseline")]
    pub tracker: TrackerKind,
    /// Print the report as JSON instead of tables.
    #[arg(long)]
    pub json: bool,
    /// Write the success and precision curves as PNG into `--out`.
    #[arg(long)]
    pub plot: bool,
    /// Where `--plot` writes.
    #[arg(long, default_value = "out/eval")]
    pub out: PathBuf,
    /// Write every predicted box in the KITTI tracking result layout (`DIR/SSSS.txt`).
    #[arg(long)]
    pub results: Option<PathBuf>,
    /// Stop after this many tracklets (for quick looks).
    #[arg(long)]
    pub limit: Option<usize>,
}

/// One tracklet's run: the tracker's output for every frame.
#[derive(Clone, Debug)]
pub struct TrackletRun {
    /// The tracklet (labels).
    pub tracklet: Tracklet,
    /// Ground truth boxes in the LiDAR frame, one per frame.
    pub truth: Vec<Box3>,
    /// The tracker's output, one per frame (frame 0 is the given box).
    pub outputs: Vec<TrackOutput>,
    /// Time spent inside the tracker (init + updates).
    pub tracker_time: Duration,
}

/// Builds the tracker to evaluate.
fn make_tracker(kind: TrackerKind) -> Box<dyn SingleTracker + Send> {
    match kind {
        TrackerKind::Baseline => Box::new(BaselineTracker::new(BaselineConfig::default())),
    }
}

/// Runs one tracklet through a fresh tracker.
pub fn run_tracklet(
    dir: &TrackingDir,
    calib: &Calib,
    tracklet: &Tracklet,
    kind: TrackerKind,
) -> Result<TrackletRun, KittiError> {
    let mut tracker = make_tracker(kind);
    let mut truth = Vec::with_capacity(tracklet.frames.len());
    let mut outputs = Vec::with_capacity(tracklet.frames.len());
    let mut tracker_time = Duration::ZERO;
    for (i, label) in tracklet.frames.iter().enumerate() {
        let gt = label.label.to_lidar_box(calib, Rectification::Ignore);
        let points = dir.points(tracklet.scene, label.frame)?;
        let frame = Frame {
            points: &points,
            image: None,
            calib: Some(calib),
            timestamp_us: label.frame as u64 * FRAME_PERIOD_US,
        };
        let start = Instant::now();
        let out = if i == 0 {
            // A label the tracker refuses (NaN, zero size) is a data error:
            // score the tracklet as lost from the start rather than abort.
            match tracker.init(&frame, gt) {
                Ok(()) => TrackOutput {
                    bbox: gt,
                    confidence: 1.0,
                    state: TrackState::Tracking,
                },
                Err(_) => TrackOutput {
                    bbox: gt,
                    confidence: 0.0,
                    state: TrackState::Lost,
                },
            }
        } else {
            tracker.update(&frame, None)
        };
        tracker_time += start.elapsed();
        truth.push(gt);
        outputs.push(out);
    }
    Ok(TrackletRun {
        tracklet: tracklet.clone(),
        truth,
        outputs,
        tracker_time,
    })
}

/// Scores one run: its OPE counters and its Lost frames.
pub fn score(run: &TrackletRun) -> (Ope, usize) {
    let mut ope = Ope::new();
    let mut lost = 0;
    for (i, (gt, out)) in run.truth.iter().zip(&run.outputs).enumerate() {
        if i == 0 {
            // The given box: IoU 1 and distance 0 by definition, as Open3DSOT counts it.
            ope.add(1.0, 0.0);
        } else {
            ope.add(iou_3d(&out.bbox, gt), center_distance(&out.bbox, gt));
        }
        lost += usize::from(out.state == TrackState::Lost);
    }
    (ope, lost)
}

/// Runs the whole evaluation, both cores, with a progress bar on stderr.
pub fn evaluate(
    args: &EvalArgs,
) -> Result<(Vec<TrackletRun>, EvalReport), Box<dyn std::error::Error>> {
    use rayon::prelude::*;
    let dir = match KittiDir::open(&args.data)? {
        KittiDir::Tracking(d) => d,
        KittiDir::Object(_) => {
            return Err(format!(
                "{}: eval needs a tracking folder (label_02/, velodyne/SSSS/)",
                args.data.display()
            )
            .into())
        }
    };
    let category = Category::from_name(&args.category);
    let mut tracklets: Vec<Tracklet> = read_tracklets(&dir, &args.scenes.0)?
        .into_iter()
        .filter(|t| t.category == category)
        .collect();
    if let Some(n) = args.limit {
        tracklets.truncate(n);
    }
    if tracklets.is_empty() {
        return Err(format!(
            "no {} tracklets in scenes {:?} of {}",
            args.category,
            args.scenes.0,
            args.data.display()
        )
        .into());
    }
    let calibs = args
        .scenes
        .0
        .iter()
        .map(|&s| dir.calib(s).map(|c| (s, c)))
        .collect::<Result<std::collections::BTreeMap<_, _>, _>>()?;
    let frames: u64 = tracklets.iter().map(|t| t.frames.len() as u64).sum();
    let bar = indicatif::ProgressBar::new(frames);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{prefix} [{bar:40}] {pos}/{len} frames, ETA {eta}",
        )
        .expect("the template is valid")
        .progress_chars("=> "),
    );
    bar.set_prefix("eval");
    let wall = Instant::now();
    let runs = tracklets
        .par_iter()
        .map(|t| {
            let run = run_tracklet(&dir, &calibs[&t.scene], t, args.tracker);
            bar.inc(t.frames.len() as u64);
            run
        })
        .collect::<Result<Vec<_>, _>>()?;
    bar.finish_and_clear();
    let report = EvalReport::new(args, &runs, wall.elapsed());
    Ok((runs, report))
}

/// Runs `pvtrack eval`.
pub fn run_eval(args: &EvalArgs) -> Result<(), Box<dyn std::error::Error>> {
    let (runs, report) = evaluate(args)?;
    if let Some(dir) = &args.results {
        report::write_results(dir, &runs, &TrackingDir::new(&args.data))?;
    }
    if args.plot {
        let written = plot::write_curves(&args.out, &report)?;
        for p in written {
            eprintln!("wrote {}", p.display());
        }
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", report.table());
    }
    Ok(())
}
