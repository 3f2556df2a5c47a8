//! A second person pasted beside the target (`Augment::distractor`).
//!
//! The shipped model loses a pedestrian walking 0.65 m beside another (KITTI-resim scene 17,
//! track 7): its proposals slide onto the neighbour. The training folders seldom show two
//! people that close, so nothing taught the network to tell them apart by the template. A
//! pasted neighbour does: its points are background, the seeds on it are negatives.
//!
//! The neighbour is another tracklet's person, taken from a frame where the LiDAR saw it with
//! about as many points as it sees the target (so it looks as the sensor at hand would see a
//! person there), turned about the sensor to its new bearing, so its visible side still faces
//! the sensor. It stands on the target's ground.

use pvtrack_geometry::{Box3, Isometry, Point};

use super::data::{TrackFrame, Tracklet};
use super::sample::unit;
use crate::rng::SplitMix64;

/// Closest and farthest centre-to-centre gap of the pasted person (m).
pub const GAP: (f32, f32) = (0.55, 1.2);

/// Donor draws tried before giving up on this sample.
const DRAWS: usize = 16;

/// Horizontal distance from the sensor.
fn range(b: &Box3) -> f32 {
    libm::hypotf(b.center[0], b.center[1])
}

/// Points of `points` that make the person in `b`: inside the box, above its bottom 10 cm
/// (the ground under the feet).
fn person_points<'p>(points: &'p [Point], b: &'p Box3) -> impl Iterator<Item = &'p Point> + 'p {
    let floor = b.center[2] - 0.5 * b.h + 0.1;
    points
        .iter()
        .filter(move |p| p.z >= floor && b.contains(p, 1.0, 0.05))
}

/// Whether two point counts are alike: neither more than twice the other plus a few.
fn alike(a: usize, b: usize) -> bool {
    2 * a.min(b) + 4 >= a.max(b)
}

/// A frame of another tracklet whose person has about as many points as `target`'s, or
/// `None` when a few draws find none.
pub fn pick_donor<'t>(
    tracklets: &'t [Tracklet],
    target_tracklet: &Tracklet,
    target: &TrackFrame,
    rng: &mut SplitMix64,
) -> Option<&'t TrackFrame> {
    if tracklets.is_empty() {
        return None;
    }
    let seen = person_points(&target.points, &target.truth).count();
    for _ in 0..DRAWS {
        let t = &tracklets[(rng.next_u64() % tracklets.len() as u64) as usize];
        if t.name == target_tracklet.name || t.frames.is_empty() {
            continue;
        }
        let f = &t.frames[(rng.next_u64() % t.frames.len() as u64) as usize];
        if alike(person_points(&f.points, &f.truth).count(), seen) {
            return Some(f);
        }
    }
    None
}

/// The donor's person (its box's points, minus the bottom 10 cm of ground) moved to stand
/// `gap` from `target` at bearing `bearing` (rad, sensor frame), feet level with the target's.
/// Points that would fall inside the target's box are left out, so the target's labels stay
/// its own.
pub fn pasted(donor: &TrackFrame, target: &Box3, gap: f32, bearing: f32) -> Vec<Point> {
    let d = donor.truth;
    let place = [
        target.center[0] + gap * libm::cosf(bearing),
        target.center[1] + gap * libm::sinf(bearing),
    ];
    let turn = libm::atan2f(place[1], place[0]) - libm::atan2f(d.center[1], d.center[0]);
    let along = libm::hypotf(place[0], place[1]) - range(&d);
    let heading = libm::atan2f(place[1], place[0]);
    let lift = (target.center[2] - 0.5 * target.h) - (d.center[2] - 0.5 * d.h);
    let motion = Isometry::translation(
        along * libm::cosf(heading),
        along * libm::sinf(heading),
        lift,
    ) * Isometry::rotation(nalgebra::Vector3::new(0.0, 0.0, turn));
    person_points(&donor.points, &d)
        .map(|p| p.transformed(&motion))
        .filter(|p| !target.contains(p, 1.0, 0.05))
        .collect()
}

/// A neighbour for the sample of `target` in `target_tracklet`, or nothing when no donor fits:
/// the gap and bearing drawn uniformly.
pub fn neighbour(
    tracklets: &[Tracklet],
    target_tracklet: &Tracklet,
    target: &TrackFrame,
    rng: &mut SplitMix64,
) -> Vec<Point> {
    let Some(donor) = pick_donor(tracklets, target_tracklet, target, rng) else {
        return Vec::new();
    };
    let gap = GAP.0 + (GAP.1 - GAP.0) * unit(rng);
    let bearing = rng.uniform(core::f32::consts::PI);
    pasted(donor, &target.truth, gap, bearing)
}
