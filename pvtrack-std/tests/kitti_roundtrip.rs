//! The KITTI tracking writer: what it writes, the readers read back unchanged.

use std::path::Path;

use image::{Rgb, RgbImage};
use pvtrack_geometry::{Box3, Point};
use pvtrack_std::kitti::{
    format_calib, format_label_02, format_label_2, parse_calib, parse_label_02, parse_label_2,
    read_label_02, read_label_2, write_calib, write_image, write_label_02, write_velodyne,
    Category, KittiDir, Label, ObjectDir, Rectification, TrackLabel, TrackingDir,
};
use pvtrack_testkit::data::require;

#[test]
fn a_written_tracking_folder_reads_back_equal() {
    let Some(object) = require("kitti/object/training").map(ObjectDir::new) else {
        return;
    };
    let calib = object.calib(0).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let out = TrackingDir::new(tmp.path().join("training"));

    let scene = 3;
    let mut labels = Vec::new();
    for frame in 0..4u32 {
        let b = Box3::new([8.0 + 0.5 * frame as f32, -1.8, -0.6], 0.5, 0.8, 1.7, 0.3);
        let label =
            Label::from_lidar_box(Category::Pedestrian, &b, &calib, Rectification::Ignore).unwrap();
        labels.push(TrackLabel {
            frame,
            track_id: 7,
            label,
        });
        let points: Vec<Point> = (0..50)
            .map(|i| Point::new(i as f32 * 0.1, -(i as f32), 0.25, 0.5))
            .collect();
        write_velodyne(&out.velodyne_path(scene, frame), &points).unwrap();
        assert_eq!(out.points(scene, frame).unwrap(), points);
        let image = RgbImage::from_fn(64, 32, |x, y| Rgb([x as u8, y as u8, frame as u8]));
        write_image(&out.image_path(scene, frame), &image).unwrap();
        assert_eq!(out.image(scene, frame).unwrap(), image);
    }
    write_label_02(&out.label_path(scene), &labels).unwrap();
    write_calib(&out.calib_path(scene), &calib).unwrap();

    assert_eq!(
        KittiDir::open(out.root()).unwrap(),
        KittiDir::Tracking(out.clone())
    );
    assert_eq!(out.scenes().unwrap(), vec![scene]);
    assert_eq!(out.labels(scene).unwrap(), labels);
    assert_eq!(out.calib(scene).unwrap(), calib);
    // Written boxes come back to where they were, in the LiDAR frame.
    let back = out.labels(scene).unwrap()[2]
        .label
        .to_lidar_box(&calib, Rectification::Ignore);
    assert!((back.center_vec() - pvtrack_geometry::Vec3::new(9.0, -1.8, -0.6)).norm() < 1e-4);
    assert!((back.yaw - 0.3).abs() < 1e-5);
    // The calibration is tracking-style, as Open3DSOT's reader expects.
    let text = std::fs::read_to_string(out.calib_path(scene)).unwrap();
    assert!(
        text.contains("\nTr_velo_cam ") && text.contains("\nR_rect ") && text.starts_with("P2: ")
    );
}

#[test]
fn real_label_files_round_trip_through_the_formatter() {
    if let Some(dir) = require("kitti/tracking/training").map(TrackingDir::new) {
        for scene in dir.scenes().unwrap() {
            let labels = read_label_02(&dir.label_path(scene)).unwrap();
            let again = parse_label_02(&format_label_02(&labels), Path::new("mem")).unwrap();
            assert_eq!(again, labels, "scene {scene}");
            let calib = dir.calib(scene).unwrap();
            assert_eq!(
                parse_calib(&format_calib(&calib), Path::new("mem")).unwrap(),
                calib
            );
        }
    }
    if let Some(dir) = require("kitti/object/training").map(ObjectDir::new) {
        for frame in dir.frames().unwrap() {
            let labels = read_label_2(&dir.label_path(frame)).unwrap();
            let again = parse_label_2(&format_label_2(&labels), Path::new("mem")).unwrap();
            assert_eq!(again, labels, "frame {frame}");
        }
    }
}

#[test]
fn boxes_behind_the_camera_have_no_label() {
    let Some(object) = require("kitti/object/training").map(ObjectDir::new) else {
        return;
    };
    let calib = object.calib(0).unwrap();
    let behind = Box3::new([-8.0, 0.0, 0.0], 0.5, 0.8, 1.7, 0.0);
    assert!(Label::from_lidar_box(Category::Car, &behind, &calib, Rectification::Ignore).is_err());
    let flat = Box3::new([8.0, 0.0, 0.0], 0.5, 0.8, 0.0, 0.0);
    assert!(Label::from_lidar_box(Category::Car, &flat, &calib, Rectification::Ignore).is_err());
}

#[test]
fn layout_is_told_from_velodyne_alone() {
    let point = [Point::new(1.0, 2.0, 3.0, 0.5)];
    let tracking = tempfile::tempdir().unwrap();
    let dir = TrackingDir::new(tracking.path());
    write_velodyne(&dir.velodyne_path(0, 0), &point).unwrap();
    assert_eq!(
        KittiDir::open(tracking.path()).unwrap(),
        KittiDir::Tracking(dir)
    );
    let object = tempfile::tempdir().unwrap();
    let dir = ObjectDir::new(object.path());
    write_velodyne(&dir.velodyne_path(5), &point).unwrap();
    assert_eq!(
        KittiDir::open(object.path()).unwrap(),
        KittiDir::Object(dir.clone())
    );
    assert_eq!(dir.frames().unwrap(), vec![5]);
    assert_eq!(dir.points(5).unwrap(), point);
}
