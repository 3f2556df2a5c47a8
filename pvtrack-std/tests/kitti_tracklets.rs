//! Tracklets built as Open3DSOT builds them, on the real tracking labels.

use std::path::Path;

use pvtrack_std::kitti::{
    count_by_category, kitti_info, parse_label_02, read_tracklets, scene_tracklets, Category,
    KittiDir, TrackingDir, TrackletCount,
};
use pvtrack_testkit::data::require;

fn tracking_dir() -> Option<TrackingDir> {
    require("kitti/tracking/training").map(TrackingDir::new)
}

fn pedestrians(dir: &TrackingDir, scenes: std::ops::RangeInclusive<u32>) -> TrackletCount {
    let scenes: Vec<u32> = scenes.collect();
    let tracklets = read_tracklets(dir, &scenes).unwrap();
    count_by_category(&tracklets)["Pedestrian"]
}

#[test]
fn pedestrian_train_scenes_give_96_tracklets_4600_frames() {
    let Some(dir) = tracking_dir() else { return };
    let count = pedestrians(&dir, 0..=16);
    assert_eq!(
        count,
        TrackletCount {
            tracklets: 96,
            frames: 4600
        }
    );
}

#[test]
fn pedestrian_validation_scenes_give_9_tracklets_782_frames() {
    let Some(dir) = tracking_dir() else { return };
    let count = pedestrians(&dir, 17..=18);
    assert_eq!(
        count,
        TrackletCount {
            tracklets: 9,
            frames: 782
        }
    );
}

#[test]
fn labels_only_folder_is_a_tracking_layout_with_19_scenes() {
    let Some(dir) = tracking_dir() else { return };
    assert_eq!(
        KittiDir::open(dir.root()).unwrap(),
        KittiDir::Tracking(dir.clone())
    );
    assert_eq!(dir.scenes().unwrap(), (0..=18).collect::<Vec<_>>());
    for scene in dir.scenes().unwrap() {
        let calib = dir.calib(scene).unwrap();
        assert!(calib.p2[(0, 0)] > 700.0, "scene {scene}: focal length");
    }
    let all = kitti_info(&dir, None).unwrap();
    assert_eq!(
        all["Pedestrian"],
        TrackletCount {
            tracklets: 105,
            frames: 5382
        }
    );
    assert!(!all.contains_key("DontCare"));
}

#[test]
fn every_real_tracklet_is_one_id_one_category_in_frame_order() {
    let Some(dir) = tracking_dir() else { return };
    for scene in [0, 17] {
        for t in read_tracklets(&dir, &[scene]).unwrap() {
            assert_eq!(t.scene, scene);
            assert!(!t.frames.is_empty());
            assert!(t.frames.iter().all(|f| f.track_id == t.track_id));
            assert!(t.frames.iter().all(|f| f.label.category == t.category));
            assert!(t.frames.windows(2).all(|w| w[0].frame < w[1].frame));
        }
    }
}

const LINES: &str = "\
0 1 Pedestrian 0 0 -0.2 700 140 800 300 1.8 0.5 1.2 1.8 1.5 8.4 0.0
0 -1 DontCare -1 -1 -10 1 2 3 4 -1000 -1000 -1000 -10 -1 -1 -1
0 2 Car 0 0 -1.5 100 150 300 250 1.5 1.6 4.0 -4.0 1.7 13.0 -2.0
2 1 Pedestrian 0 0 -0.2 702 140 802 300 1.8 0.5 1.2 1.7 1.5 8.2 0.0
1 1 Pedestrian 0 0 -0.2 701 140 801 300 1.8 0.5 1.2 1.75 1.5 8.3 0.0
1 2 Van 0 0 -1.5 100 150 300 250 1.5 1.6 4.0 -4.0 1.7 13.0 -2.0
";

#[test]
fn grouping_is_per_id_and_category_in_first_appearance_order() {
    let labels = parse_label_02(LINES, Path::new("mem.txt")).unwrap();
    assert_eq!(labels.len(), 5, "DontCare skipped");
    let tracklets = scene_tracklets(7, &labels);
    let summary: Vec<_> = tracklets
        .iter()
        .map(|t| {
            (
                t.track_id,
                t.category.clone(),
                t.frames.iter().map(|f| f.frame).collect::<Vec<_>>(),
            )
        })
        .collect();
    assert_eq!(
        summary,
        vec![
            (1, Category::Pedestrian, vec![0, 1, 2]),
            (2, Category::Car, vec![0]),
            (2, Category::Van, vec![1]),
        ]
    );
    assert!(tracklets.iter().all(|t| t.scene == 7));
    let counts = count_by_category(&tracklets);
    assert_eq!(counts["Pedestrian"].frames, 3);
    assert_eq!(counts["Van"].tracklets, 1);
}
