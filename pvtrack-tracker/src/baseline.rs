//! The classical baseline: what a robotics engineer writes without learning.
//!
//! Crop the points around the predicted position, drop the ground, group the
//! rest by Euclidean clustering, pick the person-sized cluster nearest the
//! prediction, and smooth with a constant-velocity Kalman filter. It shares
//! the anti-shake compensation and the state machine with the network
//! tracker, so the two differ only in how they find the person.

use pvtrack_geometry::crop::{points_in_box, resample};
use pvtrack_geometry::{wrap_angle, Box3, Point, Vec3};

use crate::anti_shake::{AntiShake, AntiShakeConfig};
use crate::config::{
    BASELINE_CROP_POINTS, BASELINE_REGION_POINTS, DEFAULT_SCAN_PERIOD, MAX_SCAN_GAP, SEARCH_OFFSET,
    SEARCH_SCALE,
};
use crate::frame::reachable;
use crate::kalman::{ConstantVelocity, KalmanConfig};
use crate::{Frame, Odometry, SingleTracker, TrackError, TrackOutput, TrackState};

const NONE: u16 = u16::MAX;

/// Tunables of the baseline.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BaselineConfig {
    /// Two points closer than this belong to one cluster, metres.
    pub cluster_radius: f32,
    /// Clusters with fewer points are noise.
    pub min_cluster_points: usize,
    /// Points lower than this above the reference box's bottom are ground, metres.
    pub ground_clearance: f32,
    /// Widest ground-plane extent a person cluster may have, metres.
    pub max_person_extent: f32,
    /// Association gate (1 σ) around the prediction, metres.
    pub gate: f32,
    /// Motion model noise.
    pub kalman: KalmanConfig,
    /// Compensation when the person is missed.
    pub anti_shake: AntiShakeConfig,
}

impl BaselineConfig {
    /// The defaults, usable in a `static`.
    pub const DEFAULT: Self = Self {
        cluster_radius: 0.3,
        min_cluster_points: 3,
        ground_clearance: 0.2,
        max_person_extent: 1.5,
        gate: 0.5,
        kalman: KalmanConfig::DEFAULT,
        anti_shake: AntiShakeConfig::DEFAULT,
    };
}

impl Default for BaselineConfig {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// One cluster's summary.
#[derive(Clone, Copy, Debug)]
struct Cluster {
    count: usize,
    centroid: Vec3,
    extent_xy: f32,
}

/// Clustering + nearest association + Kalman filter. All buffers are inline
/// (about 80 KiB): keep it in a `static` or a long-lived struct on firmware.
///
/// The region is resampled to exactly [`BASELINE_REGION_POINTS`] before
/// clustering, so the clustering's O(N²) work is the same every scan.
pub struct BaselineTracker {
    config: BaselineConfig,
    state: Option<Tracked>,
    anti_shake: AntiShake,
    crop: [Point; BASELINE_CROP_POINTS],
    region: [Point; BASELINE_REGION_POINTS],
    labels: [u16; BASELINE_REGION_POINTS],
    queue: [u16; BASELINE_REGION_POINTS],
}

#[derive(Clone, Copy, Debug)]
struct Tracked {
    kf: ConstantVelocity,
    /// Last output box (size from the initial box, centre and yaw estimated).
    bbox: Box3,
    /// Box centre height minus cluster centroid height, learned at init.
    z_offset: f32,
    last_time_us: u64,
}

impl BaselineTracker {
    /// A tracker with the given settings; call [`SingleTracker::init`] before
    /// `update`. `const`, so firmware can place it in a `static`.
    pub const fn new(config: BaselineConfig) -> Self {
        Self {
            config,
            state: None,
            anti_shake: AntiShake::new(config.anti_shake),
            crop: [Point::new(0.0, 0.0, 0.0, 0.0); BASELINE_CROP_POINTS],
            region: [Point::new(0.0, 0.0, 0.0, 0.0); BASELINE_REGION_POINTS],
            labels: [NONE; BASELINE_REGION_POINTS],
            queue: [0; BASELINE_REGION_POINTS],
        }
    }

    /// Crops the above-ground points of `points` inside `region` and
    /// resamples them to exactly [`BASELINE_REGION_POINTS`] in the region
    /// buffer. Answers how many distinct points that drew from (0: none).
    fn gather(&mut self, points: &[Point], region: &Box3, floor: f32) -> usize {
        let cropped = points_in_box(points, region, 1.0, 0.0, &mut self.crop).written;
        let mut kept = 0;
        for i in 0..cropped {
            if self.crop[i].z >= floor {
                self.crop[kept] = self.crop[i];
                kept += 1;
            }
        }
        resample(&self.crop[..kept], &mut self.region)
            .map_or(0, |distinct| distinct.min(BASELINE_REGION_POINTS))
    }

    /// Labels the first `n` region points by Euclidean clustering and calls
    /// `visit` once per cluster.
    fn cluster(&mut self, n: usize, mut visit: impl FnMut(Cluster)) {
        let r2 = self.config.cluster_radius * self.config.cluster_radius;
        self.labels[..n].fill(NONE);
        let mut next_label = 0u16;
        for seed in 0..n {
            if self.labels[seed] != NONE {
                continue;
            }
            self.labels[seed] = next_label;
            self.queue[0] = seed as u16;
            let (mut head, mut tail) = (0usize, 1usize);
            let mut sum = Vec3::zeros();
            let (mut min, mut max) = ([f32::MAX; 2], [f32::MIN; 2]);
            while head < tail {
                let i = self.queue[head] as usize;
                head += 1;
                let p = self.region[i];
                sum += p.position();
                min = [min[0].min(p.x), min[1].min(p.y)];
                max = [max[0].max(p.x), max[1].max(p.y)];
                for j in 0..n {
                    if self.labels[j] == NONE && p.distance_squared(&self.region[j]) <= r2 {
                        self.labels[j] = next_label;
                        self.queue[tail] = j as u16;
                        tail += 1;
                    }
                }
            }
            let count = tail;
            let extent_xy = (max[0] - min[0]).max(max[1] - min[1]);
            visit(Cluster {
                count,
                centroid: sum / count as f32,
                extent_xy,
            });
            next_label = next_label.saturating_add(1);
        }
    }
}

impl SingleTracker for BaselineTracker {
    fn init(&mut self, frame: &Frame<'_>, target: Box3) -> Result<(), TrackError> {
        crate::frame::check_start(&target)?;
        self.anti_shake.reset();
        let floor = target.center[2] - 0.5 * target.h + self.config.ground_clearance;
        let distinct = self.gather(frame.points, &target, floor);
        let mean_z = self.region.iter().map(|p| p.z).sum::<f32>() / BASELINE_REGION_POINTS as f32;
        let z_offset = if distinct > 0 {
            target.center[2] - mean_z
        } else {
            0.0
        };
        self.state = Some(Tracked {
            kf: ConstantVelocity::new(self.config.kalman, target.center[0], target.center[1]),
            bbox: target,
            z_offset,
            last_time_us: frame.timestamp_us,
        });
        Ok(())
    }

    fn update(&mut self, frame: &Frame<'_>, odometry: Option<&Odometry>) -> TrackOutput {
        let Some(mut t) = self.state else {
            // Not initialised: nothing to track.
            let empty = Box3::new([0.0; 3], 0.1, 0.1, 0.1, 0.0);
            return TrackOutput {
                bbox: empty,
                confidence: 0.0,
                state: TrackState::Lost,
            };
        };
        let dt = scan_interval(t.last_time_us, frame.timestamp_us);
        t.last_time_us = frame.timestamp_us;
        if let Some(odom) = odometry {
            let ego = odom.previous_to_current(dt);
            let moved = t.bbox.transformed(&ego);
            // Absurd (finite but huge) velocities must not push the box out of reach.
            if reachable(&moved) {
                t.kf.transform(&ego);
                self.anti_shake.transform(&ego);
                t.bbox = moved;
            }
        }
        t.kf.predict(dt);
        let (px, py) = t.kf.position();
        let predicted = Box3 {
            center: [px, py, t.bbox.center[2]],
            ..t.bbox
        };
        let normal = predicted.enlarged(SEARCH_SCALE, SEARCH_OFFSET);
        let region = if self.anti_shake.missing() > 0 {
            self.anti_shake.region(&predicted, &normal)
        } else {
            normal
        };
        let floor = predicted.center[2] - 0.5 * predicted.h + self.config.ground_clearance;
        let distinct = self.gather(frame.points, &region, floor);
        // Resampling repeats points when the region has few: scale cluster
        // sizes back to distinct points.
        let per_sample = distinct as f32 / BASELINE_REGION_POINTS as f32;
        let n = if distinct > 0 {
            BASELINE_REGION_POINTS
        } else {
            0
        };

        // Association: the person-sized cluster with the best response.
        let sigma =
            self.config.gate + 0.5 * self.anti_shake.missing() as f32 * self.anti_shake.speed();
        let (min_points, max_extent) = (
            self.config.min_cluster_points,
            self.config.max_person_extent,
        );
        let mut best: Option<(f32, Cluster)> = None;
        self.cluster(n, |c| {
            let points = c.count as f32 * per_sample;
            // (A NaN extent or a centroid that is not finite is no person either.)
            let person_sized =
                c.extent_xy <= max_extent && c.centroid.iter().all(|v| v.is_finite());
            if points < min_points as f32 || !person_sized {
                return;
            }
            let (dx, dy) = (c.centroid.x - px, c.centroid.y - py);
            let d2 = dx * dx + dy * dy;
            let support = points / (points + 10.0);
            let response = support * libm::expf(-d2 / (2.0 * sigma * sigma));
            if best.is_none_or(|(r, _)| response > r) {
                best = Some((response, c));
            }
        });

        let output = match best {
            Some((response, c)) if self.anti_shake.accepts(response) => {
                t.kf.update(c.centroid.x, c.centroid.y);
                self.anti_shake.record_found(c.centroid, response, dt);
                let (x, y) = t.kf.position();
                let z = c.centroid.z + t.z_offset;
                let (vx, vy) = t.kf.velocity();
                let yaw = if vx * vx + vy * vy > 0.16 {
                    // Heading follows the walking direction once it is clear.
                    let target = libm::atan2f(vy, vx);
                    wrap_angle(t.bbox.yaw + 0.3 * wrap_angle(target - t.bbox.yaw))
                } else {
                    t.bbox.yaw
                };
                t.bbox = Box3 {
                    center: [x, y, z],
                    yaw,
                    ..t.bbox
                };
                TrackOutput {
                    bbox: t.bbox,
                    confidence: response.clamp(0.0, 1.0),
                    state: TrackState::Tracking,
                }
            }
            other => {
                self.anti_shake
                    .record_missing(other.map_or(0.0, |(r, _)| r), dt);
                t.bbox = predicted;
                let state = if self.anti_shake.is_lost() {
                    TrackState::Lost
                } else {
                    TrackState::Compensating
                };
                let confidence = other.map_or(0.0, |(r, _)| r.clamp(0.0, 1.0));
                TrackOutput {
                    bbox: t.bbox,
                    confidence,
                    state,
                }
            }
        };
        self.state = Some(t);
        output
    }
}

/// Seconds between two scan timestamps, falling back to the nominal period
/// when the clock did not advance or jumped.
pub(crate) fn scan_interval(previous_us: u64, now_us: u64) -> f32 {
    let dt = now_us.saturating_sub(previous_us) as f32 * 1e-6;
    if dt > 0.0 && dt <= MAX_SCAN_GAP {
        dt
    } else {
        DEFAULT_SCAN_PERIOD
    }
}
