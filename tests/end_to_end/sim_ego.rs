//! Ego-motion derived from real KITTI tracking labels (scenes 0–18): every
//! frame step is one a car can make, steps change smoothly, and objects that
//! stand still in the sensor frame while the car stands stay put in the world;
//! and the simulated ground runs under the labelled pedestrians' feet.

use std::collections::HashSet;

use pvtrack_cli::sim_cli::scene_input;
use pvtrack_sim::ego::{MAX_ACCEL, MAX_DECEL, MAX_SPEED, MAX_TURN, MAX_TURN_CHANGE};
use pvtrack_sim::{KittiResim, Pose2};
use pvtrack_std::kitti::{read_calib, read_label_02, Category, TrackingDir};
use pvtrack_testkit::data::require;

fn scene(root: &std::path::Path, scene: u32) -> KittiResim {
    let dir = TrackingDir::new(root);
    let calib = read_calib(&dir.calib_path(scene)).unwrap();
    let labels = read_label_02(&dir.label_path(scene)).unwrap();
    KittiResim::new(scene_input(calib, &labels).unwrap(), 0).unwrap()
}

fn steps(sim: &KittiResim) -> Vec<Pose2> {
    (1..sim.frame_count())
        .map(|k| {
            let (a, b) = (sim.ego_pose(k - 1).unwrap(), sim.ego_pose(k).unwrap());
            a.inverse().compose(&b)
        })
        .collect()
}

#[test]
fn ego_steps_are_plausible_and_smooth_in_every_scene() {
    let Some(root) = require("kitti/tracking/training") else {
        return;
    };
    // Label-fit refinement may move a step by one grid cell (2 cm) either way.
    let slack = 0.05;
    let mut report = Vec::new();
    for s in 0..=18u32 {
        let sim = scene(&root, s);
        let st = steps(&sim);
        let max_step = st.iter().map(|m| m.x.hypot(m.y)).fold(0.0f32, f32::max);
        let max_turn = st.iter().map(|m| m.yaw.abs()).fold(0.0f32, f32::max);
        let (mut max_dstep, mut max_dturn) = (0.0f32, 0.0f32);
        for w in st.windows(2) {
            max_dstep = max_dstep.max((w[1].x - w[0].x).hypot(w[1].y - w[0].y));
            max_dturn = max_dturn.max((w[1].yaw - w[0].yaw).abs());
        }
        report.push(format!(
            "scene {s:04}: max step {max_step:.2} m, max step change {max_dstep:.3} m, \
             max turn {max_turn:.3}, max turn change {max_dturn:.3}"
        ));
        assert!(max_step <= MAX_SPEED + slack, "{}", report.join("\n"));
        assert!(max_turn <= MAX_TURN + 0.01, "{}", report.join("\n"));
        assert!(
            max_dstep <= MAX_ACCEL.max(MAX_DECEL) + slack,
            "{}",
            report.join("\n")
        );
        assert!(max_dturn <= MAX_TURN_CHANGE + 0.01, "{}", report.join("\n"));
    }
    println!("{}", report.join("\n"));
}

/// Scene 16: the car waits at a crossing while a crowd walks past; cars 0–3
/// are parked and their labels do not move in the sensor frame for all 209
/// frames. Their world positions must stay put (the old estimator let the
/// crowd drag the car 24 m).
#[test]
fn parked_cars_stay_put_in_the_world_while_a_crowd_walks_by() {
    let Some(root) = require("kitti/tracking/training") else {
        return;
    };
    let sim = scene(&root, 16);
    for id in 0..4 {
        let world: Vec<_> = (0..sim.frame_count())
            .filter_map(|k| {
                let o = sim.objects(k).iter().find(|o| o.track_id == id)?;
                Some(sim.ego_pose(k).unwrap().apply(o.bbox.center_vec()))
            })
            .collect();
        assert!(world.len() > 200);
        let spread = world
            .iter()
            .map(|p| (p - world[0]).xy().norm())
            .fold(0.0f32, f32::max);
        assert!(
            spread < 0.5,
            "parked car {id} wanders {spread:.2} m in the world"
        );
    }
}

#[test]
fn pedestrians_stand_on_the_simulated_ground_in_every_scene() {
    let Some(root) = require("kitti/tracking/training") else {
        return;
    };
    let dir = TrackingDir::new(&root);
    let mut gaps = Vec::new();
    for s in 0..=18u32 {
        let labels = read_label_02(&dir.label_path(s)).unwrap();
        let pedestrians: HashSet<(u32, i32)> = labels
            .iter()
            .filter(|l| l.label.category == Category::Pedestrian)
            .map(|l| (l.frame, l.track_id))
            .collect();
        let sim = scene(&root, s);
        for k in 0..sim.frame_count() {
            for (id, gap) in sim.ground_gaps(k) {
                if pedestrians.contains(&(k as u32, id)) {
                    gaps.push(gap.abs());
                }
            }
        }
    }
    gaps.sort_by(f32::total_cmp);
    let n = gaps.len();
    let (median, p90) = (gaps[n / 2], gaps[n * 9 / 10]);
    println!("{n} pedestrian boxes: |gap| median {median:.3} m, 90th percentile {p90:.3} m");
    // The ground field alone (12 m smoothing, one plane per frame) left them
    // floating: median 0.11 m, 90th percentile 0.39 m (0.52 m in scene 17).
    assert!(n > 5000, "{n}");
    assert!(median <= 0.06 && p90 <= 0.15, "median {median}, p90 {p90}");
}
