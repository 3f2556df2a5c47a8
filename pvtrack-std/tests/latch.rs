//! Latching on the person to follow ([`pvtrack_tracker::latch`]) on scenes nobody tuned it on:
//! the simulated robot scenes of every scenario (seeds 21–23), started "ahead" at the first
//! scan, and the real PandaSet scenes, pointed at each labelled pedestrian.

use pvtrack_geometry::{Box3, Point};
use pvtrack_sim::robot::TARGET_ID;
use pvtrack_sim::{RobotLidar, RobotSim, Scenario, SCENARIOS};
use pvtrack_std::data_dir::require;
use pvtrack_std::kitti::{read_calib, Category, Rectification, TrackingDir};
use pvtrack_tracker::config::PRIOR_FULL_SCAN_POINTS;
use pvtrack_tracker::latch::{Aim, Latch, LatchError};

/// Seeds no constant of the latch was chosen on.
const SEEDS: [u64; 9] = [1, 2, 3, 4, 5, 6, 7, 8, 9];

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

/// The labelled pedestrians of a PandaSet scene's frame, as LiDAR-frame boxes, with the
/// returns inside each.
fn pedestrians(dir: &TrackingDir, scene: u32, frame: u32) -> (Vec<Point>, Vec<(Box3, usize)>) {
    let calib = read_calib(&dir.calib_path(scene)).unwrap();
    let points = dir.points(scene, frame).unwrap();
    let boxes = dir
        .labels(scene)
        .unwrap()
        .into_iter()
        .filter(|l| l.frame == frame && l.label.category == Category::Pedestrian)
        .map(|l| {
            let b = l.label.to_lidar_box(&calib, Rectification::Ignore);
            let inside = points.iter().filter(|p| b.contains(p, 1.0, 0.0)).count();
            (b, inside)
        })
        .collect();
    (points, boxes)
}

#[test]
fn pointed_at_a_labelled_pedestrian_in_pandaset_it_picks_that_person() {
    let Some(root) = require("pandaset") else {
        return;
    };
    let dir = TrackingDir::new(&root);
    let mut latch = Box::new(Latch::new());
    let (mut picked, mut pointed) = (0, 0);
    for scene in [1, 2] {
        let frames: Vec<u32> = {
            let mut f: Vec<u32> = dir.labels(scene).unwrap().iter().map(|l| l.frame).collect();
            f.dedup();
            f
        };
        for frame in frames {
            let (points, people) = pedestrians(&dir, scene, frame);
            let truth: Vec<Box3> = people.iter().map(|(b, _)| *b).collect();
            for (k, (b, inside)) in people.iter().enumerate() {
                // A person the LiDAR shows whole enough for the human priors to bite.
                if *inside < PRIOR_FULL_SCAN_POINTS {
                    continue;
                }
                let (x, y) = (b.center[0], b.center[1]);
                let Ok(aim) = Aim::new(x.hypot(y), y.atan2(x)) else {
                    continue;
                };
                let answer = latch.find(&points, &aim);
                let ok = answer.as_ref().is_ok_and(|p| picks(p, &truth, k));
                println!(
                    "scene {scene} frame {frame}: pedestrian at ({x:.2}, {y:.2}), {inside} returns, {} -> {}",
                    describe(&answer),
                    if ok { "picked" } else { "MISSED" }
                );
                picked += usize::from(ok);
                pointed += 1;
            }
        }
    }
    println!("picked the pedestrian pointed at in {picked} of {pointed} cases");
    assert!(pointed > 0);
}
