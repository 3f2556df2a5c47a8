//! The Human-aware Proposal Network's size priors: whether a proposal's supporting points are
//! person-sized.

use pvtrack_geometry::Point;

use crate::config::*;

/// Whether the supporting points of a proposal are person-sized: the points of `crop` (region
/// frame) in a [`PRIOR_WINDOW`] footprint around `center`, above the local ground (the window's
/// lowest point plus [`PRIOR_GROUND_CLEARANCE`], when the column is person-tall) and below a
/// person's height over it. Partial scans (few points) only have to respect the upper limits.
pub fn person_sized(crop: &[Point], center: &[f32; 3], yaw: f32) -> bool {
    let (s, c) = (libm::sinf(yaw), libm::cosf(yaw));
    let half = 0.5 * PRIOR_WINDOW;
    // (along the heading, across it, height) of `p` if it is in the footprint.
    let footprint = |p: &Point| {
        let (dx, dy) = (p.x - center[0], p.y - center[1]);
        let along = c * dx + s * dy;
        let across = -s * dx + c * dy;
        (along.abs() <= half && across.abs() <= half).then_some([along, across, p.z])
    };
    let (lowest, highest) = crop
        .iter()
        .filter_map(footprint)
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), p| {
            (l.min(p[2]), h.max(p[2]))
        });
    // Only a column as tall as a person can stand on visible ground; a thin band of points
    // (a partial scan) keeps all its points.
    let clearance = if highest - lowest >= PRIOR_HEIGHT.0 {
        PRIOR_GROUND_CLEARANCE
    } else {
        0.0
    };
    let (bottom, top) = (
        lowest + clearance,
        lowest + clearance + PRIOR_HEIGHT.1 + PRIOR_SLACK,
    );
    let mut count = 0usize;
    let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
    for q in crop.iter().filter_map(footprint) {
        if q[2] < bottom || q[2] > top {
            continue;
        }
        count += 1;
        for k in 0..3 {
            lo[k] = lo[k].min(q[k]);
            hi[k] = hi[k].max(q[k]);
        }
    }
    if count == 0 {
        return false;
    }
    let extent = |k: usize| hi[k] - lo[k];
    // The narrower footprint extent is the width, whatever the proposal's heading.
    let (width, length, tall) = (
        extent(0).min(extent(1)),
        extent(0).max(extent(1)),
        extent(2),
    );
    let upper = width <= PRIOR_WIDTH.1 + PRIOR_FOOTPRINT_SLACK
        && length <= PRIOR_LENGTH.1 + PRIOR_FOOTPRINT_SLACK
        && tall <= PRIOR_HEIGHT.1 + PRIOR_SLACK;
    let full_scan = count >= PRIOR_FULL_SCAN_POINTS;
    // The lowest clearance is cut away with the ground: allow for it in the height.
    let lower = length >= PRIOR_WIDTH.0 && tall + clearance >= PRIOR_HEIGHT.0;
    upper && (!full_scan || lower)
}
