//! Procedural street scenes: crowds, groups walking side by side, people
//! crossing and passing between the sensor and others, parked and moving
//! cars, cyclists, trees and poles, seen from a car at 0–15 m/s or a slow
//! robot, by any of the simulator's LiDARs and cameras.
//!
//! A scene is generated, not re-sensed: its road ([`road`]), the platform's
//! drive ([`platform`]) and every actor's world track ([`layout`],
//! [`people`]) are drawn from (seed, scene); the tracks become per-frame label
//! boxes in the sensor's level frame, and [`KittiResim::with_setup`] senses
//! them with the ego poses known, so ground, roadside, gaits, ray casting
//! and images are the KITTI re-simulation's own.
//!
//! Every parameter the caller does not fix ([`StreetOptions`]) is drawn per
//! scene ([`StreetParams::draw`]), each from its own stream, so fixing one
//! (say the LiDAR) leaves the others as they were. [`StreetParams::describe`]
//! writes them all.
//!
//! # What a drawn scene contains
//!
//! Figures are the ranges [`StreetParams::draw`] draws from when the caller
//! fixes nothing; lengths in metres, speeds in m/s, angles in degrees, 10 Hz.
//!
//! - **Platform**: a car (4 scenes in 5) in its lane, standing, cruising at
//!   3–15, accelerating, braking (to a stop or not) or stopping and going,
//!   sometimes changing lanes; it leans in turns and dips when braking
//!   (tenths of a degree). Or a robot on the sidewalk at 0.3–1.5 with a
//!   1–4° trot shake at 1.8–3 Hz. The drive is smooth (10 ms kinematics).
//! - **Sensors**: any [`LidarKind`] (a car favours the HDL-64E and Pandar64,
//!   a robot the 16-beam ones and the QT64) at 1.5–2.0 m (7 cars in 10) or
//!   0.4–1.2 m on a car, 0.4–1.0 m on a robot; any [`CameraKind`] (a car
//!   mostly KITTI's or PandaSet's, a robot mostly its own), rigid to the
//!   LiDAR and tilting with it.
//! - **Odometry**: none for a car (as KITTI: the tracker gets no ego motion),
//!   noisy for a robot ([`crate::odometry`]: scale, gyro bias, tilt bias,
//!   10–50 ms latency); either can be asked for.
//! - **Road**: straight, one long curve, or a bend of 40–90°; 1–2 lanes each
//!   way of 3–3.6, parking strips of 2.2 (3 scenes in 5), sidewalks of 2.5–5.
//!   The roadside (buildings, trees, poles, walls, clutter) is *not* kept out
//!   of the sight lines, so trees and poles hide people.
//! - **People**: 5–40. Groups of 2–4 side by side (0.55–1.05 apart, 3 in 10
//!   standing and facing each other), walkers at 1.3 ± 0.3 that may stop,
//!   drift, turn back or cross, joggers at 2.2–3, people standing, crossers
//!   who wait at the curb and cross 5–30 ahead of the platform, and 1–3
//!   passers (scenes of 6 or more) who walk through the sight line to
//!   someone 5–25 away. Heights 1.72 ± 0.08 (6 in 100 children, 1.1–1.45).
//!   Nobody walks through anybody or the platform (0.7 between centres).
//! - **Look-alikes**: in 3 scenes in 5, 15–60 % of the people wear one of
//!   1–3 uniforms (near copies of one draw of clothes).
//! - **Vehicles**: 0–12 parked cars and vans (with a parking strip), 0–6
//!   driving at 4–14 in either direction, 0–2 cyclists at 3–6.5.
//!
//! # Labels and frames
//!
//! The world is the road's frame (s = 0 at the origin, heading +x). Scans
//! are in the sensor frame, which tilts with the platform; labels
//! ([`StreetSim::labels`]) are yaw-only boxes in that same frame, written as
//! KITTI tracking rows: every object inside the image, within 50 (people) or
//! 80 (others) and the LiDAR's range, that the LiDAR sees at least part of
//! or lost for at most [`MAX_HIDDEN_FRAMES`]; the occlusion level is
//! measured by ray casting. Track ids: people from 0, then vehicles.

pub mod layout;
pub mod people;
pub mod platform;
pub mod road;

use std::collections::BTreeMap;
use std::fmt::Write as _;

use pvtrack_geometry::{Box3, Calib, Rect, Vec3};
use rayon::prelude::*;

use crate::actors::{Appearance, ObjectClass};
use crate::camera::{CameraKind, Exposure};
use crate::lidar::LidarKind;
use crate::odometry::{Odometry, OdometryMode, OdometryNoise};
use crate::resim::{KittiResim, LabelledObject, SceneInput, Setup, SimFrame};
use crate::rng::{hash, Rng};
use crate::scene::Owner;
use crate::shapes::Pose2;
use crate::world::WorldStyle;
use crate::SimError;

use layout::{Cast, Layout, Placed, Track};
use platform::{Drive, EgoTrack, Platform, SpeedProfile};
use road::{CrossSection, Road, RoadShape};

/// Frame period, seconds (10 Hz, as KITTI).
pub const FRAME_PERIOD: f32 = 0.1;
/// Most frames a street scene may have (1000 s).
pub const MAX_FRAMES: usize = 10_000;
/// Most people a scene may be asked for.
pub const MAX_PEOPLE: usize = 200;
/// Fastest ego speed accepted, m/s.
pub const MAX_EGO_SPEED: f32 = 30.0;
/// Mounting heights accepted, metres.
pub const MOUNT_RANGE: (f32, f32) = (0.2, 3.0);
/// People are labelled out to this range (or the LiDAR's, if shorter), metres.
pub const PERSON_LABEL_RANGE: f32 = 50.0;
/// Vehicles and cyclists are labelled out to this range (or the LiDAR's), metres.
pub const VEHICLE_LABEL_RANGE: f32 = 80.0;
/// A person hidden for at most this many frames between two frames it is
/// seen in stays labelled (an annotator bridges a short occlusion).
pub const MAX_HIDDEN_FRAMES: usize = 10;

/// What the caller fixes; everything left `None` is drawn per scene.
#[derive(Clone, Debug, PartialEq)]
pub struct StreetOptions {
    /// Frames per scene (1–[`MAX_FRAMES`]).
    pub frames: usize,
    /// The LiDAR.
    pub lidar: Option<LidarKind>,
    /// The LiDAR's height above the road, metres ([`MOUNT_RANGE`]).
    pub mount_m: Option<f32>,
    /// The camera.
    pub camera: Option<CameraKind>,
    /// People in the scene (0–[`MAX_PEOPLE`]).
    pub people: Option<usize>,
    /// The ego platform's speed, held all along, m/s (0–[`MAX_EGO_SPEED`]; 0: standing).
    pub ego_speed: Option<f32>,
    /// What odometry the scene writes (drawn: none for a car, noisy for a robot).
    pub odometry: Option<OdometryMode>,
}

impl Default for StreetOptions {
    fn default() -> Self {
        Self {
            frames: 100,
            lidar: None,
            mount_m: None,
            camera: None,
            people: None,
            ego_speed: None,
            odometry: None,
        }
    }
}

impl StreetOptions {
    /// Refuses, by name, a value no scene can have.
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |name, reason: String| Err(SimError::BadParameter { name, reason });
        if !(1..=MAX_FRAMES).contains(&self.frames) {
            return bad(
                "frames",
                format!("{} (must be 1–{MAX_FRAMES})", self.frames),
            );
        }
        if let Some(m) = self.mount_m {
            if !(MOUNT_RANGE.0..=MOUNT_RANGE.1).contains(&m) {
                return bad(
                    "mount_m",
                    format!("{m} m is not in {}–{} m", MOUNT_RANGE.0, MOUNT_RANGE.1),
                );
            }
        }
        if let Some(v) = self.ego_speed {
            if !(0.0..=MAX_EGO_SPEED).contains(&v) {
                return bad(
                    "ego_speed",
                    format!("{v} m/s is not in 0–{MAX_EGO_SPEED} m/s"),
                );
            }
        }
        if let Some(n) = self.people {
            if n > MAX_PEOPLE {
                return bad("people", format!("{n} (must be 0–{MAX_PEOPLE})"));
            }
        }
        Ok(())
    }
}

/// Everything one scene was made with.
#[derive(Clone, Debug, PartialEq)]
pub struct StreetParams {
    /// Scene number.
    pub scene: u32,
    /// The run's seed.
    pub seed: u64,
    /// The scene's own seed, hash(seed, scene).
    pub scene_seed: u64,
    /// Frames.
    pub frames: usize,
    /// The LiDAR.
    pub lidar: LidarKind,
    /// LiDAR height above the road, metres.
    pub mount_m: f32,
    /// The camera.
    pub camera: CameraKind,
    /// The odometry written.
    pub odometry: OdometryMode,
    /// The platform and its drive.
    pub drive: Drive,
    /// The road's centreline.
    pub shape: RoadShape,
    /// The road's cross section.
    pub section: CrossSection,
    /// Who is in the scene.
    pub cast: Cast,
    /// People dressed in one of the uniforms (look-alikes).
    pub look_alikes: usize,
    /// Distinct uniforms the look-alikes wear.
    pub uniforms: usize,
    /// The roadside.
    pub world: WorldStyle,
    /// Camera brightness.
    pub exposure: Exposure,
}

/// Picks from `items` by `weights` (not all zero).
fn weighted<T: Copy>(rng: &mut Rng, items: &[(T, f32)]) -> T {
    let total: f32 = items.iter().map(|i| i.1).sum();
    let mut roll = rng.unit() * total;
    for &(item, w) in items {
        if roll < w {
            return item;
        }
        roll -= w;
    }
    items[items.len() - 1].0
}

/// A whole number in `lo..=hi`.
fn count(rng: &mut Rng, lo: usize, hi: usize) -> usize {
    lo + (rng.next_u64() % (hi - lo + 1) as u64) as usize
}

impl StreetParams {
    /// Scene `scene` of a run under `seed`: `options` where given, drawn otherwise.
    pub fn draw(options: &StreetOptions, seed: u64, scene: u32) -> Result<Self, SimError> {
        options.validate()?;
        let scene_seed = hash(&[seed, u64::from(scene)]);
        let stream = |key: u64| Rng::new(&[scene_seed, 0x57_8EE7, key]);
        let duration = options.frames as f32 * FRAME_PERIOD;

        let platform = match options.ego_speed {
            Some(v) if v > 2.0 => Platform::Car,
            _ if stream(1).chance(0.2) => Platform::Robot,
            _ => Platform::Car,
        };
        let car = platform == Platform::Car;
        let lidar = options.lidar.unwrap_or_else(|| {
            let w = if car {
                [0.3, 0.3, 0.15, 0.15, 0.1]
            } else {
                [0.1, 0.1, 0.3, 0.2, 0.3]
            };
            let items: Vec<(LidarKind, f32)> = LidarKind::ALL.into_iter().zip(w).collect();
            weighted(&mut stream(2), &items)
        });
        let mount_m = options.mount_m.unwrap_or_else(|| {
            let mut r = stream(3);
            if !car {
                r.range(0.4, 1.0)
            } else if r.chance(0.7) {
                r.range(1.5, 2.0)
            } else {
                r.range(0.4, 1.2)
            }
        });
        let camera = options.camera.unwrap_or_else(|| {
            let w = if car {
                [0.5, 0.4, 0.1]
            } else {
                [0.15, 0.15, 0.7]
            };
            let items: Vec<(CameraKind, f32)> = CameraKind::ALL.into_iter().zip(w).collect();
            weighted(&mut stream(4), &items)
        });
        let odometry = options.odometry.unwrap_or(if car {
            OdometryMode::None
        } else {
            OdometryMode::Noisy
        });

        let mut r = stream(5);
        let section = CrossSection {
            lane: r.range(3.0, 3.6),
            lanes: if r.chance(0.7) { 1 } else { 2 },
            parking: if r.chance(0.6) { 2.2 } else { 0.0 },
            sidewalk: r.range(2.5, 5.0),
        };

        let mut r = stream(6);
        let (profile, speed) = match options.ego_speed {
            Some(0.0) => (SpeedProfile::Standing, 0.0),
            Some(v) => (SpeedProfile::Cruise, v),
            None => drive_profile(&mut r, car, duration),
        };
        let mut r = stream(7);
        let (lateral, lane_change) = if car {
            let lane = (r.next_u64() % u64::from(section.lanes)) as u32;
            let d = section.lane_center(-1.0, lane);
            let change = (profile == SpeedProfile::Cruise
                && section.lanes == 2
                && speed >= 5.0
                && duration > 6.0
                && r.chance(0.4))
            .then(|| {
                (
                    r.range(0.5, duration - 4.0),
                    section.lane_center(-1.0, 1 - lane),
                )
            });
            (d, change)
        } else {
            let d = -(section.half_width() + section.sidewalk * r.range(0.35, 0.65));
            (d, None)
        };
        let drive = Drive {
            platform,
            profile,
            speed,
            lateral,
            lane_change,
            shake_deg: if car { 0.0 } else { r.range(1.0, 4.0) },
            shake_hz: r.range(1.8, 3.0),
        };

        let shape = road_shape(&mut stream(8), speed, duration);
        let people = options
            .people
            .unwrap_or_else(|| count(&mut stream(9), 5, 40));
        let cast = draw_cast(&mut stream(10), people, section.parking > 0.0);
        let mut r = stream(11);
        let (look_alikes, uniforms) = if people > 1 && r.chance(0.6) {
            let share = r.range(0.15, 0.6);
            let n = ((people as f32 * share).round() as usize).clamp(2, people);
            (n, count(&mut r, 1, 3))
        } else {
            (0, 0)
        };
        let mut r = stream(12);
        let world = WorldStyle {
            buildings: r.range(0.15, 0.4),
            trees: r.range(0.1, 0.35),
            poles: r.range(0.1, 0.3),
            walls: r.range(0.0, 0.1),
            clutter: r.range(0.0, 0.1),
            min_offset: section.half_width() + 0.3,
        };
        let exposure = Exposure {
            gain: stream(13).range(0.8, 1.15),
            ..Exposure::DAY
        };
        Ok(Self {
            scene,
            seed,
            scene_seed,
            frames: options.frames,
            lidar,
            mount_m,
            camera,
            odometry,
            drive,
            shape,
            section,
            cast,
            look_alikes,
            uniforms,
            world,
            exposure,
        })
    }

    /// Every parameter as `key = value` lines.
    pub fn describe(&self) -> String {
        let mut s = String::new();
        let d = &self.drive;
        let c = &self.cast;
        let w = &self.world;
        let mut line = |k: &str, v: String| {
            let _ = writeln!(s, "{k} = {v}");
        };
        line("scene", self.scene.to_string());
        line("seed", self.seed.to_string());
        line("scene_seed", self.scene_seed.to_string());
        line("frames", self.frames.to_string());
        line("frame_period_s", FRAME_PERIOD.to_string());
        line("platform", d.platform.name().to_string());
        line("lidar", self.lidar.name().to_string());
        line("mount_m", format!("{:.3}", self.mount_m));
        line("camera", self.camera.name().to_string());
        line("odometry", self.odometry.name().to_string());
        line("ego_motion", d.profile.name().to_string());
        line("ego_speed_mps", format!("{:.3}", d.speed));
        match d.profile {
            SpeedProfile::Accelerate { from, at, rate } => {
                line("ego_start_speed_mps", format!("{:.3}", from * d.speed));
                line("ego_change_at_s", format!("{at:.2}"));
                line("ego_rate_mps2", format!("{rate:.2}"));
            }
            SpeedProfile::Brake { to, at, rate } => {
                line("ego_end_speed_mps", format!("{:.3}", to * d.speed));
                line("ego_change_at_s", format!("{at:.2}"));
                line("ego_rate_mps2", format!("{rate:.2}"));
            }
            SpeedProfile::StopAndGo { at, wait, rate } => {
                line("ego_change_at_s", format!("{at:.2}"));
                line("ego_wait_s", format!("{wait:.2}"));
                line("ego_rate_mps2", format!("{rate:.2}"));
            }
            _ => {}
        }
        line("ego_lateral_m", format!("{:.3}", d.lateral));
        line(
            "ego_lane_change",
            d.lane_change
                .map_or("none".into(), |(t, to)| format!("at {t:.2} s to {to:.3} m")),
        );
        line("shake_deg", format!("{:.3}", d.shake_deg));
        line("shake_hz", format!("{:.3}", d.shake_hz));
        line("road", self.shape.describe());
        line("lane_m", format!("{:.3}", self.section.lane));
        line("lanes_each_way", self.section.lanes.to_string());
        line("parking_m", format!("{:.1}", self.section.parking));
        line("sidewalk_m", format!("{:.3}", self.section.sidewalk));
        line("people", c.people().to_string());
        line(
            "groups",
            format!(
                "{} ({} standing; sizes {:?})",
                c.groups.len(),
                c.standing_groups,
                c.groups
            ),
        );
        line("walkers", c.walkers.to_string());
        line("joggers", c.joggers.to_string());
        line("standers", c.standers.to_string());
        line("crossers", c.crossers.to_string());
        line("passers", c.passers.to_string());
        line("look_alikes", self.look_alikes.to_string());
        line("uniforms", self.uniforms.to_string());
        line("parked_vehicles", c.parked.to_string());
        line("moving_vehicles", c.moving.to_string());
        line("cyclists", c.cyclists.to_string());
        line(
            "roadside",
            format!(
                "buildings {:.2} trees {:.2} poles {:.2} walls {:.2} clutter {:.2}",
                w.buildings, w.trees, w.poles, w.walls, w.clutter
            ),
        );
        line("camera_gain", format!("{:.3}", self.exposure.gain));
        s
    }
}

/// A drive drawn for a car (0–15 m/s) or a robot (0–1.5 m/s).
fn drive_profile(r: &mut Rng, car: bool, duration: f32) -> (SpeedProfile, f32) {
    let (speed, rates) = if car {
        (r.range(3.0, 15.0), (1.0, 2.5, 2.0, 5.0))
    } else {
        (r.range(0.3, 1.5), (0.3, 0.8, 0.4, 1.0))
    };
    let kinds = if car {
        [0.2, 0.35, 0.15, 0.2, 0.1]
    } else {
        [0.15, 0.55, 0.0, 0.15, 0.15]
    };
    let kind = weighted(
        r,
        &[
            (0, kinds[0]),
            (1, kinds[1]),
            (2, kinds[2]),
            (3, kinds[3]),
            (4, kinds[4]),
        ],
    );
    let at = r.range(0.1, 0.6) * duration;
    let profile = match kind {
        0 => return (SpeedProfile::Standing, 0.0),
        1 => SpeedProfile::Cruise,
        2 => SpeedProfile::Accelerate {
            from: r.range(0.0, 0.4),
            at,
            rate: r.range(rates.0, rates.1),
        },
        3 => SpeedProfile::Brake {
            to: if r.chance(0.5) {
                0.0
            } else {
                r.range(0.2, 0.5)
            },
            at,
            rate: r.range(rates.2, rates.3),
        },
        _ => SpeedProfile::StopAndGo {
            at: r.range(0.05, 0.3) * duration,
            wait: r.range(1.0, 3.0),
            rate: r.range(rates.2, rates.3),
        },
    };
    (profile, speed)
}

/// The road's centreline for a platform at up to `speed` m/s: bends no
/// tighter than 2.5 m/s² of lateral acceleration allows.
fn road_shape(r: &mut Rng, speed: f32, duration: f32) -> RoadShape {
    let tightest = (speed * speed / 2.5).max(25.0);
    let sign = if r.chance(0.5) { 1.0 } else { -1.0 };
    let roll = r.unit();
    if roll < 0.5 {
        RoadShape::Straight
    } else if roll < 0.8 {
        RoadShape::Curve {
            radius: sign * r.range(tightest.max(60.0), 400.0),
        }
    } else {
        let travel = speed * duration;
        RoadShape::Bend {
            start: r.range(5.0, (0.5 * travel).max(10.0)),
            radius: r.range(tightest, tightest.max(50.0)),
            turn: sign * r.range(40.0, 90.0f32).to_radians(),
        }
    }
}

/// Splits `people` among the roles, and draws the vehicles.
fn draw_cast(r: &mut Rng, people: usize, parking: bool) -> Cast {
    let mut left = people;
    let take = |n: usize, left: &mut usize| {
        let n = n.min(*left);
        *left -= n;
        n
    };
    let passers = if people >= 6 {
        take(count(r, 1, 3).min(people / 5), &mut left)
    } else {
        0
    };
    let crossers = take(
        (people as f32 * r.range(0.0, 0.2)).round() as usize,
        &mut left,
    );
    let joggers = take(count(r, 0, 2), &mut left);
    let mut grouped = take(
        (people as f32 * r.range(0.15, 0.6)).round() as usize,
        &mut left,
    );
    let mut groups = Vec::new();
    while grouped >= 2 {
        let size = count(r, 2, 4).min(grouped);
        let size = if grouped - size == 1 {
            size.saturating_sub(1).max(2)
        } else {
            size
        };
        groups.push(size);
        grouped -= size;
    }
    left += grouped;
    let standing_groups = groups.iter().filter(|_| r.chance(0.3)).count();
    let standers = take(
        (left as f32 * r.range(0.1, 0.4)).round() as usize,
        &mut left,
    );
    let walkers = left;
    Cast {
        groups,
        standing_groups,
        walkers,
        joggers,
        standers,
        crossers,
        passers,
        parked: if parking { count(r, 0, 12) } else { 0 },
        moving: count(r, 0, 6),
        cyclists: count(r, 0, 2),
    }
}

/// One label of one frame: the box in the sensor frame, how much of it is
/// hidden, how much of its image box is outside the image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StreetLabel {
    /// The object, its box in the (tilted) sensor frame the scan is in.
    pub object: LabelledObject,
    /// KITTI's occlusion level: 0 at least 75 % of its solids seen from the
    /// LiDAR, 1 at least 35 %, 2 any, 3 none (a short occlusion bridged).
    pub occluded: u8,
    /// KITTI tracking's truncation: 0 inside the image, 1 up to half out, 2 more.
    pub truncated: u8,
    /// The 2D box, clipped to the image.
    pub rect: Rect,
}

/// A prepared street scene.
#[derive(Clone, Debug)]
pub struct StreetSim {
    params: StreetParams,
    road: Road,
    ego: EgoTrack,
    tracks: Vec<Track>,
    placed: Placed,
    calib: Calib,
    resim: KittiResim,
    labels: Vec<Vec<StreetLabel>>,
    noise: Option<OdometryNoise>,
}

impl StreetSim {
    /// Scene `scene` of a run under `seed`.
    pub fn new(options: &StreetOptions, seed: u64, scene: u32) -> Result<Self, SimError> {
        Self::from_params(StreetParams::draw(options, seed, scene)?)
    }

    /// The scene `params` describe.
    pub fn from_params(params: StreetParams) -> Result<Self, SimError> {
        let seed = params.scene_seed;
        let frames = params.frames;
        let duration = frames as f64 * f64::from(FRAME_PERIOD);
        // Long enough for the whole drive, the world behind and ahead of it.
        let reach = params.drive.speed * duration as f32 + 400.0;
        let road = Road::new(params.shape, params.section, -250.0, reach);
        let ego = EgoTrack::new(params.drive, &road, duration, seed);
        let (tracks, placed) = Layout::new(&road, &ego, frames, seed).place(&params.cast);
        let h = params.mount_m;
        let poses: Vec<Pose2> = (0..frames).map(|k| ego.pose(time(k))).collect();
        let attitudes = (0..frames).map(|k| ego.attitude(time(k))).collect();
        let labelled: Vec<Vec<LabelledObject>> = poses
            .iter()
            .enumerate()
            .map(|(k, pose)| {
                let to_sensor = pose.inverse();
                tracks
                    .iter()
                    .map(|t| {
                        let p = t.poses[k];
                        let c = to_sensor.apply(Vec3::new(p.x, p.y, 0.0));
                        let [w, l, height] = t.size;
                        LabelledObject {
                            track_id: t.id,
                            class: t.class,
                            bbox: Box3::new(
                                [c.x, c.y, -h + 0.5 * height],
                                w,
                                l,
                                height,
                                pvtrack_geometry::wrap_angle(p.yaw + to_sensor.yaw),
                            ),
                        }
                    })
                    .collect()
            })
            .collect();
        let (s0, s1) = (ego.s(0.0), ego.s(duration));
        let (calib, image_size) = params.camera.calib_and_size();
        let setup = Setup {
            lidar: params.lidar.model(),
            image_size,
            mount_height: h,
            poses: Some(poses),
            attitudes,
            world_path: Some(road.centreline(s0 - 60.0, s1 + 140.0)),
            world_style: params.world,
            clear_sight_lines: false,
            clear_discs: road_discs(&road, s0 - 120.0, s1 + 220.0),
            looks: looks(&params, &tracks),
            exposure: params.exposure,
        };
        let input = SceneInput {
            calib,
            frames: labelled,
        };
        let resim = KittiResim::with_setup(input, seed, setup)?;
        let noise =
            (params.odometry == OdometryMode::Noisy).then(|| OdometryNoise::draw(seed ^ 0x0D0));
        let mut sim = Self {
            params,
            road,
            ego,
            tracks,
            placed,
            calib,
            resim,
            labels: Vec::new(),
            noise,
        };
        sim.labels = sim.find_labels();
        Ok(sim)
    }

    /// The parameters.
    pub fn params(&self) -> &StreetParams {
        &self.params
    }

    /// The parameters, what the layout made of the cast, and the odometry
    /// errors, as `key = value` lines.
    pub fn describe(&self) -> String {
        let mut s = self.params.describe();
        let _ = writeln!(s, "people_made_to_stand = {}", self.placed.made_to_stand);
        let _ = writeln!(s, "vehicles_left_out = {}", self.placed.vehicles_left_out);
        if let Some(noise) = &self.noise {
            s.push_str(&noise.describe());
        }
        s
    }

    /// Frames.
    pub fn frame_count(&self) -> usize {
        self.params.frames
    }

    /// The camera calibration (LiDAR frame → image).
    pub fn calib(&self) -> &Calib {
        &self.calib
    }

    /// The road.
    pub fn road(&self) -> &Road {
        &self.road
    }

    /// Every actor's world track (people first, ids from 0).
    pub fn tracks(&self) -> &[Track] {
        &self.tracks
    }

    /// The re-simulation that senses the scene.
    pub fn resim(&self) -> &KittiResim {
        &self.resim
    }

    /// The sensor's world pose in frame `k`.
    pub fn ego_pose(&self, k: usize) -> Pose2 {
        self.ego.pose(time(k))
    }

    /// The label rows of frame `k`: objects inside the camera's image, within
    /// [`PERSON_LABEL_RANGE`] (people) or [`VEHICLE_LABEL_RANGE`] (others) and
    /// the LiDAR's range, seen from the LiDAR or hidden only briefly
    /// ([`MAX_HIDDEN_FRAMES`]).
    pub fn labels(&self, k: usize) -> &[StreetLabel] {
        self.labels.get(k).map_or(&[], |v| v.as_slice())
    }

    /// The odometry frame `k` reports, if the scene writes any.
    pub fn odometry(&self, k: usize) -> Option<Odometry> {
        let h = self.params.mount_m;
        let truth = |t: f64| self.ego.odometry(t, h);
        match self.params.odometry {
            OdometryMode::None => None,
            OdometryMode::Exact => Some(truth(time(k))),
            OdometryMode::Noisy => self.noise.map(|n| n.measure(k, time(k), truth)),
        }
    }

    /// Simulates frame `k`: the LiDAR revolution and the camera image.
    pub fn render(&self, k: usize) -> SimFrame {
        self.resim.render(k)
    }

    /// Which objects each frame labels (see [`StreetSim::labels`]).
    fn find_labels(&self) -> Vec<Vec<StreetLabel>> {
        let (w, h) = self.params.camera.calib_and_size().1;
        let reach = self.resim.lidar().max_range;
        // Per frame, the candidates: in the image and in range, and how much is seen.
        let seen: Vec<Vec<(StreetLabel, f32)>> = (0..self.frame_count())
            .into_par_iter()
            .map(|k| {
                let scene = self.resim.frame_scene(k);
                self.resim
                    .sensor_objects(k)
                    .into_iter()
                    .filter_map(|o| {
                        let range = if o.class == ObjectClass::Pedestrian {
                            PERSON_LABEL_RANGE
                        } else {
                            VEHICLE_LABEL_RANGE
                        };
                        if o.bbox.center_vec().xy().norm() > range.min(reach) {
                            return None;
                        }
                        let (rect, truncated) = in_image(&self.calib, &o.bbox, w, h)?;
                        let share = scene.visible_share(Vec3::zeros(), Owner::Track(o.track_id));
                        let occluded = match share {
                            s if s >= 0.75 => 0,
                            s if s >= 0.35 => 1,
                            s if s > 0.0 => 2,
                            _ => 3,
                        };
                        let label = StreetLabel {
                            object: o,
                            occluded,
                            truncated,
                            rect,
                        };
                        Some((label, share))
                    })
                    .collect()
            })
            .collect();
        // Bridge short occlusions: a hidden candidate is kept when the same
        // track is seen within MAX_HIDDEN_FRAMES before and after it.
        let mut visible: BTreeMap<i32, Vec<usize>> = BTreeMap::new();
        for (k, frame) in seen.iter().enumerate() {
            for (l, share) in frame {
                if *share > 0.0 {
                    visible.entry(l.object.track_id).or_default().push(k);
                }
            }
        }
        seen.iter()
            .enumerate()
            .map(|(k, frame)| {
                frame
                    .iter()
                    .filter(|(l, share)| {
                        *share > 0.0
                            || visible.get(&l.object.track_id).is_some_and(|v| {
                                let i = v.partition_point(|&j| j < k);
                                i > 0
                                    && i < v.len()
                                    && k - v[i - 1] <= MAX_HIDDEN_FRAMES
                                    && v[i] - k <= MAX_HIDDEN_FRAMES
                            })
                    })
                    .map(|(l, _)| *l)
                    .collect()
            })
            .collect()
    }
}

/// Time of frame `k`, seconds.
fn time(k: usize) -> f64 {
    k as f64 * f64::from(FRAME_PERIOD)
}

/// The image box of `b` clipped to a `w` × `h` image, and KITTI's truncation
/// level; `None` when the box is not wholly in front of the camera or misses the image.
fn in_image(calib: &Calib, b: &Box3, w: u32, h: u32) -> Option<(Rect, u8)> {
    let r = calib.project_box(b).ok()?;
    let (w, h) = (w as f32, h as f32);
    let clipped = Rect {
        left: r.left.clamp(0.0, w),
        top: r.top.clamp(0.0, h),
        right: r.right.clamp(0.0, w),
        bottom: r.bottom.clamp(0.0, h),
    };
    let area = |r: &Rect| (r.right - r.left).max(0.0) * (r.bottom - r.top).max(0.0);
    let inside = area(&clipped);
    if inside <= 0.0 {
        return None;
    }
    let share = inside / area(&r).max(1e-6);
    let truncated = match share {
        s if s >= 0.999 => 0,
        s if s >= 0.5 => 1,
        _ => 2,
    };
    Some((clipped, truncated))
}

/// Discs (world x, y, radius) covering the road from curb to curb every 2 m,
/// which the roadside must leave free.
fn road_discs(road: &Road, s0: f32, s1: f32) -> Vec<(f32, f32, f32)> {
    let half = road.section.half_width();
    road.centreline(s0, s1)
        .iter()
        .map(|p| (p.x, p.y, half - 0.2))
        .collect()
}

/// The clothes of the look-alikes: `params.look_alikes` people, drawn under
/// the scene's seed, each in one of `params.uniforms` uniforms.
fn looks(params: &StreetParams, tracks: &[Track]) -> BTreeMap<i32, Appearance> {
    let mut out = BTreeMap::new();
    if params.uniforms == 0 {
        return out;
    }
    let seed = params.scene_seed;
    let people: Vec<i32> = tracks
        .iter()
        .filter(|t| t.class == ObjectClass::Pedestrian)
        .map(|t| t.id)
        .collect();
    let mut rng = Rng::new(&[seed, 0x100C]);
    let mut pool = people;
    for i in 0..params.look_alikes.min(pool.len()) {
        let pick = (rng.next_u64() % pool.len() as u64) as usize;
        let id = pool.swap_remove(pick);
        let uniform = Appearance::for_track(seed, 100_000 + (i % params.uniforms) as i32);
        out.insert(id, Appearance::similar_to(&uniform, seed, id));
    }
    out
}

#[cfg(test)]
mod tests;
