//! `pvtrack sim robot`: the folder it writes, byte-identical reruns, and
//! refusing an unknown scenario or a wild shake before touching the output.

use std::path::{Path, PathBuf};

use pvtrack_cli::sim_cli::{sim_robot, RobotOdometry, SimRobotArgs};
use pvtrack_sim::RobotLidar;
use pvtrack_std::camera::ImageFolder;
use pvtrack_std::kitti::TrackingDir;
use pvtrack_std::sync::pair_nearest;

fn args(scenario: &str, out: &Path) -> SimRobotArgs {
    SimRobotArgs {
        scenario: scenario.into(),
        seed: 2,
        out: out.to_path_buf(),
        lidar: RobotLidar::Qt64,
        frames: 4,
        preview: false,
        shake_deg: None,
        shake_hz: None,
        odometry: RobotOdometry::Exact,
    }
}

#[test]
fn writes_kitti_layout_with_odometry_and_30hz_camera_identically_twice() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    sim_robot(&args("corridor", &a), false).unwrap();
    sim_robot(&args("corridor", &b), false).unwrap();
    let listed = pvtrack_testkit::folders::same_files(&a, &b);
    for needed in [
        "calib/0000.txt",
        "label_02/0000.txt",
        "odometry/0000.txt",
        "scenario.txt",
        "camera_30hz/0000/timestamps.txt",
    ] {
        assert!(listed.contains(&PathBuf::from(needed)), "{needed} missing");
    }
    // 4 LiDAR frames = 0.4 s = 12 camera frames at 30 Hz.
    let cams = listed
        .iter()
        .filter(|p| p.starts_with("camera_30hz") && p.extension().is_some_and(|e| e == "png"))
        .count();
    assert_eq!(cams, 12);
    let dir = TrackingDir::new(&a);
    let scans = listed.iter().filter(|p| p.starts_with("velodyne")).count();
    let odometry = std::fs::read_to_string(a.join("odometry/0000.txt")).unwrap();
    let rows: Vec<&str> = odometry.lines().filter(|l| !l.starts_with('#')).collect();
    assert_eq!(rows.len(), 4);
    let dropped = rows
        .iter()
        .filter(|r| r.split_whitespace().nth(2) == Some("1"))
        .count();
    assert_eq!(scans + dropped, 4);
    let labels = dir.labels(0).unwrap();
    assert!(
        labels.iter().any(|t| t.track_id == 0),
        "the target is labelled"
    );
    assert_eq!(dir.image(0, 0).unwrap().dimensions(), (640, 480));

    // The camera folder reads back with the camera reader, and every scan finds a frame.
    let camera = ImageFolder::open(&a.join("camera_30hz/0000")).unwrap();
    assert_eq!(camera.len(), 12);
    let scan_times: Vec<f64> = rows
        .iter()
        .map(|r| r.split_whitespace().nth(1).unwrap().parse().unwrap())
        .collect();
    let (pairs, stats) = pair_nearest(&scan_times, &camera.times(), 0.02).unwrap();
    assert_eq!(stats.dropped, 0, "{pairs:?}");
    assert!(camera.frame(0).unwrap().is_ok());
    let scenario = std::fs::read_to_string(a.join("scenario.txt")).unwrap();
    assert!(
        scenario.contains("scenario = corridor")
            && scenario.contains("corridor_half_width_m = 1.1")
    );
}

#[test]
fn an_unknown_scenario_is_refused_before_any_output() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let err = sim_robot(&args("beach", &out), false).unwrap_err();
    assert!(
        err.to_string().contains("unknown scenario \"beach\""),
        "{err}"
    );
    assert!(err.to_string().contains("crowd-crossing"), "{err}");
    assert!(!out.exists() && !tmp.path().join("out.partial").exists());
}

#[test]
fn a_harsher_shake_changes_only_the_attitude_and_a_wild_one_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let (preset, harsh) = (tmp.path().join("preset"), tmp.path().join("harsh"));
    sim_robot(&args("stairs", &preset), false).unwrap();
    let shaken = SimRobotArgs {
        shake_deg: Some(20.0),
        ..args("stairs", &harsh)
    };
    sim_robot(&shaken, false).unwrap();
    let text = |root: &Path, f: &str| std::fs::read_to_string(root.join(f)).unwrap();
    assert!(text(&harsh, "scenario.txt").contains("shake_deg = 20\n"));
    // The same walk and the same drops (columns 0-5 of the odometry), a different roll.
    let columns = |root: &Path, range: std::ops::Range<usize>| -> Vec<Vec<String>> {
        text(root, "odometry/0000.txt")
            .lines()
            .filter(|l| !l.starts_with('#'))
            .map(|l| {
                l.split_whitespace()
                    .skip(range.start)
                    .take(range.len())
                    .map(String::from)
                    .collect()
            })
            .collect()
    };
    assert_eq!(columns(&preset, 0..6), columns(&harsh, 0..6));
    assert_ne!(columns(&preset, 6..7), columns(&harsh, 6..7));

    let out = tmp.path().join("wild");
    let wild = SimRobotArgs {
        shake_deg: Some(40.0),
        ..args("stairs", &out)
    };
    let err = sim_robot(&wild, false).unwrap_err();
    assert!(err.to_string().contains("shake_deg"), "{err}");
    assert!(!out.exists() && !tmp.path().join("wild.partial").exists());
}

#[test]
fn noisy_odometry_changes_the_readings_only_and_writes_its_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let (exact, noisy) = (tmp.path().join("exact"), tmp.path().join("noisy"));
    sim_robot(&args("corridor", &exact), false).unwrap();
    let asked = SimRobotArgs {
        odometry: RobotOdometry::Noisy,
        ..args("corridor", &noisy)
    };
    sim_robot(&asked, false).unwrap();
    let read = |root: &Path, f: &str| std::fs::read(root.join(f)).unwrap();
    for same in [
        "velodyne/0000/000000.bin",
        "label_02/0000.txt",
        "image_02/0000/000000.png",
    ] {
        assert!(read(&exact, same) == read(&noisy, same), "{same} differs");
    }
    // Frame, time and drop columns and the true pose stay; the readings (3–7) change.
    let rows = |root: &Path| -> Vec<Vec<String>> {
        String::from_utf8(read(root, "odometry/0000.txt"))
            .unwrap()
            .lines()
            .filter(|l| !l.starts_with('#'))
            .map(|l| l.split_whitespace().map(String::from).collect())
            .collect()
    };
    let (e, n) = (rows(&exact), rows(&noisy));
    assert_eq!(e.len(), n.len());
    for (a, b) in e.iter().zip(&n) {
        assert_eq!((&a[..3], &a[8..]), (&b[..3], &b[8..]));
        assert_ne!(&a[3..8], &b[3..8]);
    }
    let about = String::from_utf8(read(&noisy, "scenario.txt")).unwrap();
    assert!(about.contains("odometry = noisy\n"), "{about}");
    assert!(about.contains("odometry_latency_s = "), "{about}");
    let plain = String::from_utf8(read(&exact, "scenario.txt")).unwrap();
    assert!(!plain.contains("odometry"), "{plain}");
}
