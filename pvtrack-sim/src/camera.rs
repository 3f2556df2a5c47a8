//! A pinhole colour camera, ray-cast against a [`FrameScene`] with simple
//! sun + sky shading.

use image::{Rgb, RgbImage};
use nalgebra::{Matrix3, Matrix3x4, Rotation3};
use pvtrack_geometry::{Calib, Vec3};
use rayon::prelude::*;

use crate::rng::Rng;
use crate::scene::{FrameScene, Owner};
use crate::shapes::Ray;

/// Tile edge of the broad phase, pixels.
const TILE: u32 = 16;

/// A pinhole camera in the scene's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PinholeCamera {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Centre of projection in the scene frame.
    pub origin: Vec3,
    /// Maps (u, v, 1) to a (not unit) scene-frame ray direction.
    pub pixel_to_dir: Matrix3<f32>,
    /// Maps a scene-frame offset from `origin` to homogeneous pixels (u·w, v·w, w).
    pub dir_to_pixel: Matrix3<f32>,
}

/// Errors building a camera.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum CameraError {
    /// A calibration matrix could not be inverted.
    Singular,
}

impl core::fmt::Display for CameraError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("camera calibration matrix is not invertible")
    }
}

impl std::error::Error for CameraError {}

impl PinholeCamera {
    /// KITTI's left colour camera in the LiDAR frame, exactly inverting
    /// [`Calib::project`] (`Tr_velo_to_cam`, then `R0_rect`, then `P2`).
    pub fn from_kitti(calib: &Calib, width: u32, height: u32) -> Result<Self, CameraError> {
        let m: Matrix3<f32> = calib.p2.fixed_view::<3, 3>(0, 0).into_owned();
        let p4 = calib.p2.column(3).into_owned();
        let a: Matrix3<f32> = calib.tr_velo_to_cam.fixed_view::<3, 3>(0, 0).into_owned();
        let b = calib.tr_velo_to_cam.column(3).into_owned();
        let (m_inv, r_inv, a_inv) = (
            m.try_inverse().ok_or(CameraError::Singular)?,
            calib.r0_rect.try_inverse().ok_or(CameraError::Singular)?,
            a.try_inverse().ok_or(CameraError::Singular)?,
        );
        let centre_rect = -(m_inv * p4);
        let origin = a_inv * (r_inv * centre_rect - b);
        let pixel_to_dir = a_inv * r_inv * m_inv;
        let dir_to_pixel = m * calib.r0_rect * a;
        Ok(Self {
            width,
            height,
            origin,
            pixel_to_dir,
            dir_to_pixel,
        })
    }

    /// A camera at `origin` looking along the scene's +x (image right = −y,
    /// image down = −z), turned by `axes` (camera-forward/left/up → scene), with
    /// focal length `f` pixels and principal point (cx, cy).
    pub fn looking(
        origin: Vec3,
        axes: Matrix3<f32>,
        f: f32,
        cx: f32,
        cy: f32,
        width: u32,
        height: u32,
    ) -> Self {
        // Optical frame (right, down, forward) from the scene's forward/left/up.
        let optical_to_scene = axes * Matrix3::new(0.0, 0.0, 1.0, -1.0, 0.0, 0.0, 0.0, -1.0, 0.0);
        let k = Matrix3::new(f, 0.0, cx, 0.0, f, cy, 0.0, 0.0, 1.0);
        let k_inv = Matrix3::new(1.0 / f, 0.0, -cx / f, 0.0, 1.0 / f, -cy / f, 0.0, 0.0, 1.0);
        Self {
            width,
            height,
            origin,
            pixel_to_dir: optical_to_scene * k_inv,
            dir_to_pixel: k * optical_to_scene.transpose(),
        }
    }

    /// The camera carried by a sensor that tilts by `tilt` (sensor axes →
    /// scene axes): a camera given in the sensor frame, placed in the scene.
    pub fn tilted(&self, tilt: &Rotation3<f32>) -> Self {
        let r = *tilt.matrix();
        Self {
            origin: r * self.origin,
            pixel_to_dir: r * self.pixel_to_dir,
            dir_to_pixel: self.dir_to_pixel * r.transpose(),
            ..*self
        }
    }

    /// Pixel (u, v) of a scene point, or `None` when it is behind the camera.
    pub fn project(&self, p: Vec3) -> Option<(f32, f32)> {
        let h = self.dir_to_pixel * (p - self.origin);
        (h.z > 1e-3).then(|| (h.x / h.z, h.y / h.z))
    }

    /// The ray through the centre of pixel (x, y).
    pub fn ray(&self, x: u32, y: u32) -> Ray {
        let d = self.pixel_to_dir * Vec3::new(x as f32 + 0.5, y as f32 + 0.5, 1.0);
        Ray {
            origin: self.origin,
            dir: d.normalize(),
        }
    }
}

/// How the camera exposes and degrades the image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Exposure {
    /// Brightness multiplier (1 = daylight).
    pub gain: f32,
    /// Sensor noise, standard deviation in 0–255 units.
    pub noise: f32,
    /// Sky brightness multiplier.
    pub sky: f32,
}

impl Exposure {
    /// A clear day.
    pub const DAY: Exposure = Exposure {
        gain: 1.0,
        noise: 1.5,
        sky: 1.0,
    };
}

/// Per-tile lists of groups whose bounding sphere may show in the tile.
fn tile_lists(cam: &PinholeCamera, scene: &FrameScene) -> (u32, Vec<Vec<u32>>) {
    let tiles_x = cam.width.div_ceil(TILE);
    let tiles_y = cam.height.div_ceil(TILE);
    let mut lists = vec![Vec::new(); (tiles_x * tiles_y) as usize];
    for (i, g) in scene.groups.iter().enumerate() {
        let r = g.radius;
        let mut rect = Some((f32::MAX, f32::MAX, f32::MIN, f32::MIN));
        // The sphere's bounding cube projects inside the hull of its corners.
        for k in 0..8 {
            let corner = g.center
                + Vec3::new(
                    if k & 1 == 0 { -r } else { r },
                    if k & 2 == 0 { -r } else { r },
                    if k & 4 == 0 { -r } else { r },
                );
            match (cam.project(corner), rect.as_mut()) {
                (Some((u, v)), Some(rc)) => {
                    *rc = (rc.0.min(u), rc.1.min(v), rc.2.max(u), rc.3.max(v));
                }
                _ => rect = None,
            }
        }
        let (x0, y0, x1, y1) = match rect {
            Some((l, t, rr, b)) => {
                if rr < 0.0 || b < 0.0 || l >= cam.width as f32 || t >= cam.height as f32 {
                    continue;
                }
                let clamp_x = |u: f32| (u.max(0.0) as u32 / TILE).min(tiles_x - 1);
                let clamp_y = |v: f32| (v.max(0.0) as u32 / TILE).min(tiles_y - 1);
                (clamp_x(l), clamp_y(t), clamp_x(rr), clamp_y(b))
            }
            None => {
                // Straddles the camera plane: skip only when wholly behind.
                let depth = (cam.dir_to_pixel * (g.center - cam.origin)).z
                    / (cam.dir_to_pixel.row(2).norm()).max(1e-9);
                if depth < -r {
                    continue;
                }
                (0, 0, tiles_x - 1, tiles_y - 1)
            }
        };
        for ty in y0..=y1 {
            for tx in x0..=x1 {
                lists[(ty * tiles_x + tx) as usize].push(i as u32);
            }
        }
    }
    (tiles_x, lists)
}

/// What one rendered pixel shows.
fn shade(
    scene: &FrameScene,
    ray: &Ray,
    candidates: &[u32],
    exposure: &Exposure,
) -> ([f32; 3], Option<Owner>) {
    const FAR: f32 = 250.0;
    let sky = |d: Vec3| {
        let up = d.z.clamp(0.0, 1.0);
        let horizon = [0.80, 0.85, 0.90];
        let zenith = [0.45, 0.62, 0.88];
        let mut c = [0.0; 3];
        for i in 0..3 {
            c[i] = (horizon[i] + (zenith[i] - horizon[i]) * up.sqrt()) * exposure.sky;
        }
        c
    };
    let Some(hit) = scene.cast(ray, candidates, FAR) else {
        return (sky(ray.dir), None);
    };
    let p = ray.origin + ray.dir * hit.t;
    let mut normal = hit.normal;
    if normal.dot(&ray.dir) > 0.0 {
        normal = -normal;
    }
    let light = 0.38 + 0.62 * normal.dot(&scene.sun).max(0.0) + 0.08 * normal.z.max(0.0);
    let texture = if hit.owner == Owner::Ground {
        scene.ground.texture(p)
    } else {
        1.0
    };
    // Aerial perspective: far surfaces fade to the horizon's haze.
    let haze = 1.0 - (-hit.t / 180.0).exp();
    let horizon = sky(Vec3::new(1.0, 0.0, 0.0));
    let mut c = [0.0; 3];
    for i in 0..3 {
        let lit = hit.material.albedo[i] * light * texture * exposure.gain;
        c[i] = lit * (1.0 - haze) + horizon[i] * haze;
    }
    (c, Some(hit.owner))
}

/// Renders `scene` through `cam`; `keys` fix the sensor noise.
pub fn render(
    cam: &PinholeCamera,
    scene: &FrameScene,
    exposure: &Exposure,
    keys: &[u64],
) -> RgbImage {
    let (tiles_x, lists) = tile_lists(cam, scene);
    // Centimetre roughness is invisible at camera resolution: cast onto the plane.
    let mut smooth = scene.clone();
    smooth.ground.roughness = 0.0;
    let scene = &smooth;
    let base = crate::rng::hash(keys);
    let rows: Vec<Vec<u8>> = (0..cam.height)
        .into_par_iter()
        .map(|y| {
            let mut rng = Rng::new(&[base, y as u64]);
            let mut row = Vec::with_capacity(cam.width as usize * 3);
            for x in 0..cam.width {
                let tile = &lists[((y / TILE) * tiles_x + x / TILE) as usize];
                let (c, _) = shade(scene, &cam.ray(x, y), tile, exposure);
                // Uniform noise of standard deviation `noise`, 16 random bits per channel.
                let bits = rng.next_u64();
                for (i, v) in c.into_iter().enumerate() {
                    let u = ((bits >> (16 * i)) & 0xFFFF) as f32 / 65535.0 - 0.5;
                    let noisy = v * 255.0 + exposure.noise * 3.464 * u;
                    row.push(noisy.round().clamp(0.0, 255.0) as u8);
                }
            }
            row
        })
        .collect();
    let mut img = RgbImage::new(cam.width, cam.height);
    for (y, row) in rows.iter().enumerate() {
        for x in 0..cam.width as usize {
            let px = [row[3 * x], row[3 * x + 1], row[3 * x + 2]];
            img.put_pixel(x as u32, y as u32, Rgb(px));
        }
    }
    img
}

/// What each pixel shows (`None` = sky): for tests and masks.
pub fn owner_mask(cam: &PinholeCamera, scene: &FrameScene) -> Vec<Option<Owner>> {
    let (tiles_x, lists) = tile_lists(cam, scene);
    (0..cam.height)
        .into_par_iter()
        .flat_map_iter(|y| {
            let lists = &lists;
            (0..cam.width).map(move |x| {
                let tile = &lists[((y / TILE) * tiles_x + x / TILE) as usize];
                scene.cast(&cam.ray(x, y), tile, 250.0).map(|h| h.owner)
            })
        })
        .collect()
}

/// The cameras generated scenes can carry, by the names the command line takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum CameraKind {
    /// KITTI's left colour camera, [`Calib::kitti_object_000000`], 1242 × 375.
    Kitti,
    /// PandaSet's front camera, [`pandaset_calib`], 960 × 540.
    Pandaset,
    /// The robot's RealSense-like camera, [`crate::robot::camera_calib`], 640 × 480.
    Robot,
}

named_kinds!(CameraKind, "camera", "camera", [
    Kitti => "kitti",
    Pandaset => "pandaset",
    Robot => "robot",
]);

impl CameraKind {
    /// The calibration (LiDAR frame → image) and the image size.
    pub fn calib_and_size(self) -> (Calib, (u32, u32)) {
        match self {
            Self::Kitti => (Calib::kitti_object_000000(), crate::resim::KITTI_IMAGE_SIZE),
            Self::Pandaset => (pandaset_calib(), PANDASET_IMAGE_SIZE),
            Self::Robot => (crate::robot::camera_calib(), crate::robot::CAMERA_SIZE),
        }
    }
}

/// PandaSet's front camera image size after the folder's halving.
pub const PANDASET_IMAGE_SIZE: (u32, u32) = (960, 540);

/// PandaSet's front camera as its folder's `calib/0001.txt` gives it
/// (`../shared/data/pandaset`: the camera's real 3 × 4 projection of the
/// axis-changed LiDAR frame, 960 × 540 after halving): about 0.6 m ahead of
/// and 0.1 m above the Pandar64.
pub fn pandaset_calib() -> Calib {
    Calib {
        p2: Matrix3x4::new(
            9.826565e+02,
            -2.009462e+01,
            4.893312e+02,
            -2.948556e+02,
            1.742669e+01,
            9.840405e+02,
            2.449249e+02,
            -3.710918e+01,
            -4.466324e-03,
            -3.245873e-03,
            9.999846e-01,
            -5.957434e-01,
        ),
        r0_rect: Matrix3::identity(),
        // x_cam = −y, y_cam = −z, z_cam = x.
        tr_velo_to_cam: Matrix3x4::new(
            0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0,
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pvtrack_geometry::Projection;

    #[test]
    fn kitti_camera_rays_invert_the_calibration() {
        let calib = Calib::kitti_object_000000();
        let cam = PinholeCamera::from_kitti(&calib, 1242, 375).unwrap();
        for (x, y) in [(0, 0), (620, 180), (1241, 374), (100, 300)] {
            let ray = cam.ray(x, y);
            for t in [3.0, 20.0] {
                let p = ray.origin + ray.dir * t;
                let Projection::InFront { u, v, .. } = calib.project(p) else {
                    panic!("behind")
                };
                assert!(
                    (u - (x as f32 + 0.5)).abs() < 0.02 && (v - (y as f32 + 0.5)).abs() < 0.02,
                    "{u} {v}"
                );
                let (u2, v2) = cam.project(p).unwrap();
                assert!((u2 - u).abs() < 0.02 && (v2 - v).abs() < 0.02);
            }
        }
    }

    #[test]
    fn looking_camera_sees_forward_with_right_and_down() {
        let cam = PinholeCamera::looking(
            Vec3::zeros(),
            Matrix3::identity(),
            400.0,
            320.0,
            240.0,
            640,
            480,
        );
        let (u, v) = cam.project(Vec3::new(5.0, 0.0, 0.0)).unwrap();
        assert!((u - 320.0).abs() < 1e-3 && (v - 240.0).abs() < 1e-3);
        let (u, v) = cam.project(Vec3::new(5.0, -1.0, -1.0)).unwrap();
        assert!(u > 320.0 && v > 240.0);
        assert!(cam.project(Vec3::new(-5.0, 0.0, 0.0)).is_none());
    }
}
