//! Cropping point clouds to boxes, and resampling to a fixed point count.
//!
//! Everything writes into a caller-owned output slice. A crop that finds more
//! points than the slice holds keeps the first ones (in input order) and says
//! how many did not fit; it never panics.

use crate::bbox::Canonical;
use crate::{Box3, GeometryError, Point};

pub use crate::config::{SEARCH_OFFSET, SEARCH_SCALE, TEMPLATE_OFFSET, TEMPLATE_SCALE};

/// What a crop wrote.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Cropped {
    /// Points written to the front of the output slice.
    pub written: usize,
    /// Points that were inside the box but did not fit in the output.
    pub did_not_fit: usize,
}

impl Cropped {
    /// Points inside the box, whether or not they fit.
    pub fn inside(&self) -> usize {
        self.written + self.did_not_fit
    }
}

/// Copies the points inside `b` scaled by `scale` and pushed out by `offset`
/// metres per face (see [`Box3::enlarged`]) into `out`, in input order and
/// in the frame they came in. Non-finite points are never inside.
pub fn points_in_box(
    points: &[Point],
    b: &Box3,
    scale: f32,
    offset: f32,
    out: &mut [Point],
) -> Cropped {
    crop_with(points, b, scale, offset, out, |_, world| world)
}

/// Like [`points_in_box`], but each kept point is written in the canonical
/// frame of `b` (x along its heading, origin at its centre).
pub fn crop_to_box_frame(
    points: &[Point],
    b: &Box3,
    scale: f32,
    offset: f32,
    out: &mut [Point],
) -> Cropped {
    crop_with(points, b, scale, offset, out, |local, _| local)
}

/// The search region: points within `reference` scaled by [`SEARCH_SCALE`]
/// and pushed out by [`SEARCH_OFFSET`] metres on every face, written in the
/// reference box's canonical frame (Open3DSOT's `generate_subwindow`).
pub fn crop_search_region(points: &[Point], reference: &Box3, out: &mut [Point]) -> Cropped {
    crop_to_box_frame(points, reference, SEARCH_SCALE, SEARCH_OFFSET, out)
}

/// A template crop: points within `b` scaled by [`TEMPLATE_SCALE`] and pushed
/// out by [`TEMPLATE_OFFSET`], written in the box's canonical frame
/// (Open3DSOT's `model_bb_scale` / `model_bb_offset`).
pub fn crop_template(points: &[Point], b: &Box3, out: &mut [Point]) -> Cropped {
    crop_to_box_frame(points, b, TEMPLATE_SCALE, TEMPLATE_OFFSET, out)
}

fn crop_with(
    points: &[Point],
    b: &Box3,
    scale: f32,
    offset: f32,
    out: &mut [Point],
    pick: impl Fn(Point, Point) -> Point,
) -> Cropped {
    let frame = Canonical::new(b, scale, offset);
    let mut result = Cropped {
        written: 0,
        did_not_fit: 0,
    };
    for p in points {
        let local = frame.local(p);
        if !frame.holds(local) {
            continue;
        }
        match out.get_mut(result.written) {
            Some(slot) => {
                *slot = pick(local, *p);
                result.written += 1;
            }
            None => result.did_not_fit += 1,
        }
    }
    result
}

/// Fills all of `out` with points drawn from the finite points of `input`,
/// deterministically, and answers how many finite points the input had.
///
/// With `M` finite points and `N = out.len()`:
/// - `M ≥ N`: an even pick, the finite points at ranks `⌊i·M/N⌋` for
///   `i = 0..N` (in input order, each at most once);
/// - `M < N`: all of them in input order, then again from the first, in a
///   fixed cycle, until `out` is full.
///
/// Non-finite points are dropped before anything else. No finite point at
/// all (including an empty input) answers [`GeometryError::EmptyInput`] and
/// leaves `out` untouched.
pub fn resample(input: &[Point], out: &mut [Point]) -> Result<usize, GeometryError> {
    let finite = input.iter().filter(|p| p.is_finite()).count();
    if finite == 0 {
        return Err(GeometryError::EmptyInput);
    }
    let n = out.len();
    let finite_points = input.iter().filter(|p| p.is_finite());
    if finite >= n {
        let mut ranked = finite_points.enumerate();
        for (i, slot) in out.iter_mut().enumerate() {
            // u64 so i·M cannot overflow on a 32-bit target.
            let target = (i as u64 * finite as u64 / n as u64) as usize;
            // Targets strictly increase (M/N ≥ 1) and stay below M, so the
            // search only walks forward and always finds its rank.
            if let Some((_, p)) = ranked.find(|(rank, _)| *rank == target) {
                *slot = *p;
            }
        }
    } else {
        for (slot, p) in out.iter_mut().zip(finite_points) {
            *slot = *p;
        }
        for i in finite..n {
            out[i] = out[i - finite];
        }
    }
    Ok(finite)
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f32::consts::FRAC_PI_2;

    fn p(x: f32) -> Point {
        Point::new(x, 0.0, 0.0, x)
    }

    #[test]
    fn points_in_box_counts_what_does_not_fit() {
        let b = Box3::new([0.0; 3], 1.0, 1.0, 1.0, 0.0);
        let cloud = [p(0.0), p(0.4), p(0.6), p(-0.5), p(f32::NAN)];
        let mut out = [Point::default(); 2];
        let r = points_in_box(&cloud, &b, 1.0, 0.0, &mut out);
        assert_eq!(
            r,
            Cropped {
                written: 2,
                did_not_fit: 1
            }
        );
        assert_eq!(out, [p(0.0), p(0.4)]);
        assert_eq!(r.inside(), 3);
    }

    #[test]
    fn enlargement_adds_offset_per_face() {
        // Length 1 scaled by 2 → ±1, plus 0.5 on each face → ±1.5.
        let b = Box3::new([0.0; 3], 1.0, 1.0, 1.0, 0.0);
        let cloud = [p(1.49), p(1.51), p(-1.49)];
        let mut out = [Point::default(); 4];
        let r = points_in_box(&cloud, &b, 2.0, 0.5, &mut out);
        assert_eq!(r.written, 2);
        assert_eq!(out[..2], [p(1.49), p(-1.49)]);
    }

    #[test]
    fn search_region_moves_points_into_the_box_frame() {
        // Heading +y: world (10, 12, 1) is 2 m ahead of the centre (10, 10, 1).
        let b = Box3::new([10.0, 10.0, 1.0], 0.5, 0.8, 1.7, FRAC_PI_2);
        // l 0.8 → half 0.5 + 2 = 2.5 ahead; w 0.5 → half 0.3125 + 2 across.
        let cloud = [
            Point::new(10.0, 12.0, 1.5, 0.7),
            Point::new(12.4, 10.0, 1.0, 0.1),
            Point::new(10.0, 12.6, 1.0, 0.2),
        ];
        let mut out = [Point::default(); 4];
        let r = crop_search_region(&cloud, &b, &mut out);
        assert_eq!(r.written, 1);
        let q = out[0];
        assert!((q.x - 2.0).abs() < 1e-5 && q.y.abs() < 1e-5 && (q.z - 0.5).abs() < 1e-6);
        assert_eq!(q.intensity, 0.7);
    }

    #[test]
    fn template_crop_is_tighter_than_the_search_region() {
        let b = Box3::new([0.0; 3], 0.5, 0.8, 1.8, 0.0);
        // Template reaches 0.5 m ahead (0.4 × 1.25), the search region 2.5 m.
        let cloud = [p(0.45), p(0.55), p(2.45)];
        let mut out = [Point::default(); 4];
        assert_eq!(crop_template(&cloud, &b, &mut out).written, 1);
        assert_eq!(crop_search_region(&cloud, &b, &mut out).written, 3);
    }

    #[test]
    fn resample_picks_evenly_when_more() {
        let cloud: [Point; 10] = core::array::from_fn(|i| p(i as f32));
        let mut out = [Point::default(); 4];
        assert_eq!(resample(&cloud, &mut out), Ok(10));
        // ⌊i·10/4⌋ = 0, 2, 5, 7.
        assert_eq!(out, [p(0.0), p(2.0), p(5.0), p(7.0)]);
    }

    #[test]
    fn resample_cycles_when_fewer_and_drops_non_finite() {
        let cloud = [
            p(1.0),
            p(f32::NAN),
            p(2.0),
            Point::new(0.0, f32::INFINITY, 0.0, 0.0),
        ];
        let mut out = [Point::default(); 5];
        assert_eq!(resample(&cloud, &mut out), Ok(2));
        assert_eq!(out, [p(1.0), p(2.0), p(1.0), p(2.0), p(1.0)]);
    }

    #[test]
    fn resample_same_count_is_identity_over_finite() {
        let cloud = [p(3.0), p(f32::NAN), p(4.0), p(5.0)];
        let mut out = [Point::default(); 3];
        assert_eq!(resample(&cloud, &mut out), Ok(3));
        assert_eq!(out, [p(3.0), p(4.0), p(5.0)]);
    }

    #[test]
    fn resample_empty_or_all_nan_is_an_error() {
        let mut out = [p(9.0); 3];
        assert_eq!(resample(&[], &mut out), Err(GeometryError::EmptyInput));
        assert_eq!(
            resample(&[p(f32::NAN); 4], &mut out),
            Err(GeometryError::EmptyInput)
        );
        assert_eq!(out, [p(9.0); 3]);
        assert_eq!(resample(&[p(1.0)], &mut []), Ok(1));
    }
}
