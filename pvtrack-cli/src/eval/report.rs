//! The evaluation report: overall and per-tracklet scores, as a table, as
//! JSON, and every predicted box as KITTI tracking results.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Duration;

use pvtrack_tracker::metrics::{Ope, THRESHOLDS};
use pvtrack_tracker::TrackState;
use serde::Serialize;

use super::bias::{CentreBias, ON_TARGET};
use super::{score, EvalArgs, RunScore, TrackletRun};
use pvtrack_std::kitti::{
    write_label_02, KittiError, Label, Rectification, TrackLabel, TrackingDir,
};

/// One tracklet's scores.
#[derive(Clone, Debug, Serialize)]
pub struct TrackletReport {
    /// Scene number.
    pub scene: u32,
    /// Track id in the scene.
    pub track_id: i32,
    /// Frames, the first included.
    pub frames: usize,
    /// Success, 0–100.
    pub success: f32,
    /// Precision, 0–100.
    pub precision: f32,
    /// Frames the tracker answered Lost.
    pub lost_frames: usize,
    /// Frames whose box does not touch the person (IoU 0), whatever the tracker answered.
    pub off_target_frames: usize,
    /// Frames the camera sees the person in, the first included.
    pub in_view_frames: u32,
}

/// The scores of the frames the camera sees the person in
/// ([`camera_view::sees`](super::camera_view::sees)), pooled: the frames where fusing the
/// camera can make a difference.
#[derive(Clone, Debug, Serialize)]
pub struct InView {
    /// Frames scored.
    pub frames: u32,
    /// Success over them, 0–100 (0 when there are none).
    pub success: f32,
    /// Precision over them, 0–100.
    pub precision: f32,
}

/// The whole evaluation.
#[derive(Clone, Debug, Serialize)]
pub struct EvalReport {
    /// Tracker evaluated.
    pub tracker: String,
    /// Stages switched off (`--ablate`).
    pub ablations: Vec<String>,
    /// Category evaluated.
    pub category: String,
    /// Scenes evaluated.
    pub scenes: Vec<u32>,
    /// Success over all frames pooled, 0–100.
    pub success: f32,
    /// Precision over all frames pooled, 0–100.
    pub precision: f32,
    /// Frames scored.
    pub frames: u32,
    /// Frames in state Lost.
    pub lost_frames: usize,
    /// Frames whose box does not touch the person (IoU 0): the target lost in fact, whether or
    /// not the tracker knew it.
    pub off_target_frames: usize,
    /// Frames per second of tracker time alone (one thread's view: data
    /// loading and scoring excluded).
    pub fps: f64,
    /// Wall-clock seconds of the whole run (all threads, I/O included).
    pub wall_seconds: f64,
    /// The pooled success curve, 21 values over IoU thresholds 0..1.
    pub success_curve: Vec<f32>,
    /// The pooled precision curve, 21 values over distance thresholds 0..2 m.
    pub precision_curve: Vec<f32>,
    /// The mean horizontal centre error over the frames on target.
    pub centre_bias: CentreBias,
    /// The frames the camera sees the person in.
    pub in_view: InView,
    /// Per tracklet.
    pub tracklets: Vec<TrackletReport>,
}

impl EvalReport {
    /// Scores `runs`.
    pub fn new(args: &EvalArgs, runs: &[TrackletRun], wall: Duration) -> Self {
        let (mut pooled, mut in_view) = (Ope::new(), Ope::new());
        let mut tracklets = Vec::new();
        let (mut lost_frames, mut off_target_frames) = (0, 0);
        let mut tracker_time = Duration::ZERO;
        for run in runs {
            let RunScore {
                ope,
                lost,
                off_target,
                in_view: seen,
            } = score(run);
            pooled.merge(&ope);
            in_view.merge(&seen);
            lost_frames += lost;
            off_target_frames += off_target;
            tracker_time += run.tracker_time;
            tracklets.push(TrackletReport {
                scene: run.tracklet.scene,
                track_id: run.tracklet.track_id,
                frames: run.outputs.len(),
                success: ope.success(),
                precision: ope.precision(),
                lost_frames: lost,
                off_target_frames: off_target,
                in_view_frames: seen.frames(),
            });
        }
        let fps = pooled.frames() as f64 / tracker_time.as_secs_f64().max(1e-9);
        Self {
            tracker: format!("{:?}", args.tracker).to_lowercase(),
            ablations: args.ablate.iter().map(|a| format!("{a:?}")).collect(),
            category: args.category.clone(),
            scenes: args.scenes.0.clone(),
            success: pooled.success(),
            precision: pooled.precision(),
            frames: pooled.frames(),
            lost_frames,
            off_target_frames,
            fps,
            wall_seconds: wall.as_secs_f64(),
            success_curve: pooled.success_curve().to_vec(),
            precision_curve: pooled.precision_curve().to_vec(),
            centre_bias: CentreBias::of_runs(runs),
            in_view: InView {
                frames: in_view.frames(),
                success: in_view.success(),
                precision: in_view.precision(),
            },
            tracklets,
        }
    }

    /// The report as aligned text tables.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "scene  track  frames  success  precision  lost  off  in view"
        );
        for t in &self.tracklets {
            let _ = writeln!(
                s,
                "{:>5}  {:>5}  {:>6}  {:>7.1}  {:>9.1}  {:>4}  {:>3}  {:>7}",
                t.scene,
                t.track_id,
                t.frames,
                t.success,
                t.precision,
                t.lost_frames,
                t.off_target_frames,
                t.in_view_frames
            );
        }
        let _ = writeln!(s);
        let _ = writeln!(s, "tracker    {} {:?}", self.tracker, self.ablations);
        let _ = writeln!(
            s,
            "category   {} ({} tracklets, {} frames, scenes {:?})",
            self.category,
            self.tracklets.len(),
            self.frames,
            self.scenes
        );
        let _ = writeln!(s, "Success    {:.1}", self.success);
        let _ = writeln!(s, "Precision  {:.1}", self.precision);
        let _ = writeln!(s, "Lost       {} frames", self.lost_frames);
        let _ = writeln!(
            s,
            "off target {} frames (the box not touching the person)",
            self.off_target_frames
        );
        let v = &self.in_view;
        let _ = writeln!(
            s,
            "in view    Success {:.1}, Precision {:.1} over the {} frames the camera sees the \
             person in",
            v.success, v.precision, v.frames
        );
        let _ = writeln!(
            s,
            "speed      {:.1} frames/s (tracker only, one thread), {:.1} s wall",
            self.fps, self.wall_seconds
        );
        let b = &self.centre_bias;
        let _ = writeln!(
            s,
            "centre     {:+.1} cm along the heading, {:+.1} cm to its left, {:+.1} cm toward the \
             sensor (mean of {} frames within {ON_TARGET} m)",
            100.0 * b.along,
            100.0 * b.across,
            100.0 * b.toward_sensor,
            b.frames
        );
        debug_assert_eq!(self.success_curve.len(), THRESHOLDS);
        s
    }
}

/// Writes every predicted box as KITTI tracking results: `DIR/SSSS.txt`,
/// label_02 columns plus a score (the tracker's confidence), camera
/// coordinates as KITTI defines them (Open3DSOT's label mapping inverted).
pub fn write_results(
    dir: &Path,
    runs: &[TrackletRun],
    data: &TrackingDir,
) -> Result<(), Box<dyn std::error::Error>> {
    let mut by_scene: BTreeMap<u32, Vec<TrackLabel>> = BTreeMap::new();
    for run in runs {
        let calib = data.calib(run.tracklet.scene)?;
        for (label, out) in run.tracklet.frames.iter().zip(&run.outputs) {
            let mut l = match Label::from_lidar_box(
                run.tracklet.category.clone(),
                &out.bbox,
                &calib,
                Rectification::Ignore,
            ) {
                Ok(l) => l,
                // A box partly behind the camera has no 2D box; KITTI writes -1 for unknown fields.
                Err(_) => fallback_label(&label.label, &out.bbox, &calib),
            };
            l.score = Some(if out.state == TrackState::Lost {
                0.0
            } else {
                out.confidence
            });
            by_scene
                .entry(run.tracklet.scene)
                .or_default()
                .push(TrackLabel {
                    frame: label.frame,
                    track_id: run.tracklet.track_id,
                    label: l,
                });
        }
    }
    for (scene, mut labels) in by_scene {
        labels.sort_by_key(|t| (t.frame, t.track_id));
        let path = dir.join(format!("{scene:04}.txt"));
        write_label_02(&path, &labels)
            .map_err(|e: KittiError| Box::new(e) as Box<dyn std::error::Error>)?;
    }
    Ok(())
}

/// The label of a box that does not project: 3D fields exact, 2D box -1.
fn fallback_label(
    truth: &Label,
    b: &pvtrack_geometry::Box3,
    calib: &pvtrack_geometry::Calib,
) -> Label {
    let cam = calib.velo_to_cam() * b.center_vec();
    Label {
        category: truth.category.clone(),
        truncated: 0.0,
        occluded: 0,
        alpha: -10.0,
        bbox: pvtrack_geometry::Rect {
            left: -1.0,
            top: -1.0,
            right: -1.0,
            bottom: -1.0,
        },
        h: b.h,
        w: b.w,
        l: b.l,
        location: [cam.x, cam.y + 0.5 * b.h, cam.z],
        rotation_y: pvtrack_geometry::wrap_angle(-b.yaw - core::f32::consts::FRAC_PI_2),
        score: None,
    }
}
