//! A car-mounted LiDAR with no odometry sees a pedestrian jump by the car's own motion: at
//! 12 m/s, 1.2 m a scan, past what the network's token grid reaches around the previous box.
//! Without odometry the previous box is moved as the world around it moved (scan matching), so
//! the search region is centred where the person now is.

#[path = "network_support.rs"]
mod network_support;

use network_support::{columns, lidar_frame, with_tracker};
use pvtrack_geometry::{Box3, Point};
use pvtrack_tracker::pvtrack::{world_motion, PvTrackerConfig};
use pvtrack_tracker::SingleTracker;

/// The car drives forward this far a scan, metres.
const STEP: f32 = 1.2;

/// Scan `k` of a street passing by: poles and a parked car's flank on both sides and the
/// person standing at the kerb 8 m ahead at scan 0, everything `k · STEP` nearer.
fn street(k: u64) -> Vec<Point> {
    let shift = -STEP * k as f32;
    let mut points = Vec::new();
    for pole in 0..12 {
        let x = 2.0 + 1.7 * pole as f32 + 0.4 * (pole % 3) as f32 + shift;
        for y in [-4.5, 5.0] {
            for i in 0..12 {
                points.push(Point::new(x, y, -1.6 + 0.25 * i as f32, 0.5));
            }
        }
    }
    for s in 0..25 {
        points.push(Point::new(9.0 + 0.16 * s as f32 + shift, -2.6, -1.0, 0.3));
    }
    columns(&mut points, 8.0 + shift, &[1.4, 1.6, 1.8]);
    for i in 0..60 {
        for j in 0..20 {
            points.push(Point::new(
                -4.0 + 0.5 * i as f32,
                -5.0 + 0.5 * j as f32,
                -1.75,
                0.1,
            ));
        }
    }
    points
}

fn region_centres(config: PvTrackerConfig) -> Vec<[f32; 3]> {
    with_tracker(3, config, |tracker| {
        let start = Box3::new([8.05, 1.6, -0.85], 0.5, 0.6, 1.7, 0.0);
        let points = street(0);
        tracker.init(&lidar_frame(&points, 0), start).unwrap();
        (1..=3)
            .map(|k| {
                let points = street(k);
                let frame = lidar_frame(&points, k);
                let prepared = tracker.prepare(&frame, None).unwrap();
                let centre = prepared.region().center;
                let proposals = tracker.infer();
                tracker.conclude(&frame, &prepared, &proposals);
                centre
            })
            .collect()
    })
}

#[test]
fn without_odometry_the_region_follows_the_world_around_the_person() {
    // Scan 1: where the person is now, not where they were.
    let matched = region_centres(PvTrackerConfig::DEFAULT);
    let first = matched[0];
    assert!(
        (first[0] - (8.05 - STEP)).abs() < 0.1 && (first[1] - 1.6).abs() < 0.1,
        "{first:?}"
    );
    // Switched off, the region stays at the previous box, a step behind.
    let still = region_centres(PvTrackerConfig {
        match_ambiguity: 0.0,
        ..PvTrackerConfig::DEFAULT
    });
    assert!((still[0][0] - 8.05).abs() < 1e-3, "{:?}", still[0]);
}

#[test]
fn world_motion_is_the_streets_shift_and_refused_when_switched_off() {
    let b = Box3::new([8.05, 1.6, -0.85], 0.5, 0.6, 1.7, 0.0);
    let (earlier, later) = (street(0), street(1));
    let limit = PvTrackerConfig::DEFAULT.match_ambiguity;
    let motion = world_motion(&earlier, &later, &b, limit).expect("the street matches");
    let moved = b.transformed(&motion);
    assert!(
        (moved.center[0] - (8.05 - STEP)).abs() < 0.1 && (moved.center[1] - 1.6).abs() < 0.1,
        "{moved:?}"
    );
    assert!(world_motion(&earlier, &later, &b, 0.0).is_none());
    assert!(world_motion(&earlier, &later, &b, f32::NAN).is_none());
    // An empty scan has nothing to match.
    assert!(world_motion(&earlier, &[], &b, limit).is_none());
}
