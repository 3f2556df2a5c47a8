//! The KITTI readers against real object frame 000000 (and 000001–2).

use std::f32::consts::FRAC_PI_2;

use pvtrack_geometry::{wrap_angle, Box3, Projection, Vec3};
use pvtrack_std::kitti::{Category, KittiDir, Label, ObjectDir, Rectification, TrackingDir};
use pvtrack_testkit::data::require;

fn object_dir() -> Option<ObjectDir> {
    require("kitti/object/training").map(ObjectDir::new)
}

fn pedestrian(dir: &ObjectDir) -> (Label, Box3) {
    let calib = dir.calib(0).unwrap();
    let labels = dir.labels(0).unwrap();
    assert_eq!(labels.len(), 1, "frame 000000 has one labelled object");
    let label = labels[0].clone();
    assert_eq!(label.category, Category::Pedestrian);
    let b = label.to_lidar_box(&calib, Rectification::Ignore);
    (label, b)
}

#[test]
fn frame_0_has_115384_points() {
    let Some(dir) = object_dir() else { return };
    assert_eq!(
        KittiDir::open(dir.root()).unwrap(),
        KittiDir::Object(dir.clone())
    );
    assert_eq!(dir.frames().unwrap(), vec![0, 1, 2]);
    let points = dir.points(0).unwrap();
    assert_eq!(points.len(), 115_384);
    assert!(points.iter().all(|p| p.is_finite()));
    let image = dir.image(0).unwrap();
    assert_eq!(image.dimensions(), (1224, 370));
}

#[test]
fn pedestrian_box_lands_where_open3dsot_puts_it() {
    let Some(dir) = object_dir() else { return };
    let (label, b) = pedestrian(&dir);
    let expected = [8.754, -1.802, -0.601];
    for (got, want) in b.center.iter().zip(expected) {
        assert!(
            (got - want).abs() < 2e-3,
            "centre {:?} vs {expected:?}",
            b.center
        );
    }
    assert_eq!((b.w, b.l, b.h), (0.48, 1.20, 1.89));
    assert!((b.yaw - wrap_angle(-0.01 - FRAC_PI_2)).abs() < 1e-6);
    assert_eq!(label.bbox.left, 712.40);
    assert_eq!(label.bbox.bottom, 307.92);
}

#[test]
fn pedestrian_box_holds_357_points_all_inside_its_2d_box() {
    let Some(dir) = object_dir() else { return };
    let (label, b) = pedestrian(&dir);
    let calib = dir.calib(0).unwrap();
    let points = dir.points(0).unwrap();
    let inside: Vec<_> = points.iter().filter(|p| b.contains(p, 1.0, 0.0)).collect();
    assert_eq!(inside.len(), 357);
    let r = label.bbox;
    for p in inside {
        match calib.project(p.position()) {
            Projection::InFront { u, v, .. } => assert!(
                (r.left..=r.right).contains(&u) && (r.top..=r.bottom).contains(&v),
                "{p:?} projects to ({u}, {v}), outside {r:?}"
            ),
            Projection::BehindCamera => panic!("{p:?} is behind the camera"),
        }
    }
}

#[test]
fn applying_r0_rect_moves_the_centre_a_little() {
    let Some(dir) = object_dir() else { return };
    let (label, b) = pedestrian(&dir);
    let calib = dir.calib(0).unwrap();
    let rect = label.to_lidar_box(&calib, Rectification::Apply);
    let shift = (rect.center_vec() - b.center_vec()).norm();
    // R0_rect turns by ~0.01 rad; at 8.6 m that is several centimetres.
    assert!(shift > 0.02 && shift < 0.3, "shift {shift}");
    assert_eq!(rect.yaw, b.yaw);
}

/// The yaw formula against the heading (cos r, 0, −sin r) carried through
/// the real calibrations: they must agree to the axes' misalignment.
#[test]
fn yaw_formula_matches_the_calibrated_heading() {
    let Some(object) = object_dir() else { return };
    let Some(tracking) = require("kitti/tracking/training").map(TrackingDir::new) else {
        return;
    };
    let mut calibs: Vec<_> = (0..3).map(|f| object.calib(f).unwrap()).collect();
    for scene in tracking.scenes().unwrap() {
        calibs.push(tracking.calib(scene).unwrap());
    }
    let mut worst = 0.0f32;
    for calib in &calibs {
        let cam_to_velo = calib.cam_to_velo();
        for i in 0..64 {
            let r = -3.1 + 0.1 * i as f32;
            let heading = cam_to_velo.rotation * Vec3::new(r.cos(), 0.0, -r.sin());
            let exact = heading.y.atan2(heading.x);
            let label = Label {
                rotation_y: r,
                ..object.labels(0).unwrap()[0].clone()
            };
            let yaw = label.to_lidar_box(calib, Rectification::Ignore).yaw;
            worst = worst.max(wrap_angle(yaw - exact).abs());
        }
    }
    eprintln!(
        "yaw formula vs calibrated heading: worst {worst:.5} rad over {} calibrations",
        calibs.len()
    );
    assert!(worst < 0.02, "worst yaw disagreement {worst} rad");
}

/// A wrong yaw convention (off by a quarter turn) would put fewer of an
/// elongated object's points inside its box.
#[test]
fn yaw_convention_fits_the_points_of_long_objects() {
    let Some(dir) = object_dir() else { return };
    let mut checked = 0;
    for frame in [1, 2] {
        let calib = dir.calib(frame).unwrap();
        let points = dir.points(frame).unwrap();
        for label in dir.labels(frame).unwrap() {
            let b = label.to_lidar_box(&calib, Rectification::Ignore);
            if b.l < 2.0 || b.center_vec().norm() > 40.0 {
                continue;
            }
            let count = |b: &Box3| points.iter().filter(|p| b.contains(p, 1.0, 0.0)).count();
            let turned = Box3 {
                yaw: b.yaw + FRAC_PI_2,
                ..b
            };
            let (right, wrong) = (count(&b), count(&turned));
            eprintln!(
                "{} at {:.1} m: {right} points, {wrong} turned a quarter",
                label.category,
                b.center_vec().norm()
            );
            assert!(right > wrong + 10, "{label:?}: {right} vs {wrong} points");
            checked += 1;
        }
    }
    assert!(checked >= 2, "only {checked} long objects checked");
}

#[test]
fn label_round_trips_through_the_lidar_frame() {
    let Some(dir) = object_dir() else { return };
    let calib = dir.calib(0).unwrap();
    for rect in [Rectification::Ignore, Rectification::Apply] {
        for label in dir.labels(1).unwrap() {
            let b = label.to_lidar_box(&calib, rect);
            let back = Label::from_lidar_box(label.category.clone(), &b, &calib, rect).unwrap();
            for (got, want) in back.location.iter().zip(label.location) {
                assert!((got - want).abs() < 1e-3, "{back:?} vs {label:?}");
            }
            assert!(wrap_angle(back.rotation_y - label.rotation_y).abs() < 1e-5);
            assert!(
                wrap_angle(back.alpha - label.alpha).abs() < 0.02,
                "{back:?} vs {label:?}"
            );
            assert_eq!((back.w, back.l, back.h), (label.w, label.l, label.h));
        }
    }
}
