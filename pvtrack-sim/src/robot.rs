//! Robot-follow scenes: a quadruped with a LiDAR on a mast follows a walking
//! person. Its trot shakes the sensors (roll/pitch oscillation, jolts), the
//! LiDAR sometimes drops frames, and the camera runs at 30 Hz on its own clock.
//!
//! Frames: the *world* is fixed; the *level* frame sits at the LiDAR with the
//! robot's heading but gravity-aligned; the *sensor* frame is the level frame
//! turned by the body's roll (about +x) and pitch (about +y, positive = nose
//! down). Scans are in the sensor frame; label boxes are yaw-only boxes in the
//! sensor frame (as an annotator draws them around the tilted points).

use image::RgbImage;
use nalgebra::{Matrix3, Matrix3x4, Rotation3};
use pvtrack_geometry::{Box3, Calib, Vec3};

use crate::actors::{object_solids, walking_person, Appearance, Gait, ObjectClass};
use crate::camera::{self, Exposure, PinholeCamera};
use crate::lidar::{self, LidarModel, Mount, Scan};
pub use crate::odometry::Odometry;
use crate::odometry::OdometryNoise;
use crate::resim::{sensor_box, LabelledObject};
use crate::rng::{value_noise, Rng};
use crate::robot_world::{build_world, ground_height};
use crate::scenario::Scenario;
use crate::scene::{FrameScene, Ground, Owner};
use crate::shapes::{Material, Pose2, Primitive};
use crate::world::{lifted, Piece};
use crate::SimError;

/// LiDAR frame period, seconds (10 Hz).
pub const LIDAR_PERIOD: f64 = 0.1;
/// Camera frame period, seconds (30 Hz).
pub const CAMERA_PERIOD: f64 = 1.0 / 30.0;
/// Camera image size (RealSense D455 colour).
pub const CAMERA_SIZE: (u32, u32) = (640, 480);
/// The target's track id; other people count up from 1.
pub const TARGET_ID: i32 = 0;
/// Camera position in the LiDAR (sensor) frame, metres: ahead of and below it.
const CAMERA_OFFSET: [f32; 3] = [0.08, 0.0, -0.10];
/// Camera focal length, pixels (D455 colour at 640×480).
const FOCAL: f32 = 385.0;
/// Kinematics time step, seconds.
const DT: f64 = 0.01;

/// The robot's LiDAR pattern.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RobotLidar {
    /// Velodyne VLP-16 pattern.
    Vlp16,
    /// Hesai Pandar QT64 pattern.
    Qt64,
}

impl core::str::FromStr for RobotLidar {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "vlp16" => Ok(Self::Vlp16),
            "qt64" => Ok(Self::Qt64),
            _ => Err(format!("unknown LiDAR {s:?} (known: vlp16, qt64)")),
        }
    }
}

/// One LiDAR frame of a robot scene.
#[derive(Clone, Debug)]
pub struct RobotFrame {
    /// Frame index (10 Hz).
    pub index: usize,
    /// The scan, or `None` when the LiDAR dropped this frame.
    pub scan: Option<Scan>,
    /// Ground truth: every person, boxes in the sensor frame.
    pub objects: Vec<LabelledObject>,
    /// Odometry and IMU.
    pub odometry: Odometry,
}

#[derive(Clone, Copy, Debug)]
struct State {
    target: (f32, f32, f32, f32), // x, y, heading, distance walked
    robot: (f32, f32, f32),       // x, y, yaw
}

#[derive(Clone, Copy, Debug)]
struct Crosser {
    start: (f32, f32),
    heading: f32,
    speed: f32,
    t0: f32,
}

/// A prepared robot scene.
#[derive(Clone, Debug)]
pub struct RobotSim {
    scenario: Scenario,
    seed: u64,
    lidar: LidarModel,
    frames: usize,
    states: Vec<State>,
    crossers: Vec<Crosser>,
    world: Vec<Piece>,
    jolts: Vec<(f32, f32, f32)>, // time, roll kick, pitch kick (radians)
    dropped: Vec<bool>,
    target_look: Appearance,
    odometry_noise: Option<OdometryNoise>,
}

/// The robot camera's calibration in KITTI terms (LiDAR = sensor frame, the
/// camera rigidly ahead of and below it, looking along +x; 640 × 480).
pub fn camera_calib() -> Calib {
    let (w, h) = CAMERA_SIZE;
    let (cx, cy) = (w as f32 * 0.5, h as f32 * 0.5);
    let c = CAMERA_OFFSET;
    Calib {
        p2: Matrix3x4::new(FOCAL, 0.0, cx, 0.0, 0.0, FOCAL, cy, 0.0, 0.0, 0.0, 1.0, 0.0),
        r0_rect: Matrix3::identity(),
        // Optical axes: x = −y_sensor, y = −z_sensor, z = x_sensor; t = −R·c.
        tr_velo_to_cam: Matrix3x4::new(
            0.0, -1.0, 0.0, c[1], 0.0, 0.0, -1.0, c[2], 1.0, 0.0, 0.0, -c[0],
        ),
    }
}

impl RobotSim {
    /// Prepares `frames` LiDAR frames of `scenario` under `seed`.
    pub fn new(
        scenario: Scenario,
        lidar: RobotLidar,
        frames: usize,
        seed: u64,
    ) -> Result<Self, SimError> {
        if frames == 0 || frames > 100_000 {
            return Err(SimError::BadParameter {
                name: "frames",
                reason: format!("{frames} (must be 1–100000)"),
            });
        }
        let mut rng = Rng::new(&[seed, 0x20B07]);
        let duration = frames as f64 * LIDAR_PERIOD + 0.5;
        let states = walk(&scenario, duration, seed);
        let crossers = (0..scenario.crossers)
            .map(|i| {
                // Each crosser passes between robot and target at its own time.
                let t0 = (0.5
                    + (i as f32 + rng.range(0.0, 0.8)) * duration as f32
                        / scenario.crossers as f32)
                    .min(duration as f32);
                let s = states[((t0 as f64 / DT) as usize).min(states.len() - 1)];
                let (tx, ty, th, _) = s.target;
                let mid = (0.5 * (tx + s.robot.0), 0.5 * (ty + s.robot.1));
                let side = if rng.chance(0.5) { 1.0 } else { -1.0 };
                let heading = th + side * core::f32::consts::FRAC_PI_2 + rng.range(-0.3, 0.3);
                let speed = rng.range(1.1, 1.6);
                Crosser {
                    start: mid,
                    heading,
                    speed,
                    t0,
                }
            })
            .collect();
        let walkers: Vec<(f32, f32)> = states
            .iter()
            .step_by(20)
            .map(|s| (s.target.0, s.target.1))
            .collect();
        let robot_path: Vec<(f32, f32)> = states
            .iter()
            .step_by(20)
            .map(|s| (s.robot.0, s.robot.1))
            .collect();
        let world = build_world(&scenario, &walkers, &robot_path, seed);
        let mut jolts = Vec::new();
        let mut t = 0.0;
        loop {
            t += -rng.unit().max(1e-6).ln() / scenario.jolts_per_s.max(1e-3);
            if t > duration as f32 {
                break;
            }
            let kick = |rng: &mut Rng| {
                rng.range(3.0, 6.0).to_radians() * if rng.chance(0.5) { 1.0 } else { -1.0 }
            };
            jolts.push((t, kick(&mut rng), kick(&mut rng)));
        }
        let mut dropped = vec![false; frames];
        let mut k = 1;
        while k < frames {
            if rng.chance(scenario.drop_chance) {
                let len = 1 + (rng.next_u64() % 3) as usize; // 100–300 ms
                for d in dropped.iter_mut().skip(k).take(len) {
                    *d = true;
                }
                k += len;
            }
            k += 1;
        }
        let lidar = match lidar {
            RobotLidar::Vlp16 => LidarModel::vlp16(),
            RobotLidar::Qt64 => LidarModel::qt64(),
        };
        Ok(Self {
            target_look: Appearance::for_track(seed, TARGET_ID),
            scenario,
            seed,
            lidar,
            frames,
            states,
            crossers,
            world,
            jolts,
            dropped,
            odometry_noise: None,
        })
    }

    /// The scene with odometry as a real robot's reports it: with `noise`'s
    /// errors ([`crate::odometry`]), drawing nothing else, so scans, images
    /// and labels stay the same; `None`: exact.
    pub fn with_odometry_noise(self, noise: Option<OdometryNoise>) -> Self {
        Self {
            odometry_noise: noise,
            ..self
        }
    }

    /// The odometry errors, when the odometry is noisy.
    pub fn odometry_noise(&self) -> Option<&OdometryNoise> {
        self.odometry_noise.as_ref()
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// Number of LiDAR frames.
    pub fn frame_count(&self) -> usize {
        self.frames
    }

    /// Number of camera frames over the same time.
    pub fn camera_frame_count(&self) -> usize {
        (self.frames as f64 * LIDAR_PERIOD / CAMERA_PERIOD) as usize
    }

    /// The camera calibration in KITTI terms ([`camera_calib`]).
    pub fn calib(&self) -> Calib {
        camera_calib()
    }

    fn state(&self, t: f64) -> State {
        self.states[((t / DT).round() as usize).min(self.states.len() - 1)]
    }

    /// Body roll and pitch at time `t` (shake + jolts + the ground's incline), radians.
    fn attitude(&self, t: f64) -> (f32, f32) {
        let s = &self.scenario;
        let tf = t as f32;
        let w = core::f32::consts::TAU * s.shake_hz;
        let amp = s.shake_deg.to_radians();
        let mut roll = amp * (w * tf).sin();
        let mut pitch = 0.6 * amp * (2.0 * w * tf + 0.7).sin();
        for &(tj, kr, kp) in &self.jolts {
            if tf >= tj && tf < tj + 0.6 {
                let decay = (-(tf - tj) / 0.12).exp() * (25.0 * (tf - tj)).cos();
                roll += kr * decay;
                pitch += kp * decay;
            }
        }
        let st = self.state(t);
        let (x, y, yaw) = st.robot;
        // The body follows the ground's incline along its heading.
        let ahead = ground_height(s, x + 0.3 * yaw.cos(), y + 0.3 * yaw.sin());
        let behind = ground_height(s, x - 0.3 * yaw.cos(), y - 0.3 * yaw.sin());
        pitch -= ((ahead - behind) / 0.6).atan();
        (roll, pitch)
    }

    fn tilt(&self, t: f64) -> Rotation3<f32> {
        let (roll, pitch) = self.attitude(t);
        Rotation3::from_euler_angles(roll, pitch, 0.0)
    }

    /// The LiDAR's world pose (x, y, z, yaw).
    fn sensor_pose(&self, t: f64) -> [f32; 4] {
        let (x, y, yaw) = self.state(t).robot;
        [
            x,
            y,
            ground_height(&self.scenario, x, y) + self.scenario.mast_m,
            yaw,
        ]
    }

    /// Every person at time `t`: (track id, world box, gait).
    fn people(&self, t: f64) -> Vec<(i32, Box3, Gait)> {
        let s = &self.scenario;
        let st = self.state(t);
        let (tx, ty, th, walked) = st.target;
        let height = 1.75;
        let mut out = vec![(
            TARGET_ID,
            Box3::new(
                [tx, ty, ground_height(s, tx, ty) + 0.5 * height],
                0.55,
                0.8,
                height,
                th,
            ),
            Gait {
                phase: (walked / Gait::cycle_length(height)).fract() * core::f32::consts::TAU,
                swing: Gait::swing_for_speed(s.walk_speed),
            },
        )];
        for (i, c) in self.crossers.iter().enumerate() {
            // Crossers walk from 6 m before their crossing point to 6 m past it.
            let along = (t as f32 - c.t0) * c.speed;
            if along.abs() > 6.0 {
                continue;
            }
            let (x, y) = (
                c.start.0 + along * c.heading.cos(),
                c.start.1 + along * c.heading.sin(),
            );
            let h = 1.6 + 0.3 * Rng::new(&[self.seed, 0xC7055, i as u64]).unit();
            out.push((
                i as i32 + 1,
                Box3::new(
                    [x, y, ground_height(s, x, y) + 0.5 * h],
                    0.55,
                    0.8,
                    h,
                    c.heading,
                ),
                Gait {
                    phase: ((along + 6.0) / Gait::cycle_length(h)).fract() * core::f32::consts::TAU,
                    swing: Gait::swing_for_speed(c.speed),
                },
            ));
        }
        out
    }

    /// The scene at time `t` in the level frame (origin at the LiDAR).
    fn level_scene(&self, t: f64) -> FrameScene {
        let s = &self.scenario;
        let [sx, sy, sz, yaw] = self.sensor_pose(t);
        let to_level = Pose2 { x: sx, y: sy, yaw }.inverse();
        let slope = s.slope_deg.to_radians().tan();
        // World ground z = slope·x: in the level frame z0 + gx·x + gy·y.
        let ground = Ground {
            z0: slope * sx - sz,
            gx: slope * yaw.cos(),
            gy: -slope * yaw.sin(),
            sensor_to_world: Pose2 { x: sx, y: sy, yaw },
            roughness: s.roughness,
            seed: self.seed ^ 0x6120,
            material: if s.corridor_half_width.is_some() {
                Material::rgb(150, 140, 125, 0.3)
            } else {
                Material::rgb(95, 120, 70, 0.25)
            },
        };
        let sun = to_level.rotate(Vec3::new(0.4, 0.3, 0.85).normalize());
        let mut scene = FrameScene::new(ground, sun);
        let down = Vec3::new(0.0, 0.0, -sz);
        for (id, b, gait) in self.people(t) {
            let level = level_box(&b, &to_level, sz);
            let solids = if id == TARGET_ID {
                walking_person(&level, gait, &self.target_look)
            } else if s.look_alikes && id % 2 == 1 {
                walking_person(
                    &level,
                    gait,
                    &Appearance::similar_to(&self.target_look, self.seed, id),
                )
            } else {
                object_solids(ObjectClass::Pedestrian, &level, gait, self.seed, id)
            };
            scene.push_group(Owner::Track(id), &solids);
        }
        for piece in &self.world {
            let d = (piece.center.xy() - nalgebra::Vector2::new(sx, sy)).norm();
            if d - piece.radius > self.lidar.max_range + 20.0 {
                continue;
            }
            let local: Vec<Primitive> = piece
                .primitives
                .iter()
                .map(|p| lifted(&p.transformed(&to_level), down))
                .collect();
            scene.push_group(Owner::World, &local);
        }
        scene
    }

    /// LiDAR frame `k`: scan (unless dropped), labels and odometry.
    pub fn lidar_frame(&self, k: usize) -> RobotFrame {
        let t = k as f64 * LIDAR_PERIOD;
        let tilt = self.tilt(t);
        let [sx, sy, sz, yaw] = self.sensor_pose(t);
        let to_level = Pose2 { x: sx, y: sy, yaw }.inverse();
        let scan = (!self.dropped.get(k).copied().unwrap_or(false)).then(|| {
            let mount = Mount {
                origin: Vec3::zeros(),
                tilt,
            };
            lidar::scan(
                &self.lidar,
                &self.level_scene(t),
                &mount,
                &[self.seed, k as u64, 1],
            )
        });
        let objects = self
            .people(t)
            .into_iter()
            .filter_map(|(id, b, _)| {
                let bbox = sensor_box(&level_box(&b, &to_level, sz), &tilt);
                (bbox.center_vec().xy().norm() < self.lidar.max_range).then_some(LabelledObject {
                    track_id: id,
                    class: ObjectClass::Pedestrian,
                    bbox,
                })
            })
            .collect();
        let odometry = match &self.odometry_noise {
            None => self.true_odometry(t),
            Some(noise) => noise.measure(k, t, |t| self.true_odometry(t)),
        };
        RobotFrame {
            index: k,
            scan,
            objects,
            odometry,
        }
    }

    /// The true odometry and attitude at time `t`: the motion over ±50 ms.
    fn true_odometry(&self, t: f64) -> Odometry {
        let [sx, sy, sz, yaw] = self.sensor_pose(t);
        let (roll, pitch) = self.attitude(t);
        let (prev, next) = (self.state((t - 0.05).max(0.0)), self.state(t + 0.05));
        let span = (t + 0.05 - (t - 0.05).max(0.0)) as f32;
        let (dx, dy) = (next.robot.0 - prev.robot.0, next.robot.1 - prev.robot.1);
        let (s, c) = yaw.sin_cos();
        Odometry {
            time: t,
            vx: (c * dx + s * dy) / span,
            vy: (-s * dx + c * dy) / span,
            yaw_rate: pvtrack_geometry::wrap_angle(next.robot.2 - prev.robot.2) / span,
            roll,
            pitch,
            pose: [sx, sy, sz, yaw],
        }
    }

    /// Time stamp of camera frame `j`: its own clock (11 ms offset, ±2 ms jitter).
    pub fn camera_time(&self, j: usize) -> f64 {
        let jitter = Rng::new(&[self.seed, 0xCA3, j as u64]).range(-0.002, 0.002) as f64;
        j as f64 * CAMERA_PERIOD + 0.011 + jitter
    }

    /// The camera frame nearest to LiDAR frame `k`.
    pub fn camera_frame_near(&self, k: usize) -> usize {
        let t = k as f64 * LIDAR_PERIOD;
        let j = ((t - 0.011) / CAMERA_PERIOD).round().max(0.0) as usize;
        j.min(self.camera_frame_count().saturating_sub(1))
    }

    /// The camera and the scene it sees at time `t` (level frame).
    pub fn camera_view(&self, t: f64) -> (PinholeCamera, FrameScene) {
        let (w, h) = CAMERA_SIZE;
        let tilt = self.tilt(t);
        let c = Vec3::new(CAMERA_OFFSET[0], CAMERA_OFFSET[1], CAMERA_OFFSET[2]);
        let cam = PinholeCamera::looking(
            tilt * c,
            *tilt.matrix(),
            FOCAL,
            w as f32 * 0.5,
            h as f32 * 0.5,
            w,
            h,
        );
        (cam, self.level_scene(t))
    }

    /// Camera frame `j`.
    pub fn camera_image(&self, j: usize) -> RgbImage {
        let t = self.camera_time(j);
        let view = |t: f64| self.camera_view(t);
        let keys = [self.seed, j as u64, 2];
        if !self.scenario.night {
            let (cam, scene) = view(t);
            return camera::render(&cam, &scene, &Exposure::DAY, &keys);
        }
        // Night: dark and noisy, blurred over a 1/60 s exposure.
        let exposure = Exposure {
            gain: 0.3,
            noise: 6.0,
            sky: 0.04,
        };
        let (cam_a, scene_a) = view(t - 1.0 / 120.0);
        let (cam_b, scene_b) = view(t + 1.0 / 120.0);
        let a = camera::render(&cam_a, &scene_a, &exposure, &keys);
        let b = camera::render(&cam_b, &scene_b, &exposure, &[self.seed, j as u64, 3]);
        let mut out = a.clone();
        for (o, (pa, pb)) in out.pixels_mut().zip(a.pixels().zip(b.pixels())) {
            for i in 0..3 {
                o.0[i] = ((pa.0[i] as u16 + pb.0[i] as u16) / 2) as u8;
            }
        }
        out
    }
}

/// A world box in the level frame (yaw-only; heights relative to the sensor).
fn level_box(b: &Box3, to_level: &Pose2, sensor_z: f32) -> Box3 {
    let c = to_level.apply(b.center_vec());
    Box3 {
        center: [c.x, c.y, c.z - sensor_z],
        yaw: pvtrack_geometry::wrap_angle(b.yaw + to_level.yaw),
        ..*b
    }
}

/// Target walk and robot pursuit, integrated every [`DT`].
fn walk(s: &Scenario, duration: f64, seed: u64) -> Vec<State> {
    let steps = (duration / DT) as usize + 2;
    let mut st = State {
        target: (s.follow_m, 0.0, 0.0, 0.0),
        robot: (0.0, 0.0, 0.0),
    };
    let mut out = Vec::with_capacity(steps);
    let half = duration as f32 * 0.5;
    for i in 0..steps {
        out.push(st);
        let t = i as f32 * DT as f32;
        let dt = DT as f32;
        let (mut x, mut y, mut h, mut walked) = st.target;
        let speed = s.walk_speed * (1.0 + 0.1 * (0.3 * t).sin());
        // Gentle wandering; corridors and stairs keep straight; slopes turn back halfway.
        let mut turn = if s.corridor_half_width.is_some() || s.stairs {
            -1.5 * h - 0.6 * y
        } else {
            0.35 * value_noise(seed ^ 0x7A1C, t * 0.15, 0.5)
        };
        if s.slope_deg > 0.0 && (half..half + 3.0).contains(&t) {
            turn = core::f32::consts::PI / 3.0;
        }
        h += turn * dt;
        x += speed * h.cos() * dt;
        y += speed * h.sin() * dt;
        walked += speed * dt;
        st.target = (x, y, h, walked);
        // Pursuit: turn toward the target, close the gap to the follow distance.
        let (rx, ry, ryaw) = st.robot;
        let (dx, dy) = (x - rx, y - ry);
        let gap = (dx * dx + dy * dy).sqrt();
        let want = dy.atan2(dx);
        let yaw_rate = (2.5 * pvtrack_geometry::wrap_angle(want - ryaw)).clamp(-1.5, 1.5);
        let v = (1.2 * (gap - s.follow_m) + speed * 0.8).clamp(0.0, 2.0);
        let ryaw = pvtrack_geometry::wrap_angle(ryaw + yaw_rate * dt);
        st.robot = (rx + v * ryaw.cos() * dt, ry + v * ryaw.sin() * dt, ryaw);
    }
    out
}
