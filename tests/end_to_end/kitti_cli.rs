//! End to end: the `pvtrack` binary's `kitti-info` and `show-frame` subcommands, and `eval` and
//! `train` refusing settings out of range.

use std::path::Path;

use pvtrack_cli::show_frame::FRAME_BEV;
use pvtrack_testkit::cli::{run, succeeded};
use pvtrack_testkit::data::require;

use crate::pvtrack;

#[test]
fn kitti_info_json_counts_the_pedestrian_tracklets() {
    let Some(dir) = require("kitti/tracking/training") else {
        return;
    };
    let dir = dir.to_str().unwrap();
    let train: serde_json::Value = serde_json::from_str(&pvtrack().stdout_of([
        "kitti-info",
        dir,
        "--scenes",
        "0-16",
        "--json",
    ]))
    .unwrap();
    assert_eq!(
        train["Pedestrian"],
        serde_json::json!({"tracklets": 96, "frames": 4600})
    );
    let val: serde_json::Value = serde_json::from_str(&pvtrack().stdout_of([
        "kitti-info",
        dir,
        "--scenes",
        "17-18",
        "--json",
    ]))
    .unwrap();
    assert_eq!(
        val["Pedestrian"],
        serde_json::json!({"tracklets": 9, "frames": 782})
    );
    assert!(val.get("DontCare").is_none());
    // Without --scenes: all of them; without --json: a table.
    let table = pvtrack().stdout_of(["kitti-info", dir]);
    let row = table
        .lines()
        .find(|l| l.starts_with("Pedestrian"))
        .unwrap_or_else(|| panic!("no Pedestrian row in\n{table}"));
    assert_eq!(
        row.split_whitespace().collect::<Vec<_>>(),
        ["Pedestrian", "105", "5382"]
    );
}

#[test]
fn kitti_info_fails_clearly_on_a_missing_scene() {
    let Some(dir) = require("kitti/tracking/training") else {
        return;
    };
    let err = pvtrack().stderr_of_failure(["kitti-info", dir.to_str().unwrap(), "--scenes", "40"]);
    assert!(err.contains("label_02/0040.txt"), "{err}");
}

fn check_png(path: &Path, size: (u32, u32)) {
    let image = image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgb8();
    assert_eq!(image.dimensions(), size, "{}", path.display());
}

#[test]
fn show_frame_writes_both_pictures() {
    let Some(kitti) = require("kitti/object/training") else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let out_dir = tmp.path().join("pictures");
    let stdout = pvtrack().stdout_of([
        "show-frame",
        "--kitti",
        kitti.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    let camera = out_dir.join("frame_camera.png");
    let bev = out_dir.join("frame_bev.png");
    assert!(stdout.contains(&camera.display().to_string()), "{stdout}");
    assert!(stdout.contains(&bev.display().to_string()), "{stdout}");
    assert!(stdout.contains("115384 points"), "{stdout}");
    assert!(stdout.contains("357 points inside"), "{stdout}");
    let source = image::open(kitti.join("image_2/000000.png")).unwrap();
    check_png(&camera, (source.width(), source.height()));
    check_png(&bev, FRAME_BEV.size());
}

#[test]
fn show_frame_defaults_to_the_shared_data() {
    if require("kitti/object/training").is_none() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    succeeded(&run(pvtrack()
        .command()
        .arg("show-frame")
        .current_dir(tmp.path())));
    check_png(&tmp.path().join("out/frame_camera.png"), (1224, 370));
    check_png(&tmp.path().join("out/frame_bev.png"), FRAME_BEV.size());
}

#[test]
fn show_frame_names_the_missing_file() {
    let tmp = tempfile::tempdir().unwrap();
    let err = pvtrack().stderr_of_failure([
        "show-frame",
        "--kitti",
        tmp.path().to_str().unwrap(),
        "--out",
        "unused",
    ]);
    assert!(err.contains("velodyne/000000.bin"), "{err}");
}

#[test]
fn eval_refuses_tracking_settings_out_of_range_by_name() {
    for (flag, bad) in [
        ("--centre-gain", "2"),
        ("--centre-gain", "0"),
        ("--centre-gain", "NaN"),
        ("--footprint-exempt-radius", "inf"),
        ("--footprint-exempt-radius", "-0.1"),
        ("--min-image-contrast", "nan"),
        ("--range-offset", "0.6"),
        ("--range-offset", "-inf"),
        ("--range-offset", "NaN"),
        ("--occlusion-radius", "-0.3"),
        ("--occlusion-radius", "NaN"),
    ] {
        let setting = format!("{flag}={bad}");
        let err = pvtrack().stderr_of_failure(["eval", "--data", "/nonexistent", &setting]);
        assert!(err.contains(flag), "{setting}: {err}");
    }
}

#[test]
fn train_refuses_a_probability_out_of_range() {
    for (flag, bad) in [
        ("--mirror", "1.5"),
        ("--mirror", "-0.1"),
        ("--mirror", "NaN"),
        ("--distractor", "2"),
        ("--distractor", "NaN"),
    ] {
        let setting = format!("{flag}={bad}");
        let err = pvtrack().stderr_of_failure([
            "train",
            "--data",
            "/nonexistent",
            "--out",
            "/nonexistent/m.pvw",
            &setting,
        ]);
        assert!(err.contains(flag), "{setting}: {err}");
    }
}
