use crate::{GeometryError, Isometry, Point, Vec3};

/// An oriented 3D box: centre (the box's middle, not its bottom), size, and
/// yaw about +z.
///
/// In the box's own (canonical) frame the box spans `[-l/2, l/2]` along x,
/// `[-w/2, w/2]` along y and `[-h/2, h/2]` along z.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Box3 {
    /// Centre of the box, metres.
    pub center: [f32; 3],
    /// Width (across the heading, box-frame y), metres.
    pub w: f32,
    /// Length (along the heading, box-frame x), metres.
    pub l: f32,
    /// Height (box-frame z), metres.
    pub h: f32,
    /// Heading, radians, about +z.
    pub yaw: f32,
}

impl Box3 {
    /// A box centred at `center` with width `w`, length `l`, height `h`, heading `yaw`.
    pub const fn new(center: [f32; 3], w: f32, l: f32, h: f32, yaw: f32) -> Self {
        Self {
            center,
            w,
            l,
            h,
            yaw,
        }
    }

    /// Centre as a vector.
    pub fn center_vec(&self) -> Vec3 {
        Vec3::new(self.center[0], self.center[1], self.center[2])
    }

    /// Checks that every field is finite and every dimension positive.
    pub fn validate(&self) -> Result<(), GeometryError> {
        let finite = self.center.iter().all(|c| c.is_finite())
            && self.w.is_finite()
            && self.l.is_finite()
            && self.h.is_finite()
            && self.yaw.is_finite();
        if finite && self.w > 0.0 && self.l > 0.0 && self.h > 0.0 {
            Ok(())
        } else {
            Err(GeometryError::InvalidBox)
        }
    }

    /// The pose of the box: maps box-frame coordinates to the frame the box lives in.
    pub fn pose(&self) -> Isometry {
        Isometry::new(self.center_vec(), Vec3::z() * self.yaw)
    }

    /// Volume, cubic metres.
    pub fn volume(&self) -> f32 {
        self.w * self.l * self.h
    }

    /// The box scaled by `scale` on every dimension, then pushed out by
    /// `offset` metres on every face: each dimension becomes
    /// `size * scale + 2 * offset`.
    ///
    /// This is Open3DSOT's crop region (`crop_pc_axis_aligned`: corners of
    /// the scaled box, then `max + offset` / `min - offset`), so the search
    /// region 1.25× + 2 m reaches 2 m past every face of the scaled box.
    pub fn enlarged(&self, scale: f32, offset: f32) -> Self {
        Self {
            w: self.w * scale + 2.0 * offset,
            l: self.l * scale + 2.0 * offset,
            h: self.h * scale + 2.0 * offset,
            ..*self
        }
    }

    /// The box moved by the rigid motion `t` (its centre moved, its yaw turned
    /// by `t`'s rotation about +z; tilt out of the ground plane is dropped).
    pub fn transformed(&self, t: &Isometry) -> Self {
        let c = t.transform_point(&nalgebra::Point3::new(
            self.center[0],
            self.center[1],
            self.center[2],
        ));
        let heading = t.rotation * Vec3::x();
        let yaw = libm::atan2f(heading.y, heading.x) + self.yaw;
        Self {
            center: [c.x, c.y, c.z],
            yaw: wrap_angle(yaw),
            ..*self
        }
    }

    /// This box expressed in the canonical frame of `reference`.
    pub fn in_frame_of(&self, reference: &Box3) -> Self {
        self.transformed(&reference.pose().inverse())
    }

    /// A point expressed in this box's canonical frame.
    pub fn to_local(&self, p: &Point) -> Point {
        p.transformed(&self.pose().inverse())
    }

    /// A point given in this box's canonical frame, moved back out.
    pub fn from_local(&self, p: &Point) -> Point {
        p.transformed(&self.pose())
    }

    /// True when `p` lies inside this box scaled by `scale` and pushed out
    /// by `offset` (see [`Box3::enlarged`]); faces count as inside.
    /// Non-finite points are never inside.
    pub fn contains(&self, p: &Point, scale: f32, offset: f32) -> bool {
        let frame = Canonical::new(self, scale, offset);
        frame.holds(frame.local(p))
    }

    /// The eight corners. Order: the four bottom corners counter-clockwise
    /// seen from above, starting at (+l/2, +w/2), then the four top corners
    /// in the same order.
    pub fn corners(&self) -> [[f32; 3]; 8] {
        let (s, c) = (libm::sinf(self.yaw), libm::cosf(self.yaw));
        let (hl, hw, hh) = (self.l * 0.5, self.w * 0.5, self.h * 0.5);
        let xy = [(hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw)];
        let mut out = [[0.0; 3]; 8];
        for (i, (lx, ly)) in xy.iter().enumerate() {
            let x = self.center[0] + c * lx - s * ly;
            let y = self.center[1] + s * lx + c * ly;
            out[i] = [x, y, self.center[2] - hh];
            out[i + 4] = [x, y, self.center[2] + hh];
        }
        out
    }

    /// The four ground-plane (x, y) corners, counter-clockwise.
    pub fn footprint(&self) -> [[f32; 2]; 4] {
        let c = self.corners();
        [
            [c[0][0], c[0][1]],
            [c[1][0], c[1][1]],
            [c[2][0], c[2][1]],
            [c[3][0], c[3][1]],
        ]
    }
}

/// An angle wrapped into (-π, π]. Non-finite input gives NaN.
pub fn wrap_angle(a: f32) -> f32 {
    use core::f32::consts::PI;
    // π - a lands in [0, 2π) after the fmod, so the result lands in (-π, π].
    let mut m = libm::fmodf(PI - a, 2.0 * PI);
    if m < 0.0 {
        m += 2.0 * PI;
    }
    let r = PI - m;
    // `m += 2π` can round up to exactly 2π for a tiny negative `m`.
    if r <= -PI {
        PI
    } else {
        r
    }
}

/// A box's world → canonical map with its sine and cosine computed once, and
/// the half extents of the (possibly enlarged) box: the inner loop of every
/// crop, shared with [`Box3::contains`] so both agree to the bit.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Canonical {
    center: [f32; 3],
    sin: f32,
    cos: f32,
    half: [f32; 3],
}

impl Canonical {
    /// The frame of `b`, with bounds of `b.enlarged(scale, offset)`.
    pub(crate) fn new(b: &Box3, scale: f32, offset: f32) -> Self {
        let half = |d: f32| 0.5 * d * scale + offset;
        Self {
            center: b.center,
            sin: libm::sinf(b.yaw),
            cos: libm::cosf(b.yaw),
            half: [half(b.l), half(b.w), half(b.h)],
        }
    }

    /// `p` in the box's canonical frame (x along the heading).
    pub(crate) fn local(&self, p: &Point) -> Point {
        let (dx, dy, dz) = (
            p.x - self.center[0],
            p.y - self.center[1],
            p.z - self.center[2],
        );
        // Rotate by -yaw.
        Point::new(
            self.cos * dx + self.sin * dy,
            -self.sin * dx + self.cos * dy,
            dz,
            p.intensity,
        )
    }

    /// True when a canonical-frame point lies within the bounds (faces included).
    pub(crate) fn holds(&self, local: Point) -> bool {
        libm::fabsf(local.x) <= self.half[0]
            && libm::fabsf(local.y) <= self.half[1]
            && libm::fabsf(local.z) <= self.half[2]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f32::consts::FRAC_PI_2;

    #[test]
    fn enlarged_scales_then_adds_offset_on_each_face() {
        let b = Box3::new([1.0, 2.0, 3.0], 0.4, 0.8, 1.6, 0.3);
        let e = b.enlarged(1.25, 2.0);
        assert_eq!((e.w, e.l, e.h), (4.5, 5.0, 6.0));
        assert_eq!((e.center, e.yaw), (b.center, b.yaw));
    }

    #[test]
    fn contains_follows_the_heading() {
        // Heading +y: the 2 m length runs along world y.
        let b = Box3::new([0.0; 3], 0.5, 2.0, 1.0, FRAC_PI_2);
        assert!(b.contains(&Point::new(0.0, 0.99, 0.0, 0.0), 1.0, 0.0));
        assert!(!b.contains(&Point::new(0.99, 0.0, 0.0, 0.0), 1.0, 0.0));
        assert!(b.contains(&Point::new(0.24, 0.0, 0.49, 0.0), 1.0, 0.0));
        assert!(!b.contains(&Point::new(0.0, 0.0, 0.51, 0.0), 1.0, 0.0));
        // Pushed out by 0.5 m per face, the half width grows to 0.75.
        assert!(b.contains(&Point::new(0.7, 0.0, 0.0, 0.0), 1.0, 0.5));
        assert!(!b.contains(&Point::new(f32::NAN, 0.0, 0.0, 0.0), 1.0, 0.0));
    }

    #[test]
    fn corners_start_front_left_and_turn_counter_clockwise() {
        let b = Box3::new([0.0; 3], 2.0, 4.0, 1.0, 0.0);
        let c = b.corners();
        assert_eq!(c[0], [2.0, 1.0, -0.5]);
        assert_eq!(c[1], [-2.0, 1.0, -0.5]);
        assert_eq!(c[2], [-2.0, -1.0, -0.5]);
        assert_eq!(c[7], [2.0, -1.0, 0.5]);
    }

    #[test]
    fn validate_rejects_broken_boxes() {
        let b = Box3::new([0.0; 3], 1.0, 1.0, 1.0, 0.0);
        assert_eq!(b.validate(), Ok(()));
        assert_eq!(
            Box3 { h: 0.0, ..b }.validate(),
            Err(GeometryError::InvalidBox)
        );
        assert_eq!(
            Box3 { yaw: f32::NAN, ..b }.validate(),
            Err(GeometryError::InvalidBox)
        );
    }
}
