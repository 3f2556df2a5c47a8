//! Starting "ahead" against starting on the true box, on the simulated robot scenes
//! ([`pvtrack_tracker::latch`]): a measurement, run by hand.
//!
//! For every scenario and each seed (21–25 unless given: nothing was tuned on them), simulates
//! the robot scene (`pvtrack sim robot`, 100 frames), then follows the person the robot follows
//! (track 0) twice with the same tracker, as `pvtrack eval` runs a tracklet: started on their
//! labelled box at the first scan, and started on the box [`Latch`] answers at that scan for
//! the aim `ahead` (5 m, 0°). Prints per scene whether the latch picked them (its box nearer
//! their centre than anyone else's, within 0.5 m) and both Successes, then the fraction picked
//! and the mean Successes.
//!
//! The run started on the labelled box scores its first frame as the given box (IoU 1), as
//! `pvtrack eval` does; the run started ahead scores its first frame by the latched box's own
//! overlap, and a scene where nothing was latched scores 0 on every frame.
//!
//! At 2ccd61b (shipped model, seeds 21–25, 35 scenes, two cores, about 3 minutes with the
//! scenes already simulated; 25 s a scene to simulate): picked in 35 of 35; mean Success 74.1
//! from the true box, 71.6 ahead (−2.5; per scenario −1.8 to −3.6). The box's size is most of
//! the gap: the simulator labels people 0.55 × 0.80 m, the latch answers the measured width
//! and KITTI's mean length (0.87 m), which caps every frame's overlap near 0.86. With KITTI's
//! mean footprint (0.66 × 0.87 m) instead of the measured width, −5.0 (34 scenes). With main's
//! retrained model (cae4d22, merged at a056e77): 35 of 35; 75.1 from the true box, 72.4 ahead
//! (−2.7; per scenario −1.1 to −4.7).
//!
//! ```text
//! LATCH_WORK=/tmp/latch cargo test -p pvtrack-std --test latch_measure -- --ignored --nocapture
//! ```

use std::path::{Path, PathBuf};

use pvtrack_cli::eval::{ablated, run_tracklet, score, Feeds, TrackletRun};
use pvtrack_cli::sim_cli::{sim_robot, RobotOdometry, SimRobotArgs};
use pvtrack_geometry::{center_distance, iou_3d, Box3};
use pvtrack_sim::robot::TARGET_ID;
use pvtrack_sim::{RobotLidar, SCENARIOS};
use pvtrack_std::kitti::{read_tracklets, Rectification, TrackingDir};
use pvtrack_std::model::ModelFile;
use pvtrack_tracker::baseline::{BaselineConfig, BaselineTracker};
use pvtrack_tracker::latch::{Aim, Latch, LatchError};
use pvtrack_tracker::metrics::Ope;
use pvtrack_tracker::pvtrack::{PvStorage, PvTracker};
use pvtrack_tracker::{Frame, Odometry, SingleTracker, TrackError, TrackOutput, TrackState};

type Error = Box<dyn std::error::Error + Send + Sync>;

/// A tracker started on the person [`Latch`] finds along `aim`, whatever box it is given.
struct Latched<'t> {
    inner: &'t mut dyn SingleTracker,
    latch: Box<Latch>,
    aim: Aim,
    /// What the latch answered at the start.
    found: Option<Result<Box3, LatchError>>,
}

impl SingleTracker for Latched<'_> {
    fn init(&mut self, frame: &Frame<'_>, _given: Box3) -> Result<(), TrackError> {
        let found = self.latch.find(frame.points, &self.aim);
        self.found = Some(found);
        self.inner
            .init(frame, found.map_err(|_| TrackError::InvalidBox)?)
    }

    fn start(&mut self, frame: &Frame<'_>, given: Box3) -> Result<TrackOutput, TrackError> {
        self.init(frame, given)?;
        Ok(TrackOutput {
            bbox: self.found.and_then(Result::ok).unwrap_or(given),
            confidence: 1.0,
            state: TrackState::Tracking,
        })
    }

    fn update(&mut self, frame: &Frame<'_>, odometry: Option<&Odometry>) -> TrackOutput {
        self.inner.update(frame, odometry)
    }
}

/// Success of a run started ahead: every frame by its own overlap, the first included; 0 on
/// every frame when nothing was latched.
fn success_ahead(run: &TrackletRun, latched: bool) -> f32 {
    let mut ope = Ope::new();
    for (gt, out) in run.truth.iter().zip(&run.outputs) {
        if latched {
            ope.add(iou_3d(&out.bbox, gt), center_distance(&out.bbox, gt));
        } else {
            ope.add(0.0, f32::INFINITY);
        }
    }
    ope.success()
}

/// Whether `picked` is the person `truth[k]` (as tests/latch.rs counts it).
fn picks(picked: &Box3, truth: &[Box3], k: usize) -> bool {
    let d = |b: &Box3| (b.center[0] - picked.center[0]).hypot(b.center[1] - picked.center[1]);
    let own = d(&truth[k]);
    own <= 0.5 && truth.iter().enumerate().all(|(i, b)| i == k || d(b) > own)
}

fn scene_dir(work: &Path, scenario: &str, seed: u64) -> Result<PathBuf, Error> {
    let out = work.join(format!("{scenario}-{seed}"));
    if !out.join("label_02").exists() {
        let args = SimRobotArgs {
            scenario: scenario.to_string(),
            seed,
            out: out.clone(),
            lidar: RobotLidar::Vlp16,
            frames: 100,
            preview: false,
            shake_deg: None,
            shake_hz: None,
            odometry: RobotOdometry::Exact,
        };
        sim_robot(&args, false)?;
    }
    Ok(out)
}

/// Runs `tracklet` on a fresh tracker (PVTrack on `model`, else the baseline), started by the
/// label, or by the latch when `aim` is given; answers the run and the latch's answer.
fn follow(
    dir: &TrackingDir,
    tracklet: &pvtrack_std::kitti::Tracklet,
    model: Option<&ModelFile>,
    aim: Option<Aim>,
) -> Result<(TrackletRun, Option<Result<Box3, LatchError>>), Error> {
    let calib = dir.calib(tracklet.scene)?;
    let mut storage = Box::new(PvStorage::new());
    let config = ablated(&[]);
    let (mut pv, mut baseline);
    let (tracker, feeds): (&mut dyn SingleTracker, Feeds) = match model {
        Some(m) => {
            pv = Box::new(PvTracker::new(m.network()?, &mut storage, config));
            let feeds = Feeds {
                image: config.ablation.image,
                odometry: true,
            };
            (pv.as_mut(), feeds)
        }
        None => {
            baseline = Box::new(BaselineTracker::new(BaselineConfig::default()));
            let feeds = Feeds {
                image: false,
                odometry: true,
            };
            (baseline.as_mut(), feeds)
        }
    };
    match aim {
        None => Ok((run_tracklet(dir, &calib, tracklet, tracker, feeds)?, None)),
        Some(aim) => {
            let mut latched = Latched {
                inner: tracker,
                latch: Box::new(Latch::new()),
                aim,
                found: None,
            };
            let run = run_tracklet(dir, &calib, tracklet, &mut latched, feeds)?;
            Ok((run, latched.found))
        }
    }
}

/// The table: run with `--ignored --nocapture`; LATCH_WORK (the scenes' folder, kept between
/// runs; a temporary one otherwise), LATCH_MODEL (`baseline` or a weights container; the
/// shipped `models/pvtrack.pvw` otherwise), LATCH_SEEDS (default `21 22 23 24 25`).
#[test]
#[ignore = "a measurement: minutes on two cores"]
fn ahead_against_the_true_box_on_every_scenario() -> Result<(), Error> {
    let tmp = tempfile::tempdir()?;
    let work =
        std::env::var_os("LATCH_WORK").map_or_else(|| tmp.path().to_path_buf(), PathBuf::from);
    let model_arg = std::env::var("LATCH_MODEL")
        .unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/../models/pvtrack.pvw").into());
    let model = match model_arg.as_str() {
        "baseline" => None,
        path => Some(ModelFile::read(Path::new(path))?),
    };
    let seeds: Vec<u64> = std::env::var("LATCH_SEEDS")
        .unwrap_or_else(|_| "21 22 23 24 25".into())
        .split_whitespace()
        .map(str::parse)
        .collect::<Result<_, _>>()?;
    std::fs::create_dir_all(&work)?;
    println!("tracker: {model_arg}; aim: ahead (5 m, 0°) at the first scan");
    println!(
        "{:>14} {:>4}  {:<7} {:>9} {:>9}  latch",
        "scenario", "seed", "picked", "true box", "ahead"
    );
    let (mut picked, mut scenes, mut sum_true, mut sum_ahead) = (0, 0, 0.0f64, 0.0f64);
    for scenario in SCENARIOS {
        for &seed in &seeds {
            let dir = TrackingDir::new(&scene_dir(&work, scenario, seed)?);
            let tracklets = read_tracklets(&dir, &[0])?;
            let Some(target) = tracklets.iter().find(|t| t.track_id == TARGET_ID) else {
                return Err(format!("{scenario} seed {seed}: no track {TARGET_ID}").into());
            };
            // Everyone labelled at the target's first frame, the target among them.
            let calib = dir.calib(0)?;
            let first = target.frames[0].frame;
            let mut truth = Vec::new();
            let mut k = 0;
            for t in &tracklets {
                if let Some(l) = t.frames.iter().find(|l| l.frame == first) {
                    if t.track_id == TARGET_ID {
                        k = truth.len();
                    }
                    truth.push(l.label.to_lidar_box(&calib, Rectification::Ignore));
                }
            }
            let (given, _) = follow(&dir, target, model.as_ref(), None)?;
            let (ahead, found) = follow(&dir, target, model.as_ref(), Some(Aim::AHEAD))?;
            let found = found.ok_or("the latched run never started")?;
            let ok = found.as_ref().is_ok_and(|b| picks(b, &truth, k));
            let s_true = score(&given).ope.success();
            let s_ahead = success_ahead(&ahead, found.is_ok());
            let what = match &found {
                Ok(b) => format!(
                    "box at ({:.2}, {:.2}) h {:.2}",
                    b.center[0], b.center[1], b.h
                ),
                Err(e) => e.to_string(),
            };
            println!(
                "{scenario:>14} {seed:>4}  {:<7} {s_true:>9.1} {s_ahead:>9.1}  {what}",
                if ok { "yes" } else { "NO" }
            );
            picked += usize::from(ok);
            scenes += 1;
            sum_true += f64::from(s_true);
            sum_ahead += f64::from(s_ahead);
        }
    }
    let n = scenes.max(1) as f64;
    println!(
        "picked the followed person in {picked} of {scenes} scenes ({:.1} %); mean Success: true box {:.1}, ahead {:.1} ({:+.1})",
        100.0 * picked as f64 / n,
        sum_true / n,
        sum_ahead / n,
        (sum_ahead - sum_true) / n
    );
    Ok(())
}
