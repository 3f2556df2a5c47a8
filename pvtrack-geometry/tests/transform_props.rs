//! Property tests of frames, transforms, point-in-box, crops and the camera.

mod common;

use core::f32::consts::PI;

use common::{any_box, any_planar_motion, any_point, cloud_with_junk};
use proptest::prelude::*;
use pvtrack_geometry::config::{SEARCH_OFFSET, SEARCH_SCALE};
use pvtrack_geometry::crop::{crop_search_region, crop_to_box_frame, points_in_box};
use pvtrack_geometry::{wrap_angle, Box3, Calib, Point, Projection, Vec3};

fn near(a: &Point, b: &Point, tol: f32) -> bool {
    (a.x - b.x).abs() < tol && (a.y - b.y).abs() < tol && (a.z - b.z).abs() < tol
}

fn same_angle(a: f32, b: f32) -> bool {
    wrap_angle(a - b).abs() < 1e-4
}

/// A box in front of the car, where the camera sees it.
fn box_ahead() -> impl Strategy<Value = Box3> {
    (
        5.0f32..40.0,
        -8.0f32..8.0,
        -2.0f32..1.0,
        0.2f32..2.0,
        0.2f32..2.0,
        0.3f32..2.5,
        -PI..PI,
    )
        .prop_map(|(x, y, z, w, l, h, yaw)| Box3::new([x, y, z], w, l, h, yaw))
}

#[test]
fn kitti_label_centre_maps_to_the_known_lidar_centre() {
    // Frame 000000's pedestrian: bottom centre (1.84, 1.47, 8.41) in camera
    // coordinates, h = 1.89, so the middle is 0.945 m higher (camera y down).
    let middle = Vec3::new(1.84, 1.47 - 0.945, 8.41);
    let c = Calib::kitti_object_000000()
        .cam_to_velo()
        .transform_point(&middle.into());
    let expected = [8.754, -1.802, -0.601];
    for (got, want) in [c.x, c.y, c.z].iter().zip(expected) {
        assert!((got - want).abs() < 2e-3, "{got} vs {want}");
    }
}

#[test]
fn wrap_angle_edges() {
    assert_eq!(wrap_angle(PI), PI);
    assert_eq!(wrap_angle(-PI), PI);
    assert_eq!(wrap_angle(0.0), 0.0);
    assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-5);
    assert!((wrap_angle(-0.5 - 4.0 * PI) + 0.5).abs() < 1e-5);
    assert!(wrap_angle(f32::NAN).is_nan());
}

proptest! {
    #[test]
    fn wrap_angle_lands_in_range_and_keeps_the_direction(a in -100.0f32..100.0) {
        let r = wrap_angle(a);
        prop_assert!(r > -PI && r <= PI, "{r}");
        prop_assert!((libm::sinf(r) - libm::sinf(a)).abs() < 1e-4);
        prop_assert!((libm::cosf(r) - libm::cosf(a)).abs() < 1e-4);
    }

    #[test]
    fn to_local_and_from_local_round_trip(b in any_box(), p in any_point(50.0)) {
        prop_assert!(near(&b.from_local(&b.to_local(&p)), &p, 1e-4));
        prop_assert!(near(&b.to_local(&b.from_local(&p)), &p, 1e-4));
        // The box's own centre is the origin of its frame.
        let c = Point::new(b.center[0], b.center[1], b.center[2], 0.0);
        prop_assert!(near(&b.to_local(&c), &Point::default(), 1e-5));
    }

    #[test]
    fn isometry_round_trips(motion in any_planar_motion(), p in any_point(50.0), b in any_box()) {
        let back = p.transformed(&motion).transformed(&motion.inverse());
        prop_assert!(near(&back, &p, 1e-4));
        let moved = b.transformed(&motion).transformed(&motion.inverse());
        prop_assert!(near(
            &Point::new(moved.center[0], moved.center[1], moved.center[2], 0.0),
            &Point::new(b.center[0], b.center[1], b.center[2], 0.0),
            1e-4,
        ));
        prop_assert!(same_angle(moved.yaw, b.yaw));
        prop_assert_eq!((moved.w, moved.l, moved.h), (b.w, b.l, b.h));
        // Moving a point and its box together keeps the point's local coordinates.
        let local = b.to_local(&p);
        let moved_local = b.transformed(&motion).to_local(&p.transformed(&motion));
        prop_assert!(near(&local, &moved_local, 2e-4));
    }

    #[test]
    fn in_frame_of_round_trips(b in any_box(), reference in any_box()) {
        let local = b.in_frame_of(&reference);
        let back = local.transformed(&reference.pose());
        prop_assert!((back.center[0] - b.center[0]).abs() < 1e-4);
        prop_assert!((back.center[1] - b.center[1]).abs() < 1e-4);
        prop_assert!((back.center[2] - b.center[2]).abs() < 1e-4);
        prop_assert!(same_angle(back.yaw, b.yaw));
        // A box in its own frame sits at the origin, heading +x.
        let own = b.in_frame_of(&b);
        prop_assert!(own.center.iter().all(|c| c.abs() < 1e-5));
        prop_assert!(same_angle(own.yaw, 0.0));
    }

    #[test]
    fn contains_agrees_with_local_bounds(
        b in any_box(),
        local in any_point(3.0),
        scale in 0.5f32..2.0,
        offset in 0.0f32..2.5,
    ) {
        let p = b.from_local(&local);
        let l = b.to_local(&p);
        let e = b.enlarged(scale, offset);
        let margins = [e.l * 0.5 - l.x.abs(), e.w * 0.5 - l.y.abs(), e.h * 0.5 - l.z.abs()];
        // Too close to a face to call either way in f32.
        prop_assume!(margins.iter().all(|m| m.abs() > 1e-4));
        let inside = margins.iter().all(|&m| m > 0.0);
        prop_assert_eq!(b.contains(&p, scale, offset), inside);
        prop_assert_eq!(e.contains(&p, 1.0, 0.0), inside);
    }

    #[test]
    fn corners_lie_on_the_box(b in any_box()) {
        for c in b.corners() {
            let l = b.to_local(&Point::new(c[0], c[1], c[2], 0.0));
            prop_assert!((l.x.abs() - b.l * 0.5).abs() < 1e-4);
            prop_assert!((l.y.abs() - b.w * 0.5).abs() < 1e-4);
            prop_assert!((l.z.abs() - b.h * 0.5).abs() < 1e-4);
        }
        // Shoelace area of the counter-clockwise footprint is +w·l.
        let f = b.footprint();
        let twice: f32 = (0..4).map(|i| {
            let (p, q) = (f[i], f[(i + 1) % 4]);
            p[0] * q[1] - q[0] * p[1]
        }).sum();
        prop_assert!((0.5 * twice - b.w * b.l).abs() < 1e-3 * (1.0 + b.w * b.l));
    }

    #[test]
    fn crops_agree_with_contains_and_to_local(
        cloud in cloud_with_junk(200),
        b in any_box(),
    ) {
        // Centre the cloud on the box so crops are not always empty.
        let cloud: Vec<Point> = cloud
            .iter()
            .map(|p| Point::new(p.x * 0.2 + b.center[0], p.y * 0.2 + b.center[1], p.z * 0.2 + b.center[2], p.intensity))
            .collect();
        let expected: Vec<&Point> = cloud.iter().filter(|p| b.contains(p, SEARCH_SCALE, SEARCH_OFFSET)).collect();
        let mut out = vec![Point::default(); 64];
        let world = points_in_box(&cloud, &b, SEARCH_SCALE, SEARCH_OFFSET, &mut out);
        prop_assert_eq!(world.inside(), expected.len());
        prop_assert_eq!(world.written, expected.len().min(64));
        for (got, want) in out.iter().zip(&expected) {
            prop_assert_eq!(got, *want);
        }
        let mut local = vec![Point::default(); 64];
        let region = crop_search_region(&cloud, &b, &mut local);
        prop_assert_eq!(region, world);
        prop_assert_eq!(region, crop_to_box_frame(&cloud, &b, SEARCH_SCALE, SEARCH_OFFSET, &mut out));
        for (got, want) in local.iter().zip(&expected) {
            prop_assert!(near(got, &b.to_local(want), 1e-4));
            prop_assert_eq!(got.intensity, want.intensity);
        }
    }

    #[test]
    fn projected_centre_lies_in_the_projected_box(b in box_ahead()) {
        let calib = Calib::kitti_object_000000();
        let rect = calib.project_box(&b).unwrap();
        match calib.project(b.center_vec()) {
            Projection::InFront { u, v, depth } => {
                prop_assert!(depth > 0.0);
                prop_assert!(rect.left - 1e-2 <= u && u <= rect.right + 1e-2);
                prop_assert!(rect.top - 1e-2 <= v && v <= rect.bottom + 1e-2);
            }
            Projection::BehindCamera => prop_assert!(false, "centre behind the camera"),
        }
        // And the car's other side is behind the camera.
        let behind = Box3 { center: [-b.center[0], b.center[1], b.center[2]], ..b };
        prop_assert_eq!(calib.project(behind.center_vec()), Projection::BehindCamera);
        prop_assert!(calib.project_box(&behind).is_err());
    }

    #[test]
    fn velo_cam_round_trip(p in any_point(50.0)) {
        let calib = Calib::kitti_object_000000();
        let q = calib.cam_to_velo() * (calib.velo_to_cam() * nalgebra::Point3::new(p.x, p.y, p.z));
        prop_assert!(near(&Point::new(q.x, q.y, q.z, p.intensity), &p, 1e-4));
    }
}
