//! Neighbour searches (k nearest, ball query) and inverse-distance-weighted
//! interpolation over the three nearest centres (paper eq. 1).
//!
//! Brute force over the input: the clouds here are small (≤ a few thousand
//! points) and a fixed scan keeps the cost about the same every frame. `knn`
//! over a large cloud first bounds the answer from a sample, so that only the
//! points within the bound are sorted in; a bound that proves too tight costs
//! a second scan (1.6 % of the tracker's searches for k = 3, none for k = 16).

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
    if k == 0 {
        // Only whether any point is finite matters.
        return match points.iter().any(Point::is_finite) {
            true => Ok(0),
            false => Err(GeometryError::EmptyInput),
        };
    }
    let bound = if points.len() >= SAMPLED_MIN_POINTS_PER_NEIGHBOUR * k {
        sampled_bound(points, query, k)
    } else {
        f32::INFINITY
    };
    knn_bounded(points, query, bound, indices, distances)
}

/// [`knn`] for `k = indices.len() ≥ 1` and a finite query, trying `bound` first: a squared
/// distance that the answer may lie within. It only saves work; when fewer than `k` points
/// lie within it, every finite point is searched.
fn knn_bounded(
    points: &[Point],
    query: &Point,
    bound: f32,
    indices: &mut [usize],
    distances: &mut [f32],
) -> Result<usize, GeometryError> {
    let k = indices.len();
    let mut found = 0;
    if bound < f32::INFINITY {
        found = nearest_within(points, query, bound, indices, distances);
    }
    if found < k {
        // No bound, or one that bounded too tightly: every finite point is a candidate.
        found = nearest_within(points, query, f32::INFINITY, indices, distances);
    }
    if found == 0 {
        return Err(GeometryError::EmptyInput);
    }
    for j in found..k {
        distances[j] = distances[found - 1];
        indices[j] = indices[found - 1];
    }
    Ok(found)
}

/// Clouds of at least this many points per neighbour asked for are searched with a bound
/// taken from a sample first ([`sampled_bound`]).
const SAMPLED_MIN_POINTS_PER_NEIGHBOUR: usize = 16;
/// Every this-many-th point is in the sample.
const SAMPLE_STRIDE: usize = 8;
/// The bound is the sample's `(k / SAMPLE_RANK_DIVISOR + 1)`-th smallest distance: on the
/// tracker's clouds that bounds too tightly in 0 of 99 k searches for k = 16 and 1.6 % for
/// k = 3 (a quarter, `⌈k / 4⌉`, failed 11 % and 16 %).
const SAMPLE_RANK_DIVISOR: usize = 3;
/// The rank is capped here (the sample's distances are kept in a fixed array).
const MAX_SAMPLE_RANK: usize = 8;

/// A squared distance that about `(k / 3 + 1) · 8` points of the cloud lie within: a rank of
/// the distances of every [`SAMPLE_STRIDE`]-th point. +∞ when the sample is too small to say.
///
/// Why: filling the list from the points in input order sorts in every point nearer than
/// those before it, and the tracker's clouds come in scan order, so the nearest approach ring
/// by ring and most of the cost was such insertions. Only points within the bound are
/// sorted in now; the bound decides nothing, because [`nearest_within`] finding fewer than
/// `k` points within it makes [`knn_bounded`] search again without one.
fn sampled_bound(points: &[Point], query: &Point, k: usize) -> f32 {
    let rank = (k / SAMPLE_RANK_DIVISOR + 1).min(MAX_SAMPLE_RANK);
    let mut smallest = [f32::INFINITY; MAX_SAMPLE_RANK];
    let mut seen = 0;
    for p in points.iter().step_by(SAMPLE_STRIDE) {
        let d = p.distance_squared(query);
        if p.is_finite() && d < smallest[rank - 1] {
            let mut j = rank - 1;
            while j > 0 && smallest[j - 1] > d {
                smallest[j] = smallest[j - 1];
                j -= 1;
            }
            smallest[j] = d;
        }
        seen += usize::from(p.is_finite());
    }
    if seen < rank {
        return f32::INFINITY;
    }
    smallest[rank - 1]
}

/// The `k = indices.len() ≥ 1` finite points nearest `query` among those at most `bound`
/// (squared) from it, sorted, ties to the lower index; answers how many were found (the
/// slots past that are left as they were). With `bound = +∞` every finite point is a
/// candidate, as its distance is at most +∞.
fn nearest_within(
    points: &[Point],
    query: &Point,
    bound: f32,
    indices: &mut [usize],
    distances: &mut [f32],
) -> usize {
    let k = indices.len();
    let mut found = 0;
    // While the list fills, a point enters when within the bound; once full, only when
    // strictly nearer than the farthest kept, so a later point at an equal distance loses.
    let mut limit = bound;
    let mut consider = |d: f32, p: &Point, i: usize, found: &mut usize, limit: &mut f32| {
        let enters = if *found < k { d <= bound } else { d < *limit };
        if enters && p.is_finite() {
            let last = (*found).min(k - 1);
            insert_sorted(indices, distances, last, d, i);
            *found = (*found + 1).min(k);
            if *found == k {
                *limit = distances[k - 1];
            }
        }
    };
    // Distances eight at a time with no branch (the loop vectorises); a non-finite point's
    // distance is NaN or +∞, so it fails the compare or the finiteness check. Only the points
    // within the limit as it was are visited (bit by bit, not a branch per point).
    let (chunks, tail) = points.as_chunks::<CHUNK>();
    for (c, chunk) in chunks.iter().enumerate() {
        let (d, mut within) = chunk_distances_within(chunk, query, limit);
        while within != 0 {
            let j = within.trailing_zeros() as usize;
            within &= within - 1;
            consider(d[j], &chunk[j], c * CHUNK + j, &mut found, &mut limit);
        }
    }
    let start = chunks.len() * CHUNK;
    for (j, p) in tail.iter().enumerate() {
        consider(
            p.distance_squared(query),
            p,
            start + j,
            &mut found,
            &mut limit,
        );
    }
    found
}

/// Points per [`chunk_distances`] call.
pub(crate) const CHUNK: usize = 8;

/// The squared distances of a chunk of points to `query`.
#[cfg(not(target_arch = "x86_64"))]
pub(crate) fn chunk_distances(chunk: &[Point; CHUNK], query: &Point) -> [f32; CHUNK] {
    core::array::from_fn(|j| chunk[j].distance_squared(query))
}

/// [`chunk_distances`] and the bit mask of those at most `limit` (bit `j` for point `j`; NaN
/// is never within).
#[cfg(not(target_arch = "x86_64"))]
fn chunk_distances_within(
    chunk: &[Point; CHUNK],
    query: &Point,
    limit: f32,
) -> ([f32; CHUNK], u32) {
    let d = chunk_distances(chunk, query);
    let mut within = 0u32;
    for (j, dj) in d.iter().enumerate() {
        within |= u32::from(*dj <= limit) << j;
    }
    (d, within)
}

/// [`chunk_distances`] with SSE.
#[cfg(target_arch = "x86_64")]
pub(crate) fn chunk_distances(chunk: &[Point; CHUNK], query: &Point) -> [f32; CHUNK] {
    use core::arch::x86_64::{_mm_loadu_ps, _mm_storeu_ps};
    let mut d = [0.0f32; CHUNK];
    // SAFETY: SSE2 is part of x86-64; `Point` is `repr(C)` of four `f32`, so the load reads
    // the query; each store writes four floats of `d` at 0 or 4.
    unsafe {
        let q = _mm_loadu_ps(core::ptr::from_ref(query).cast());
        for half in 0..CHUNK / 4 {
            let sum = four_distances(&chunk[4 * half..4 * half + 4], q);
            _mm_storeu_ps(d.as_mut_ptr().add(4 * half), sum);
        }
    }
    d
}

/// [`chunk_distances_within`] with SSE: the mask is a compare and a `movmskps` per four, where
/// the compiler built it bit by bit from scalar compares (the chunk loop was half of `knn`'s
/// time, perf).
#[cfg(target_arch = "x86_64")]
fn chunk_distances_within(
    chunk: &[Point; CHUNK],
    query: &Point,
    limit: f32,
) -> ([f32; CHUNK], u32) {
    use core::arch::x86_64::{
        _mm_cmple_ps, _mm_loadu_ps, _mm_movemask_ps, _mm_set1_ps, _mm_storeu_ps,
    };
    let mut d = [0.0f32; CHUNK];
    let mut within = 0u32;
    // SAFETY: as in `chunk_distances`.
    unsafe {
        let q = _mm_loadu_ps(core::ptr::from_ref(query).cast());
        let limit = _mm_set1_ps(limit);
        for half in 0..CHUNK / 4 {
            let sum = four_distances(&chunk[4 * half..4 * half + 4], q);
            _mm_storeu_ps(d.as_mut_ptr().add(4 * half), sum);
            within |= (_mm_movemask_ps(_mm_cmple_ps(sum, limit)) as u32) << (4 * half);
        }
    }
    (d, within)
}

/// The squared distances of four points to the query in `q`: the points are transposed into
/// x, y and z lanes (the compiler gathered each coordinate with a scalar load), then the same
/// subtractions, products and sums in the same order as [`Point::distance_squared`], so the
/// same bits.
///
/// # Safety
/// `points` holds at least four points (SSE2 is part of x86-64).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn four_distances(
    points: &[Point],
    q: core::arch::x86_64::__m128,
) -> core::arch::x86_64::__m128 {
    use core::arch::x86_64::{
        _mm_add_ps, _mm_loadu_ps, _mm_movehl_ps, _mm_movelh_ps, _mm_mul_ps, _mm_sub_ps,
        _mm_unpackhi_ps, _mm_unpacklo_ps,
    };
    // SAFETY: each load reads one `repr(C)` point of four floats, of the four the caller
    // promises.
    unsafe {
        let [a, b, c, e] = core::array::from_fn(|j| {
            _mm_sub_ps(
                _mm_loadu_ps(core::ptr::from_ref(points.get_unchecked(j)).cast()),
                q,
            )
        });
        // (ax bx ay by), (cx ex cy ey), (az bz ai bi), (cz ez ci ei)
        let (ab_xy, ce_xy) = (_mm_unpacklo_ps(a, b), _mm_unpacklo_ps(c, e));
        let (ab_zi, ce_zi) = (_mm_unpackhi_ps(a, b), _mm_unpackhi_ps(c, e));
        let x = _mm_movelh_ps(ab_xy, ce_xy);
        let y = _mm_movehl_ps(ce_xy, ab_xy);
        let z = _mm_movelh_ps(ab_zi, ce_zi);
        _mm_add_ps(
            _mm_add_ps(_mm_mul_ps(x, x), _mm_mul_ps(y, y)),
            _mm_mul_ps(z, z),
        )
    }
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
    Ok(idw_weights(indices, squared, found))
}

/// The [`Idw3`] of the `found` nearest centres at squared distances `squared`.
fn idw_weights(
    indices: [usize; IDW_NEIGHBOURS],
    squared: [f32; IDW_NEIGHBOURS],
    found: usize,
) -> Idw3 {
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
    Idw3 { indices, weights }
}

/// [`idw3`] for a run of points, each searched first within a bound taken from the point
/// before: its third-nearest centre, plus how far this point is from it (the triangle
/// inequality), holds at least three centres. The same answers as [`idw3`] point by point.
///
/// Why: a cloud in scan order puts each point beside the one before, so the bound is tight
/// and few centres are sorted in, where [`idw3`]'s bound from a sample of the centres let in
/// about eight per point.
#[derive(Clone, Copy, Debug)]
pub struct Idw3Walk<'c> {
    centres: &'c [Point],
    /// The last point answered and its third-nearest squared distance.
    last: Option<(Point, f32)>,
}

impl<'c> Idw3Walk<'c> {
    /// A walk over `centres`, with no point answered yet.
    pub fn new(centres: &'c [Point]) -> Self {
        Self {
            centres,
            last: None,
        }
    }

    /// [`idw3`]`(centres, point)`.
    pub fn next(&mut self, point: &Point) -> Result<Idw3, GeometryError> {
        let mut indices = [0; IDW_NEIGHBOURS];
        let mut squared = [0.0; IDW_NEIGHBOURS];
        let found = match self.last {
            Some((last, last_d2)) if point.is_finite() => {
                // Widened by a part in 10⁵ for rounding; too tight only costs a second search.
                let reach = libm::sqrtf(last_d2) + libm::sqrtf(point.distance_squared(&last));
                let bound = reach * reach * (1.0 + 1e-5);
                knn_bounded(self.centres, point, bound, &mut indices, &mut squared)?
            }
            _ => knn(self.centres, point, &mut indices, &mut squared)?,
        };
        self.last = Some((*point, squared[IDW_NEIGHBOURS - 1]));
        Ok(idw_weights(indices, squared, found))
    }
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
    fn knn_searches_again_when_the_sample_bounds_too_tightly() {
        // Every 8th point (the sample) is near, all others far: the sample's bound holds only
        // the sampled points, fewer than k, so the search must run again without a bound.
        let cloud: [Point; 256] = core::array::from_fn(|i| match i % SAMPLE_STRIDE {
            0 => p(i as f32 * 0.001),
            _ => p(50.0 + i as f32),
        });
        let k = 16;
        assert!(cloud.len() >= SAMPLED_MIN_POINTS_PER_NEIGHBOUR * k);
        assert!(sampled_bound(&cloud, &p(0.0), k) < 1.0);
        let (mut idx, mut d2) = ([0; 16], [0.0; 16]);
        assert_eq!(knn(&cloud, &p(0.0), &mut idx, &mut d2), Ok(16));
        // The 32 sampled points are the nearest: the first 16 of them in order.
        assert_eq!(idx, core::array::from_fn(|j| j * SAMPLE_STRIDE));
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
