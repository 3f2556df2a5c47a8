//! The sequence the firmware replays.
//!
//! Until the simulator's robot scenes land, this is a small synthetic
//! robot-following scene: a person walking ahead of a trotting robot (roll
//! and pitch shake), ground, poles, and a scan dropout, with odometry.

use std::path::{Path, PathBuf};

use pvtrack_geometry::{Box3, Isometry, Point, Vec3};
use pvtrack_tracker::recording;
use pvtrack_tracker::Odometry;

const FRAMES: usize = 24;
const PERIOD_US: u64 = 100_000;

fn person(center: Vec3, out: &mut Vec<Point>) {
    for ring in 0..18 {
        let z = center.z - 0.85 + ring as f32 * 0.1;
        for k in 0..14 {
            let a = k as f32 * std::f32::consts::TAU / 14.0;
            out.push(Point::new(
                center.x + 0.2 * a.cos(),
                center.y + 0.13 * a.sin(),
                z,
                0.5,
            ));
        }
    }
}

pub fn write_default_recording(dir: &Path) -> Result<PathBuf, String> {
    let mut frames: Vec<(u64, Option<Odometry>, Vec<Point>)> = Vec::new();
    let robot_speed = 1.0;
    let mut truth = Vec::new();
    for i in 0..FRAMES {
        let t = i as f32 * 0.1;
        // World: person walks along +x at 1.1 m/s starting 3 m ahead; the
        // robot follows at 1.0 m/s. In the robot frame the gap grows slowly.
        let person_world = Vec3::new(3.0 + 1.1 * t, 0.3 * (0.5 * t).sin(), -0.55);
        let robot_x = robot_speed * t;
        let roll = 0.06 * (2.0 * std::f32::consts::PI * 2.5 * t).sin();
        let pitch = 0.04 * (2.0 * std::f32::consts::PI * 2.5 * t + 1.0).cos();
        let shake = Isometry::rotation(Vec3::new(roll, pitch, 0.0));
        let to_sensor =
            |p: Vec3| shake.inverse_transform_vector(&(p - Vec3::new(robot_x, 0.0, 0.0)));
        let mut pts = Vec::new();
        if i != 15 {
            // Scan 15 is dropped by the driver: an empty frame.
            let mut world = Vec::new();
            person(person_world, &mut world);
            for gx in -10..=40 {
                for gy in -12..=12 {
                    world.push(Point::new(
                        gx as f32 * 0.4,
                        gy as f32 * 0.4,
                        -1.4 + 0.02 * ((gx * 7 + gy * 3) % 5) as f32,
                        0.1,
                    ));
                }
            }
            for (px, py) in [(6.0, 1.8), (9.0, -2.0), (12.0, 1.5)] {
                for k in 0..25 {
                    world.push(Point::new(px, py, -1.4 + k as f32 * 0.1, 0.8));
                }
            }
            for p in world {
                let s = to_sensor(p.position());
                pts.push(Point::new(s.x, s.y, s.z, p.intensity));
            }
        }
        let odom = Odometry {
            vx: robot_speed,
            vy: 0.0,
            yaw_rate: 0.0,
            roll,
            pitch,
        };
        frames.push((i as u64 * PERIOD_US, (i > 0).then_some(odom), pts));
        truth.push(to_sensor(person_world));
    }
    let c = truth[0];
    let init = Box3::new([c.x, c.y, c.z], 0.5, 0.6, 1.75, 0.0);
    let mut out = vec![0u8; 64 << 20];
    let mut scratch = vec![0u8; 1 << 20];
    let iter = frames.iter().map(|(t, o, p)| (*t, *o, p.as_slice()));
    let n = recording::write(&init, iter, &mut out, &mut scratch)
        .ok_or("recording buffer too small")?;
    let path = dir.join("recording.bin");
    std::fs::write(&path, &out[..n]).map_err(|e| format!("{}: {e}", path.display()))?;
    eprintln!(
        "firmware: wrote {} ({n} bytes, {FRAMES} frames)",
        path.display()
    );
    Ok(path)
}
