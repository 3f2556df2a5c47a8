//! `pvtrack eval`: One Pass Evaluation over every tracklet of a KITTI
//! tracking folder, exactly on Open3DSOT's protocol (see DESIGN.md): the
//! tracker is given the first labelled box of each tracklet and then each
//! following labelled scan; every frame, the first included, is scored by
//! 3D IoU and centre distance against the label; frames are pooled.

pub mod bias;
pub mod camera_view;
pub mod odometry;
pub mod plot;
pub mod render;
mod report;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use pvtrack_geometry::{center_distance, iou_3d, Box3, Calib};
use pvtrack_tracker::baseline::{BaselineConfig, BaselineTracker};
use pvtrack_tracker::metrics::Ope;
use pvtrack_tracker::pvtrack::{PvStorage, PvTracker, PvTrackerConfig};
use pvtrack_tracker::{Frame, ImageView, SingleTracker, TrackOutput, TrackState};

use crate::flag_value::f32_where;
use crate::model::{ModelFile, SHIPPED_MODEL};

use crate::kitti::{
    read_tracklets, Category, KittiDir, KittiError, Rectification, SceneList, TrackingDir, Tracklet,
};

pub use odometry::{parse_odometry, read_odometry, OdometryLog};
pub use report::{EvalReport, InView, TrackletReport};

/// Scan period of a KITTI tracking sequence (10 Hz), microseconds.
pub const FRAME_PERIOD_US: u64 = 100_000;

/// Which tracker to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum TrackerKind {
    /// The PVTrack network (`--model`, by default the shipped one).
    Pvtrack,
    /// The classical baseline: clustering + nearest association + Kalman filter.
    Baseline,
}

/// A stage the PVTrack tracker can run without (the paper's Table III ablations).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum AblationSwitch {
    /// Points only: no camera.
    NoImage,
    /// Camera + depth only: no point branch.
    NoPoints,
    /// No Siamese point-video transformer: tokens go straight to the HPN.
    NoSpvt,
    /// No human size priors on the proposals.
    NoPriors,
    /// No anti-shake compensation.
    NoAntiShake,
}

/// The PVTrack tracker's settings with `switches` off.
pub fn ablated(switches: &[AblationSwitch]) -> PvTrackerConfig {
    let mut config = PvTrackerConfig::DEFAULT;
    for s in switches {
        let a = &mut config.ablation;
        match s {
            AblationSwitch::NoImage => a.image = false,
            AblationSwitch::NoPoints => a.points = false,
            AblationSwitch::NoSpvt => a.spvt = false,
            AblationSwitch::NoPriors => a.priors = false,
            AblationSwitch::NoAntiShake => a.anti_shake = false,
        }
    }
    config
}

/// A finite number ≥ 0 (a radius, a contrast).
fn non_negative(text: &str) -> Result<f32, String> {
    f32_where(text, |v| v.is_finite() && v >= 0.0, "a finite number ≥ 0")
}

/// A finite offset within ±0.5 m (a correction of centimetres, not a jump).
fn small_offset(text: &str) -> Result<f32, String> {
    f32_where(text, |v| v.abs() <= 0.5, "an offset within ±0.5 m")
}

/// A gain in (0, 1].
fn gain(text: &str) -> Result<f32, String> {
    f32_where(text, |v| v > 0.0 && v <= 1.0, "a gain in (0, 1]")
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
    #[arg(long, value_enum, default_value = "pvtrack")]
    pub tracker: TrackerKind,
    /// The weights container for `--tracker pvtrack` (default: the shipped model,
    /// [`SHIPPED_MODEL`]).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Scale every weight of the model by `1 + PERTURB · u`, u uniform in ±1 (seeded by
    /// `--perturb-seed`), for `--tracker pvtrack`: runs with a few seeds at 1e-5 show how much
    /// of a figure is chance.
    #[arg(long)]
    pub perturb: Option<f32>,
    /// The draw of `--perturb`.
    #[arg(long, default_value_t = 1)]
    pub perturb_seed: u64,
    /// Stages to switch off (comma-separated), for `--tracker pvtrack`.
    #[arg(long, value_enum, value_delimiter = ',')]
    pub ablate: Vec<AblationSwitch>,
    /// Override the tracker's heading gain (`PvTrackerConfig::yaw_gain`), for `--tracker pvtrack`.
    #[arg(long)]
    pub yaw_gain: Option<f32>,
    /// Override how far the heading turns toward the walking direction
    /// (`PvTrackerConfig::walk_gain`), for `--tracker pvtrack`.
    #[arg(long)]
    pub walk_gain: Option<f32>,
    /// Override the radius within which proposals are blended into the winner's centre
    /// (`PvTrackerConfig::blend_radius`, metres; 0 turns blending off), for `--tracker pvtrack`.
    #[arg(long)]
    pub blend_radius: Option<f32>,
    /// Override the distance from the last position within which a proposal passes the size
    /// priors by height alone (`PvTrackerConfig::footprint_exempt_radius`, metres; 0: never),
    /// for `--tracker pvtrack`.
    #[arg(long, value_parser = non_negative)]
    pub footprint_exempt_radius: Option<f32>,
    /// Override how much of the gap between the paced prediction and the network's centre the
    /// answer takes (`PvTrackerConfig::centre_gain`; 1: the network's centre as it is), for
    /// `--tracker pvtrack`.
    #[arg(long, value_parser = gain)]
    pub centre_gain: Option<f32>,
    /// Override the contrast (grey levels) below which a camera crop is not fed to the network
    /// (`PvTrackerConfig::min_image_contrast`; 0: every crop is), for `--tracker pvtrack`.
    #[arg(long, value_parser = non_negative)]
    pub min_image_contrast: Option<f32>,
    /// Override how far the found centre moves away from the sensor
    /// (`PvTrackerConfig::range_offset`, metres; 0: not moved), for `--tracker pvtrack`.
    #[arg(long, value_parser = small_offset, allow_negative_numbers = true)]
    pub range_offset: Option<f32>,
    /// Override the distance from where the pace puts a hidden person beyond which the
    /// network's answer is refused (`PvTrackerConfig::occlusion_radius`, metres; 0: never),
    /// for `--tracker pvtrack`.
    #[arg(long, value_parser = non_negative)]
    pub occlusion_radius: Option<f32>,
    /// Override the largest ambiguity of a scan match used to move the box when no odometry is
    /// given (`PvTrackerConfig::match_ambiguity`; 0: no scan matching), for `--tracker pvtrack`.
    #[arg(long, value_parser = non_negative)]
    pub match_ambiguity: Option<f32>,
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
    /// Write every frame's overlay (camera with the boxes, bird's-eye view) into this folder.
    #[arg(long)]
    pub render: Option<PathBuf>,
    /// Stop after this many tracklets (for quick looks).
    #[arg(long)]
    pub limit: Option<usize>,
    /// Withhold the robot's odometry (`odometry/SSSS.txt`) from the tracker, as when its IMU
    /// and wheel feed is down: no ego-motion and no levelling of the scan.
    #[arg(long)]
    pub no_odometry: bool,
}

impl EvalArgs {
    /// PVTrack with `model` and its default settings on the pedestrians of `scenes` in `data`,
    /// a text report and nothing written: `pvtrack eval`'s defaults.
    pub fn pvtrack(data: PathBuf, scenes: SceneList, model: PathBuf) -> Self {
        Self {
            data,
            scenes,
            category: "Pedestrian".into(),
            tracker: TrackerKind::Pvtrack,
            model: Some(model),
            perturb: None,
            perturb_seed: 1,
            ablate: Vec::new(),
            yaw_gain: None,
            walk_gain: None,
            blend_radius: None,
            footprint_exempt_radius: None,
            centre_gain: None,
            min_image_contrast: None,
            range_offset: None,
            occlusion_radius: None,
            match_ambiguity: None,
            json: false,
            plot: false,
            out: PathBuf::from("out/eval"),
            results: None,
            render: None,
            limit: None,
            no_odometry: false,
        }
    }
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
    /// Whether the camera sees the person, one per frame ([`camera_view::sees`]; never when the
    /// folder has no images).
    pub in_view: Vec<bool>,
    /// Time spent inside the tracker (init + updates).
    pub tracker_time: Duration,
}

/// Runs one tracklet through a fresh tracker of the kind `args` names.
fn run_tracklet_with(
    dir: &TrackingDir,
    calib: &Calib,
    tracklet: &Tracklet,
    args: &EvalArgs,
    model: Option<&ModelFile>,
) -> Result<TrackletRun, Box<dyn std::error::Error + Send + Sync>> {
    match (args.tracker, model) {
        (TrackerKind::Baseline, _) => {
            let mut tracker = Box::new(BaselineTracker::new(BaselineConfig::default()));
            let feeds = Feeds {
                image: false,
                odometry: !args.no_odometry,
            };
            Ok(run_tracklet(dir, calib, tracklet, tracker.as_mut(), feeds)?)
        }
        (TrackerKind::Pvtrack, Some(model)) => {
            let network = model.network().map_err(|e| e.to_string())?;
            let mut storage = Box::new(PvStorage::new());
            let mut config = ablated(&args.ablate);
            if let Some(gain) = args.yaw_gain {
                config.yaw_gain = gain;
            }
            if let Some(gain) = args.walk_gain {
                config.walk_gain = gain;
            }
            if let Some(radius) = args.blend_radius {
                config.blend_radius = radius;
            }
            if let Some(radius) = args.footprint_exempt_radius {
                config.footprint_exempt_radius = radius;
            }
            if let Some(gain) = args.centre_gain {
                config.centre_gain = gain;
            }
            if let Some(contrast) = args.min_image_contrast {
                config.min_image_contrast = contrast;
            }
            if let Some(offset) = args.range_offset {
                config.range_offset = offset;
            }
            if let Some(radius) = args.occlusion_radius {
                config.occlusion_radius = radius;
            }
            if let Some(ambiguity) = args.match_ambiguity {
                config.match_ambiguity = ambiguity;
            }
            let mut tracker = Box::new(PvTracker::new(network, &mut storage, config));
            let feeds = Feeds {
                image: config.ablation.image,
                odometry: !args.no_odometry,
            };
            Ok(run_tracklet(dir, calib, tracklet, tracker.as_mut(), feeds)?)
        }
        (TrackerKind::Pvtrack, None) => Err("the PVTrack tracker needs a model".into()),
    }
}

/// What a tracklet's scans come with, where the folder has it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Feeds {
    /// Each scan's camera frame (`image_02`).
    pub image: bool,
    /// The robot's odometry (`odometry/SSSS.txt`).
    pub odometry: bool,
}

/// Runs one tracklet through `tracker` (freshly made): init on the first
/// labelled scan, update on each following one, each scan with what `feeds`
/// asks for and the folder has.
pub fn run_tracklet(
    dir: &TrackingDir,
    calib: &Calib,
    tracklet: &Tracklet,
    tracker: &mut dyn SingleTracker,
    feeds: Feeds,
) -> Result<TrackletRun, KittiError> {
    let mut truth = Vec::with_capacity(tracklet.frames.len());
    let mut outputs = Vec::with_capacity(tracklet.frames.len());
    let mut in_view = Vec::with_capacity(tracklet.frames.len());
    let image_paths: Vec<_> = tracklet
        .frames
        .iter()
        .map(|label| dir.image_path(tracklet.scene, label.frame))
        .collect();
    // Whether or not the tracker is fed the images: the frames are the same frames.
    let image_size = camera_view::image_size(image_paths.iter().map(|p| p.as_path()));
    let mut tracker_time = Duration::ZERO;
    let odometry = if feeds.odometry {
        read_odometry(&dir.odometry_path(tracklet.scene))?
    } else {
        OdometryLog::new()
    };
    for (i, (label, image_path)) in tracklet.frames.iter().zip(&image_paths).enumerate() {
        let gt = label.label.to_lidar_box(calib, Rectification::Ignore);
        let points = dir.points(tracklet.scene, label.frame)?;
        let image = if feeds.image && image_path.exists() {
            Some(dir.image(tracklet.scene, label.frame)?)
        } else {
            None
        };
        let view = image.as_ref().and_then(|im| {
            let (w, h) = (
                u16::try_from(im.width()).ok()?,
                u16::try_from(im.height()).ok()?,
            );
            ImageView::new(w, h, im.as_raw()).ok()
        });
        let frame = Frame {
            points: &points,
            image: view,
            calib: Some(calib),
            timestamp_us: label.frame as u64 * FRAME_PERIOD_US,
        };
        let start = Instant::now();
        let out = if i == 0 {
            // A label the tracker refuses (NaN, zero size) is a data error:
            // score the tracklet as lost from the start rather than abort.
            match tracker.start(&frame, gt) {
                Ok(out) => out,
                Err(_) => TrackOutput {
                    bbox: gt,
                    confidence: 0.0,
                    state: TrackState::Lost,
                },
            }
        } else {
            tracker.update(&frame, odometry.get(&label.frame))
        };
        tracker_time += start.elapsed();
        in_view.push(image_size.is_some_and(|size| camera_view::sees(calib, &gt, size)));
        truth.push(gt);
        outputs.push(out);
    }
    Ok(TrackletRun {
        tracklet: tracklet.clone(),
        truth,
        outputs,
        in_view,
        tracker_time,
    })
}

/// One run's scores.
#[derive(Clone, Debug)]
pub struct RunScore {
    /// The OPE counters.
    pub ope: Ope,
    /// Frames the tracker answered Lost (its own verdict).
    pub lost: usize,
    /// Frames whose box shares no volume with the person's (IoU 0, or no box at all): the
    /// tracker has lost them whatever state it reports. This is VOT's failure; the given first
    /// box is never one.
    pub off_target: usize,
    /// The OPE counters of the frames the camera sees the person in.
    pub in_view: Ope,
}

/// Scores one run: its OPE counters, its Lost frames and its frames off target.
pub fn score(run: &TrackletRun) -> RunScore {
    let (mut ope, mut in_view) = (Ope::new(), Ope::new());
    let (mut lost, mut off_target) = (0, 0);
    for (i, (gt, out)) in run.truth.iter().zip(&run.outputs).enumerate() {
        // The given box: IoU 1 and distance 0 by definition, as Open3DSOT counts it.
        let (iou, distance) = if i == 0 {
            (1.0, 0.0)
        } else {
            let iou = iou_3d(&out.bbox, gt);
            // A NaN overlap (a box that is not there) is off target too.
            off_target += usize::from(iou.is_nan() || iou <= 0.0);
            (iou, center_distance(&out.bbox, gt))
        };
        ope.add(iou, distance);
        if run.in_view.get(i) == Some(&true) {
            in_view.add(iou, distance);
        }
        lost += usize::from(out.state == TrackState::Lost);
    }
    RunScore {
        ope,
        lost,
        off_target,
        in_view,
    }
}

/// The tracking folder `data`; an object-detection folder is refused, naming `command`.
pub fn open_tracking(
    data: &std::path::Path,
    command: &str,
) -> Result<TrackingDir, Box<dyn std::error::Error>> {
    match KittiDir::open(data)? {
        KittiDir::Tracking(d) => Ok(d),
        KittiDir::Object(_) => Err(format!(
            "{}: {command} needs a tracking folder (label_02/, velodyne/SSSS/)",
            data.display()
        )
        .into()),
    }
}

/// The `category` tracklets of `scenes` in `dir`, scene by scene.
pub fn tracklets_of(
    dir: &TrackingDir,
    scenes: &[u32],
    category: &Category,
) -> Result<Vec<Tracklet>, KittiError> {
    Ok(read_tracklets(dir, scenes)?
        .into_iter()
        .filter(|t| t.category == *category)
        .collect())
}

/// Runs the whole evaluation `args` asks for.
pub fn evaluate(
    args: &EvalArgs,
) -> Result<(Vec<TrackletRun>, EvalReport), Box<dyn std::error::Error>> {
    let dir = open_tracking(&args.data, "eval")?;
    let category = Category::from_name(&args.category);
    let mut tracklets = tracklets_of(&dir, &args.scenes.0, &category)?;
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
    let model = load_model(args)?;
    evaluate_model(args, &dir, &tracklets, model.as_ref())
}

/// The model `args` names, perturbed as they ask; `None` for the baseline.
fn load_model(args: &EvalArgs) -> Result<Option<ModelFile>, Box<dyn std::error::Error>> {
    if args.perturb.is_some() && args.tracker != TrackerKind::Pvtrack {
        return Err("--perturb scales a model's weights: it needs --tracker pvtrack".into());
    }
    if args.model.is_some() && args.tracker != TrackerKind::Pvtrack {
        return Err("--model names PVTrack's weights: the baseline has none".into());
    }
    Ok(match args.tracker {
        TrackerKind::Pvtrack => {
            let shipped = PathBuf::from(SHIPPED_MODEL);
            let m = ModelFile::read(args.model.as_ref().unwrap_or(&shipped))?;
            m.network()?; // fail once, up front, on a bad file
            match args.perturb {
                Some(relative) => Some(
                    m.perturbed(relative, args.perturb_seed)
                        .map_err(|e| format!("--perturb: {e}"))?,
                ),
                None => Some(m),
            }
        }
        TrackerKind::Baseline => None,
    })
}

/// Runs `tracklets` of `dir` through the tracker `args` names with `model` (both cores, a
/// progress bar on stderr) and scores them.
pub fn evaluate_model(
    args: &EvalArgs,
    dir: &TrackingDir,
    tracklets: &[Tracklet],
    model: Option<&ModelFile>,
) -> Result<(Vec<TrackletRun>, EvalReport), Box<dyn std::error::Error>> {
    use rayon::prelude::*;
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
            let run = run_tracklet_with(dir, &calibs[&t.scene], t, args, model);
            bar.inc(t.frames.len() as u64);
            run
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| e as Box<dyn std::error::Error>)?;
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
    if let Some(dir) = &args.render {
        let written = render::render_runs(dir, &TrackingDir::new(&args.data), &runs)?;
        eprintln!("wrote {} overlays into {}", written.len(), dir.display());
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

#[cfg(test)]
mod tests {
    use super::bias::tests::{person, run};
    use super::*;

    #[test]
    fn off_target_counts_the_boxes_that_miss_the_person_whatever_the_state() {
        let truth: Vec<_> = (0..6).map(|i| person(8.0, 0.2 * i as f32, 0.0)).collect();
        let mut answers = truth.clone();
        answers[0].center[0] += 5.0; // the given box: never off target
        answers[1].center[0] += 0.3; // overlapping: on target
        answers[2].center[0] += 1.5; // beside the person, Tracking: off target
        answers[3].center[2] = f32::NAN; // no box at all: off target
        answers[4].center[0] += 0.79; // 1 cm of overlap along the 0.8 m length: on target
        let mut r = run(truth, answers);
        r.outputs[5].state = TrackState::Lost; // Lost on the person: Lost, not off target
        let s = score(&r);
        assert_eq!((s.lost, s.off_target), (1, 2));
        assert_eq!(s.ope.frames(), 6);
    }

    #[test]
    fn in_view_pools_only_the_frames_the_camera_sees() {
        let truth: Vec<_> = (0..4).map(|i| person(8.0, 0.2 * i as f32, 0.0)).collect();
        let mut answers = truth.clone();
        answers[2].center[0] += 1.5; // off target, out of view
        answers[3].center[0] += 0.2; // in view, overlapping
        let mut r = run(truth, answers);
        r.in_view = vec![true, false, false, true];
        let s = score(&r);
        assert_eq!((s.ope.frames(), s.in_view.frames()), (4, 2));
        // The miss is outside the camera's view: the frames in view score higher.
        assert!(s.in_view.success() > s.ope.success());
        let mut seen_only = Ope::new();
        seen_only.add(1.0, 0.0);
        let (gt, out) = (&r.truth[3], &r.outputs[3].bbox);
        seen_only.add(iou_3d(out, gt), center_distance(out, gt));
        assert_eq!(s.in_view, seen_only);
        // No flags (a folder without images): nothing in view.
        r.in_view.clear();
        assert_eq!(score(&r).in_view.frames(), 0);
    }
}
