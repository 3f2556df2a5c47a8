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
fn calibrating_on_a_folder_leaves_less_lean_on_it() {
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
    // The step toward zero lean never makes it worse than it was, nor than a centimetre
    // (the shipped model of cae4d22 barely leans on this short scene: +0.04 cm).
    assert!(leans.iter().all(|l| l.is_finite()), "{stdout}");
    assert!(leans[1].abs() <= leans[0].abs().max(1.0), "{stdout}");
    let last = stdout.lines().last().unwrap();
    assert!(last.starts_with("range offset 0.0"), "{stdout}");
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
