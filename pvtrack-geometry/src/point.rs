use crate::{Isometry, Vec3};

/// One LiDAR return: position in metres and the sensor's intensity.
///
/// `repr(C)` with four `f32` so a KITTI `.bin` record (x, y, z, reflectance)
/// maps onto it field for field.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[repr(C)]
pub struct Point {
    /// x, metres.
    pub x: f32,
    /// y, metres.
    pub y: f32,
    /// z, metres.
    pub z: f32,
    /// Return intensity (KITTI: reflectance in [0, 1]).
    pub intensity: f32,
}

impl Point {
    /// A point at (x, y, z) with the given intensity.
    pub const fn new(x: f32, y: f32, z: f32, intensity: f32) -> Self {
        Self { x, y, z, intensity }
    }

    /// The position as a vector.
    pub fn position(&self) -> Vec3 {
        Vec3::new(self.x, self.y, self.z)
    }

    /// True when x, y and z are all finite (neither NaN nor infinite).
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite()
    }

    /// This point moved by `t`; intensity is kept.
    pub fn transformed(&self, t: &Isometry) -> Self {
        let p = t.transform_point(&nalgebra::Point3::new(self.x, self.y, self.z));
        Self::new(p.x, p.y, p.z, self.intensity)
    }

    /// Squared Euclidean distance to `other` (positions only).
    pub fn distance_squared(&self, other: &Point) -> f32 {
        let (dx, dy, dz) = (self.x - other.x, self.y - other.y, self.z - other.z);
        dx * dx + dy * dy + dz * dz
    }
}
