//! Property tests of farthest point sampling, neighbour searches, IDW
//! interpolation and fixed-N resampling, each against a brute-force oracle.

mod common;

use common::{any_point, cloud_with_junk};
use proptest::prelude::*;
use pvtrack_geometry::crop::resample;
use pvtrack_geometry::neighbors::{ball_query, idw3, interpolate_features, knn, Idw3Walk};
use pvtrack_geometry::sampling::{farthest_point_sample, Sampled};
use pvtrack_geometry::{GeometryError, Point};

/// Finite points as (index, point).
fn finite(cloud: &[Point]) -> Vec<(usize, Point)> {
    cloud
        .iter()
        .copied()
        .enumerate()
        .filter(|(_, p)| p.is_finite())
        .collect()
}

/// `knn` over a cloud with at least one finite point gives the brute-force answer: sorted by
/// distance, ties to the lower index, padded with the farthest found.
fn knn_is_brute_force(cloud: &[Point], query: &Point, k: usize) -> Result<(), TestCaseError> {
    let mut idx = vec![usize::MAX; k];
    let mut d2 = vec![f32::NAN; k];
    let found = knn(cloud, query, &mut idx, &mut d2).unwrap();
    let mut oracle: Vec<(f32, usize)> = finite(cloud)
        .iter()
        .map(|&(i, p)| (p.distance_squared(query), i))
        .collect();
    oracle.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    prop_assert_eq!(found, k.min(oracle.len()));
    for j in 0..k {
        prop_assert_eq!((d2[j], idx[j]), oracle[j.min(found - 1)], "slot {}", j);
    }
    Ok(())
}

proptest! {
    #[test]
    fn knn_equals_brute_force(cloud in cloud_with_junk(120), query in any_point(20.0), k in 0usize..20) {
        let mut idx = vec![usize::MAX; k];
        let mut d2 = vec![f32::NAN; k];
        let result = knn(&cloud, &query, &mut idx, &mut d2);
        let mut oracle: Vec<(f32, usize)> =
            finite(&cloud).iter().map(|&(i, p)| (p.distance_squared(&query), i)).collect();
        if oracle.is_empty() {
            prop_assert_eq!(result, Err(GeometryError::EmptyInput));
            return Ok(());
        }
        oracle.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let found = result.unwrap();
        prop_assert_eq!(found, k.min(oracle.len()));
        for j in 0..k {
            let (d, i) = oracle[j.min(found.max(1) - 1)];
            prop_assert_eq!((d2[j], idx[j]), (d, i), "slot {}", j);
        }
    }

    /// Clouds as the tracker hands them over: scan rings in order, repeated in a cycle to fill
    /// the buffer (as `resample` does), with some junk. These are large enough for the
    /// sample-bounded search, and the repeats make ties at every distance.
    #[test]
    fn knn_over_scan_ordered_clouds_equals_brute_force(
        rings in prop::collection::vec((0.2f32..6.0, -1.0f32..1.5, 3usize..60), 1..12),
        junk in prop::collection::vec((0usize..2000, prop::bool::ANY), 0..6),
        length in 200usize..1200,
        query in any_point(4.0),
        k in 1usize..20,
    ) {
        let mut scan = Vec::new();
        for &(radius, z, count) in &rings {
            for j in 0..count {
                let a = j as f32 / count as f32 * core::f32::consts::TAU;
                scan.push(Point::new(radius * a.cos(), radius * a.sin(), z, 0.5));
            }
        }
        let mut cloud: Vec<Point> = scan.iter().cycle().take(length).copied().collect();
        for &(at, nan) in &junk {
            let bad = if nan { f32::NAN } else { f32::INFINITY };
            let at = at % cloud.len();
            cloud[at].x = bad;
        }
        knn_is_brute_force(&cloud, &query, k)?;
    }

    /// A walk over points in scan order (small steps, a few far jumps, repeats, junk that
    /// must fail) answers exactly what `idw3` answers for each point alone.
    #[test]
    fn idw3_walk_equals_idw3_point_by_point(
        centres in cloud_with_junk(70),
        steps in prop::collection::vec((-0.3f32..0.3, -0.3f32..0.3, -0.1f32..0.1, 0u8..20), 1..150),
    ) {
        let mut walk = Idw3Walk::new(&centres);
        let mut at = Point::new(0.0, 0.0, 0.0, 0.0);
        for &(dx, dy, dz, kind) in &steps {
            let point = match kind {
                0 => Point::new(f32::NAN, at.y, at.z, 0.0),
                1 => Point::new(-at.x * 9.0, 15.0, at.z, 0.0),
                2 => at,
                _ => Point::new(at.x + dx, at.y + dy, at.z + dz, 0.0),
            };
            if point.is_finite() {
                at = point;
            }
            prop_assert_eq!(walk.next(&point), idw3(&centres, &point));
        }
    }

    /// Many equal distances (a few distinct points, repeated): ties go to the lower index, in
    /// both the filling and the full-list phases.
    #[test]
    fn knn_breaks_ties_like_brute_force(
        distinct in prop::collection::vec(any_point(3.0), 1..5),
        picks in prop::collection::vec(0usize..5, 1..60),
        k in 1usize..20,
    ) {
        let cloud: Vec<Point> = picks.iter().map(|&i| distinct[i % distinct.len()]).collect();
        let query = Point::new(0.0, 0.0, 0.0, 0.0);
        knn_is_brute_force(&cloud, &query, k)?;
    }

    #[test]
    fn ball_query_matches_its_definition(
        cloud in cloud_with_junk(120),
        query in any_point(20.0),
        radius in 0.0f32..15.0,
        k in 1usize..24,
    ) {
        let mut out = vec![usize::MAX; k];
        let result = ball_query(&cloud, &query, radius, &mut out);
        let points = finite(&cloud);
        if points.is_empty() {
            prop_assert_eq!(result, Err(GeometryError::EmptyInput));
            return Ok(());
        }
        let within: Vec<usize> = points
            .iter()
            .filter(|(_, p)| p.distance_squared(&query) < radius * radius)
            .map(|&(i, _)| i)
            .take(k)
            .collect();
        let found = result.unwrap();
        prop_assert_eq!(found, within.len());
        if within.is_empty() {
            let nearest = points
                .iter()
                .map(|&(i, p)| (p.distance_squared(&query), i))
                .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
                .unwrap()
                .1;
            prop_assert!(out.iter().all(|&i| i == nearest));
        } else {
            prop_assert_eq!(&out[..found], &within[..]);
            prop_assert!(out[found..].iter().all(|&i| i == within[0]));
        }
    }

    #[test]
    fn fps_is_deterministic_distinct_and_farthest(cloud in cloud_with_junk(150), k in 0usize..40) {
        let mut scratch = vec![0.0; cloud.len()];
        let mut first = vec![usize::MAX; k];
        let result = farthest_point_sample(&cloud, &mut scratch, &mut first);
        let points = finite(&cloud);
        if points.is_empty() {
            prop_assert_eq!(result, Err(GeometryError::EmptyInput));
            return Ok(());
        }
        // Same input, same output, whatever the scratch held before.
        let mut again = vec![0; k];
        scratch.iter_mut().for_each(|d| *d = -7.0);
        prop_assert_eq!(farthest_point_sample(&cloud, &mut scratch, &mut again), result);
        prop_assert_eq!(&again, &first);

        let distinct = k.min(points.len());
        if distinct < k {
            prop_assert_eq!(result, Ok(Sampled::Repeated { distinct }));
            for i in distinct..k {
                prop_assert_eq!(first[i], first[i - distinct]);
            }
        } else {
            prop_assert_eq!(result, Ok(Sampled::Distinct));
        }
        let picks = &first[..distinct];
        let mut sorted = picks.to_vec();
        sorted.sort_unstable();
        sorted.dedup();
        prop_assert_eq!(sorted.len(), distinct, "indices not distinct");
        if distinct > 0 {
            prop_assert_eq!(picks[0], points[0].0);
        }
        // Oracle: each pick is the unpicked finite point farthest from the
        // picks before it (lowest index on ties).
        for s in 1..distinct {
            let earlier = &picks[..s];
            let expected = points
                .iter()
                .filter(|(i, _)| !earlier.contains(i))
                .map(|&(i, p)| {
                    let d = earlier
                        .iter()
                        .map(|&e| p.distance_squared(&cloud[e]))
                        .fold(f32::INFINITY, f32::min);
                    (d, i)
                })
                .max_by(|a, b| a.0.total_cmp(&b.0).then(b.1.cmp(&a.1)))
                .unwrap()
                .1;
            prop_assert_eq!(picks[s], expected, "pick {}", s);
        }
    }

    #[test]
    fn idw_weights_sum_to_one_and_interpolate(
        centres in proptest::collection::vec(any_point(10.0), 1..40),
        point in any_point(12.0),
        channels in 1usize..6,
    ) {
        let w = idw3(&centres, &point).unwrap();
        let total: f32 = w.weights.iter().sum();
        prop_assert!((total - 1.0).abs() < 1e-5, "sum {}", total);
        prop_assert!(w.weights.iter().all(|&x| (0.0..=1.0).contains(&x)));
        // Nearer centres weigh at least as much.
        let used = centres.len().min(3);
        for j in 1..used {
            prop_assert!(w.weights[j] <= w.weights[j - 1] + 1e-6);
        }
        // A feature constant across centres interpolates to itself, and a
        // feature equal to the centre's x interpolates into [min x, max x].
        let mut table = Vec::new();
        for c in &centres {
            for ch in 0..channels {
                table.push(if ch == 0 { c.x } else { 2.5 });
            }
        }
        let mut out = vec![0.0; channels];
        interpolate_features(&w, &table, &mut out).unwrap();
        for &v in &out[1..] {
            prop_assert!((v - 2.5).abs() < 1e-4);
        }
        let xs = w.indices[..used].iter().map(|&i| centres[i].x);
        let (lo, hi) = xs.fold((f32::MAX, f32::MIN), |(lo, hi), x| (lo.min(x), hi.max(x)));
        prop_assert!(out[0] >= lo - 1e-4 && out[0] <= hi + 1e-4);
    }

    #[test]
    fn resampling_returns_n_points_drawn_from_the_finite_input(
        cloud in cloud_with_junk(200),
        n in 0usize..300,
    ) {
        // Tag each point with its index so the draw can be traced back.
        let tagged: Vec<Point> = cloud
            .iter()
            .enumerate()
            .map(|(i, p)| Point { intensity: i as f32, ..*p })
            .collect();
        let mut out = vec![Point::new(-1.0, -1.0, -1.0, -1.0); n];
        let result = resample(&tagged, &mut out);
        let points = finite(&tagged);
        if points.is_empty() {
            prop_assert_eq!(result, Err(GeometryError::EmptyInput));
            prop_assert!(out.iter().all(|p| p.x == -1.0));
            return Ok(());
        }
        prop_assert_eq!(result, Ok(points.len()));
        let sources: Vec<usize> = out.iter().map(|p| p.intensity as usize).collect();
        for (p, &i) in out.iter().zip(&sources) {
            prop_assert!(p.is_finite());
            prop_assert_eq!(*p, tagged[i]);
        }
        let m = points.len();
        if m >= n {
            // An even pick: strictly increasing, so each point at most once.
            prop_assert!(sources.windows(2).all(|w| w[0] < w[1]));
        } else {
            // Every finite point ⌊n/m⌋ or ⌈n/m⌉ times, in a fixed cycle.
            for (j, &i) in sources.iter().enumerate() {
                prop_assert_eq!(i, points[j % m].0);
            }
        }
    }
}
