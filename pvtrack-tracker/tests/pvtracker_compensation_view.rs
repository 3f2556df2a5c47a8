//! While compensating, the network sees the view it was trained on until the region has
//! actually grown: a missed scan alone must not widen the token grid's view box to the whole
//! region (tokens twice as coarse), which made the network miss a person standing right where
//! the box was carried.

#[path = "network_support.rs"]
mod network_support;

use network_support::{lidar_frame, with_tracker};
use pvtrack_geometry::{Box3, Point};
use pvtrack_tracker::config::PROPOSALS;
use pvtrack_tracker::network::Proposal;
use pvtrack_tracker::pvtrack::PvTrackerConfig;
use pvtrack_tracker::{Odometry, SingleTracker, TrackState};

/// A person standing at x = 6: three columns of 40 points from the ground up, and the ground.
fn scan() -> Vec<Point> {
    let mut points = Vec::new();
    network_support::columns(&mut points, 6.0, &[-0.2, 0.0, 0.2]);
    points.extend(network_support::flat_ground());
    points
}

/// Scan by scan while nothing is proposed: whether the search input (points and cells) is
/// the one an ordinary scan around the same box gets, and whether the region has grown.
fn views_while_missing(scans: u64) -> Vec<(bool, bool)> {
    with_tracker(3, PvTrackerConfig::DEFAULT, |tracker| {
        let points = scan();
        let person = Box3::new([6.0, 0.0, -0.85], 0.5, 0.6, 1.7, 0.0);
        tracker.init(&lidar_frame(&points, 0), person).unwrap();
        let odometry = Odometry::default();
        let mut seen = Vec::new();
        for k in 1..=scans {
            let now = lidar_frame(&points, k);
            // An ordinary scan around the same box (nobody walked: a carried box stays put).
            let ordinary = tracker.prepare_at(&now, person, Some(&odometry));
            let ordinary_region = *ordinary.region();
            let (search, _) = tracker.inputs();
            let (ordinary_points, ordinary_cells) = (search.points.to_vec(), search.cells.to_vec());
            // The scan as the tracker prepares it, last, so that it concludes on its own crop.
            let prepared = tracker.prepare(&now, Some(&odometry)).unwrap();
            let region = *prepared.region();
            let (search, _) = tracker.inputs();
            let same = search.points == ordinary_points.as_slice()
                && search.cells == ordinary_cells.as_slice();
            let grown = region.l > ordinary_region.l || region.w > ordinary_region.w;
            seen.push((same, grown));
            // Nothing proposed: the scan is missed.
            let out = tracker.conclude(&now, &prepared, &[Proposal::EMPTY; PROPOSALS]);
            assert_eq!(out.state, TrackState::Compensating, "scan {k}");
        }
        seen
    })
}

#[test]
fn the_view_widens_only_once_the_region_has_grown() {
    let seen = views_while_missing(12);
    // The first scan is an ordinary one; from the second the tracker compensates.
    assert_eq!(seen[0], (true, false));
    let first_grown = seen.iter().position(|&(_, grown)| grown);
    let first_grown = first_grown.expect("twelve misses grow the region");
    assert!(first_grown >= 2, "{seen:?}");
    for &(same, grown) in &seen[..first_grown] {
        assert!(same && !grown, "before the region grows: {seen:?}");
    }
    for &(same, grown) in &seen[first_grown..] {
        assert!(!same && grown, "once it has grown: {seen:?}");
    }
}
