//! The simulated KITTI sensor against the real one: the pedestrian of KITTI
//! object frame 000000, re-sensed at its labelled box, must give about as many
//! points, spread over its height like the real cut-out.

use pvtrack_geometry::{Box3, Point, Vec3};
use pvtrack_sim::lidar::{scan, LidarModel, Mount};
use pvtrack_sim::{actors, Appearance, FrameScene, Gait, Ground, Material, Owner, Pose2};
use pvtrack_std::kitti::{read_velodyne, ObjectDir, Rectification};
use pvtrack_testkit::data::require;

/// Real points inside the pedestrian's box in scan 000000 (the reference).
const REAL_COUNT: usize = 357;

fn quantile(sorted: &[f32], q: f32) -> f32 {
    sorted[((sorted.len() - 1) as f32 * q).round() as usize]
}

fn real_box() -> Option<Box3> {
    let dir = ObjectDir::new(require("kitti/object/training")?);
    let calib = dir.calib(0).unwrap();
    let label = dir.labels(0).unwrap().into_iter().next().unwrap();
    Some(label.to_lidar_box(&calib, Rectification::Ignore))
}

/// The person alone on flat ground at the box's bottom, sensed once at gait phase `phase`.
fn simulate(b: &Box3, phase: f32) -> (Vec<Point>, Vec<Owner>) {
    let ground = Ground {
        z0: b.center[2] - 0.5 * b.h,
        gx: 0.0,
        gy: 0.0,
        sensor_to_world: Pose2::default(),
        roughness: 0.025,
        seed: 1,
        material: Material::rgb(105, 105, 108, 0.22),
    };
    let mut scene = FrameScene::new(ground, Vec3::z());
    let gait = Gait {
        phase,
        swing: Gait::swing_for_speed(1.3),
    };
    let body = actors::walking_person(b, gait, &Appearance::for_track(0, 0));
    scene.push_group(Owner::Track(0), &body);
    let s = scan(
        &LidarModel::hdl64e(),
        &scene,
        &Mount::default(),
        &[7, phase.to_bits() as u64],
    );
    (s.points, s.owners)
}

#[test]
fn the_reference_box_and_count_are_the_real_ones() {
    let Some(b) = real_box() else { return };
    let expect = [8.754, -1.802, -0.601];
    for (c, e) in b.center.iter().zip(expect) {
        assert!((c - e).abs() < 0.01, "centre {:?}", b.center);
    }
    assert_eq!((b.h, b.w, b.l), (1.89, 0.48, 1.20));
    let scan =
        read_velodyne(&require("kitti/object/training/velodyne/000000.bin").unwrap()).unwrap();
    let inside = scan.iter().filter(|p| b.contains(p, 1.0, 0.0)).count();
    assert_eq!(inside, REAL_COUNT);
}

#[test]
fn simulated_pedestrian_count_is_within_35_percent_of_the_real_one() {
    let Some(b) = real_box() else { return };
    let (lo, hi) = (REAL_COUNT as f32 * 0.65, REAL_COUNT as f32 * 1.35);
    let mut total = 0;
    // Over a whole stride: every phase, not one picked to match.
    for i in 0..8 {
        let phase = i as f32 * core::f32::consts::TAU / 8.0;
        let (points, _) = simulate(&b, phase);
        let inside = points.iter().filter(|p| b.contains(p, 1.0, 0.0)).count();
        assert!(
            (lo..=hi).contains(&(inside as f32)),
            "phase {phase}: {inside} points in the box"
        );
        total += inside;
    }
    let mean = total as f32 / 8.0;
    assert!(
        (mean - REAL_COUNT as f32).abs() < 0.2 * REAL_COUNT as f32,
        "mean {mean}"
    );
}

#[test]
fn simulated_pedestrian_spreads_over_height_like_the_real_cutout() {
    let Some(b) = real_box() else { return };
    let Some(path) = require("kitti/gt_database/0_Pedestrian_0.bin") else {
        return;
    };
    let real = read_velodyne(&path).unwrap();
    assert_eq!(real.len(), 377);
    let mut real_z: Vec<f32> = real.iter().map(|p| p.z).collect();
    real_z.sort_by(f32::total_cmp);
    let bottom = b.center[2] - 0.5 * b.h;
    let (points, _) = simulate(&b, core::f32::consts::FRAC_PI_2);
    let mut sim_z: Vec<f32> = points
        .iter()
        .filter(|p| b.contains(p, 1.0, 0.0))
        .map(|p| p.z - bottom)
        .collect();
    sim_z.sort_by(f32::total_cmp);
    for q in [0.1, 0.25, 0.5, 0.75, 0.9] {
        let (r, s) = (quantile(&real_z, q), quantile(&sim_z, q));
        assert!(
            (r - s).abs() < 0.15,
            "z quantile {q}: real {r:.2} m, simulated {s:.2} m"
        );
    }
    let (r_top, s_top) = (real_z[real_z.len() - 1], sim_z[sim_z.len() - 1]);
    assert!(
        (r_top - s_top).abs() < 0.15,
        "top: real {r_top:.2}, simulated {s_top:.2}"
    );
    assert!(sim_z[0] < 0.1, "lowest {:.2}", sim_z[0]);
}

#[test]
fn every_simulated_pedestrian_point_is_in_or_near_its_box() {
    let Some(b) = real_box() else { return };
    for i in 0..4 {
        let (points, owners) = simulate(&b, i as f32 * 1.6);
        let ours: Vec<_> = points
            .iter()
            .zip(&owners)
            .filter(|(_, o)| **o == Owner::Track(0))
            .collect();
        assert!(ours.len() > 200);
        for (p, _) in ours {
            // 6 cm: three standard deviations of the range noise.
            assert!(b.contains(p, 1.0, 0.12), "{p:?} is outside the box");
        }
    }
}
