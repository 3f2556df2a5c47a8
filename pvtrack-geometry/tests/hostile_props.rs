//! Any bit pattern in, no panic and no NaN out: every entry point fed
//! arbitrary floats (NaN, ±∞, subnormals, huge values) and odd buffer sizes.

use proptest::prelude::*;
use pvtrack_geometry::crop::{crop_search_region, points_in_box, resample};
use pvtrack_geometry::neighbors::{ball_query, idw3, interpolate_features, knn};
use pvtrack_geometry::sampling::farthest_point_sample;
use pvtrack_geometry::{center_distance, iou_3d, iou_bev, wrap_angle, Box3, Point};

/// Any f32 at all, weighted towards the awkward ones.
fn any_float() -> impl Strategy<Value = f32> {
    prop_oneof![
        4 => -100.0f32..100.0,
        1 => any::<u32>().prop_map(f32::from_bits),
        1 => prop::sample::select(vec![
            0.0, -0.0, f32::NAN, f32::INFINITY, f32::NEG_INFINITY,
            f32::MAX, f32::MIN, f32::MIN_POSITIVE, 1e-40, 1e30,
        ]),
    ]
}

fn any_box() -> impl Strategy<Value = Box3> {
    prop::array::uniform7(any_float())
        .prop_map(|f| Box3::new([f[0], f[1], f[2]], f[3], f[4], f[5], f[6]))
}

fn any_point() -> impl Strategy<Value = Point> {
    prop::array::uniform4(any_float()).prop_map(|f| Point::new(f[0], f[1], f[2], f[3]))
}

fn any_cloud() -> impl Strategy<Value = Vec<Point>> {
    prop::collection::vec(any_point(), 0..64)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn overlap_measures_stay_in_range(a in any_box(), b in any_box()) {
        for v in [iou_3d(&a, &b), iou_bev(&a, &b)] {
            prop_assert!((0.0..=1.0).contains(&v), "{v}");
        }
        prop_assert!(!center_distance(&a, &b).is_nan());
        let _ = wrap_angle(a.yaw);
    }

    #[test]
    fn crops_and_resampling_never_panic(
        cloud in any_cloud(),
        b in any_box(),
        scale in any_float(),
        offset in any_float(),
        n in 0usize..80,
    ) {
        let mut out = vec![Point::default(); n];
        let r = points_in_box(&cloud, &b, scale, offset, &mut out);
        prop_assert!(r.written <= n && r.inside() <= cloud.len());
        let r = crop_search_region(&cloud, &b, &mut out);
        prop_assert!(r.written <= n && r.inside() <= cloud.len());
        if resample(&cloud, &mut out).is_ok() {
            prop_assert!(out.iter().all(|p| p.is_finite()));
        }
    }

    #[test]
    fn searches_never_panic(
        cloud in any_cloud(),
        query in any_point(),
        radius in any_float(),
        k in 0usize..20,
        scratch_len in 0usize..80,
    ) {
        let mut idx = vec![0; k];
        let mut d2 = vec![0.0; k];
        if knn(&cloud, &query, &mut idx, &mut d2).is_ok() {
            prop_assert!(idx.iter().all(|&i| i < cloud.len()));
            prop_assert!(d2.windows(2).all(|w| w[0] <= w[1]));
        }
        if ball_query(&cloud, &query, radius, &mut idx).is_ok() {
            prop_assert!(idx.iter().all(|&i| i < cloud.len()));
        }
        let mut scratch = vec![0.0; scratch_len];
        if farthest_point_sample(&cloud, &mut scratch, &mut idx).is_ok() {
            prop_assert!(idx.iter().all(|&i| i < cloud.len() && cloud[i].is_finite()));
        }
        if let Ok(w) = idw3(&cloud, &query) {
            prop_assert!(w.weights.iter().all(|x| x.is_finite()));
            let mut out = [0.0; 2];
            let features = vec![1.0; cloud.len() * 2];
            prop_assert!(interpolate_features(&w, &features, &mut out).is_ok());
            prop_assert!(interpolate_features(&w, &[], &mut out).is_err());
        }
    }
}
