//! The classical baseline on synthetic scans: a walking person, ground,
//! clutter, gaps with no points at all, and garbage.

use pvtrack_geometry::{iou_3d, Box3, Point};
use pvtrack_tracker::baseline::{BaselineConfig, BaselineTracker};
use pvtrack_tracker::{Frame, Odometry, SingleTracker, TrackState};

const PERIOD_US: u64 = 100_000;

/// A person-shaped point column (an elliptic cylinder of rings) standing
/// on the ground at (x, y), 1.75 m tall.
fn person(x: f32, y: f32, out: &mut Vec<Point>) {
    for ring in 0..16 {
        let z = -1.7 + 0.1 + ring as f32 * 0.1;
        for k in 0..12 {
            let a = k as f32 * core::f32::consts::TAU / 12.0;
            out.push(Point::new(x + 0.2 * a.cos(), y + 0.12 * a.sin(), z, 0.4));
        }
    }
}

/// Flat ground 1.8 m below the sensor, a grid every 0.5 m around the origin.
fn ground(out: &mut Vec<Point>) {
    for i in -20..=40 {
        for j in -20..=20 {
            out.push(Point::new(i as f32 * 0.5, j as f32 * 0.5, -1.8, 0.1));
        }
    }
}

fn truth(x: f32, y: f32) -> Box3 {
    Box3::new([x, y, -0.9], 0.5, 0.7, 1.8, 0.0)
}

fn frame(points: &[Point], i: u64) -> Frame<'_> {
    Frame {
        points,
        image: None,
        calib: None,
        timestamp_us: i * PERIOD_US,
    }
}

/// A baseline tracker started on a person standing 5 m ahead, and that person's points.
fn started_on_a_person_5_m_ahead() -> (BaselineTracker, Vec<Point>) {
    let mut tracker = BaselineTracker::new(BaselineConfig::default());
    let mut points = Vec::new();
    person(5.0, 0.0, &mut points);
    tracker.init(&frame(&points, 0), truth(5.0, 0.0)).unwrap();
    (tracker, points)
}

fn assert_sane(b: &Box3) {
    assert!(
        b.center.iter().all(|c| c.is_finite()) && b.yaw.is_finite(),
        "{b:?}"
    );
}

#[test]
fn follows_a_walking_person_past_a_pole() {
    let mut tracker = BaselineTracker::new(BaselineConfig::default());
    let mut points = Vec::new();
    let (mut x, y) = (4.0, 0.5);
    person(x, y, &mut points);
    ground(&mut points);
    tracker.init(&frame(&points, 0), truth(x, y)).unwrap();
    let mut ious = Vec::new();
    for i in 1..60 {
        x += 0.12; // 1.2 m/s
        points.clear();
        person(x, y, &mut points);
        ground(&mut points);
        // A pole 1.5 m to the side of the path.
        for k in 0..20 {
            points.push(Point::new(8.0, 2.0, -1.7 + k as f32 * 0.1, 0.9));
        }
        let out = tracker.update(&frame(&points, i), None);
        assert_sane(&out.bbox);
        assert_eq!(out.state, TrackState::Tracking, "frame {i}");
        ious.push(iou_3d(&out.bbox, &truth(x, y)));
    }
    let mean = ious.iter().sum::<f32>() / ious.len() as f32;
    assert!(mean > 0.6, "mean IoU {mean}");
}

#[test]
fn goes_lost_on_empty_scans_and_recovers() {
    let (mut tracker, mut points) = started_on_a_person_5_m_ahead();
    for i in 1..5 {
        assert_eq!(
            tracker.update(&frame(&points, i), None).state,
            TrackState::Tracking
        );
    }
    // 30 scans with no points at all.
    let mut states = Vec::new();
    for i in 5..35 {
        let out = tracker.update(&frame(&[], i), None);
        assert_sane(&out.bbox);
        states.push(out.state);
    }
    assert_eq!(states[0], TrackState::Compensating);
    assert_eq!(*states.last().unwrap(), TrackState::Lost);
    // The person reappears 1.5 m from where it was lost.
    points.clear();
    person(6.0, 1.1, &mut points);
    let out = tracker.update(&frame(&points, 35), None);
    assert_eq!(out.state, TrackState::Tracking);
    assert!(iou_3d(&out.bbox, &truth(6.0, 1.1)) > 0.3, "{:?}", out.bbox);
}

#[test]
fn nan_points_and_nan_odometry_give_no_nan() {
    let (mut tracker, points) = started_on_a_person_5_m_ahead();
    let nan = vec![Point::new(f32::NAN, f32::NAN, f32::NAN, f32::NAN); 500];
    let bad_odom = Odometry {
        vx: f32::NAN,
        vy: f32::INFINITY,
        yaw_rate: f32::NAN,
        roll: 0.0,
        pitch: 0.0,
    };
    for i in 1..40 {
        let out = tracker.update(&frame(&nan, i), Some(&bad_odom));
        assert_sane(&out.bbox);
        assert!(out.confidence.is_finite());
    }
    // Timestamps going backwards are survived too.
    let out = tracker.update(&frame(&points, 0), None);
    assert_sane(&out.bbox);
}

#[test]
fn odometry_keeps_a_standing_person_while_the_robot_turns() {
    // The person stands still in the world at (5, 0); the robot turns left
    // at 0.5 rad/s, so in the sensor frame the person swings to the right.
    let mut tracker = BaselineTracker::new(BaselineConfig::default());
    let odom = Odometry {
        vx: 0.0,
        vy: 0.0,
        yaw_rate: 0.5,
        roll: 0.0,
        pitch: 0.0,
    };
    let mut points = Vec::new();
    person(5.0, 0.0, &mut points);
    tracker.init(&frame(&points, 0), truth(5.0, 0.0)).unwrap();
    for i in 1..20 {
        let heading = 0.05 * i as f32;
        let (x, y) = (5.0 * heading.cos(), -5.0 * heading.sin());
        points.clear();
        person(x, y, &mut points);
        let out = tracker.update(&frame(&points, i), Some(&odom));
        assert_eq!(out.state, TrackState::Tracking, "frame {i}");
        let d = ((out.bbox.center[0] - x).powi(2) + (out.bbox.center[1] - y).powi(2)).sqrt();
        assert!(d < 0.15, "frame {i}: {d} m off");
    }
}

#[test]
fn init_rejects_a_bad_box() {
    let mut tracker = BaselineTracker::new(BaselineConfig::default());
    let bad = Box3::new([f32::NAN, 0.0, 0.0], 0.5, 0.5, 1.8, 0.0);
    assert!(tracker.init(&frame(&[], 0), bad).is_err());
    let flat = Box3::new([1.0, 0.0, 0.0], 0.5, 0.0, 1.8, 0.0);
    assert!(tracker.init(&frame(&[], 0), flat).is_err());
}

#[test]
fn init_refuses_a_box_out_of_reach_and_the_tracker_stays_sane() {
    use pvtrack_tracker::config::{MAX_TARGET_RANGE, MAX_TARGET_SIZE};
    use pvtrack_tracker::TrackError;
    let mut tracker = BaselineTracker::new(BaselineConfig::default());
    // The start box `cargo fuzz run tracker` found: finite, 1.7e38 m down. Accepted, its
    // points' sum overflowed and the box came out at z = -inf, in state Tracking.
    let deep = Box3::new([2.0, 0.0, -1.7014118e38], 0.6, 0.8, 1.7, 0.0);
    let mut points = Vec::new();
    person(2.0, 0.0, &mut points);
    points.iter_mut().for_each(|p| p.z -= 1.7014118e38);
    assert_eq!(
        tracker.init(&frame(&points, 0), deep),
        Err(TrackError::OutOfReach)
    );
    let out = tracker.update(&frame(&points, 1), None);
    assert_eq!(out.state, TrackState::Lost, "never started");
    assert_sane(&out.bbox);

    let wide = Box3::new([5.0, 0.0, -0.9], MAX_TARGET_SIZE * 1.01, 0.7, 1.8, 0.0);
    assert_eq!(
        tracker.init(&frame(&points, 0), wide),
        Err(TrackError::OutOfReach)
    );
    // At the edge of reach it tracks, and the sums over the person's points stay finite.
    let x = MAX_TARGET_RANGE - 1.0;
    points.clear();
    person(x, 0.0, &mut points);
    tracker.init(&frame(&points, 0), truth(x, 0.0)).unwrap();
    for i in 1..5 {
        let out = tracker.update(&frame(&points, i), None);
        assert_eq!(out.state, TrackState::Tracking, "scan {i}");
        assert_sane(&out.bbox);
        assert!((out.bbox.center[0] - x).abs() < 0.5, "{:?}", out.bbox);
    }
}

#[test]
fn absurd_odometry_cannot_carry_the_box_out_of_reach() {
    let (mut tracker, points) = started_on_a_person_5_m_ahead();
    // Finite, so `Odometry::previous_to_current` takes it: 3e37 m in one scan.
    let absurd = Odometry {
        vx: 3e38,
        ..Odometry::default()
    };
    for i in 1..10 {
        let out = tracker.update(&frame(&points, i), Some(&absurd));
        assert_sane(&out.bbox);
        assert!(out.bbox.center[0].abs() < 10.0, "scan {i}: {:?}", out.bbox);
    }
}
