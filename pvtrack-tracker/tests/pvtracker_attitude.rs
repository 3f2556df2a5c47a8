//! The previous box is in the previous scan's tilted frame. When the sensor's roll and pitch
//! change between scans (a trotting robot), the search region must still be centred where the
//! box is in the level frame: the box is levelled by the attitude it was seen at, moved by the
//! ego-motion, and tilted as the sensor is now. Moving the tilted box as it is put the region
//! off by the change of tilt: 2 m in height at 6 m for a 20° change of pitch.

#[path = "network_support.rs"]
mod network_support;

use nalgebra::Point3;
use network_support::{lidar_frame, with_tracker};
use pvtrack_geometry::{Box3, Point};
use pvtrack_tracker::config::PROPOSALS;
use pvtrack_tracker::network::Proposal;
use pvtrack_tracker::pvtrack::PvTrackerConfig;
use pvtrack_tracker::{Odometry, SingleTracker};

/// Where the person stands, level frame: 6 m ahead, centre 0.85 m below the sensor.
const PERSON: [f32; 3] = [6.0, 0.0, -0.85];

/// Scan `k`'s attitude: pitch +10° for the first two scans, then alternating ±10°, with a
/// roll of ±6° on every other scan (the robot does not move).
fn attitude(k: u64) -> Odometry {
    let pitch = if k < 2 || k % 2 == 1 { 10.0 } else { -10.0 };
    let roll = if k % 4 < 2 { 6.0 } else { -6.0 };
    Odometry {
        roll: f32::to_radians(roll),
        pitch: f32::to_radians(pitch),
        ..Odometry::default()
    }
}

/// The person (three columns from the ground up) and flat ground, as the sensor tilted by
/// `odometry` sees them.
fn scan(odometry: &Odometry) -> Vec<Point> {
    let mut level = Vec::new();
    network_support::columns(&mut level, PERSON[0], &[-0.2, 0.0, 0.2]);
    level.extend(network_support::flat_ground());
    let to_sensor = odometry.gravity_alignment().inverse();
    level.iter().map(|p| p.transformed(&to_sensor)).collect()
}

#[test]
fn the_region_stays_on_the_box_in_the_level_frame_while_the_sensor_tilts() {
    with_tracker(5, PvTrackerConfig::DEFAULT, |tracker| {
        // The start box as drawn around the tilted points of scan 0: its centre in the sensor
        // frame, yaw-only.
        let first = attitude(0);
        let seen = first
            .gravity_alignment()
            .inverse_transform_point(&Point3::from(PERSON));
        let start = Box3::new([seen.x, seen.y, seen.z], 0.5, 0.6, 1.7, 0.0);
        let points = scan(&first);
        tracker.init(&lidar_frame(&points, 0), start).unwrap();
        for k in 1..=8 {
            let odometry = attitude(k);
            let points = scan(&odometry);
            let frame = lidar_frame(&points, k);
            let prepared = tracker.prepare(&frame, Some(&odometry)).unwrap();
            let c = prepared.region().center;
            let off = (0..3).map(|i| (c[i] - PERSON[i]).abs()).fold(0.0, f32::max);
            assert!(
                off < 1e-3,
                "scan {k}: region centre {c:?}, the box is at {PERSON:?}"
            );
            // Nothing proposed: the box is carried (the person stands still), as it was seen.
            tracker.conclude(&frame, &prepared, &[Proposal::EMPTY; PROPOSALS]);
        }
    });
}
