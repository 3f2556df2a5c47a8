//! `pvtrack eval --no-odometry`: the tracker runs as if the scene had no odometry file (the
//! robot's IMU and wheel feed down), and that is not the run with it.

use std::path::Path;

use pvtrack_cli::eval::{evaluate, EvalArgs, TrackerKind, TrackletRun};
use pvtrack_cli::sim_cli::{sim_robot, RobotOdometry, SimRobotArgs};
use pvtrack_sim::RobotLidar;

/// Every box of every run, as numbers.
fn boxes(runs: &[TrackletRun]) -> Vec<[f32; 4]> {
    runs.iter()
        .flat_map(|r| r.outputs.iter())
        .map(|o| {
            let [x, y, z] = o.bbox.center;
            [x, y, z, o.bbox.yaw]
        })
        .collect()
}

fn baseline(data: &Path, no_odometry: bool) -> Vec<[f32; 4]> {
    let args = EvalArgs {
        tracker: TrackerKind::Baseline,
        model: None,
        no_odometry,
        ..EvalArgs::pvtrack(data.to_path_buf(), "0".parse().unwrap(), Default::default())
    };
    boxes(&evaluate(&args).unwrap().0)
}

#[test]
fn no_odometry_runs_as_if_the_file_were_not_there() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = tmp.path().join("stairs");
    let sim = SimRobotArgs {
        scenario: "stairs".into(),
        seed: 3,
        out: scene.clone(),
        lidar: RobotLidar::Vlp16,
        frames: 12,
        preview: false,
        shake_deg: None,
        shake_hz: None,
        odometry: RobotOdometry::Exact,
    };
    sim_robot(&sim, false).unwrap();
    let with = baseline(&scene, false);
    let withheld = baseline(&scene, true);
    assert_eq!(with.len(), withheld.len());
    // The robot climbs and turns: without its odometry the tracker answers otherwise.
    assert_ne!(with, withheld);
    std::fs::remove_dir_all(scene.join("odometry")).unwrap();
    assert_eq!(baseline(&scene, false), withheld);
}
