//! Is the person hidden where they should be? Someone passing between the LiDAR and the person
//! takes away the person's returns for a few scans while a neighbour beside them stays in
//! sight, and the network then answers on the neighbour with full confidence (KITTI-resim
//! scene 17, track 7: 1 return in its box at frame 32, 0 at frame 38, its neighbour 0.65 m away
//! in full view). A miss is the right answer then: the compensation carries the box at the
//! person's pace and the template keeps the person. While the person is only partly hidden,
//! the network's answer counts for less against the pace (track 4 of the same scene: a
//! passer-by in front leaves it 300 of its 600 returns for three scans, and the answers lean
//! onto the passer-by).
//!
//! Hidden means both: fewer returns where the pace puts the person than they have had lately
//! ([`thinned`]), and returns *in front of* that place along the same lines of sight
//! ([`covered`]) — an occluder, not a person who walked elsewhere.

use pvtrack_geometry::{Box3, Point};

use crate::config::PRIOR_GROUND_CLEARANCE;

/// How much nearer than the person's box an occluder must be (m): a return just in front of
/// the person is their own near side.
pub const OCCLUDER_GAP: f32 = 0.5;

/// Returns the person must have had lately before a hole in them means anything.
pub const MIN_SUPPORT: f32 = 8.0;

/// Scans found in a row before the pace is trusted to say where the person is: after misses,
/// or a wrong answer the misses came with, the pace is a guess. A single miss in a run (a dip
/// in the response) does not end the run; a second in a row does.
pub const MIN_FOUND_IN_ROW: u32 = 5;

/// Scans in a row the box is carried through a hole before the network's answer stands again
/// (1.5 s at 10 Hz): someone passing in front is gone by then, and a person standing behind a
/// wall should not be walked on through it forever.
pub const MAX_HELD_SCANS: u32 = 15;

/// Metres added to each side of the footprint where returns are counted: the pace is a guess
/// by a few centimetres, and a person half outside the box is not a hole.
pub const SUPPORT_MARGIN: f32 = 0.1;

/// Each found scan, the usual returns fall by this factor unless the scan's returns are more:
/// a peak that fades, so the few scans in which an occluder slides over the person do not
/// lower it before the person is gone.
pub const USUAL_FADE: f32 = 0.9;

/// The usual returns after a found scan with `returns`, from `usual` before it.
pub fn usual_support(usual: f32, returns: usize) -> f32 {
    (returns as f32).max(USUAL_FADE * usual)
}

/// Points of `crop` (region frame) inside the footprint of `b` (region frame; its heading is
/// the region's) grown by [`SUPPORT_MARGIN`], above the ground clearance: the returns the
/// person at `b` gives.
pub fn support(crop: &[Point], b: &Box3) -> usize {
    let [cx, cy, cz] = b.center;
    let (hl, hw) = (0.5 * b.l + SUPPORT_MARGIN, 0.5 * b.w + SUPPORT_MARGIN);
    let (low, high) = (cz - 0.5 * b.h + PRIOR_GROUND_CLEARANCE, cz + 0.5 * b.h);
    crop.iter()
        .filter(|p| (p.x - cx).abs() <= hl && (p.y - cy).abs() <= hw && p.z >= low && p.z <= high)
        .count()
}

/// Points of `scan` (sensor frame, the LiDAR at the origin) between the LiDAR and the box `b`
/// (same frame): inside the box's window of bearings and elevations (above its ground
/// clearance), more than [`OCCLUDER_GAP`] nearer than its centre.
pub fn occluders(scan: &[Point], b: &Box3) -> usize {
    let [cx, cy, cz] = b.center;
    let range = libm::sqrtf(cx * cx + cy * cy);
    if !range.is_finite() || range <= OCCLUDER_GAP {
        return 0;
    }
    // The bearing window's half-width, as a tangent: the footprint's half diagonal at range.
    let reach = 0.5 * libm::sqrtf(b.l * b.l + b.w * b.w);
    let tan_half = reach / range;
    // Elevation window as slopes z / r.
    let (low, high) = (
        (cz - 0.5 * b.h + PRIOR_GROUND_CLEARANCE) / range,
        (cz + 0.5 * b.h) / range,
    );
    let nearer = range - OCCLUDER_GAP;
    scan.iter()
        .filter(|p| {
            let r = libm::sqrtf(p.x * p.x + p.y * p.y);
            // NaN fails every compare.
            if !(r > 0.1 && r < nearer) {
                return false;
            }
            let along = cx * p.x + cy * p.y;
            let across = cx * p.y - cy * p.x;
            along > 0.0 && across.abs() <= tan_half * along && p.z >= low * r && p.z <= high * r
        })
        .count()
}

/// Whether `support` returns (crop units) are a hole in a person who has had `usual` lately:
/// fewer than two thirds of them, after at least [`MIN_SUPPORT`]. A third missing already
/// turns the network's answers toward whatever hides the rest (the fractions tried:
/// `docs/results-log.md`, section 9).
pub fn thinned(support: usize, usual: f32) -> bool {
    usual >= MIN_SUPPORT && (support as f32) * 3.0 < 2.0 * usual
}

/// Whether `occluders` returns in front cover a person who has had `usual` lately: at least a
/// third as many (a LiDAR's returns per degree are the same at any range, so an occluder
/// covering the person gives about as many as the person did).
pub fn covered(occluders: usize, usual: f32) -> bool {
    (occluders as f32) * 3.0 >= usual
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A person-sized box 10 m ahead of the LiDAR, on ground 1.7 m below it.
    const PERSON: Box3 = Box3 {
        center: [10.0, 0.0, -0.85],
        w: 0.5,
        l: 0.6,
        h: 1.7,
        yaw: 0.0,
    };

    fn at(x: f32, y: f32, z: f32) -> Point {
        Point::new(x, y, z, 0.0)
    }

    #[test]
    fn occluders_stand_in_front_within_the_persons_window() {
        let scan = [
            at(5.0, 0.0, -0.4),           // in front, on the line of sight: counted
            at(5.0, 0.1, 0.0),            // in front, within the bearing window: counted
            at(9.8, 0.0, -0.4),           // the person's own near side: not
            at(12.0, 0.0, -0.4),          // behind: not
            at(5.0, 0.5, -0.4),           // in front but beside the window: not
            at(5.0, 0.0, -1.7),           // the ground in front, below the window: not
            at(5.0, 0.0, 1.0),            // above the window: not
            at(-5.0, 0.0, -0.4),          // behind the LiDAR: not
            at(f32::NAN, 0.0, -0.4),      // not a point: not
            at(5.0, f32::INFINITY, -0.4), // nor this
        ];
        assert_eq!(occluders(&scan, &PERSON), 2);
        // A box on top of the LiDAR has nothing in front of it.
        let here = Box3 {
            center: [0.2, 0.0, -0.85],
            ..PERSON
        };
        assert_eq!(occluders(&scan, &here), 0);
    }

    #[test]
    fn support_counts_the_footprint_and_its_margin_above_the_ground() {
        let b = Box3 {
            center: [0.0, 0.0, 0.0],
            ..PERSON
        };
        let crop = [
            at(0.0, 0.0, 0.0),
            at(0.3 + SUPPORT_MARGIN - 0.01, 0.0, 0.5), // inside the margin
            at(0.3 + SUPPORT_MARGIN + 0.01, 0.0, 0.5), // beyond it
            at(0.0, 0.25 + SUPPORT_MARGIN + 0.01, 0.5),
            at(0.0, 0.0, -0.85 + PRIOR_GROUND_CLEARANCE - 0.01), // ground
            at(0.0, 0.0, 0.86),                                  // above the head
            at(f32::NAN, 0.0, 0.0),
        ];
        assert_eq!(support(&crop, &b), 2);
    }

    #[test]
    fn a_hole_is_a_third_of_the_usual_returns_missing_covered_by_a_third_in_front() {
        assert!(thinned(19, 30.0));
        assert!(!thinned(20, 30.0));
        // Too few returns lately to tell a hole from noise.
        assert!(!thinned(0, MIN_SUPPORT - 1.0));
        assert!(covered(10, 30.0));
        assert!(!covered(9, 30.0));
        // The usual count takes a larger scan at once and fades after a smaller one.
        assert_eq!(usual_support(30.0, 50), 50.0);
        assert_eq!(usual_support(30.0, 10), 30.0 * USUAL_FADE);
        assert_eq!(usual_support(0.0, 12), 12.0);
    }
}
