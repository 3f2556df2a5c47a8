//! Strategies and helpers shared by the property tests.
#![allow(dead_code)]

use core::f32::consts::PI;

use proptest::prelude::*;
use pvtrack_geometry::{Box3, Isometry, Point, Vec3};

/// A person- to car-sized box somewhere in a LiDAR's range.
pub fn any_box() -> impl Strategy<Value = Box3> {
    (
        -40.0f32..40.0,
        -40.0f32..40.0,
        -3.0f32..3.0,
        0.1f32..4.0,
        0.1f32..4.0,
        0.1f32..3.0,
        -PI..PI,
    )
        .prop_map(|(x, y, z, w, l, h, yaw)| Box3::new([x, y, z], w, l, h, yaw))
}

/// Two boxes close enough to overlap often: the second is the first moved
/// by up to about its size, resized and turned.
pub fn nearby_boxes() -> impl Strategy<Value = (Box3, Box3)> {
    (
        any_box(),
        -1.0f32..1.0,
        -1.0f32..1.0,
        -0.8f32..0.8,
        0.5f32..1.6,
        0.5f32..1.6,
        0.5f32..1.6,
        -PI..PI,
    )
        .prop_map(|(a, dx, dy, dz, sw, sl, sh, yaw)| {
            let b = Box3::new(
                [
                    a.center[0] + dx * a.l,
                    a.center[1] + dy * a.w,
                    a.center[2] + dz * a.h,
                ],
                a.w * sw,
                a.l * sl,
                a.h * sh,
                yaw,
            );
            (a, b)
        })
}

/// A rigid motion in the ground plane: a turn about +z and a translation.
pub fn any_planar_motion() -> impl Strategy<Value = Isometry> {
    (-PI..PI, -30.0f32..30.0, -30.0f32..30.0, -2.0f32..2.0)
        .prop_map(|(yaw, x, y, z)| Isometry::new(Vec3::new(x, y, z), Vec3::z() * yaw))
}

/// A finite point within `extent` metres of the origin; intensity in [0, 1].
pub fn any_point(extent: f32) -> impl Strategy<Value = Point> {
    (
        -extent..extent,
        -extent..extent,
        -extent..extent,
        0.0f32..1.0,
    )
        .prop_map(|(x, y, z, i)| Point::new(x, y, z, i))
}

/// A cloud of up to `max` points where about one in ten is NaN or infinite.
pub fn cloud_with_junk(max: usize) -> impl Strategy<Value = Vec<Point>> {
    proptest::collection::vec(
        prop_oneof![
            9 => any_point(20.0),
            1 => Just(Point::new(f32::NAN, 0.0, 1.0, 0.5)),
            1 => Just(Point::new(0.0, f32::INFINITY, 1.0, 0.5)),
        ],
        0..max,
    )
}
