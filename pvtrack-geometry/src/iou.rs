//! Overlap of oriented boxes: 3D IoU, bird's-eye-view IoU, centre distance.
//!
//! The ground-plane part is exact: one footprint is clipped by the other
//! (Sutherland–Hodgman; both are convex) and the clipped polygon's area is
//! taken with the shoelace formula. All of it runs on the stack.
//!
//! # Against Open3DSOT
//!
//! Open3DSOT (`estimateOverlap`, in camera coordinates with y down) takes the
//! vertical overlap of the intervals `[c − h, c]`, where `c` is the centre's
//! height coordinate: a quirk, not the box's real extent. It equals the true
//! overlap whenever the two heights are equal, which is always the case in its
//! protocol because predictions copy the template's size. We compute the true
//! overlap of `[c − h/2, c + h/2]`, so results agree with Open3DSOT there and
//! stay right when heights differ.

use core::cmp::Ordering;

use crate::config::CLIP_VERTICES;
use crate::Box3;

/// A convex polygon in the ground plane, counter-clockwise.
type Polygon = heapless::Vec<[f32; 2], CLIP_VERTICES>;

/// 3D intersection over union of two oriented boxes, in [0, 1].
///
/// Intersection = footprint overlap area × vertical overlap; union = the two
/// volumes minus the intersection. `iou_3d(a, a)` is exactly 1.0 for a valid
/// box, and `iou_3d(a, b) == iou_3d(b, a)` to the bit. An invalid box
/// (non-finite field, non-positive size; see [`Box3::validate`]) gives 0.0.
pub fn iou_3d(a: &Box3, b: &Box3) -> f32 {
    if a.validate().is_err() || b.validate().is_err() {
        return 0.0;
    }
    if a == b {
        return 1.0;
    }
    let vertical = vertical_overlap(a, b);
    if vertical <= 0.0 {
        return 0.0;
    }
    let intersection = footprint_intersection(a, b) * vertical;
    ratio(intersection, a.volume() + b.volume() - intersection)
}

/// Bird's-eye-view IoU: footprint overlap area over footprint union area, in
/// [0, 1]. Same guarantees as [`iou_3d`]; heights and vertical positions are
/// ignored.
pub fn iou_bev(a: &Box3, b: &Box3) -> f32 {
    if a.validate().is_err() || b.validate().is_err() {
        return 0.0;
    }
    if a == b {
        return 1.0;
    }
    let intersection = footprint_intersection(a, b);
    ratio(intersection, a.w * a.l + b.w * b.l - intersection)
}

/// Euclidean distance between the two centres, metres (Open3DSOT's
/// precision measure). A non-finite centre gives +∞, so a broken prediction
/// counts as a miss at every threshold rather than poisoning a sum with NaN.
pub fn center_distance(a: &Box3, b: &Box3) -> f32 {
    let (dx, dy, dz) = (
        a.center[0] - b.center[0],
        a.center[1] - b.center[1],
        a.center[2] - b.center[2],
    );
    let d = libm::sqrtf(dx * dx + dy * dy + dz * dz);
    if d.is_finite() {
        d
    } else {
        f32::INFINITY
    }
}

/// `intersection / union` clamped into [0, 1], 0 for anything degenerate.
fn ratio(intersection: f32, union: f32) -> f32 {
    let r = intersection / union;
    if union > 0.0 && r.is_finite() {
        r.clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// Length of the overlap of the boxes' vertical extents (≤ 0 when apart).
fn vertical_overlap(a: &Box3, b: &Box3) -> f32 {
    let top = (a.center[2] + 0.5 * a.h).min(b.center[2] + 0.5 * b.h);
    let bottom = (a.center[2] - 0.5 * a.h).max(b.center[2] - 0.5 * b.h);
    top - bottom
}

/// Area of the intersection of the two footprints.
///
/// The boxes are put in a fixed order first, so swapping the arguments gives
/// the same bits, and both footprints are taken around the midpoint of the
/// centres, so boxes far from the origin lose no precision to large
/// coordinates.
fn footprint_intersection(a: &Box3, b: &Box3) -> f32 {
    let (first, second) = if total_order(a, b) == Ordering::Greater {
        (b, a)
    } else {
        (a, b)
    };
    let origin = [
        0.5 * (a.center[0] + b.center[0]),
        0.5 * (a.center[1] + b.center[1]),
    ];
    let subject = footprint_around(first, origin);
    let clip = footprint_around(second, origin);
    clipped_area(&subject, &clip)
}

/// A total order on boxes (field by field, `f32::total_cmp`).
fn total_order(a: &Box3, b: &Box3) -> Ordering {
    let fields = |x: &Box3| [x.center[0], x.center[1], x.center[2], x.w, x.l, x.h, x.yaw];
    let (fa, fb) = (fields(a), fields(b));
    fa.iter()
        .zip(fb.iter())
        .map(|(x, y)| x.total_cmp(y))
        .find(|o| o.is_ne())
        .unwrap_or(Ordering::Equal)
}

/// The footprint of `b`, counter-clockwise, relative to `origin`.
fn footprint_around(b: &Box3, origin: [f32; 2]) -> [[f32; 2]; 4] {
    Box3 {
        center: [b.center[0] - origin[0], b.center[1] - origin[1], 0.0],
        ..*b
    }
    .footprint()
}

/// Area of `subject ∩ clip` for two counter-clockwise convex quadrilaterals.
fn clipped_area(subject: &[[f32; 2]; 4], clip: &[[f32; 2]; 4]) -> f32 {
    let mut polygon = Polygon::new();
    for &p in subject {
        push(&mut polygon, p);
    }
    let mut next = Polygon::new();
    for edge in 0..clip.len() {
        let from = clip[edge];
        let to = clip[(edge + 1) % clip.len()];
        clip_by_half_plane(&polygon, from, to, &mut next);
        core::mem::swap(&mut polygon, &mut next);
        if polygon.len() < 3 {
            return 0.0;
        }
    }
    shoelace_area(&polygon).max(0.0)
}

/// Sutherland–Hodgman step: the part of `polygon` left of the directed line
/// `from → to` (on the line counts as inside), written to `out`.
fn clip_by_half_plane(polygon: &Polygon, from: [f32; 2], to: [f32; 2], out: &mut Polygon) {
    out.clear();
    let edge = [to[0] - from[0], to[1] - from[1]];
    let side = |p: [f32; 2]| edge[0] * (p[1] - from[1]) - edge[1] * (p[0] - from[0]);
    let n = polygon.len();
    for i in 0..n {
        let current = polygon[i];
        let previous = polygon[(i + n - 1) % n];
        let (s_cur, s_prev) = (side(current), side(previous));
        if s_cur >= 0.0 {
            if s_prev < 0.0 {
                push(out, crossing(previous, current, s_prev, s_cur));
            }
            push(out, current);
        } else if s_prev >= 0.0 {
            push(out, crossing(previous, current, s_prev, s_cur));
        }
    }
}

/// Where segment `p → q` crosses the clip line, given the signed sides of its
/// ends (of opposite sign, so the denominator is never zero).
fn crossing(p: [f32; 2], q: [f32; 2], side_p: f32, side_q: f32) -> [f32; 2] {
    let t = side_p / (side_p - side_q);
    [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]
}

/// Appends a vertex; a full polygon drops it. Only near-degenerate float
/// cases come near [`CLIP_VERTICES`], and a dropped vertex there sits on a
/// clip line next to its neighbours, so the area barely moves.
fn push(polygon: &mut Polygon, p: [f32; 2]) {
    let _ = polygon.push(p);
}

/// Signed area (positive for counter-clockwise vertices).
fn shoelace_area(polygon: &Polygon) -> f32 {
    let n = polygon.len();
    let mut twice = 0.0;
    for i in 0..n {
        let (p, q) = (polygon[i], polygon[(i + 1) % n]);
        twice += p[0] * q[1] - q[0] * p[1];
    }
    0.5 * twice
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f32::consts::{FRAC_PI_4, PI};

    fn unit_cube(center: [f32; 3]) -> Box3 {
        Box3::new(center, 1.0, 1.0, 1.0, 0.0)
    }

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() < 1e-5
    }

    #[test]
    fn identical_boxes_give_exactly_one() {
        let b = Box3::new([8.754, -1.802, -0.601], 0.48, 1.2, 1.89, 0.2);
        assert_eq!(iou_3d(&b, &b), 1.0);
        assert_eq!(iou_bev(&b, &b), 1.0);
        assert_eq!(center_distance(&b, &b), 0.0);
    }

    #[test]
    fn cubes_offset_by_half_along_x_give_one_third() {
        // Overlap 0.5 × 1 × 1, union 2 − 0.5 = 1.5.
        let (a, b) = (unit_cube([0.0; 3]), unit_cube([0.5, 0.0, 0.0]));
        assert!(close(iou_3d(&a, &b), 1.0 / 3.0));
        assert!(close(iou_bev(&a, &b), 1.0 / 3.0));
    }

    #[test]
    fn cubes_offset_by_half_vertically_touch_only_in_3d() {
        // Same footprint: BEV IoU 1; vertical overlap 0.5 → 3D IoU 1/3.
        let (a, b) = (unit_cube([0.0; 3]), unit_cube([0.0, 0.0, 0.5]));
        assert!(close(iou_bev(&a, &b), 1.0));
        assert!(close(iou_3d(&a, &b), 1.0 / 3.0));
    }

    #[test]
    fn cubes_offset_diagonally() {
        // Overlap 0.5 × 0.5 × 1 = 0.25, union 1.75.
        let (a, b) = (unit_cube([0.0; 3]), unit_cube([0.5, 0.5, 0.0]));
        assert!(close(iou_3d(&a, &b), 0.25 / 1.75));
    }

    #[test]
    fn square_rotated_by_45_degrees_over_itself() {
        // Unit square ∩ the same square turned 45°: a regular octagon of
        // area 2(√2 − 1) ≈ 0.828427.
        let a = unit_cube([0.0; 3]);
        let b = Box3 {
            yaw: FRAC_PI_4,
            ..a
        };
        let octagon = 2.0 * (core::f32::consts::SQRT_2 - 1.0);
        assert!(close(iou_bev(&a, &b), octagon / (2.0 - octagon)));
        assert!(close(iou_3d(&a, &b), octagon / (2.0 - octagon)));
    }

    #[test]
    fn a_half_turn_is_the_same_box() {
        let a = Box3::new([1.0, 2.0, 0.3], 0.5, 0.9, 1.7, 0.4);
        let b = Box3 { yaw: 0.4 + PI, ..a };
        assert!(close(iou_3d(&a, &b), 1.0));
    }

    #[test]
    fn nested_boxes_give_volume_ratio() {
        let outer = Box3::new([0.0; 3], 2.0, 2.0, 2.0, 0.3);
        let inner = Box3::new([0.1, -0.1, 0.2], 1.0, 1.0, 1.0, 1.1);
        assert!(close(iou_3d(&outer, &inner), 1.0 / 8.0));
        assert!(close(iou_bev(&outer, &inner), 1.0 / 4.0));
    }

    #[test]
    fn heights_differ_true_vertical_overlap() {
        // a spans z ∈ [-1, 1], b spans [0, 1]: overlap 1 (Open3DSOT's quirk
        // would give [-2, 0] ∩ [-0.5, 0.5] = 0.5).
        let a = Box3::new([0.0; 3], 1.0, 1.0, 2.0, 0.0);
        let b = Box3::new([0.0, 0.0, 0.5], 1.0, 1.0, 1.0, 0.0);
        assert!(close(iou_3d(&a, &b), 0.5));
    }

    #[test]
    fn disjoint_and_touching_boxes_give_zero() {
        let a = unit_cube([0.0; 3]);
        assert_eq!(iou_3d(&a, &unit_cube([3.0, 0.0, 0.0])), 0.0);
        assert_eq!(iou_3d(&a, &unit_cube([1.0, 0.0, 0.0])), 0.0);
        assert_eq!(iou_3d(&a, &unit_cube([0.0, 0.0, 1.0])), 0.0);
        assert_eq!(iou_bev(&a, &unit_cube([0.0, 5.0, 0.0])), 0.0);
    }

    #[test]
    fn far_from_origin_keeps_precision() {
        let a = Box3::new([1000.0, -2000.0, 3.0], 1.0, 1.0, 1.0, 0.0);
        let b = Box3::new([1000.5, -2000.0, 3.0], 1.0, 1.0, 1.0, 0.0);
        assert!(close(iou_3d(&a, &b), 1.0 / 3.0));
    }

    #[test]
    fn invalid_boxes_give_zero_not_nan() {
        let a = unit_cube([0.0; 3]);
        let broken = [
            Box3 { w: 0.0, ..a },
            Box3 { l: -1.0, ..a },
            Box3 { h: f32::NAN, ..a },
            Box3 {
                yaw: f32::INFINITY,
                ..a
            },
            Box3 {
                center: [f32::NAN, 0.0, 0.0],
                ..a
            },
        ];
        for b in broken {
            assert_eq!(iou_3d(&a, &b), 0.0);
            assert_eq!(iou_3d(&b, &b), 0.0);
            assert_eq!(iou_bev(&b, &a), 0.0);
        }
        // Sizes so large the volumes overflow: still a number in [0, 1].
        let huge = Box3::new([0.0; 3], 1e30, 1e30, 1e30, 0.1);
        let v = iou_3d(&huge, &a);
        assert!((0.0..=1.0).contains(&v));
    }

    #[test]
    fn center_distance_is_euclidean_and_infinite_for_nan() {
        let (a, b) = (unit_cube([0.0; 3]), unit_cube([3.0, 4.0, 12.0]));
        assert!(close(center_distance(&a, &b), 13.0));
        let nan = unit_cube([f32::NAN, 0.0, 0.0]);
        assert_eq!(center_distance(&a, &nan), f32::INFINITY);
    }

    #[test]
    fn swapping_arguments_gives_the_same_bits() {
        let a = Box3::new([0.1, 0.2, 0.0], 0.7, 1.3, 1.0, 0.3);
        let b = Box3::new([0.4, -0.1, 0.2], 0.5, 1.1, 1.4, -0.9);
        assert_eq!(iou_3d(&a, &b).to_bits(), iou_3d(&b, &a).to_bits());
        assert_eq!(iou_bev(&a, &b).to_bits(), iou_bev(&b, &a).to_bits());
    }
}
