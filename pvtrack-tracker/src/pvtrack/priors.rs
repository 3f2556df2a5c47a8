//! The Human-aware Proposal Network's size priors: whether a proposal's supporting points are
//! person-sized.

use pvtrack_geometry::Point;

use crate::config::*;

/// Whether the supporting points of a proposal are person-sized: the points of `crop` (region
/// frame) in a [`PRIOR_WINDOW`] footprint around `center`, above the local ground (the lowest
/// point of their third of the window plus [`PRIOR_GROUND_CLEARANCE`], when the column is
/// person-tall) and below a person's height over it. Partial scans (few points) only have to respect the upper limits.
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
    // The ground, cell by cell (3 × 3 over the window), so a slope's uphill ground does not
    // count as support; a cell without points takes the window's lowest.
    let cell = |q: &[f32; 3]| -> usize {
        let index = |v: f32| (((v + half) / PRIOR_WINDOW * 3.0) as usize).min(2);
        index(q[0]) * 3 + index(q[1])
    };
    let mut ground = [f32::INFINITY; 9];
    let (mut lowest, mut highest) = (f32::INFINITY, f32::NEG_INFINITY);
    for q in crop.iter().filter_map(footprint) {
        let g = &mut ground[cell(&q)];
        *g = g.min(q[2]);
        lowest = lowest.min(q[2]);
        highest = highest.max(q[2]);
    }
    for g in &mut ground {
        if !g.is_finite() {
            *g = lowest;
        }
    }
    // Only a column as tall as a person can stand on visible ground; a thin band of points
    // (a partial scan) keeps all its points.
    let clearance = if highest - lowest >= PRIOR_HEIGHT.0 {
        PRIOR_GROUND_CLEARANCE
    } else {
        0.0
    };
    let mut count = 0usize;
    let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
    for q in crop.iter().filter_map(footprint) {
        let bottom = ground[cell(&q)] + clearance;
        if q[2] < bottom || q[2] > bottom + PRIOR_HEIGHT.1 + PRIOR_SLACK {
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

/// The ground under a person standing at `center` (region frame): the lowest point of `crop`
/// within [`GROUND_RADIUS`] of it horizontally, when the column above that point is
/// person-tall (so the ground, not a partial scan's lowest body point, was seen). Persons stand
/// on the ground: the tracker puts the box's bottom there rather than trusting the network's
/// vertical offset, which is its least accurate output.
pub fn ground_under(crop: &[Point], center: &[f32; 3]) -> Option<f32> {
    let r2 = GROUND_RADIUS * GROUND_RADIUS;
    let (lowest, highest) = crop
        .iter()
        .filter(|p| {
            let (dx, dy) = (p.x - center[0], p.y - center[1]);
            dx * dx + dy * dy <= r2
        })
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), p| {
            (l.min(p.z), h.max(p.z))
        });
    (highest - lowest >= PRIOR_HEIGHT.0).then_some(lowest)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn column(bottom: f32, top: f32, at: [f32; 2]) -> impl Iterator<Item = Point> {
        (0..40).map(move |i| {
            let z = bottom + (top - bottom) * i as f32 / 39.0;
            Point::new(at[0] + 0.1 * (i % 3) as f32, at[1], z, 0.0)
        })
    }

    #[test]
    fn the_ground_is_the_lowest_point_under_a_standing_person() {
        let mut crop: Vec<Point> = column(-1.6, 0.1, [0.0, 0.0]).collect();
        crop.push(Point::new(0.4, 0.2, -1.72, 0.0)); // ground beside the feet
        crop.push(Point::new(2.0, 0.0, -3.0, 0.0)); // a ditch farther away
        assert_eq!(ground_under(&crop, &[0.0, 0.0, -0.8]), Some(-1.72));
    }

    #[test]
    fn a_person_on_a_steep_slope_is_person_sized() {
        // Ground rising 0.3 m per metre along x, the person standing at the origin on it.
        let mut crop: Vec<Point> = column(-1.7, 0.0, [0.0, 0.0]).collect();
        for i in -9..=9 {
            for j in -9..=9 {
                let (x, y) = (i as f32 * 0.1, j as f32 * 0.1);
                crop.push(Point::new(x, y, -1.75 + 0.3 * x, 0.0));
            }
        }
        assert!(person_sized(&crop, &[0.0, 0.0, -0.85], 0.0));
        // Flat ground only (no person): nothing stands there.
        let flat: Vec<Point> = crop[40..]
            .iter()
            .map(|p| Point::new(p.x, p.y, -1.75, 0.0))
            .collect();
        assert!(!person_sized(&flat, &[0.0, 0.0, -0.85], 0.0));
    }

    #[test]
    fn a_partial_scan_gives_no_ground() {
        let crop: Vec<Point> = column(-0.5, 0.1, [0.0, 0.0]).collect();
        assert_eq!(ground_under(&crop, &[0.0, 0.0, -0.8]), None);
        assert_eq!(ground_under(&[], &[0.0, 0.0, 0.0]), None);
    }
}
