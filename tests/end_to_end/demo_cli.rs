//! End to end: `pvtrack demo` simulates a robot scene, tracks it with the shipped model and
//! writes its pictures — with nothing but the repository. And `pvtrack train` makes a model
//! from a simulated folder that `pvtrack eval` then loads.

use std::path::Path;

use crate::pvtrack;

fn png_size(path: &Path) -> (u32, u32) {
    image::image_dimensions(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The figure after `key` on the demo's last line (the number after `Success `, say).
fn figure(line: &str, key: &str) -> f32 {
    let rest = &line[line.find(key).unwrap_or_else(|| panic!("{key} in {line}")) + key.len()..];
    let number = rest.split_whitespace().next().unwrap();
    number.trim_end_matches(',').parse().unwrap()
}

#[test]
fn demo_tracks_a_simulated_robot_scene_with_the_shipped_model() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let stdout = pvtrack().stdout_of(["demo", "--frames", "20", "--out", out.to_str().unwrap()]);
    let last = stdout.lines().last().unwrap();
    let (success, precision) = (figure(last, "Success "), figure(last, "Precision "));
    assert!((0.0..=100.0).contains(&success), "{last}");
    // Twenty scans of a person walking ahead of the robot: a working model stays on them.
    assert!(precision > 50.0, "{last}");
    for name in ["success.png", "precision.png"] {
        assert!(png_size(&out.join(name)).0 > 100);
    }
    let overlay = png_size(&out.join("demo_track_last.png"));
    assert!(overlay.0 > 640 && overlay.1 >= 360, "{overlay:?}");
}

#[test]
fn demo_without_a_model_says_which_file_is_missing() {
    let err = pvtrack().stderr_of_failure(["demo", "--model", "/nonexistent/model.pvw"]);
    assert!(err.contains("/nonexistent/model.pvw"), "{err}");
}

/// A short simulated open-field scene in `dir/scene` (seed 3); answers its path.
fn open_field(dir: &Path, frames: &str) -> String {
    let scene = dir.join("scene").to_str().unwrap().to_owned();
    pvtrack().stdout_of([
        "sim",
        "robot",
        "--scenario",
        "open-field",
        "--seed",
        "3",
        "--frames",
        frames,
        "--out",
        &scene,
    ]);
    scene
}

#[test]
fn train_exports_a_model_that_eval_loads() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = open_field(tmp.path(), "6");
    let scene = scene.as_str();
    let model = tmp.path().join("m.pvw");
    let model = model.to_str().unwrap();
    let log = pvtrack().stdout_of([
        "train",
        "--data",
        scene,
        "--val",
        scene,
        "--epochs",
        "1",
        "--batch",
        "4",
        "--val-samples",
        "4",
        "--out",
        model,
    ]);
    assert!(log.contains("epoch   0"), "{log}");
    assert!(Path::new(model).exists());
    let report: serde_json::Value = serde_json::from_str(&pvtrack().stdout_of([
        "eval",
        "--data",
        scene,
        "--scenes",
        "0",
        "--tracker",
        "pvtrack",
        "--model",
        model,
        "--json",
    ]))
    .unwrap();
    assert!(report["success"].as_f64().unwrap() >= 0.0);
}

#[test]
fn eval_runs_the_shipped_model_unless_told_otherwise() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = open_field(tmp.path(), "8");
    let scene = scene.as_str();
    let report = |extra: &[&str]| -> serde_json::Value {
        let mut args = vec!["eval", "--data", scene, "--scenes", "0", "--json"];
        args.extend_from_slice(extra);
        serde_json::from_str(&pvtrack().stdout_of(&args)).unwrap()
    };
    let default = report(&[]);
    let shipped = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/pvtrack.pvw");
    let named = report(&["--tracker", "pvtrack", "--model", shipped]);
    let baseline = report(&["--tracker", "baseline"]);
    assert_eq!(default["tracker"], "pvtrack");
    assert_eq!(default["success_curve"], named["success_curve"]);
    assert_eq!(baseline["tracker"], "baseline");
}
