//! Deskew: a sensor moving and turning during its sweep sees a static wall
//! smeared; deskewing by the odometry puts every point back where the
//! sensor at the reference time would have seen it.

use pvtrack_geometry::Point;
use pvtrack_std::sync::{deskew, SweepMotion, SyncError};

/// World → sensor frame when the sensor sits at (x, y) with heading yaw.
fn world_to_sensor(p: [f32; 2], pose: (f32, f32, f32)) -> [f32; 2] {
    let (x, y, yaw) = pose;
    let (s, c) = yaw.sin_cos();
    let (dx, dy) = (p[0] - x, p[1] - y);
    [c * dx + s * dy, -s * dx + c * dy]
}

/// The sensor's pose by brute-force integration of the motion (reference
/// pose = origin), to check the closed form against.
fn integrate(m: &SweepMotion, t: f32) -> (f32, f32, f32) {
    let steps = 10_000;
    let h = t / steps as f32;
    let (mut x, mut y, mut yaw) = (0.0f64, 0.0f64, 0.0f64);
    for _ in 0..steps {
        let mid = yaw + 0.5 * f64::from(m.yaw_rate * h);
        x += (mid.cos() * f64::from(m.vx) - mid.sin() * f64::from(m.vy)) * f64::from(h);
        y += (mid.sin() * f64::from(m.vx) + mid.cos() * f64::from(m.vy)) * f64::from(h);
        yaw += f64::from(m.yaw_rate * h);
    }
    (x as f32, y as f32, yaw as f32)
}

#[test]
fn closed_form_pose_matches_integration() {
    for m in [
        SweepMotion {
            vx: 1.5,
            vy: 0.2,
            yaw_rate: 0.8,
        },
        SweepMotion {
            vx: -0.7,
            vy: 0.0,
            yaw_rate: -2.0,
        },
        SweepMotion {
            vx: 2.0,
            vy: 0.0,
            yaw_rate: 0.0,
        },
    ] {
        for t in [-0.1f32, 0.05, 0.1] {
            let (a, b) = (m.pose_at(t), integrate(&m, t));
            assert!(
                (a.0 - b.0).abs() < 1e-5 && (a.1 - b.1).abs() < 1e-5,
                "{m:?} {t}: {a:?} {b:?}"
            );
            assert!((a.2 - b.2).abs() < 1e-6);
        }
    }
}

#[test]
fn deskew_undoes_the_sweep_smear() {
    // A square room 10 m across, the sensor near its middle, sweeping one
    // revolution in 0.1 s while driving 1.5 m/s and turning 1 rad/s.
    let motion = SweepMotion {
        vx: 1.5,
        vy: 0.0,
        yaw_rate: 1.0,
    };
    let n = 2000;
    let mut seen = Vec::with_capacity(n);
    let mut truth = Vec::with_capacity(n);
    let mut times = Vec::with_capacity(n);
    for i in 0..n {
        let frac = i as f32 / n as f32;
        let azimuth = frac * std::f32::consts::TAU;
        // Measured during the sweep; the reference is the end of the sweep.
        let dt = frac * 0.1 - 0.1;
        // The wall point this ray hits (world frame = sensor at reference time).
        let (s, c) = azimuth.sin_cos();
        let reach = 5.0 / c.abs().max(s.abs());
        let wall = [c * reach, s * reach];
        let pose = motion.pose_at(dt);
        let local = world_to_sensor(wall, pose);
        seen.push(Point::new(local[0], local[1], 0.3, 1.0));
        truth.push(wall);
        times.push(dt);
    }
    let worst = |pts: &[Point]| {
        pts.iter()
            .zip(&truth)
            .map(|(p, t)| ((p.x - t[0]).powi(2) + (p.y - t[1]).powi(2)).sqrt())
            .fold(0.0f32, f32::max)
    };
    let before = worst(&seen);
    let mut fixed = seen.clone();
    deskew(&mut fixed, &times, &motion).unwrap();
    let after = worst(&fixed);
    assert!(before > 0.3, "the smear must be real: {before} m");
    assert!(after < 1e-4, "deskewed error {after} m (was {before} m)");
    assert!(fixed.iter().all(|p| p.z == 0.3 && p.intensity == 1.0));
}

#[test]
fn deskew_without_motion_changes_nothing_and_bad_input_is_refused() {
    let mut pts = vec![Point::new(1.0, 2.0, 3.0, 0.5); 3];
    deskew(&mut pts, &[-0.1, 0.0, 0.05], &SweepMotion::default()).unwrap();
    assert!(pts.iter().all(|p| *p == Point::new(1.0, 2.0, 3.0, 0.5)));
    assert_eq!(
        deskew(&mut pts, &[0.0], &SweepMotion::default()),
        Err(SyncError::LengthMismatch {
            points: 3,
            times: 1
        })
    );
    assert_eq!(
        deskew(&mut pts, &[0.0, f32::NAN, 0.0], &SweepMotion::default()),
        Err(SyncError::NotFinite {
            series: "point",
            index: 1
        })
    );
}
