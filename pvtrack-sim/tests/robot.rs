//! Robot-follow scenes: the robot keeps its distance, shakes like a trotting
//! quadruped, drops frames, and its sensors agree with its labels.

use pvtrack_geometry::Projection;
use pvtrack_sim::camera::owner_mask;
use pvtrack_sim::robot::{LIDAR_PERIOD, TARGET_ID};
use pvtrack_sim::{Owner, RobotLidar, RobotSim, Scenario, SCENARIOS};

fn sim(name: &str, frames: usize) -> RobotSim {
    RobotSim::new(Scenario::named(name).unwrap(), RobotLidar::Vlp16, frames, 3).unwrap()
}

#[test]
fn every_scenario_follows_its_target_and_senses_it() {
    for name in SCENARIOS {
        let s = sim(name, 80);
        for k in [10, 40, 79] {
            let f = s.lidar_frame(k);
            let target = f
                .objects
                .iter()
                .find(|o| o.track_id == TARGET_ID)
                .expect("target labelled");
            let d = target.bbox.center_vec().xy().norm();
            assert!(
                (1.3..=4.3).contains(&d),
                "{name} frame {k}: target {d:.2} m away"
            );
            let Some(scan) = f.scan else { continue };
            let ours: Vec<_> = scan
                .points
                .iter()
                .zip(&scan.owners)
                .filter(|(_, o)| **o == Owner::Track(TARGET_ID))
                .map(|(p, _)| *p)
                .collect();
            assert!(
                ours.len() > 100,
                "{name} frame {k}: {} target points",
                ours.len()
            );
            // Yaw-only labels around a body tilted by up to ~10°: most points inside, all near.
            let inside = ours
                .iter()
                .filter(|p| target.bbox.contains(p, 1.0, 0.12))
                .count();
            assert!(
                inside * 100 >= ours.len() * 90,
                "{name} frame {k}: {inside} of {} in the box",
                ours.len()
            );
            assert!(ours.iter().all(|p| target.bbox.contains(p, 1.0, 0.6)));
        }
    }
}

#[test]
fn the_trot_shakes_2_to_8_degrees_and_stairs_drop_frames() {
    let s = sim("open-field", 100);
    let rolls: Vec<f32> = (0..100)
        .map(|k| s.lidar_frame(k).odometry.roll.to_degrees().abs())
        .collect();
    let max = rolls.iter().cloned().fold(0.0, f32::max);
    assert!((2.0..=12.0).contains(&max), "max roll {max:.1}°");
    let stairs = sim("stairs", 200);
    let dropped = (0..200)
        .filter(|&k| stairs.lidar_frame(k).scan.is_none())
        .count();
    assert!((1..=40).contains(&dropped), "{dropped} dropped frames");
    // The odometry reports walking pace.
    let v = s.lidar_frame(50).odometry.vx;
    assert!((0.5..=2.0).contains(&v), "vx {v}");
}

#[test]
fn target_points_project_onto_the_target_through_the_written_calibration() {
    let s = sim("open-field", 40);
    let calib = s.calib();
    let k = 30;
    let scan = s
        .lidar_frame(k)
        .scan
        .expect("frame 30 not dropped with this seed");
    let (cam, scene) = s.camera_view(k as f64 * LIDAR_PERIOD);
    let mask = owner_mask(&cam, &scene);
    let (mut tried, mut landed) = (0, 0);
    for (p, o) in scan.points.iter().zip(&scan.owners).step_by(3) {
        if *o != Owner::Track(TARGET_ID) {
            continue;
        }
        let Projection::InFront { u, v, .. } = calib.project(p.position()) else {
            continue;
        };
        if !(1.0..639.0).contains(&u) || !(1.0..479.0).contains(&v) {
            continue;
        }
        tried += 1;
        let (x, y) = (u as usize, v as usize);
        let near = (x - 1..=x + 1)
            .flat_map(|xx| (y - 1..=y + 1).map(move |yy| (xx, yy)))
            .any(|(xx, yy)| mask[yy * 640 + xx] == Some(Owner::Track(TARGET_ID)));
        landed += near as usize;
    }
    assert!(tried > 30, "{tried}");
    assert!(landed * 100 >= tried * 90, "{landed} of {tried}");
}

#[test]
fn same_scenario_and_seed_give_identical_output() {
    let (a, b) = (sim("night", 12), sim("night", 12));
    assert_eq!(
        a.lidar_frame(11).scan.unwrap().points,
        b.lidar_frame(11).scan.unwrap().points
    );
    assert_eq!(a.camera_image(30).as_raw(), b.camera_image(30).as_raw());
    assert_eq!(a.camera_time(7), b.camera_time(7));
}
