//! `pvtrack eval` end to end on a short KITTI re-simulation of validation
//! scene 17, with the result files re-scored independently of the harness.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use pvtrack_cli::eval::{evaluate, run_eval, AblationSwitch, EvalArgs, TrackerKind};
use pvtrack_cli::sim_cli::{sim_kitti, FrameRange, SimKittiArgs};
use pvtrack_geometry::{center_distance, iou_3d};
use pvtrack_std::kitti::{read_label_02, Rectification, TrackingDir};
use pvtrack_testkit::data::require;
use pvtrack_tracker::metrics::Ope;

/// Frames 0–9 of scene 17, simulated once for every test in this file.
fn simulated() -> Option<PathBuf> {
    static SIM: OnceLock<tempfile::TempDir> = OnceLock::new();
    let labels = require("kitti/tracking/training")?;
    let dir = SIM.get_or_init(|| {
        let tmp = tempfile::tempdir().unwrap();
        simulate(&labels, &tmp.path().join("sim"));
        tmp
    });
    Some(dir.path().join("sim"))
}

fn simulate(labels: &Path, out: &Path) {
    let args = SimKittiArgs {
        labels: labels.to_path_buf(),
        scenes: "17".parse().unwrap(),
        frames: Some(FrameRange { first: 0, last: 9 }),
        out: out.to_path_buf(),
        preview: false,
        seed: 0,
    };
    sim_kitti(&args, false).unwrap();
}

fn args(data: &Path) -> EvalArgs {
    EvalArgs {
        tracker: TrackerKind::Baseline,
        model: None,
        out: data.join("eval"),
        ..EvalArgs::pvtrack(data.to_path_buf(), "17".parse().unwrap(), PathBuf::new())
    }
}

#[test]
fn baseline_on_resimulated_scene_17_and_results_rescore_identically() {
    let Some(data) = simulated() else { return };
    let tmp = tempfile::tempdir().unwrap();

    let (runs, report) = evaluate(&args(&data)).unwrap();
    // Frames 0–9 of scene 17 hold 7 pedestrian tracklets, 62 labelled frames.
    assert_eq!(report.tracklets.len(), 7);
    assert_eq!(report.frames, 62);
    assert_eq!(runs.iter().map(|r| r.outputs.len()).sum::<usize>(), 62);
    // The baseline follows pedestrians on clean simulated scans (74.6 / 94.2 when written).
    assert!(report.success > 50.0, "success {}", report.success);
    assert!(report.precision > 75.0, "precision {}", report.precision);
    // KITTI's camera looks ahead of the car, where scene 17's pedestrians are: the frames the
    // camera sees the person in are counted per tracklet and pooled, whichever tracker runs.
    let in_view: u32 = report.tracklets.iter().map(|t| t.in_view_frames).sum();
    assert_eq!(in_view, report.in_view.frames);
    assert!(in_view > 0 && in_view <= report.frames, "{in_view}");
    assert!(report.in_view.success.is_finite());

    // --results, then re-score from the files alone.
    let results = tmp.path().join("results");
    let mut with_results = args(&data);
    with_results.results = Some(results.clone());
    with_results.plot = true;
    with_results.out = tmp.path().join("eval");
    run_eval(&with_results).unwrap();
    assert!(
        tmp.path().join("eval/success.png").exists()
            && tmp.path().join("eval/precision.png").exists()
    );
    let dir = TrackingDir::new(&data);
    let calib = dir.calib(17).unwrap();
    let truth = dir.labels(17).unwrap();
    let predicted = read_label_02(&results.join("0017.txt")).unwrap();
    assert_eq!(predicted.len(), 62);
    let mut ope = Ope::new();
    for p in &predicted {
        let gt = truth
            .iter()
            .find(|t| t.frame == p.frame && t.track_id == p.track_id)
            .expect("every result line has a label");
        let first = truth
            .iter()
            .filter(|t| t.track_id == p.track_id)
            .map(|t| t.frame)
            .min()
            .unwrap();
        let (a, b) = (
            p.label.to_lidar_box(&calib, Rectification::Ignore),
            gt.label.to_lidar_box(&calib, Rectification::Ignore),
        );
        if p.frame == first {
            ope.add(1.0, 0.0);
        } else {
            ope.add(iou_3d(&a, &b), center_distance(&a, &b));
        }
    }
    // Result files carry boxes as decimal text: allow for the rounding.
    assert!(
        (ope.success() - report.success).abs() < 0.5,
        "{} vs {}",
        ope.success(),
        report.success
    );
    assert!(
        (ope.precision() - report.precision).abs() < 0.5,
        "{} vs {}",
        ope.precision(),
        report.precision
    );
}

#[test]
fn eval_refuses_an_object_folder_and_a_category_with_no_tracklets() {
    let Some(object) = require("kitti/object/training") else {
        return;
    };
    let err = evaluate(&args(&object)).unwrap_err().to_string();
    assert!(err.contains("tracking folder"), "{err}");
    let Some(labels) = require("kitti/tracking/training") else {
        return;
    };
    let mut a = args(&labels);
    a.category = "Tram".into();
    a.scenes = "18".parse().unwrap();
    let err = evaluate(&a).unwrap_err().to_string();
    assert!(err.contains("no Tram tracklets"), "{err}");
}

#[test]
fn pvtrack_runs_every_frame_from_a_model_file_and_refuses_a_corrupt_one() {
    let Some(data) = simulated() else { return };
    let tmp = tempfile::tempdir().unwrap();
    // No trained model ships yet: seeded random weights exercise the whole
    // path (file, checks, network, loop, scoring), not the accuracy.
    let mut bytes = pvtrack_std::model::seeded_container(7).unwrap();
    let model = tmp.path().join("random.pvw");
    std::fs::write(&model, &bytes).unwrap();
    for ablate in [
        vec![],
        vec![AblationSwitch::NoImage, AblationSwitch::NoAntiShake],
    ] {
        let mut a = args(&data);
        a.tracker = TrackerKind::Pvtrack;
        a.model = Some(model.clone());
        a.ablate = ablate;
        let (runs, report) = evaluate(&a).unwrap();
        assert_eq!(report.frames, 62);
        assert!(report.success.is_finite() && report.precision.is_finite());
        for run in &runs {
            assert!(run
                .outputs
                .iter()
                .all(|o| o.bbox.center.iter().all(|c| c.is_finite())));
        }
    }
    // One flipped byte: the CRC catches it and the error names the file.
    let n = bytes.len();
    bytes[n / 2] ^= 0x40;
    let bad = tmp.path().join("corrupt.pvw");
    std::fs::write(&bad, &bytes[..n]).unwrap();
    let mut a = args(&data);
    a.tracker = TrackerKind::Pvtrack;
    a.model = Some(bad);
    let err = evaluate(&a).unwrap_err().to_string();
    assert!(err.contains("corrupt.pvw"), "{err}");
    // Without --model, the shipped model runs.
    a.model = None;
    assert_eq!(evaluate(&a).unwrap().1.frames, 62);
}

#[test]
fn perturb_zero_changes_nothing_and_bad_perturbs_are_refused() {
    let Some(data) = simulated() else { return };
    let model = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../models/pvtrack.pvw"
    ));
    let mut a = args(&data);
    a.tracker = TrackerKind::Pvtrack;
    a.model = Some(model);
    let (_, plain) = evaluate(&a).unwrap();
    a.perturb = Some(0.0);
    let (_, zero) = evaluate(&a).unwrap();
    assert_eq!(
        (zero.success, zero.precision),
        (plain.success, plain.precision)
    );
    a.perturb = Some(1e-3);
    let (_, moved) = evaluate(&a).unwrap();
    assert!(moved.success.is_finite() && moved.precision.is_finite());
    for bad in [f32::NAN, -1e-5, 1.0, f32::INFINITY] {
        a.perturb = Some(bad);
        let err = evaluate(&a).unwrap_err().to_string();
        assert!(err.contains("--perturb"), "{err}");
    }
    let mut baseline = args(&data);
    baseline.perturb = Some(1e-5);
    let err = evaluate(&baseline).unwrap_err().to_string();
    assert!(err.contains("--tracker pvtrack"), "{err}");
}
