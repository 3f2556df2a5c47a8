//! KITTI re-simulation: real tracking labels re-sensed by a simulated
//! HDL-64E and left colour camera, over a generated static world.
//!
//! The same machinery re-senses any labelled scene: [`Setup`] says which
//! LiDAR and camera, how high the sensor sits and how it tilts, and whether
//! the ego poses are known (generated scenes, [`crate::street`]) or
//! estimated from the labels (KITTI, [`crate::ego`]).

use std::collections::{BTreeMap, HashMap};

use image::RgbImage;
use nalgebra::Rotation3;
use pvtrack_geometry::{Box3, Calib, Vec3};

use crate::actors::{object_solids, walking_person, Appearance, Gait, ObjectClass};
use crate::camera::{self, Exposure, PinholeCamera};
use crate::ego::{self, Sighting};
use crate::lidar::{self, LidarModel, Mount, Scan};
use crate::rng::Rng;
use crate::scene::{FrameScene, Ground, Owner};
use crate::shapes::{Material, Pose2};
use crate::world::{self, GroundField, KeepClear, World, WorldStyle, KITTI_MOUNT_HEIGHT};
use crate::SimError;

/// KITTI's frame period, seconds.
pub const FRAME_PERIOD: f32 = 0.1;
/// Largest label box side accepted, metres (a tram is ~30 m).
pub const MAX_OBJECT_SIZE: f32 = 50.0;
/// Farthest label box centre accepted, metres from the sensor.
pub const MAX_OBJECT_DISTANCE: f32 = 1000.0;
/// Most frames a scene may have.
pub const MAX_FRAMES: usize = 100_000;
/// KITTI's colour image size.
pub const KITTI_IMAGE_SIZE: (u32, u32) = (1242, 375);

/// One labelled object in one frame, its box in the LiDAR frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LabelledObject {
    /// Track id (stable over the sequence).
    pub track_id: i32,
    /// Class.
    pub class: ObjectClass,
    /// Box in the LiDAR frame (centre at the box's middle).
    pub bbox: Box3,
}

/// A KITTI tracking scene as the simulator needs it.
#[derive(Clone, Debug)]
pub struct SceneInput {
    /// The scene's calibration.
    pub calib: Calib,
    /// `frames[k]` lists the objects labelled in frame k (may be empty).
    pub frames: Vec<Vec<LabelledObject>>,
}

/// One simulated frame.
#[derive(Clone, Debug)]
pub struct SimFrame {
    /// The LiDAR revolution, in the LiDAR frame.
    pub scan: Scan,
    /// The left colour image.
    pub image: RgbImage,
}

/// How a re-simulation senses its scene, besides the labels and calibration.
#[derive(Clone, Debug)]
pub struct Setup {
    /// The LiDAR.
    pub lidar: LidarModel,
    /// The camera's image size, pixels (its projection is the scene's calibration).
    pub image_size: (u32, u32),
    /// Height of the LiDAR above the road, metres.
    pub mount_height: f32,
    /// The LiDAR's world pose in every frame, when known; `None`: estimated
    /// from the labels ([`ego::estimate`]), the world being frame 0's LiDAR frame.
    pub poses: Option<Vec<Pose2>>,
    /// Per frame, the sensor's roll (about +x) and pitch (about +y, positive =
    /// nose down), radians, as [`crate::robot`] tilts its sensors; empty: level.
    /// Labels are then level boxes, and [`KittiResim::sensor_objects`] the boxes
    /// in the tilted sensor frame.
    pub attitudes: Vec<(f32, f32)>,
    /// The line the roadside world is laid out along (world poses); `None`: the ego path.
    pub world_path: Option<Vec<Pose2>>,
    /// The kind of roadside.
    pub world_style: WorldStyle,
    /// Keep the world's pieces out of the sight lines to labelled objects
    /// (KITTI labels only what was seen); off, trees and poles occlude people.
    pub clear_sight_lines: bool,
    /// More places (world x, y, radius) the roadside must leave free (a
    /// generated road from curb to curb).
    pub clear_discs: Vec<(f32, f32, f32)>,
    /// Clothes of particular pedestrians, by track id (look-alikes); the
    /// others dress as [`Appearance::for_track`] draws.
    pub looks: BTreeMap<i32, Appearance>,
    /// The camera's exposure.
    pub exposure: Exposure,
}

impl Setup {
    /// KITTI's: an HDL-64E 1.73 m above the road, level, the left colour
    /// camera's 1242 × 375 image, ego-motion estimated from the labels, a
    /// street world kept out of the sight lines, a clear day.
    pub fn kitti() -> Self {
        Self {
            lidar: LidarModel::hdl64e(),
            image_size: KITTI_IMAGE_SIZE,
            mount_height: KITTI_MOUNT_HEIGHT,
            poses: None,
            attitudes: Vec::new(),
            world_path: None,
            world_style: WorldStyle::STREET,
            clear_sight_lines: true,
            clear_discs: Vec::new(),
            looks: BTreeMap::new(),
            exposure: Exposure::DAY,
        }
    }
}

/// A prepared re-simulation of one scene.
#[derive(Clone, Debug)]
pub struct KittiResim {
    seed: u64,
    camera: PinholeCamera,
    lidar: LidarModel,
    frames: Vec<Vec<LabelledObject>>,
    gaits: Vec<Vec<Gait>>,
    poses: Vec<Pose2>,
    ground: GroundField,
    world: World,
    sun: Vec3,
    mount_height: f32,
    tilts: Vec<Rotation3<f32>>,
    looks: BTreeMap<i32, Appearance>,
    exposure: Exposure,
}

impl KittiResim {
    /// Prepares `input` under `seed` as KITTI senses it ([`Setup::kitti`]):
    /// ego-motion, gaits, ground and world.
    pub fn new(input: SceneInput, seed: u64) -> Result<Self, SimError> {
        Self::with_setup(input, seed, Setup::kitti())
    }

    /// Prepares `input` under `seed`, sensed as `setup` says. Known poses and
    /// attitudes must number one per frame ([`SimError::BadParameter`]
    /// otherwise), the mount height be in 0.1–5 m.
    pub fn with_setup(input: SceneInput, seed: u64, setup: Setup) -> Result<Self, SimError> {
        let n = input.frames.len();
        let bad = |name, reason: String| Err(SimError::BadParameter { name, reason });
        if setup.poses.as_ref().is_some_and(|p| p.len() != n) {
            return bad("poses", format!("not one per frame ({n} frames)"));
        }
        if !setup.attitudes.is_empty() && setup.attitudes.len() != n {
            return bad("attitudes", format!("not one per frame ({n} frames)"));
        }
        let finite = |p: &Pose2| p.x.is_finite() && p.y.is_finite() && p.yaw.is_finite();
        if !setup.poses.iter().flatten().all(finite)
            || !setup
                .attitudes
                .iter()
                .all(|(r, p)| r.abs() < 1.0 && p.abs() < 1.0)
        {
            return bad(
                "poses",
                "a pose is not finite or a tilt is past 1 rad".into(),
            );
        }
        if !(0.1..=5.0).contains(&setup.mount_height) {
            return bad(
                "mount_m",
                format!("{} m is not in 0.1–5 m", setup.mount_height),
            );
        }
        for (frame, objects) in input.frames.iter().enumerate() {
            for o in objects {
                let b = &o.bbox;
                // Finite and positive, and of a size and place a street can hold.
                let sane = b.validate().is_ok()
                    && b.w.max(b.l).max(b.h) <= MAX_OBJECT_SIZE
                    && b.center.iter().all(|c| c.abs() <= MAX_OBJECT_DISTANCE);
                if !sane {
                    return Err(SimError::InvalidBox {
                        frame,
                        track_id: o.track_id,
                    });
                }
            }
        }
        let (w, h) = setup.image_size;
        let camera =
            PinholeCamera::from_kitti(&input.calib, w, h).map_err(|_| SimError::BadCalibration)?;
        let poses = match setup.poses {
            Some(p) => p,
            None => ego::estimate(&sightings(&input.frames)),
        };
        let gaits = gaits(&input.frames, &poses, seed);
        let (ground, mut clear) = ground_and_clearance(
            &input.frames,
            &poses,
            setup.mount_height,
            setup.clear_sight_lines,
        );
        for &(x, y, r) in &setup.clear_discs {
            clear.add_disc(x, y, r);
        }
        let path = setup.world_path.as_deref().unwrap_or(&poses);
        let world = world::build(seed, path, &ground, &clear, &setup.world_style);
        let mut rng = Rng::new(&[seed, 0x5B7]);
        let (sun_az, sun_el) = (rng.range(0.0, core::f32::consts::TAU), rng.range(0.5, 1.0));
        let sun = Vec3::new(
            sun_el.cos() * sun_az.cos(),
            sun_el.cos() * sun_az.sin(),
            sun_el.sin(),
        );
        let tilts = setup
            .attitudes
            .iter()
            .map(|&(roll, pitch)| Rotation3::from_euler_angles(roll, pitch, 0.0))
            .collect();
        Ok(Self {
            seed,
            camera,
            lidar: setup.lidar,
            frames: input.frames,
            gaits,
            poses,
            ground,
            world,
            sun,
            mount_height: setup.mount_height,
            tilts,
            looks: setup.looks,
            exposure: setup.exposure,
        })
    }

    /// Number of frames.
    pub fn frame_count(&self) -> usize {
        self.frames.len()
    }

    /// The estimated pose of frame `k`'s LiDAR in the world (frame 0's LiDAR frame).
    pub fn ego_pose(&self, k: usize) -> Option<Pose2> {
        self.poses.get(k).copied()
    }

    /// The camera (in the LiDAR frame).
    pub fn camera(&self) -> &PinholeCamera {
        &self.camera
    }

    /// The static world pieces (world frame).
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The LiDAR model.
    pub fn lidar(&self) -> &LidarModel {
        &self.lidar
    }

    /// The labelled objects of frame `k` (in the level frame at the LiDAR).
    pub fn objects(&self, k: usize) -> &[LabelledObject] {
        self.frames.get(k).map_or(&[], |v| v.as_slice())
    }

    /// The sensor's tilt in frame `k` (sensor axes → level axes); `None` when level.
    pub fn tilt(&self, k: usize) -> Option<Rotation3<f32>> {
        self.tilts.get(k).copied()
    }

    /// The labelled objects of frame `k` as boxes in the (tilted) sensor frame
    /// the scan is in: [`sensor_box`] of each; [`KittiResim::objects`] when level.
    pub fn sensor_objects(&self, k: usize) -> Vec<LabelledObject> {
        let objects = self.objects(k);
        match self.tilt(k) {
            None => objects.to_vec(),
            Some(tilt) => objects
                .iter()
                .map(|o| LabelledObject {
                    bbox: sensor_box(&o.bbox, &tilt),
                    ..*o
                })
                .collect(),
        }
    }

    /// Frame `k`'s scene in its LiDAR frame (empty of objects past the end).
    pub fn frame_scene(&self, k: usize) -> FrameScene {
        let pose = self.poses.get(k).copied().unwrap_or_default();
        let (z0, gx, gy) = self.ground_plane(k);
        let ground = Ground {
            z0,
            gx,
            gy,
            sensor_to_world: pose,
            roughness: 0.025,
            seed: self.seed ^ 0x0612_017D,
            material: Material::rgb(105, 105, 108, 0.22),
        };
        let to_sensor = pose.inverse();
        let mut scene = FrameScene::new(ground, to_sensor.rotate(self.sun));
        for (o, gait) in self
            .objects(k)
            .iter()
            .zip(self.gaits.get(k).into_iter().flatten())
        {
            let solids = match self.looks.get(&o.track_id) {
                Some(look) if o.class == ObjectClass::Pedestrian => {
                    walking_person(&o.bbox, *gait, look)
                }
                _ => object_solids(o.class, &o.bbox, *gait, self.seed, o.track_id),
            };
            scene.push_group(Owner::Track(o.track_id), &solids);
        }
        // The camera sees the world out to 120 m even past a short-range LiDAR's reach.
        let reach = self.lidar.max_range.max(CAMERA_REACH);
        for piece in &self.world.pieces {
            let d = (piece.center.xy() - Vec3::new(pose.x, pose.y, 0.0).xy()).norm();
            if d - piece.radius > reach {
                continue;
            }
            let local: Vec<_> = piece
                .primitives
                .iter()
                .map(|p| p.transformed(&to_sensor))
                .collect();
            scene.push_group(Owner::World, &local);
        }
        scene
    }

    /// Frame `k`'s ground plane in its LiDAR frame, `(z0, gx, gy)`: a weighted
    /// least-squares fit through the bottoms of the frame's labelled objects and
    /// the road under the car, pulled towards the world's ground field where
    /// labels are few. Fitting the frame's own labels (not only the field, which
    /// averages over 12 m and lags where the road bends) keeps people standing on
    /// the ground instead of floating over it or sinking into it.
    fn ground_plane(&self, k: usize) -> (f32, f32, f32) {
        let pose = self.poses.get(k).copied().unwrap_or_default();
        let prior = self.ground.local_plane(&pose);
        let mut fit = PlaneFit::default();
        const R: f32 = 15.0;
        for (x, y) in [(0.0, 0.0), (R, 0.0), (-R, 0.0), (0.0, R), (0.0, -R)] {
            fit.add(x, y, prior.0 + prior.1 * x + prior.2 * y, PRIOR_WEIGHT);
        }
        fit.add(0.0, 0.0, -self.mount_height, ROAD_WEIGHT);
        for o in self.objects(k) {
            let c = o.bbox.center_vec();
            if c.xy().norm() <= GROUND_FIT_RANGE {
                fit.add(c.x, c.y, c.z - 0.5 * o.bbox.h, LABEL_WEIGHT);
            }
        }
        fit.solve(MAX_GROUND_SLOPE).unwrap_or(prior)
    }

    /// How far each labelled object of frame `k` floats above the simulated
    /// ground (negative: sunk into it), by track id: the ground plane under the
    /// box centre minus the box bottom, roughness left out.
    pub fn ground_gaps(&self, k: usize) -> Vec<(i32, f32)> {
        let (z0, gx, gy) = self.ground_plane(k);
        self.objects(k)
            .iter()
            .map(|o| {
                let c = o.bbox.center_vec();
                let bottom = c.z - 0.5 * o.bbox.h;
                (o.track_id, bottom - (z0 + gx * c.x + gy * c.y))
            })
            .collect()
    }

    /// Simulates frame `k`: LiDAR revolution and camera image.
    pub fn render(&self, k: usize) -> SimFrame {
        self.render_scene(k, &self.frame_scene(k))
    }

    /// Simulates frame `k` from its scene ([`KittiResim::frame_scene`]), for a
    /// caller that also looks at the scene itself.
    pub fn render_scene(&self, k: usize, scene: &FrameScene) -> SimFrame {
        let (mount, camera) = match self.tilt(k) {
            None => (Mount::default(), self.camera),
            Some(tilt) => (
                Mount {
                    origin: Vec3::zeros(),
                    tilt,
                },
                self.camera.tilted(&tilt),
            ),
        };
        let scan = lidar::scan(&self.lidar, scene, &mount, &[self.seed, k as u64, 1]);
        let image = camera::render(&camera, scene, &self.exposure, &[self.seed, k as u64, 2]);
        SimFrame { scan, image }
    }
}

/// A level-frame box as seen in a sensor frame tilted by `tilt` (sensor axes
/// → level axes): its centre turned into the sensor frame, its heading the
/// tilted heading's direction in the sensor's x–y plane, its size kept (a
/// yaw-only box, as an annotator draws one around the tilted points).
pub fn sensor_box(level: &Box3, tilt: &Rotation3<f32>) -> Box3 {
    let c = tilt.inverse() * level.center_vec();
    let heading = tilt.inverse() * Vec3::new(level.yaw.cos(), level.yaw.sin(), 0.0);
    Box3 {
        center: [c.x, c.y, c.z],
        yaw: heading.y.atan2(heading.x),
        ..*level
    }
}

/// The labels as the ego-motion estimate reads them.
fn sightings(frames: &[Vec<LabelledObject>]) -> Vec<Vec<Sighting>> {
    frames
        .iter()
        .map(|objs| {
            objs.iter()
                .map(|o| Sighting {
                    track_id: o.track_id,
                    class: o.class,
                    center: o.bbox.center_vec(),
                    yaw: o.bbox.yaw,
                })
                .collect()
        })
        .collect()
}

/// Per frame and object, the gait: speed from the world-frame track (±3 frames), phase integrated.
fn gaits(frames: &[Vec<LabelledObject>], poses: &[Pose2], seed: u64) -> Vec<Vec<Gait>> {
    let mut tracks: HashMap<i32, Vec<(usize, Vec3)>> = HashMap::new();
    for (k, objs) in frames.iter().enumerate() {
        for o in objs {
            tracks
                .entry(o.track_id)
                .or_default()
                .push((k, poses[k].apply(o.bbox.center_vec())));
        }
    }
    let mut per_track: HashMap<i32, HashMap<usize, (f32, f32)>> = HashMap::new();
    for (&id, seen) in &tracks {
        let mut phase_at = HashMap::new();
        let mut distance = Rng::new(&[seed, 0x6A17, id as u64]).range(0.0, 10.0);
        for j in 0..seen.len() {
            let (a, b) = (j.saturating_sub(3), (j + 3).min(seen.len() - 1));
            let dt = (seen[b].0 - seen[a].0) as f32 * FRAME_PERIOD;
            let speed = if dt > 0.0 {
                (seen[b].1 - seen[a].1).xy().norm() / dt
            } else {
                0.0
            };
            if j > 0 {
                let gap = (seen[j].0 - seen[j - 1].0) as f32 * FRAME_PERIOD;
                distance += speed * gap;
            }
            phase_at.insert(seen[j].0, (speed, distance));
        }
        per_track.insert(id, phase_at);
    }
    frames
        .iter()
        .enumerate()
        .map(|(k, objs)| {
            objs.iter()
                .map(|o| {
                    let (speed, distance) = per_track[&o.track_id][&k];
                    let cycle = if o.class == ObjectClass::Cyclist {
                        2.2
                    } else {
                        Gait::cycle_length(o.bbox.h)
                    };
                    Gait {
                        phase: (distance / cycle).fract() * core::f32::consts::TAU,
                        swing: Gait::swing_for_speed(speed),
                    }
                })
                .collect()
        })
        .collect()
}

/// Weights of the per-frame ground fit: a labelled object's bottom, the road
/// under the car, and each of the five points taken from the ground field.
const LABEL_WEIGHT: f64 = 4.0;
const ROAD_WEIGHT: f64 = 2.0;
const PRIOR_WEIGHT: f64 = 0.5;
/// How far the camera sees the world, metres (past a short-range LiDAR's reach).
const CAMERA_REACH: f32 = 120.0;
/// Labels farther than this (m) do not shape the frame's ground.
const GROUND_FIT_RANGE: f32 = 60.0;
/// Steepest ground the simulator draws (8 %, a steep street).
const MAX_GROUND_SLOPE: f32 = 0.08;

/// Weighted least squares for `z = z0 + gx·x + gy·y` (normal equations in f64).
#[derive(Default)]
struct PlaneFit {
    /// Σw·[1, x, y]ᵀ[1, x, y] (upper triangle used) and Σw·z·[1, x, y].
    ata: [[f64; 3]; 3],
    atz: [f64; 3],
}

impl PlaneFit {
    fn add(&mut self, x: f32, y: f32, z: f32, w: f64) {
        let row = [1.0, f64::from(x), f64::from(y)];
        for i in 0..3 {
            for j in 0..3 {
                self.ata[i][j] += w * row[i] * row[j];
            }
            self.atz[i] += w * f64::from(z) * row[i];
        }
    }

    /// The fitted `(z0, gx, gy)`, slopes clamped to ±`max_slope` (z0 refitted
    /// when a slope is clamped); `None` if the system is singular.
    fn solve(&self, max_slope: f32) -> Option<(f32, f32, f32)> {
        let a = &self.ata;
        let det3 = |m: &[[f64; 3]; 3]| {
            m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
                - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
        };
        let det = det3(a);
        if det.abs() < 1e-9 {
            return None;
        }
        // Cramer's rule: replace column i by Aᵀz.
        let solve_col = |i: usize| {
            let mut m = *a;
            for (r, row) in m.iter_mut().enumerate() {
                row[i] = self.atz[r];
            }
            det3(&m) / det
        };
        let (z0, gx, gy) = (solve_col(0), solve_col(1), solve_col(2));
        let limit = f64::from(max_slope);
        let (cx, cy) = (gx.clamp(-limit, limit), gy.clamp(-limit, limit));
        if cx == gx && cy == gy {
            return Some((z0 as f32, gx as f32, gy as f32));
        }
        // With the slopes fixed, z0 is the weighted mean of z − gx·x − gy·y.
        let z0 = (self.atz[0] - cx * a[0][1] - cy * a[0][2]) / a[0][0];
        Some((z0 as f32, cx as f32, cy as f32))
    }
}

/// The ground field (through object bottoms and the road under the car,
/// `mount_height` below the LiDAR) and what the world must leave free
/// (objects, the road, and with `sight_lines` the lines of sight to them).
fn ground_and_clearance(
    frames: &[Vec<LabelledObject>],
    poses: &[Pose2],
    mount_height: f32,
    sight_lines: bool,
) -> (GroundField, KeepClear) {
    let mut samples = Vec::new();
    let mut clear = KeepClear::default();
    for (k, (objs, pose)) in frames.iter().zip(poses).enumerate() {
        clear.add_disc(pose.x, pose.y, 3.5);
        if k % 5 == 0 {
            samples.push((pose.x, pose.y, -mount_height));
        }
        for o in objs {
            let c = pose.apply(o.bbox.center_vec());
            let footprint = 0.5 * (o.bbox.l.hypot(o.bbox.w)) + 0.6;
            if k % 2 == 0 {
                clear.add_disc(c.x, c.y, footprint);
            }
            if k % 5 == 0 {
                samples.push((c.x, c.y, c.z - 0.5 * o.bbox.h));
                if sight_lines && o.bbox.center_vec().xy().norm() < 60.0 {
                    clear.add_segment(pose.x, pose.y, c.x, c.y);
                }
            }
        }
    }
    (GroundField::new(&samples, -mount_height), clear)
}

#[cfg(test)]
mod tests {
    use super::PlaneFit;

    #[test]
    fn plane_fit_recovers_a_plane_and_clamps_steep_ones() {
        let plane = |x: f32, y: f32| -1.7 + 0.03 * x - 0.02 * y;
        let mut fit = PlaneFit::default();
        for (x, y) in [(0.0, 0.0), (10.0, 2.0), (-5.0, 8.0), (20.0, -12.0)] {
            fit.add(x, y, plane(x, y), 1.0);
        }
        let (z0, gx, gy) = fit.solve(0.08).unwrap();
        assert!((z0 + 1.7).abs() < 1e-4 && (gx - 0.03).abs() < 1e-5 && (gy + 0.02).abs() < 1e-5);

        // A 20 % slope is drawn at 8 %, through the points' weighted centre.
        let mut steep = PlaneFit::default();
        for x in [-10.0, 10.0] {
            for y in [-10.0, 10.0] {
                steep.add(x, y, 0.2 * x, 1.0);
            }
        }
        let (z0, gx, gy) = steep.solve(0.08).unwrap();
        assert!(z0.abs() < 1e-5 && (gx - 0.08).abs() < 1e-6 && gy.abs() < 1e-6);

        // Points on a line cannot fix a plane.
        let mut line = PlaneFit::default();
        for x in [0.0, 1.0, 2.0] {
            line.add(x, 0.0, x, 1.0);
        }
        assert!(line.solve(0.08).is_none());
    }
}
