//! Spinning multi-beam LiDARs, ray-cast against a [`FrameScene`].

use nalgebra::Rotation3;
use pvtrack_geometry::{Point, Vec3};
use rayon::prelude::*;

use crate::rng::Rng;
use crate::scene::{FrameScene, Owner};
use crate::shapes::Ray;

/// Azimuth bins of the broad phase (0.5° each).
const SECTORS: usize = 720;

/// Pandar QT64 per-laser elevations, degrees (laser 1 first), from the
/// sensor's calibration file `PandarQT64.csv` in tier4/nebula (Apache-2.0).
const QT64_ELEVATIONS: [f32; 64] = [
    -52.121, -49.785, -47.577, -45.477, -43.465, -41.528, -39.653, -37.831, -36.055, -34.320,
    -32.619, -30.950, -29.308, -27.690, -26.094, -24.517, -22.964, -21.420, -19.889, -18.372,
    -16.865, -15.368, -13.880, -12.399, -10.925, -9.457, -7.994, -6.535, -5.079, -3.626, -2.175,
    -0.725, 0.725, 2.175, 3.626, 5.079, 6.534, 7.993, 9.456, 10.923, 12.397, 13.877, 15.365,
    16.861, 18.368, 19.885, 21.415, 22.959, 24.524, 26.101, 27.697, 29.315, 30.957, 32.627, 34.328,
    36.064, 37.840, 39.662, 41.537, 43.475, 45.487, 47.587, 49.795, 52.133,
];

/// Pandar QT64 per-laser azimuth offsets, degrees, from the same file.
const QT64_AZIMUTHS: [f32; 64] = [
    8.736, 8.314, 7.964, 7.669, 7.417, 7.198, 7.007, 6.838, 6.688, 6.554, 6.434, 6.326, 6.228,
    6.140, 6.059, 5.987, -5.270, -5.216, -5.167, -5.123, -5.083, -5.047, -5.016, -4.988, -4.963,
    -4.942, -4.924, -4.910, -4.898, -4.889, -4.884, -4.881, 5.493, 5.496, 5.502, 5.512, 5.525,
    5.541, 5.561, 5.584, 5.611, 5.642, 5.676, 5.716, 5.759, 5.808, 5.862, 5.921, -5.330, -5.396,
    -5.469, -5.550, -5.640, -5.740, -5.850, -5.974, -6.113, -6.269, -6.447, -6.651, -6.887, -7.163,
    -7.493, -7.892,
];

/// Hesai Pandar64 per-laser elevations, degrees (laser 1 first), from the
/// sensor's angle correction file `Pandar64.csv` in tier4/nebula (Apache-2.0):
/// +14.9° … −24.879°, 0.17° apart between +2° and −6°.
const PANDAR64_ELEVATIONS: [f32; 64] = [
    14.9, 11.05, 8.077, 5.075, 3.058, 2.046, 1.878, 1.706, 1.54, 1.369, 1.202, 1.031, 0.864, 0.693,
    0.526, 0.355, 0.187, 0.018, -0.151, -0.319, -0.49, -0.657, -0.827, -0.995, -1.166, -1.333,
    -1.504, -1.67, -1.842, -2.01, -2.18, -2.347, -2.518, -2.682, -2.855, -3.022, -3.192, -3.357,
    -3.53, -3.694, -3.866, -4.032, -4.203, -4.367, -4.54, -4.702, -4.874, -5.039, -5.211, -5.373,
    -5.547, -5.708, -5.88, -6.043, -7.045, -8.041, -9.042, -10.027, -11.014, -11.988, -12.956,
    -13.912, -18.871, -24.879,
];

/// Pandar64 per-laser azimuth offsets, degrees, from the same file: the
/// lasers between +1.9° and −5.9° fire in six staggered columns.
const PANDAR64_AZIMUTHS: [f32; 64] = [
    -1.042, -1.042, -1.042, -1.042, -1.042, -1.042, 1.042, 3.125, 5.208, -5.208, -3.125, -1.042,
    1.042, 3.125, 5.208, -5.208, -3.125, -1.042, 1.042, 3.125, 5.208, -5.208, -3.125, -1.042,
    1.042, 3.125, 5.208, -5.208, -3.125, -1.042, 1.042, 3.125, 5.208, -5.208, -3.125, -1.042,
    1.042, 3.125, 5.208, -5.208, -3.125, -1.042, 1.042, 3.125, 5.208, -5.208, -3.125, -1.042,
    1.042, 3.125, 5.208, -5.208, -3.125, -1.042, -1.042, -1.042, -1.042, -1.042, -1.042, -1.042,
    -1.042, -1.042, -1.042, -1.042,
];

/// The LiDARs the simulator models, by the names the command line takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LidarKind {
    /// Velodyne HDL-64E (KITTI's), [`LidarModel::hdl64e`].
    Hdl64e,
    /// Hesai Pandar64 (PandaSet's), [`LidarModel::pandar64`].
    Pandar64,
    /// Velodyne VLP-16, [`LidarModel::vlp16`].
    Vlp16,
    /// RoboSense RS-LiDAR-16, [`LidarModel::rs16`].
    Rs16,
    /// Hesai Pandar QT64, [`LidarModel::qt64`].
    Qt64,
}

named_kinds!(LidarKind, "lidar", "LiDAR", [
    Hdl64e => "hdl64e",
    Pandar64 => "pandar64",
    Vlp16 => "vlp16",
    Rs16 => "rs16",
    Qt64 => "qt64",
]);

impl LidarKind {
    /// The model of this kind.
    pub fn model(self) -> LidarModel {
        match self {
            Self::Hdl64e => LidarModel::hdl64e(),
            Self::Pandar64 => LidarModel::pandar64(),
            Self::Vlp16 => LidarModel::vlp16(),
            Self::Rs16 => LidarModel::rs16(),
            Self::Qt64 => LidarModel::qt64(),
        }
    }
}

/// A spinning LiDAR: one column of beams fired every `azimuth_step`.
#[derive(Clone, Debug, PartialEq)]
pub struct LidarModel {
    /// Beam elevations, degrees, in firing order (ring order of the output).
    pub elevations_deg: Vec<f32>,
    /// Per-beam azimuth offsets, degrees (empty: all beams fire at the column's azimuth).
    pub azimuth_offsets_deg: Vec<f32>,
    /// Columns per revolution.
    pub columns: u32,
    /// Returns nearer than this (metres) are dropped (the vehicle's own body).
    pub min_range: f32,
    /// Returns farther than this (metres) are never seen.
    pub max_range: f32,
    /// Standard deviation of the range noise, metres.
    pub range_sigma: f32,
    /// Probability that a return is lost even on a good surface.
    pub dropout: f32,
}

impl LidarModel {
    /// Velodyne HDL-64E as mounted on KITTI's car: 32 upper beams from +2° to
    /// −8.33° (1/3° apart) and 32 lower beams from −8.83° to −24.33° (½°
    /// apart); 2083 columns per turn at 10 Hz (0.173°, close to the 0.18°
    /// spacing measured in KITTI object scan 000000); ±2 cm range accuracy.
    pub fn hdl64e() -> Self {
        let upper = (0..32).map(|i| 2.0 - i as f32 * (10.33 / 31.0));
        let lower = (0..32).map(|i| -8.83 - i as f32 * 0.5);
        Self {
            elevations_deg: upper.chain(lower).collect(),
            azimuth_offsets_deg: Vec::new(),
            columns: 2083,
            min_range: 2.0,
            max_range: 120.0,
            range_sigma: 0.02,
            dropout: 0.02,
        }
    }

    /// Velodyne VLP-16: 16 beams from −15° to +15° (2° apart, in the VLP-16's
    /// interleaved firing order), 0.2° azimuth at 10 Hz, ±3 cm.
    pub fn vlp16() -> Self {
        const ORDER: [f32; 16] = [
            -15.0, 1.0, -13.0, 3.0, -11.0, 5.0, -9.0, 7.0, -7.0, 9.0, -5.0, 11.0, -3.0, 13.0, -1.0,
            15.0,
        ];
        Self {
            elevations_deg: ORDER.to_vec(),
            azimuth_offsets_deg: Vec::new(),
            columns: 1800,
            min_range: 0.4,
            max_range: 100.0,
            range_sigma: 0.03,
            dropout: 0.03,
        }
    }

    /// Hesai Pandar64 (PandaSet's roof LiDAR) with its calibrated per-laser
    /// elevations (+14.9° … −24.9°) and azimuth offsets; 1800 columns per turn
    /// at 10 Hz (0.2°), ±2 cm, 0.3–200 m, from Hesai's data sheet.
    pub fn pandar64() -> Self {
        Self {
            elevations_deg: PANDAR64_ELEVATIONS.to_vec(),
            azimuth_offsets_deg: PANDAR64_AZIMUTHS.to_vec(),
            columns: 1800,
            min_range: 0.3,
            max_range: 200.0,
            range_sigma: 0.02,
            dropout: 0.02,
        }
    }

    /// RoboSense RS-LiDAR-16: 16 beams from −15° to +15° (2° apart) in the
    /// user guide's channel order (−15° … −1°, then +15° … +1°, as the
    /// project's RS-16 decoder reads them), 0.2° azimuth at 10 Hz, ±2 cm, 0.2–150 m.
    pub fn rs16() -> Self {
        let lower = (0..8).map(|ch| -15.0 + 2.0 * ch as f32);
        let upper = (0..8).map(|ch| 15.0 - 2.0 * ch as f32);
        Self {
            elevations_deg: lower.chain(upper).collect(),
            azimuth_offsets_deg: Vec::new(),
            columns: 1800,
            min_range: 0.2,
            max_range: 150.0,
            range_sigma: 0.02,
            dropout: 0.03,
        }
    }

    /// Hesai Pandar QT64 with its real per-laser elevations (−52.1° … +52.1°)
    /// and azimuth offsets, 600 columns per turn at 10 Hz (0.6°), ±3 cm, 0.1–30 m.
    pub fn qt64() -> Self {
        Self {
            elevations_deg: QT64_ELEVATIONS.to_vec(),
            azimuth_offsets_deg: QT64_AZIMUTHS.to_vec(),
            columns: 600,
            min_range: 0.1,
            max_range: 30.0,
            range_sigma: 0.03,
            dropout: 0.03,
        }
    }
}

/// One revolution's returns, in the sensor frame, with who each came from.
#[derive(Clone, Debug, Default)]
pub struct Scan {
    /// The points (x, y, z, reflectance in [0, 1]).
    pub points: Vec<Point>,
    /// `owners[i]` is what `points[i]` hit.
    pub owners: Vec<Owner>,
}

/// Where the sensor is and how it is tilted in the scene's frame.
#[derive(Clone, Copy, Debug)]
pub struct Mount {
    /// Sensor origin in the scene frame.
    pub origin: Vec3,
    /// Sensor axes → scene axes (identity for KITTI; roll/pitch shake for robots).
    pub tilt: Rotation3<f32>,
}

impl Default for Mount {
    fn default() -> Self {
        Self {
            origin: Vec3::zeros(),
            tilt: Rotation3::identity(),
        }
    }
}

/// Per-sector lists of groups whose bounding sphere may meet a ray in that sector.
fn sector_lists(scene: &FrameScene, origin: Vec3) -> Vec<Vec<u32>> {
    let mut lists = vec![Vec::new(); SECTORS];
    let width = core::f32::consts::TAU / SECTORS as f32;
    for (i, g) in scene.groups.iter().enumerate() {
        let c = g.center - origin;
        let dxy = (c.x * c.x + c.y * c.y).sqrt();
        if dxy <= g.radius + 1e-3 {
            lists.iter_mut().for_each(|l| l.push(i as u32));
            continue;
        }
        let az = c.y.atan2(c.x);
        let half = (g.radius / dxy).asin();
        let first = ((az - half) / width).floor() as i64;
        let last = ((az + half) / width).floor() as i64;
        for s in first..=last {
            lists[s.rem_euclid(SECTORS as i64) as usize].push(i as u32);
        }
    }
    lists
}

fn sector_of(dir: Vec3) -> usize {
    let az = dir.y.atan2(dir.x);
    let s = (az / (core::f32::consts::TAU / SECTORS as f32)).floor() as i64;
    s.rem_euclid(SECTORS as i64) as usize
}

/// Casts one revolution of `model` from `mount` into `scene`.
///
/// `keys` fix the noise (seed, frame, …): the same keys give the same scan.
/// Points come column by column, beams in `model`'s order within a column.
pub fn scan(model: &LidarModel, scene: &FrameScene, mount: &Mount, keys: &[u64]) -> Scan {
    let lists = sector_lists(scene, mount.origin);
    let base = crate::rng::hash(keys);
    let beams: Vec<(f32, f32, f32)> = model
        .elevations_deg
        .iter()
        .enumerate()
        .map(|(i, e)| {
            let (s, c) = e.to_radians().sin_cos();
            let offset = model.azimuth_offsets_deg.get(i).copied().unwrap_or(0.0);
            (s, c, offset.to_radians())
        })
        .collect();
    let columns: Vec<Vec<(Point, Owner)>> = (0..model.columns)
        .into_par_iter()
        .map(|col| {
            let column_az = col as f32 * core::f32::consts::TAU / model.columns as f32;
            let mut out = Vec::with_capacity(beams.len());
            for (ring, &(sel, cel, offset)) in beams.iter().enumerate() {
                let (saz, caz) = (column_az + offset).sin_cos();
                let local = Vec3::new(cel * caz, cel * saz, sel);
                let ray = Ray {
                    origin: mount.origin,
                    dir: mount.tilt * local,
                };
                let Some(hit) = scene.cast(&ray, &lists[sector_of(ray.dir)], model.max_range)
                else {
                    continue;
                };
                let mut rng = Rng::new(&[base, col as u64, ring as u64]);
                let cos_in = (-hit.normal.dot(&ray.dir)).clamp(0.0, 1.0);
                // Dark, grazing or far surfaces lose more returns.
                let weak =
                    (1.0 - hit.material.reflectance).powi(3) * 0.25 * (hit.t / model.max_range)
                        + 0.25 * (1.0 - cos_in).powi(8);
                if rng.chance(model.dropout + weak) {
                    continue;
                }
                let range = hit.t + model.range_sigma * rng.normal();
                if range < model.min_range {
                    continue;
                }
                let reflect =
                    hit.material.reflectance * (0.45 + 0.55 * cos_in) * (1.0 + 0.1 * rng.normal());
                // KITTI stores reflectance in steps of 0.01.
                let intensity = (reflect.clamp(0.0, 1.0) * 100.0).round() / 100.0;
                let p = local * range;
                out.push((Point::new(p.x, p.y, p.z, intensity), hit.owner));
            }
            out
        })
        .collect();
    let mut result = Scan::default();
    for (p, o) in columns.into_iter().flatten() {
        result.points.push(p);
        result.owners.push(o);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Ground;
    use crate::shapes::{Material, Pose2};

    fn flat_scene() -> FrameScene {
        let ground = Ground {
            z0: -1.73,
            gx: 0.0,
            gy: 0.0,
            sensor_to_world: Pose2::default(),
            roughness: 0.02,
            seed: 3,
            material: Material::rgb(80, 80, 80, 0.25),
        };
        FrameScene::new(ground, Vec3::z())
    }

    #[test]
    fn hdl64e_beams_span_kittis_field_of_view() {
        let m = LidarModel::hdl64e();
        assert_eq!(m.elevations_deg.len(), 64);
        let max = m.elevations_deg.iter().cloned().fold(f32::MIN, f32::max);
        let min = m.elevations_deg.iter().cloned().fold(f32::MAX, f32::min);
        assert!((max - 2.0).abs() < 1e-3 && (min + 24.33).abs() < 1e-2);
        assert_eq!(LidarModel::vlp16().elevations_deg.len(), 16);
        let qt = LidarModel::qt64();
        assert_eq!(
            (qt.elevations_deg.len(), qt.azimuth_offsets_deg.len()),
            (64, 64)
        );
        let top = qt.elevations_deg.iter().cloned().fold(f32::MIN, f32::max);
        assert!((qt.elevations_deg[0] + 52.121).abs() < 1e-3 && top > 52.0);
    }

    #[test]
    fn ground_returns_lie_on_the_ground_and_repeat_exactly() {
        let scene = flat_scene();
        let m = LidarModel::hdl64e();
        let a = scan(&m, &scene, &Mount::default(), &[1, 2]);
        // Only the downward beams can hit a ground 1.73 m below.
        assert!(a.points.len() > 40_000, "{}", a.points.len());
        for p in &a.points {
            assert!((p.z + 1.73).abs() < 0.2, "{p:?}");
            assert!((0.0..=1.0).contains(&p.intensity));
        }
        let b = scan(&m, &scene, &Mount::default(), &[1, 2]);
        assert_eq!(a.points, b.points);
        let c = scan(&m, &scene, &Mount::default(), &[1, 3]);
        assert_ne!(a.points, c.points);
    }
}
