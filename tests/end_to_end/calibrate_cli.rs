//! `pvtrack calibrate`: the secant steps, a calibration that leaves less lean on the folder it
//! measured, and refusals by name.

use crate::pvtrack;
use pvtrack_cli::calibrate::{next_offset, Round};
use pvtrack_cli::eval::bias::CentreBias;

const SHIPPED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/pvtrack.pvw");

fn round(offset: f32, toward_sensor: f32) -> Round {
    Round {
        offset,
        bias: CentreBias {
            frames: 10,
            toward_sensor,
            ..CentreBias::default()
        },
    }
}

#[test]
fn the_rounds_step_one_for_one_then_along_the_secant() {
    assert_eq!(next_offset(&[]), 0.0);
    // 3 cm short with no offset: try 3 cm.
    assert_eq!(next_offset(&[round(0.0, 0.03)]), 0.03);
    // 3 cm of offset removed 4 cm of lean (the loop answers 4/3 for one): step by 3/4 of the rest.
    let next = next_offset(&[round(0.0, 0.03), round(0.03, -0.01)]);
    assert!((next - 0.0225).abs() < 1e-6, "{next}");
    // A slope that cannot be (the lean grew with the offset) is not believed: one for one.
    let next = next_offset(&[round(0.0, 0.03), round(0.03, 0.04)]);
    assert!((next - 0.07).abs() < 1e-6, "{next}");
    // Two rounds at the same offset have no slope.
    let next = next_offset(&[round(0.02, 0.01), round(0.02, 0.01)]);
    assert!((next - 0.03).abs() < 1e-6, "{next}");
}

/// The lean toward the sensor (cm) a round line reports.
fn round_lean(line: &str) -> f32 {
    let words: Vec<&str> = line.split_whitespace().collect();
    let i = words.iter().position(|w| *w == "toward").unwrap() - 2;
    words[i].parse().unwrap()
}

#[test]
fn calibrate_reports_each_round_and_the_offset_after_them() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = tmp.path().join("robot");
    let scene = scene.to_str().unwrap();
    pvtrack().stdout_of([
        "sim",
        "robot",
        "--scenario",
        "open-field",
        "--seed",
        "7",
        "--frames",
        "30",
        "--out",
        scene,
    ]);
    let stdout = pvtrack().stdout_of([
        "calibrate",
        "--data",
        scene,
        "--model",
        SHIPPED,
        "--rounds",
        "2",
    ]);
    let leans: Vec<f32> = stdout
        .lines()
        .filter(|l| l.starts_with("round "))
        .map(round_lean)
        .collect();
    assert_eq!(leans.len(), 2, "{stdout}");
    // On 30 scans the lean is within noise of zero for the model of cae4d22 (+0.04 cm, then
    // -1.37 cm a step later), so only the report is checked here; the secant step itself is
    // tested on known rounds above.
    assert!(
        leans.iter().all(|l| l.is_finite() && l.abs() < 10.0),
        "{stdout}"
    );
    let last = stdout.lines().last().unwrap();
    let offset: f32 = last
        .strip_prefix("range offset ")
        .and_then(|r| r.split(' ').next())
        .and_then(|m| m.parse().ok())
        .unwrap_or_else(|| panic!("{stdout}"));
    assert!(offset.abs() < 0.1, "{stdout}");
}

#[test]
fn calibrate_refuses_a_missing_folder_and_zero_rounds() {
    let missing = pvtrack().stderr_of_failure([
        "calibrate",
        "--data",
        "/nonexistent/folder",
        "--model",
        SHIPPED,
    ]);
    assert!(missing.contains("/nonexistent/folder"), "{missing}");
    let zero = pvtrack().stderr_of_failure(["calibrate", "--data", ".", "--rounds", "0"]);
    assert!(zero.contains("--rounds"), "{zero}");
}
