//! Property tests of 3D and bird's-eye-view IoU.

mod common;

use common::{any_box, any_planar_motion, nearby_boxes};
use proptest::prelude::*;
use pvtrack_geometry::{center_distance, iou_3d, iou_bev, Box3};
use pvtrack_testkit::rng::SplitMix64;

/// Monte-Carlo samples per estimate: the IoU estimate's standard deviation
/// is at most 2 · 0.5 / √N ≈ 0.0016, so the 0.01 tolerance is ≥ 6σ.
const SAMPLES: usize = 400_000;

/// True when (x, y, z) lies inside `b`; written independently of the crate,
/// in f64.
fn inside(b: &Box3, x: f64, y: f64, z: f64, check_z: bool) -> bool {
    let (s, c) = (b.yaw as f64).sin_cos();
    let (dx, dy) = (x - b.center[0] as f64, y - b.center[1] as f64);
    let lx = c * dx + s * dy;
    let ly = -s * dx + c * dy;
    let dz = z - b.center[2] as f64;
    lx.abs() <= 0.5 * b.l as f64
        && ly.abs() <= 0.5 * b.w as f64
        && (!check_z || dz.abs() <= 0.5 * b.h as f64)
}

/// IoU estimated by sampling `a` uniformly and counting hits in `b`.
fn monte_carlo_iou(a: &Box3, b: &Box3, seed: u64, three_d: bool) -> f64 {
    let mut rng = SplitMix64::new(seed);
    let (s, c) = (a.yaw as f64).sin_cos();
    let mut hits = 0usize;
    for _ in 0..SAMPLES {
        let lx = rng.centred() * a.l as f64;
        let ly = rng.centred() * a.w as f64;
        let lz = rng.centred() * a.h as f64;
        let x = a.center[0] as f64 + c * lx - s * ly;
        let y = a.center[1] as f64 + s * lx + c * ly;
        let z = a.center[2] as f64 + lz;
        hits += inside(b, x, y, z, three_d) as usize;
    }
    let size = |b: &Box3| {
        let area = b.w as f64 * b.l as f64;
        if three_d {
            area * b.h as f64
        } else {
            area
        }
    };
    let intersection = hits as f64 / SAMPLES as f64 * size(a);
    intersection / (size(a) + size(b) - intersection)
}

proptest! {
    #[test]
    fn iou_of_a_box_with_itself_is_exactly_one(a in any_box()) {
        prop_assert_eq!(iou_3d(&a, &a), 1.0);
        prop_assert_eq!(iou_bev(&a, &a), 1.0);
    }

    #[test]
    fn iou_is_symmetric_and_bounded((a, b) in nearby_boxes()) {
        let (ab, ba) = (iou_3d(&a, &b), iou_3d(&b, &a));
        prop_assert_eq!(ab.to_bits(), ba.to_bits());
        prop_assert!((0.0..=1.0).contains(&ab));
        let (ab, ba) = (iou_bev(&a, &b), iou_bev(&b, &a));
        prop_assert_eq!(ab.to_bits(), ba.to_bits());
        prop_assert!((0.0..=1.0).contains(&ab));
        // Same height and vertical centre: the 3D IoU is the BEV IoU.
        let level = Box3 { h: a.h, center: [b.center[0], b.center[1], a.center[2]], ..b };
        prop_assert!((iou_3d(&a, &level) - iou_bev(&a, &level)).abs() < 1e-5);
        prop_assert_eq!(center_distance(&a, &b), center_distance(&b, &a));
    }

    #[test]
    fn iou_is_invariant_under_a_common_rigid_motion(
        (a, b) in nearby_boxes(),
        motion in any_planar_motion(),
    ) {
        let (ma, mb) = (a.transformed(&motion), b.transformed(&motion));
        prop_assert!((iou_3d(&a, &b) - iou_3d(&ma, &mb)).abs() < 1e-3);
        prop_assert!((iou_bev(&a, &b) - iou_bev(&ma, &mb)).abs() < 1e-3);
        prop_assert!((center_distance(&a, &b) - center_distance(&ma, &mb)).abs() < 1e-3);
    }

    #[test]
    fn far_apart_boxes_do_not_overlap(a in any_box(), dx in 10.0f32..20.0) {
        let b = Box3 { center: [a.center[0] + dx, a.center[1], a.center[2]], ..a };
        prop_assert_eq!(iou_3d(&a, &b), 0.0);
        prop_assert_eq!(iou_bev(&a, &b), 0.0);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(40))]

    #[test]
    fn iou_3d_matches_monte_carlo((a, b) in nearby_boxes(), seed in any::<u64>()) {
        let exact = iou_3d(&a, &b) as f64;
        let estimate = monte_carlo_iou(&a, &b, seed, true);
        prop_assert!((exact - estimate).abs() < 0.01, "exact {exact}, estimate {estimate}");
    }

    #[test]
    fn iou_bev_matches_monte_carlo((a, b) in nearby_boxes(), seed in any::<u64>()) {
        let exact = iou_bev(&a, &b) as f64;
        let estimate = monte_carlo_iou(&a, &b, seed, false);
        prop_assert!((exact - estimate).abs() < 0.01, "exact {exact}, estimate {estimate}");
    }
}
