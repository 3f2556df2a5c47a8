use nalgebra::{Matrix3, Matrix3x4, Vector4};

use crate::{Box3, GeometryError, Isometry, Vec3};

/// A LiDAR + pinhole camera calibration in KITTI's terms.
///
/// `P2` projects rectified camera coordinates to pixels, `R0_rect` (`R_rect`
/// in tracking files) rectifies the camera frame, and `Tr_velo_to_cam`
/// (`Tr_velo_cam`) maps LiDAR coordinates to the (unrectified) camera frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Calib {
    /// 3×4 projection matrix of the left colour camera.
    pub p2: Matrix3x4<f32>,
    /// 3×3 rectifying rotation.
    pub r0_rect: Matrix3<f32>,
    /// 3×4 rigid transform LiDAR → camera.
    pub tr_velo_to_cam: Matrix3x4<f32>,
}

/// Where a LiDAR point lands in the image.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Projection {
    /// In front of the camera, at pixel (u, v), `depth` metres along the optical axis.
    /// The pixel may still be outside the image bounds.
    InFront {
        /// Column, pixels.
        u: f32,
        /// Row, pixels.
        v: f32,
        /// Distance along the optical axis, metres (> 0).
        depth: f32,
    },
    /// On or behind the camera's image plane: no pixel.
    BehindCamera,
}

/// A 2D pixel rectangle (left, top, right, bottom), as KITTI's `bbox` columns.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Rect {
    /// Left edge, pixels.
    pub left: f32,
    /// Top edge, pixels.
    pub top: f32,
    /// Right edge, pixels.
    pub right: f32,
    /// Bottom edge, pixels.
    pub bottom: f32,
}

/// Points closer to the image plane than this (metres) count as behind it.
const MIN_DEPTH: f32 = 1e-3;

impl Calib {
    /// KITTI's left colour camera (1242 × 375) as calibrated for object frame 000000
    /// (`calib/000000.txt` of the object benchmark, rounded to f32): the camera of simulated
    /// scenes that use KITTI's, and a real calibration for tests.
    pub fn kitti_object_000000() -> Self {
        Self::from_rows(
            &[
                707.0493,
                0.0,
                604.0814,
                45.75831,
                0.0,
                707.0493,
                180.5066,
                -0.3454157,
                0.0,
                0.0,
                1.0,
                0.004981016,
            ],
            &[
                0.9999128,
                0.01009263,
                -0.008511932,
                -0.01012729,
                0.9999406,
                -0.004037671,
                0.008470675,
                0.004123522,
                0.9999556,
            ],
            &[
                0.006927964,
                -0.9999722,
                -0.002757829,
                -0.02457729,
                -0.001162982,
                0.002749836,
                -0.9999955,
                -0.06127237,
                0.9999753,
                0.006931141,
                -0.001143899,
                -0.3321029,
            ],
        )
    }

    /// The calibration from its three matrices row-major, in the order and units a KITTI
    /// calibration file writes them: `P2` (pixels), `R0_rect`, `Tr_velo_to_cam` (rotation,
    /// then translation in metres).
    pub fn from_rows(p2: &[f32; 12], r0_rect: &[f32; 9], tr_velo_to_cam: &[f32; 12]) -> Self {
        Self {
            p2: Matrix3x4::from_row_slice(p2),
            r0_rect: Matrix3::from_row_slice(r0_rect),
            tr_velo_to_cam: Matrix3x4::from_row_slice(tr_velo_to_cam),
        }
    }

    /// LiDAR → camera as a rigid transform (the rotation part of `Tr_velo_to_cam`
    /// orthonormalised; KITTI's is orthonormal to about 1e-6).
    pub fn velo_to_cam(&self) -> Isometry {
        let r: Matrix3<f32> = self.tr_velo_to_cam.fixed_view::<3, 3>(0, 0).into_owned();
        let t = Vec3::new(
            self.tr_velo_to_cam[(0, 3)],
            self.tr_velo_to_cam[(1, 3)],
            self.tr_velo_to_cam[(2, 3)],
        );
        let rot = nalgebra::Rotation3::from_matrix_unchecked(r);
        Isometry::from_parts(
            t.into(),
            nalgebra::UnitQuaternion::from_rotation_matrix(&rot),
        )
    }

    /// Camera → LiDAR: the inverse of [`Calib::velo_to_cam`].
    pub fn cam_to_velo(&self) -> Isometry {
        self.velo_to_cam().inverse()
    }

    /// Projects a LiDAR-frame point through `Tr_velo_to_cam`, `R0_rect` and `P2`.
    pub fn project(&self, p: Vec3) -> Projection {
        let cam = self.tr_velo_to_cam * Vector4::new(p.x, p.y, p.z, 1.0);
        let rect = self.r0_rect * cam;
        let uvw = self.p2 * Vector4::new(rect.x, rect.y, rect.z, 1.0);
        // Written so a NaN depth also counts as behind.
        let in_front = uvw.z > MIN_DEPTH;
        if !in_front || !uvw.x.is_finite() || !uvw.y.is_finite() {
            return Projection::BehindCamera;
        }
        Projection::InFront {
            u: uvw.x / uvw.z,
            v: uvw.y / uvw.z,
            depth: uvw.z,
        }
    }

    /// The pixel rectangle around the projections of a box's 8 corners.
    ///
    /// Answers [`GeometryError::BehindCamera`] when any corner is behind the
    /// camera (KITTI's 2D boxes are only defined for boxes in front of it).
    pub fn project_box(&self, b: &Box3) -> Result<Rect, GeometryError> {
        let mut r = Rect {
            left: f32::MAX,
            top: f32::MAX,
            right: f32::MIN,
            bottom: f32::MIN,
        };
        for c in b.corners() {
            match self.project(Vec3::new(c[0], c[1], c[2])) {
                Projection::InFront { u, v, .. } => {
                    r.left = r.left.min(u);
                    r.right = r.right.max(u);
                    r.top = r.top.min(v);
                    r.bottom = r.bottom.max(v);
                }
                Projection::BehindCamera => return Err(GeometryError::BehindCamera),
            }
        }
        Ok(r)
    }
}
