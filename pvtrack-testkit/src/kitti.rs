//! KITTI calibration fixtures, as the numbers a calibration file holds (row-major), so that
//! this crate needs no geometry type: build a `pvtrack_geometry::Calib` with
//! `Calib::from_rows(&c.p2, &c.r0_rect, &c.tr_velo_to_cam)`.

/// The three matrices of a KITTI calibration file, row-major.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CalibRows {
    /// `P2`: the left colour camera's 3×4 projection, pixels.
    pub p2: [f32; 12],
    /// `R0_rect`: the 3×3 rectifying rotation.
    pub r0_rect: [f32; 9],
    /// `Tr_velo_to_cam`: LiDAR → camera, 3×4 (rotation, then translation in metres).
    pub tr_velo_to_cam: [f32; 12],
}

/// KITTI object frame 000000's calibration (`data/kitti/object/training/calib/000000.txt`,
/// rounded to f32).
pub const OBJECT_000000: CalibRows = CalibRows {
    p2: [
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
    r0_rect: [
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
    tr_velo_to_cam: [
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
};
