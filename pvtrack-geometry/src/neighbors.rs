//! Neighbour searches (k nearest, ball query) and inverse-distance-weighted
//! interpolation over the three nearest centres (paper eq. 1).
//!
//! Brute force over the input: the clouds here are small (≤ a few thousand
//! points) and a fixed scan keeps the cost the same every frame.

use crate::config::{IDW_EPSILON, IDW_NEIGHBOURS};
use crate::{GeometryError, Point};

/// The `indices.len()` points of `points` nearest to `query`, nearest first,
/// with their squared distances; equal distances keep the lower index first.
///
/// Answers how many were found: `min(k, finite points)`. When that is less
/// than `k`, the remaining slots repeat the last (farthest) one found, so the
/// output stays sorted and fully written. Non-finite points are skipped.
///
/// Errors: [`GeometryError::LengthMismatch`] when `distances` and `indices`
/// differ in length, [`GeometryError::NonFinite`] for a non-finite query,
/// [`GeometryError::EmptyInput`] when no point is finite.
pub fn knn(
    points: &[Point],
    query: &Point,
    indices: &mut [usize],
    distances: &mut [f32],
) -> Result<usize, GeometryError> {
    if distances.len() != indices.len() {
        return Err(GeometryError::LengthMismatch {
            expected: indices.len(),
            actual: distances.len(),
        });
    }
    if !query.is_finite() {
        return Err(GeometryError::NonFinite);
    }
    let k = indices.len();
    // Phase 1: the first k finite points, kept sorted.
    let mut found = 0;
    let mut any_finite = false;
    let mut next = points.len();
    for (i, p) in points.iter().enumerate() {
        // (With k = 0 only whether any point is finite matters.)
        if found == k && any_finite {
            next = i;
            break;
        }
        if !p.is_finite() {
            continue;
        }
        any_finite = true;
        if k > 0 {
            insert_sorted(indices, distances, found, p.distance_squared(query), i);
            found += 1;
        }
    }
    // Phase 2 (the list is full): a point enters only when strictly nearer than the farthest
    // kept, so a later point at an equal distance loses. Distances come eight at a time with no
    // branch (the loop vectorises); a non-finite point's distance is NaN or +∞, never below
    // the bound, so it is rejected by the same compare. Only the rare entrant is checked.
    if found == k && k > 0 {
        const CHUNK: usize = 8;
        let rest = &points[next..];
        let mut worst = distances[k - 1];
        let mut chunks = rest.chunks_exact(CHUNK);
        for (c, chunk) in chunks.by_ref().enumerate() {
            // A fixed-size chunk: the distances and the compare unroll without bounds checks.
            let Ok(chunk) = <&[Point; CHUNK]>::try_from(chunk) else {
                continue;
            };
            let d: [f32; CHUNK] = core::array::from_fn(|j| chunk[j].distance_squared(query));
            let mut nearer = 0u32;
            for (j, dj) in d.iter().enumerate() {
                nearer |= u32::from(*dj < worst) << j;
            }
            // Only the points below the bound as it was are visited (bit by bit, not a branch
            // per point); each is checked again against the bound as it has become.
            while nearer != 0 {
                let j = nearer.trailing_zeros() as usize;
                nearer &= nearer - 1;
                if d[j] < worst && chunk[j].is_finite() {
                    insert_sorted(indices, distances, k - 1, d[j], next + c * CHUNK + j);
                    worst = distances[k - 1];
                }
            }
        }
        let tail = rest.len() - chunks.remainder().len();
        for (j, p) in chunks.remainder().iter().enumerate() {
            let dj = p.distance_squared(query);
            if dj < worst && p.is_finite() {
                insert_sorted(indices, distances, k - 1, dj, next + tail + j);
                worst = distances[k - 1];
            }
        }
    }
    if !any_finite {
        return Err(GeometryError::EmptyInput);
    }
    for j in found..k {
        distances[j] = distances[found - 1];
        indices[j] = indices[found - 1];
    }
    Ok(found)
}

/// Puts `(d, i)` into the sorted `distances[..=last]` / `indices[..=last]`, shifting the larger
/// ones up (the one at `last` is overwritten); equal distances stay ahead of it.
#[inline(always)]
fn insert_sorted(indices: &mut [usize], distances: &mut [f32], last: usize, d: f32, i: usize) {
    let mut j = last;
    while j > 0 && distances[j - 1] > d {
        distances[j] = distances[j - 1];
        indices[j] = indices[j - 1];
        j -= 1;
    }
    distances[j] = d;
    indices[j] = i;
}

/// Ball query as PointNet++ does it: the first `out.len()` points (in input
/// order) strictly within `radius` of `query`, the rest of `out` padded with
/// the first one found. When none is within the radius, every slot holds the
/// nearest point (lowest index on ties) so a group is never empty.
///
/// Answers how many were found within the radius (0 means nearest-padded).
/// Non-finite points are skipped.
///
/// Errors: [`GeometryError::NonFinite`] for a non-finite query or radius,
/// [`GeometryError::EmptyInput`] when no point is finite.
pub fn ball_query(
    points: &[Point],
    query: &Point,
    radius: f32,
    out: &mut [usize],
) -> Result<usize, GeometryError> {
    if !query.is_finite() || !radius.is_finite() {
        return Err(GeometryError::NonFinite);
    }
    let radius_squared = radius * radius;
    let mut found = 0;
    let mut nearest: Option<(usize, f32)> = None;
    for (i, p) in points.iter().enumerate() {
        if !p.is_finite() {
            continue;
        }
        let d = p.distance_squared(query);
        if nearest.is_none_or(|(_, best)| d < best) {
            nearest = Some((i, d));
        }
        if d < radius_squared && radius >= 0.0 && found < out.len() {
            out[found] = i;
            found += 1;
        }
    }
    let Some((nearest, _)) = nearest else {
        return Err(GeometryError::EmptyInput);
    };
    let pad = if found == 0 { nearest } else { out[0] };
    for slot in &mut out[found..] {
        *slot = pad;
    }
    Ok(found)
}

/// The three centres nearest a point and their interpolation weights.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Idw3 {
    /// Indices into the centres, nearest first.
    pub indices: [usize; IDW_NEIGHBOURS],
    /// Weights `(1 / (d_j + ε)) / Σ_k (1 / (d_k + ε))`, summing to 1. With
    /// fewer than three centres the missing slots weigh 0.
    pub weights: [f32; IDW_NEIGHBOURS],
}

/// Inverse-distance weights of the three centres nearest `point` (paper
/// eq. 1, normalised per point, ε = [`IDW_EPSILON`]; `d` is the Euclidean
/// distance).
///
/// Errors as [`knn`]: a non-finite point, or no finite centre.
pub fn idw3(centres: &[Point], point: &Point) -> Result<Idw3, GeometryError> {
    let mut indices = [0; IDW_NEIGHBOURS];
    let mut squared = [0.0; IDW_NEIGHBOURS];
    let found = knn(centres, point, &mut indices, &mut squared)?;
    let mut weights = [0.0; IDW_NEIGHBOURS];
    let mut total = 0.0;
    for (w, d2) in weights.iter_mut().zip(squared).take(found) {
        *w = 1.0 / (libm::sqrtf(d2) + IDW_EPSILON);
        total += *w;
    }
    if total > 0.0 && total.is_finite() {
        for w in &mut weights {
            *w /= total;
        }
    } else {
        // Every centre absurdly far (1/d underflowed to 0): all on the nearest.
        weights = [0.0; IDW_NEIGHBOURS];
        weights[0] = 1.0;
    }
    Ok(Idw3 { indices, weights })
}

/// Interpolates one point's feature vector: `out = Σ_j w_j · features[j]`,
/// where `features` is a row-major table of one `out.len()`-channel row per
/// centre and `idw` comes from [`idw3`] over the same centres.
///
/// Errors: [`GeometryError::LengthMismatch`] when `features` lacks a row
/// that `idw` names.
pub fn interpolate_features(
    idw: &Idw3,
    features: &[f32],
    out: &mut [f32],
) -> Result<(), GeometryError> {
    let channels = out.len();
    let rows = idw.indices.iter().max().map_or(0, |m| m + 1);
    let needed = rows.saturating_mul(channels);
    if features.len() < needed {
        return Err(GeometryError::LengthMismatch {
            expected: needed,
            actual: features.len(),
        });
    }
    out.fill(0.0);
    for (&row, &w) in idw.indices.iter().zip(&idw.weights) {
        let start = row * channels;
        for (o, f) in out.iter_mut().zip(&features[start..start + channels]) {
            *o += w * f;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f32) -> Point {
        Point::new(x, 0.0, 0.0, 0.0)
    }

    #[test]
    fn knn_sorts_and_breaks_ties_by_index() {
        let cloud = [p(3.0), p(-1.0), p(1.0), p(f32::NAN), p(0.5), p(-3.0)];
        let mut idx = [0; 4];
        let mut d2 = [0.0; 4];
        assert_eq!(knn(&cloud, &p(0.0), &mut idx, &mut d2), Ok(4));
        assert_eq!(idx, [4, 1, 2, 0]);
        assert_eq!(d2, [0.25, 1.0, 1.0, 9.0]);
    }

    #[test]
    fn knn_with_few_points_pads_with_the_farthest() {
        let cloud = [p(2.0), p(1.0)];
        let mut idx = [7; 4];
        let mut d2 = [0.0; 4];
        assert_eq!(knn(&cloud, &p(0.0), &mut idx, &mut d2), Ok(2));
        assert_eq!(idx, [1, 0, 0, 0]);
        assert_eq!(d2, [1.0, 4.0, 4.0, 4.0]);
    }

    #[test]
    fn knn_errors() {
        let mut idx = [0; 2];
        assert_eq!(
            knn(&[p(1.0)], &p(0.0), &mut idx, &mut [0.0; 3]),
            Err(GeometryError::LengthMismatch {
                expected: 2,
                actual: 3
            })
        );
        assert_eq!(
            knn(&[p(1.0)], &p(f32::NAN), &mut idx, &mut [0.0; 2]),
            Err(GeometryError::NonFinite)
        );
        assert_eq!(
            knn(&[p(f32::NAN)], &p(0.0), &mut idx, &mut [0.0; 2]),
            Err(GeometryError::EmptyInput)
        );
    }

    #[test]
    fn ball_query_pads_with_first_found() {
        let cloud = [p(5.0), p(0.2), p(-0.1), p(0.3), p(0.05)];
        let mut out = [9; 5];
        assert_eq!(ball_query(&cloud, &p(0.0), 0.25, &mut out), Ok(3));
        assert_eq!(out, [1, 2, 4, 1, 1]);
        // Capacity smaller than the neighbourhood: the first ones in order.
        let mut out = [9; 2];
        assert_eq!(ball_query(&cloud, &p(0.0), 0.25, &mut out), Ok(2));
        assert_eq!(out, [1, 2]);
    }

    #[test]
    fn ball_query_with_none_inside_pads_with_nearest() {
        let cloud = [p(5.0), p(-2.0), p(2.0)];
        let mut out = [9; 3];
        assert_eq!(ball_query(&cloud, &p(0.0), 0.5, &mut out), Ok(0));
        assert_eq!(out, [1, 1, 1]);
        // Radius is strict: a point exactly on the sphere is outside.
        assert_eq!(ball_query(&cloud, &p(0.0), 2.0, &mut out), Ok(0));
        assert_eq!(
            ball_query(&cloud, &p(0.0), f32::NAN, &mut out),
            Err(GeometryError::NonFinite)
        );
        assert_eq!(
            ball_query(&[], &p(0.0), 1.0, &mut out),
            Err(GeometryError::EmptyInput)
        );
    }

    #[test]
    fn idw3_weights_by_inverse_distance() {
        // Distances 1, 2, 4 → 1/d ∝ 4, 2, 1 → weights 4/7, 2/7, 1/7.
        let centres = [p(4.0), p(10.0), p(-1.0), p(2.0)];
        let w = idw3(&centres, &p(0.0)).unwrap();
        assert_eq!(w.indices, [2, 3, 0]);
        let expected = [4.0 / 7.0, 2.0 / 7.0, 1.0 / 7.0];
        for (a, b) in w.weights.iter().zip(expected) {
            assert!((a - b).abs() < 1e-6, "{a} vs {b}");
        }
    }

    #[test]
    fn idw3_on_a_centre_takes_its_feature() {
        let centres = [p(0.0), p(1.0), p(2.0)];
        let w = idw3(&centres, &p(1.0)).unwrap();
        assert_eq!(w.indices[0], 1);
        assert!(w.weights[0] > 0.999_999);
    }

    #[test]
    fn idw3_with_one_centre_puts_all_weight_on_it() {
        let w = idw3(&[p(3.0)], &p(0.0)).unwrap();
        assert_eq!(w.weights, [1.0, 0.0, 0.0]);
    }

    #[test]
    fn interpolates_channels_and_checks_rows() {
        let idw = Idw3 {
            indices: [2, 0, 1],
            weights: [0.5, 0.25, 0.25],
        };
        // Three centres × two channels.
        let features = [1.0, 10.0, 2.0, 20.0, 4.0, 40.0];
        let mut out = [0.0; 2];
        interpolate_features(&idw, &features, &mut out).unwrap();
        assert_eq!(out, [0.5 * 4.0 + 0.25 + 0.5, 20.0 + 2.5 + 5.0]);
        assert_eq!(
            interpolate_features(&idw, &features[..4], &mut out),
            Err(GeometryError::LengthMismatch {
                expected: 6,
                actual: 4
            })
        );
    }
}
