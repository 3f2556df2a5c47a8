//! `pvtrack sim street`: the KITTI folder it writes, byte-identical reruns,
//! the drawn parameters per scene, odometry only when asked, `pvtrack eval`
//! reading the folder, and bad options refused before the output is touched.

use std::path::{Path, PathBuf};

use pvtrack_cli::eval::{evaluate, EvalArgs, TrackerKind};
use pvtrack_cli::sim_cli::{sim_street, SimCliError, SimStreetArgs};
use pvtrack_cli::train_cli::load_tracklets;
use pvtrack_sim::{CameraKind, LidarKind, OdometryMode, SimError};
use pvtrack_std::kitti::read_odometry;
use pvtrack_std::kitti::{Category, Rectification, TrackingDir};

/// Two short scenes with cheap sensors: a VLP-16 and the robot's camera.
fn args(out: &Path) -> SimStreetArgs {
    SimStreetArgs {
        scenes: "0-1".parse().unwrap(),
        seed: 3,
        out: out.to_path_buf(),
        frames: 4,
        lidar: Some(LidarKind::Vlp16),
        mount_m: None,
        camera: Some(CameraKind::Robot),
        people: Some(15),
        ego_speed: Some(6.0),
        odometry: None,
        preview: false,
    }
}

#[test]
fn writes_kitti_layout_with_each_scenes_parameters_identically_twice() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let report = sim_street(&args(&a), false).unwrap();
    sim_street(&args(&b), false).unwrap();
    assert_eq!(report.frames, 8);
    let listed = pvtrack_testkit::folders::same_files(&a, &b);
    let dir = TrackingDir::new(&a);
    let (mut points, mut checked) = (0, 0);
    for scene in 0..2u32 {
        for needed in [
            format!("calib/{scene:04}.txt"),
            format!("label_02/{scene:04}.txt"),
            format!("scenario/{scene:04}.txt"),
            format!("velodyne/{scene:04}/000003.bin"),
            format!("image_02/{scene:04}/000003.png"),
        ] {
            assert!(listed.contains(&PathBuf::from(&needed)), "{needed} missing");
        }
        for k in 0..4 {
            points += dir.points(scene, k).unwrap().len();
        }
        let about = std::fs::read_to_string(a.join(format!("scenario/{scene:04}.txt"))).unwrap();
        for line in [
            format!("scene = {scene}"),
            "seed = 3".into(),
            "frames = 4".into(),
            "lidar = vlp16".into(),
            "camera = robot".into(),
            "people = 15".into(),
            "ego_speed_mps = 6.000".into(),
            // A car at 6 m/s, as KITTI's: no odometry.
            "odometry = none".into(),
        ] {
            assert!(about.lines().any(|l| l == line), "{line:?} not in\n{about}");
        }
        let rows = dir.labels(scene).unwrap();
        let written: usize = about
            .lines()
            .find_map(|l| l.strip_prefix("label_rows = "))
            .unwrap()
            .parse()
            .unwrap();
        assert_eq!(rows.len(), written);
        assert!(rows.iter().all(|r| r.frame < 4));
        assert!(rows
            .iter()
            .any(|r| r.label.category == Category::Pedestrian));
        // Read back as eval and the trainer read them, the boxes of the people in plain view
        // near the sensor hold their returns.
        let calib = dir.calib(scene).unwrap();
        for r in rows
            .iter()
            .filter(|r| r.label.category == Category::Pedestrian)
        {
            let b = r.label.to_lidar_box(&calib, Rectification::Ignore);
            if r.label.occluded > 0 || b.center_vec().xy().norm() > 20.0 {
                continue;
            }
            let scan = dir.points(scene, r.frame).unwrap();
            let inside = scan.iter().filter(|p| b.contains(p, 1.0, 0.1)).count();
            assert!(
                inside >= 3,
                "scene {scene} frame {}: {inside} points in {b:?}",
                r.frame
            );
            checked += 1;
        }
    }
    assert!(checked > 0, "no person in plain view within 20 m");
    assert_eq!(points, report.points);
    assert!(!listed.iter().any(|p| p.starts_with("odometry")));
    // Another seed, other scenes.
    let c = tmp.path().join("c");
    sim_street(
        &SimStreetArgs {
            seed: 4,
            ..args(&c)
        },
        false,
    )
    .unwrap();
    assert_ne!(
        std::fs::read(c.join("scenario/0000.txt")).unwrap(),
        std::fs::read(a.join("scenario/0000.txt")).unwrap()
    );
}

#[test]
fn noisy_odometry_is_written_when_asked_and_eval_reads_the_folder() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("st");
    let asked = SimStreetArgs {
        odometry: Some(OdometryMode::Noisy),
        ego_speed: Some(0.0),
        ..args(&out)
    };
    sim_street(&asked, false).unwrap();
    let dir = TrackingDir::new(&out);
    for scene in 0..2 {
        let log = read_odometry(&dir.odometry_path(scene)).unwrap();
        assert_eq!(log.keys().copied().collect::<Vec<_>>(), vec![0, 1, 2, 3]);
        let about = std::fs::read_to_string(out.join(format!("scenario/{scene:04}.txt"))).unwrap();
        assert!(about.contains("odometry = noisy\n"), "{about}");
        assert!(about.contains("odometry_latency_s = "), "{about}");
    }
    let eval = EvalArgs {
        tracker: TrackerKind::Baseline,
        model: None,
        out: tmp.path().join("eval"),
        ..EvalArgs::pvtrack(out.clone(), "0-1".parse().unwrap(), PathBuf::new())
    };
    // The trainer reads the folder as it reads KITTI-resim and robot folders, odometry and all.
    let tracklets = load_tracklets(&out, None, "Pedestrian").unwrap();
    assert!(!tracklets.is_empty());
    assert!(tracklets.iter().all(|t| t
        .frames
        .iter()
        .all(|f| f.odometry.is_some() && f.image.is_some())));
    let (runs, report) = evaluate(&eval).unwrap();
    assert!(!runs.is_empty());
    assert_eq!(report.tracklets.len(), runs.len());
    assert!(report.frames > 0 && report.success.is_finite());
}

#[test]
fn bad_options_are_refused_by_name_before_the_output_is_touched() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("st");
    for (asked, field) in [
        (
            SimStreetArgs {
                mount_m: Some(5.0),
                ..args(&out)
            },
            "mount_m",
        ),
        (
            SimStreetArgs {
                ego_speed: Some(-2.0),
                ..args(&out)
            },
            "ego_speed",
        ),
        (
            SimStreetArgs {
                frames: 0,
                ..args(&out)
            },
            "frames",
        ),
        (
            SimStreetArgs {
                people: Some(1000),
                ..args(&out)
            },
            "people",
        ),
    ] {
        let err = sim_street(&asked, false).unwrap_err();
        assert!(
            matches!(&err, SimCliError::Street(SimError::BadParameter { name, .. }) if *name == field),
            "{err}"
        );
        assert!(!out.exists() && !tmp.path().join("st.partial").exists());
    }
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("keep.txt"), "mine").unwrap();
    let err = sim_street(&args(&out), false).unwrap_err();
    assert!(matches!(err, SimCliError::OutputNotEmpty(_)), "{err}");
    assert_eq!(
        std::fs::read_to_string(out.join("keep.txt")).unwrap(),
        "mine"
    );

    // The command line names the option and the known values.
    let run = crate::pvtrack()
        .command()
        .args(["sim", "street", "--scenes", "0", "--out"])
        .arg(tmp.path().join("cli"))
        .args(["--lidar", "hdl32"])
        .output()
        .unwrap();
    assert!(!run.status.success());
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        err.contains("--lidar") && err.contains("hdl64e, pandar64"),
        "{err}"
    );
    assert!(!tmp.path().join("cli").exists());
}

#[test]
fn the_command_line_writes_a_folder_that_eval_scores() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("st");
    let pvtrack = |args: &[&str]| {
        let run = crate::pvtrack().command().args(args).output().unwrap();
        let text = String::from_utf8_lossy(&run.stdout).into_owned();
        assert!(
            run.status.success(),
            "pvtrack {args:?}: {}{text}",
            String::from_utf8_lossy(&run.stderr)
        );
        text
    };
    let o = out.to_str().unwrap();
    let said = pvtrack(&[
        "sim",
        "street",
        "--scenes",
        "0-1",
        "--frames",
        "4",
        "--out",
        o,
        "--lidar",
        "rs16",
        "--camera",
        "pandaset",
        "--people",
        "12",
        "--mount-m",
        "0.8",
        "--ego-speed",
        "0",
        "--odometry",
        "exact",
        "--seed",
        "9",
    ]);
    assert!(said.contains("8 frames"), "{said}");
    let about = std::fs::read_to_string(out.join("scenario/0001.txt")).unwrap();
    for line in [
        "lidar = rs16",
        "camera = pandaset",
        "mount_m = 0.800",
        "odometry = exact",
    ] {
        assert!(about.lines().any(|l| l == line), "{line:?} not in\n{about}");
    }
    let e = tmp.path().join("eval");
    let said = pvtrack(&[
        "eval",
        "--data",
        o,
        "--scenes",
        "0-1",
        "--tracker",
        "baseline",
        "--out",
        e.to_str().unwrap(),
    ]);
    assert!(said.to_lowercase().contains("success"), "{said}");
}
