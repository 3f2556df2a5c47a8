//! Farthest point sampling (FPS) into a fixed-size index output.

use crate::neighbors::{chunk_distances, CHUNK};
use crate::{GeometryError, Point};

/// How [`farthest_point_sample`] filled its output.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Sampled {
    /// Every output index names a different input point.
    Distinct,
    /// The input had only `distinct` finite points, fewer than asked for:
    /// those come first, in sampling order, then repeat in the same order
    /// until the output is full.
    Repeated {
        /// Different points in the output.
        distinct: usize,
    },
}

/// `d[i] = min(d[i], |points[i] − last|²)` (NaN, a non-finite point, and −∞, excluded, both
/// keep `d[i]`), answering the largest `d[i]` afterwards (−∞ for none).
///
/// Eight points at a time through the neighbour search's SSE distances, where the compiler
/// gathered each coordinate with a scalar load (perf: 60 % of FPS), and eight running maxima
/// kept by a plain select so they compile to vector maxima; the maximum cannot depend on the
/// order, as `d` holds no NaN.
fn lower_to(d: &mut [f32], points: &[Point], last: &Point) -> f32 {
    let n = d.len().min(points.len());
    // Point by point on other targets: the chunked form cost the Cortex-M7 0.5 % more
    // instructions per update.
    let chunked = if cfg!(target_arch = "x86_64") {
        n - n % CHUNK
    } else {
        0
    };
    let (d_chunks, d_tail) = d[..n].split_at_mut(chunked);
    let (p_chunks, p_tail) = points[..n].split_at(chunked);
    let (d_chunks, p_chunks) = (
        d_chunks.as_chunks_mut::<CHUNK>().0,
        p_chunks.as_chunks::<CHUNK>().0,
    );
    let mut lanes = [f32::NEG_INFINITY; CHUNK];
    for (d, p) in d_chunks.iter_mut().zip(p_chunks) {
        let to_last = chunk_distances(p, last);
        for j in 0..CHUNK {
            d[j] = if to_last[j] < d[j] { to_last[j] } else { d[j] };
            lanes[j] = if d[j] > lanes[j] { d[j] } else { lanes[j] };
        }
    }
    let mut max = f32::NEG_INFINITY;
    for (d, p) in d_tail.iter_mut().zip(p_tail) {
        let to_last = p.distance_squared(last);
        *d = if to_last < *d { to_last } else { *d };
        max = if *d > max { *d } else { max };
    }
    lanes.iter().fold(max, |m, &v| if v > m { v } else { m })
}

/// Where `value` first is in `x`, eight at a time by one compare and bit mask (a scalar
/// search was a fifth of FPS).
fn first_equal(x: &[f32], value: f32) -> Option<usize> {
    let (chunks, tail) = x.as_chunks::<CHUNK>();
    for (c, chunk) in chunks.iter().enumerate() {
        let mask = equal_mask(chunk, value);
        if mask != 0 {
            return Some(c * CHUNK + mask.trailing_zeros() as usize);
        }
    }
    let start = chunks.len() * CHUNK;
    tail.iter().position(|&v| v == value).map(|j| start + j)
}

/// Bit `j` set where `chunk[j] == value`.
#[cfg(not(target_arch = "x86_64"))]
fn equal_mask(chunk: &[f32; CHUNK], value: f32) -> u32 {
    let mut mask = 0;
    for (j, &v) in chunk.iter().enumerate() {
        mask |= u32::from(v == value) << j;
    }
    mask
}

/// [`equal_mask`] with SSE: two compares and two `movmskps`.
#[cfg(target_arch = "x86_64")]
fn equal_mask(chunk: &[f32; CHUNK], value: f32) -> u32 {
    use core::arch::x86_64::{_mm_cmpeq_ps, _mm_loadu_ps, _mm_movemask_ps, _mm_set1_ps};
    // SAFETY: SSE2 is part of x86-64; the loads read floats 0..4 and 4..8 of the chunk.
    unsafe {
        let v = _mm_set1_ps(value);
        let low = _mm_movemask_ps(_mm_cmpeq_ps(_mm_loadu_ps(chunk.as_ptr()), v)) as u32;
        let high = _mm_movemask_ps(_mm_cmpeq_ps(_mm_loadu_ps(chunk.as_ptr().add(4)), v)) as u32;
        low | high << 4
    }
}

/// Picks `out.len()` indices of `points` by farthest point sampling: each
/// pick is the point whose squared distance to its nearest earlier pick is
/// largest.
///
/// Deterministic: the first pick is the first finite point (index 0 for a
/// clean cloud), and ties go to the lowest index. Non-finite points are never
/// picked. Picked points are never picked again, so duplicated input points
/// still give distinct indices as long as there are enough of them.
///
/// `min_distance` is scratch for the running minimum distance of each point,
/// at least `points.len()` long; the whole thing is O(N·K) with no square
/// roots.
///
/// Errors: [`GeometryError::OutputTooSmall`] when the scratch is shorter
/// than `points`, [`GeometryError::EmptyInput`] when no point is finite.
pub fn farthest_point_sample(
    points: &[Point],
    min_distance: &mut [f32],
    out: &mut [usize],
) -> Result<Sampled, GeometryError> {
    let capacity = min_distance.len();
    let scratch = min_distance
        .get_mut(..points.len())
        .ok_or(GeometryError::OutputTooSmall {
            needed: points.len(),
            capacity,
        })?;
    // +∞: not yet near any pick; −∞: never pick (non-finite or already picked).
    let mut finite = 0;
    let mut first = None;
    for (i, (d, p)) in scratch.iter_mut().zip(points).enumerate() {
        if p.is_finite() {
            *d = f32::INFINITY;
            finite += 1;
            first.get_or_insert(i);
        } else {
            *d = f32::NEG_INFINITY;
        }
    }
    let Some(first) = first else {
        return Err(GeometryError::EmptyInput);
    };
    let picks = out.len().min(finite);
    if picks == 0 {
        return Ok(Sampled::Distinct);
    }

    out[0] = first;
    scratch[first] = f32::NEG_INFINITY;
    let mut last = points[first];
    for slot in out.iter_mut().take(picks).skip(1) {
        // Two passes that each vectorise (one fused pass with its running index did not):
        // lower the distances and find the largest, then find where it first is.
        let best_distance = lower_to(scratch, points, &last);
        let best = if best_distance > f32::NEG_INFINITY {
            first_equal(scratch, best_distance).unwrap_or(0)
        } else {
            0
        };
        *slot = best;
        scratch[best] = f32::NEG_INFINITY;
        last = points[best];
    }

    if picks == out.len() {
        return Ok(Sampled::Distinct);
    }
    for i in picks..out.len() {
        out[i] = out[i - picks];
    }
    Ok(Sampled::Repeated { distinct: picks })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f32, y: f32) -> Point {
        Point::new(x, y, 0.0, 0.0)
    }

    #[test]
    fn picks_corners_of_a_line_then_middle() {
        let cloud = [
            p(0.0, 0.0),
            p(1.0, 0.0),
            p(2.0, 0.0),
            p(3.0, 0.0),
            p(4.0, 0.0),
        ];
        let mut scratch = [0.0; 5];
        let mut out = [0; 3];
        let r = farthest_point_sample(&cloud, &mut scratch, &mut out);
        assert_eq!(r, Ok(Sampled::Distinct));
        assert_eq!(out, [0, 4, 2]);
    }

    #[test]
    fn ties_go_to_the_lowest_index() {
        // A cross: 1..=4 are all 1 from the centre 0. After 0 the four tie
        // (→ 1); then 2, 3 and 4 all sit at squared distance 1 from their
        // nearest pick, the centre (→ 2).
        let cloud = [
            p(0.0, 0.0),
            p(1.0, 0.0),
            p(0.0, 1.0),
            p(-1.0, 0.0),
            p(0.0, -1.0),
        ];
        let mut scratch = [0.0; 5];
        let mut out = [0; 3];
        farthest_point_sample(&cloud, &mut scratch, &mut out).unwrap();
        assert_eq!(out, [0, 1, 2]);
    }

    #[test]
    fn skips_non_finite_and_starts_at_first_finite() {
        let cloud = [
            p(f32::NAN, 0.0),
            p(0.0, 0.0),
            p(f32::INFINITY, 0.0),
            p(5.0, 0.0),
        ];
        let mut scratch = [0.0; 4];
        let mut out = [0; 2];
        farthest_point_sample(&cloud, &mut scratch, &mut out).unwrap();
        assert_eq!(out, [1, 3]);
    }

    #[test]
    fn fewer_points_than_asked_repeat_in_order() {
        let cloud = [p(0.0, 0.0), p(1.0, 0.0), p(f32::NAN, 0.0)];
        let mut scratch = [0.0; 3];
        let mut out = [9; 5];
        let r = farthest_point_sample(&cloud, &mut scratch, &mut out);
        assert_eq!(r, Ok(Sampled::Repeated { distinct: 2 }));
        assert_eq!(out, [0, 1, 0, 1, 0]);
    }

    #[test]
    fn duplicates_still_give_distinct_indices() {
        let cloud = [p(1.0, 1.0); 4];
        let mut scratch = [0.0; 4];
        let mut out = [0; 4];
        farthest_point_sample(&cloud, &mut scratch, &mut out).unwrap();
        assert_eq!(out, [0, 1, 2, 3]);
    }

    #[test]
    fn bad_buffers_and_empty_input_are_errors() {
        let cloud = [p(0.0, 0.0); 3];
        let mut out = [0; 2];
        assert_eq!(
            farthest_point_sample(&cloud, &mut [0.0; 2], &mut out),
            Err(GeometryError::OutputTooSmall {
                needed: 3,
                capacity: 2
            })
        );
        assert_eq!(
            farthest_point_sample(&[], &mut [], &mut out),
            Err(GeometryError::EmptyInput)
        );
        assert_eq!(
            farthest_point_sample(&[p(f32::NAN, 0.0)], &mut [0.0], &mut out),
            Err(GeometryError::EmptyInput)
        );
    }
}
