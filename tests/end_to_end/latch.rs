//! Latching on the person to follow ([`pvtrack_tracker::latch`]) on scenes nobody tuned it on:
//! the simulated robot scenes of every scenario (seeds 21–25), started "ahead" at the first
//! scan, and the real PandaSet scenes, pointed at each labelled pedestrian.

use pvtrack_cli::replay::{track_scans, TrackArgs};
use pvtrack_geometry::{Box3, Point};
use pvtrack_sim::robot::TARGET_ID;
use pvtrack_sim::{RobotLidar, RobotSim, Scenario, SCENARIOS};
use pvtrack_std::kitti::{read_calib, Category, Rectification, TrackingDir};
use pvtrack_std::lidar::scan::Scan;
use pvtrack_std::lidar::{LidarPoint, ReturnType};
use pvtrack_testkit::data::require;
use pvtrack_tracker::config::{LATCH_SEEK_SCANS, PRIOR_FULL_SCAN_POINTS, PRIOR_HEIGHT};
use pvtrack_tracker::latch::{Aim, Latch, LatchError};

/// Seeds no constant of the latch was chosen on.
const SEEDS: [u64; 5] = [21, 22, 23, 24, 25];

/// Whether `picked` is the person `truth[k]`: its centre nearer theirs than anyone else's, and
/// within half a metre of it (horizontally).
fn picks(picked: &Box3, truth: &[Box3], k: usize) -> bool {
    let d = |b: &Box3| (b.center[0] - picked.center[0]).hypot(b.center[1] - picked.center[1]);
    let own = d(&truth[k]);
    own <= 0.5 && truth.iter().enumerate().all(|(i, b)| i == k || d(b) > own)
}

fn describe(r: &Result<Box3, LatchError>) -> String {
    match r {
        Ok(b) => format!(
            "box at ({:.2}, {:.2}, {:.2}) h {:.2}",
            b.center[0], b.center[1], b.center[2], b.h
        ),
        Err(e) => e.to_string(),
    }
}

#[test]
fn ahead_at_the_first_scan_picks_the_followed_person_in_the_simulated_robot_scenes() {
    let mut latch = Box::new(Latch::new());
    let (mut picked, mut scenes) = (0, 0);
    for name in SCENARIOS {
        for seed in SEEDS {
            let scenario = Scenario::named(name).unwrap();
            let sim = RobotSim::new(scenario, RobotLidar::Vlp16, 1, seed).unwrap();
            let frame = sim.lidar_frame(0);
            let scan = frame.scan.expect("the first scan is never dropped");
            let truth: Vec<Box3> = frame.objects.iter().map(|o| o.bbox).collect();
            let target = frame
                .objects
                .iter()
                .position(|o| o.track_id == TARGET_ID)
                .unwrap();
            let answer = latch.find(&scan.points, &Aim::AHEAD);
            let ok = answer.as_ref().is_ok_and(|b| picks(b, &truth, target));
            let t = truth[target].center;
            println!(
                "{name:>14} seed {seed}: target at ({:.2}, {:.2}), {} -> {}",
                t[0],
                t[1],
                describe(&answer),
                if ok { "picked" } else { "MISSED" }
            );
            picked += usize::from(ok);
            scenes += 1;
        }
    }
    println!("picked the followed person in {picked} of {scenes} scenes");
    assert!(picked * 100 >= 95 * scenes, "{picked} of {scenes}");
}

/// The labelled pedestrians of a PandaSet scene's frame, as LiDAR-frame boxes, with how many
/// returns lie inside each and how high those returns reach over their lowest.
fn pedestrians(dir: &TrackingDir, scene: u32, frame: u32) -> (Vec<Point>, Vec<(Box3, usize, f32)>) {
    let calib = read_calib(&dir.calib_path(scene)).unwrap();
    let points = dir.points(scene, frame).unwrap();
    let boxes = dir
        .labels(scene)
        .unwrap()
        .into_iter()
        .filter(|l| l.frame == frame && l.label.category == Category::Pedestrian)
        .map(|l| {
            let b = l.label.to_lidar_box(&calib, Rectification::Ignore);
            let (mut n, mut lo, mut hi) = (0, f32::INFINITY, f32::NEG_INFINITY);
            for p in points.iter().filter(|p| b.contains(p, 1.0, 0.0)) {
                (n, lo, hi) = (n + 1, lo.min(p.z), hi.max(p.z));
            }
            (b, n, (hi - lo).max(0.0))
        })
        .collect();
    (points, boxes)
}

/// Pointed at each labelled pedestrian the LiDAR shows (enough returns for the human priors
/// to bite), at their bearing and range: every one it shows whole (their returns a person's
/// least height tall) within [`NEAR`] is picked. Those whose legs are hidden (behind a parked
/// car) or who stand farther are counted and printed, not asserted: one scan cannot tell an
/// upper body from a bin, and a robot does not start following someone 40 m away.
const NEAR: f32 = 20.0;

#[test]
fn pointed_at_a_labelled_pedestrian_in_pandaset_it_picks_that_person() {
    let Some(root) = require("pandaset") else {
        return;
    };
    let dir = TrackingDir::new(&root);
    let mut latch = Box::new(Latch::new());
    let (mut whole, mut whole_picked, mut hidden, mut hidden_picked) = (0, 0, 0, 0);
    for scene in [1, 2] {
        let mut frames: Vec<u32> = dir.labels(scene).unwrap().iter().map(|l| l.frame).collect();
        frames.sort_unstable();
        frames.dedup();
        for frame in frames {
            let (points, people) = pedestrians(&dir, scene, frame);
            let truth: Vec<Box3> = people.iter().map(|(b, ..)| *b).collect();
            for (k, &(b, inside, span)) in people.iter().enumerate() {
                if inside < PRIOR_FULL_SCAN_POINTS {
                    continue;
                }
                let (x, y) = (b.center[0], b.center[1]);
                let Ok(aim) = Aim::new(x.hypot(y), y.atan2(x)) else {
                    continue;
                };
                let answer = latch.find(&points, &aim);
                let ok = answer.as_ref().is_ok_and(|p| picks(p, &truth, k));
                let shown_whole = span >= PRIOR_HEIGHT.0 && x.hypot(y) <= NEAR;
                println!(
                    "scene {scene} frame {frame}: pedestrian at ({x:.2}, {y:.2}), {inside} returns \
                     {span:.2} m tall ({}), {} -> {}",
                    match (span >= PRIOR_HEIGHT.0, shown_whole) {
                        (_, true) => "whole",
                        (true, false) => "whole, far",
                        (false, _) => "legs hidden",
                    },
                    describe(&answer),
                    if ok { "picked" } else { "MISSED" }
                );
                if shown_whole {
                    (whole, whole_picked) = (whole + 1, whole_picked + usize::from(ok));
                } else {
                    (hidden, hidden_picked) = (hidden + 1, hidden_picked + usize::from(ok));
                }
            }
        }
    }
    println!(
        "picked the pedestrian pointed at: {whole_picked} of {whole} shown whole within {NEAR} m, \
         {hidden_picked} of {hidden} with their legs hidden or farther"
    );
    assert!(whole > 0);
    assert_eq!(whole_picked, whole);
}

/// `frames` scans of a robot scene as a decoder would hand them to `pvtrack replay`.
fn robot_scans(scenario: &str, seed: u64, frames: usize) -> Vec<Scan> {
    let sim = RobotSim::new(
        Scenario::named(scenario).unwrap(),
        RobotLidar::Vlp16,
        frames,
        seed,
    )
    .unwrap();
    (0..frames)
        .filter_map(|k| sim.lidar_frame(k).scan)
        .enumerate()
        .map(|(k, s)| Scan {
            stamp_ns: 1_000_000_000 + k as u64 * 100_000_000,
            points: s
                .points
                .iter()
                .map(|p| LidarPoint {
                    x: p.x,
                    y: p.y,
                    z: p.z,
                    distance: (p.x * p.x + p.y * p.y + p.z * p.z).sqrt(),
                    intensity: (p.intensity.clamp(0.0, 1.0) * 255.0) as u8,
                    ring: 0,
                    azimuth_cdeg: 0,
                    sweep_cdeg: 0,
                    time_ns: 0,
                    return_type: ReturnType::Strongest,
                })
                .collect(),
            sweep_span_cdeg: (0, 35_999),
        })
        .collect()
}

fn track_args(init: &str, results: Option<std::path::PathBuf>) -> TrackArgs {
    TrackArgs {
        init: init.parse().unwrap(),
        model: None,
        link: None,
        images: None,
        camera_calib: None,
        sync_tolerance_ms: 20.0,
        results,
    }
}

#[test]
fn replay_with_init_ahead_starts_on_the_person_and_gives_up_when_nobody_is_there() {
    let scans = robot_scans("open-field", 21, 12);
    let bar = indicatif::ProgressBar::hidden();
    let tmp = tempfile::tempdir().unwrap();
    let csv = tmp.path().join("ahead.csv");
    let ahead = track_scans(
        scans.iter().cloned().map(Ok),
        &track_args("ahead", Some(csv.clone())),
        &bar,
    )
    .unwrap();
    assert_eq!((ahead.seeking, ahead.scans), (0, scans.len()), "{ahead:?}");
    let rows = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(rows.lines().count(), scans.len() + 1);

    // Aimed behind the robot, where nobody stands: the state says Seeking scan after scan, and
    // the run ends with an error naming what it looked for.
    let csv = tmp.path().join("behind.csv");
    let behind = track_scans(
        scans.iter().cloned().map(Ok),
        &track_args("ahead:3:180", Some(csv.clone())),
        &bar,
    );
    let err = behind.unwrap_err().to_string();
    assert!(err.contains("while looking for the person"), "{err}");
    let rows = std::fs::read_to_string(&csv).unwrap();
    assert!(
        rows.lines()
            .skip(1)
            .all(|r| r.split(',').nth(2) == Some("Seeking")),
        "{rows}"
    );

    // Past the bounded number of scans, it gives up.
    let many: Vec<Scan> = (0..LATCH_SEEK_SCANS as usize + 5)
        .map(|k| scans[k % scans.len()].clone())
        .collect();
    let gave_up = track_scans(
        many.into_iter().map(Ok),
        &track_args("ahead:3:180", None),
        &bar,
    );
    let err = gave_up.unwrap_err().to_string();
    assert!(
        err.contains(&format!("no person found in {LATCH_SEEK_SCANS} scans")),
        "{err}"
    );
}
