//! The last stage's choices, driven by hand-made proposals through `PvTracker::conclude` (the
//! network's own proposals, from seeded weights, land anywhere): a neighbour beside the person
//! no longer fails every proposal on them, even when they walk faster than the exemption's
//! radius per scan, a found centre takes part of the way from the
//! paced prediction, the range offset moves it away from the sensor, and a person too close
//! for the LiDAR to show their height still passes the size priors.

#[path = "network_support.rs"]
mod network_support;

use network_support::{lidar_frame, with_tracker};
use pvtrack_geometry::{Box3, Point};
use pvtrack_tracker::config::PROPOSALS;
use pvtrack_tracker::network::Proposal;
use pvtrack_tracker::pvtrack::{person_sized, PvTrackerConfig, Sight};
use pvtrack_tracker::{Odometry, SingleTracker, TrackOutput, TrackState};

/// Columns of points 1.7 m tall at `x`, one per `ys`, and flat ground around them.
fn scene(x: f32, ys: &[f32]) -> Vec<Point> {
    let mut points = Vec::new();
    network_support::columns(&mut points, x, ys);
    points.extend(network_support::flat_ground());
    points
}

/// The person, 0.7 m across (arms swinging), at x = 6.
const PERSON: [f32; 3] = [-0.35, 0.0, 0.35];
/// The person and a neighbour walking beside them, 0.9 m to their left.
const PAIR: [f32; 5] = [-0.35, 0.0, 0.35, 0.85, 0.9];

fn proposal(x: f32, y: f32, score: f32) -> Proposal {
    Proposal {
        center: [x, y, 0.0],
        yaw: 0.0,
        score,
    }
}

/// `given` first, the rest empty.
fn proposals(given: &[Proposal]) -> [Proposal; PROPOSALS] {
    let mut all = [Proposal::EMPTY; PROPOSALS];
    all[..given.len()].copy_from_slice(given);
    all
}

/// Starts on the person at (6, 0) and concludes one scan of `points` per entry of `scans`
/// with those proposals (region frame); the outputs.
fn conclude_scans(
    config: PvTrackerConfig,
    points: &[Point],
    scans: &[&[Proposal]],
) -> Vec<TrackOutput> {
    let first = Box3::new([6.0, 0.0, -0.85], 0.5, 0.6, 1.7, 0.0);
    conclude_from(config, first, points, scans)
}

/// As [`conclude_scans`], starting on `first`.
fn conclude_from(
    config: PvTrackerConfig,
    first: Box3,
    points: &[Point],
    scans: &[&[Proposal]],
) -> Vec<TrackOutput> {
    conclude_each(
        config,
        first,
        points,
        scans.iter().map(|given| (points, *given)),
    )
}

/// Starts on `first` in a scan of `start` and concludes one scan per `(points, proposals)`,
/// 0.1 s apart; the outputs.
fn conclude_each<'a>(
    config: PvTrackerConfig,
    first: Box3,
    start: &[Point],
    scans: impl Iterator<Item = (&'a [Point], &'a [Proposal])>,
) -> Vec<TrackOutput> {
    with_tracker(5, config, |tracker| {
        tracker.init(&lidar_frame(start, 0), first).unwrap();
        let mut outputs = Vec::new();
        for (t, (points, given)) in scans.enumerate() {
            let now = lidar_frame(points, t as u64 + 1);
            let prepared = tracker.prepare(&now, Some(&Odometry::default())).unwrap();
            outputs.push(tracker.conclude(&now, &prepared, &proposals(given)));
        }
        outputs
    })
}

/// The network's centre as it is: no smoothing, no range offset.
const RAW: PvTrackerConfig = PvTrackerConfig {
    centre_gain: 1.0,
    range_offset: 0.0,
    ..PvTrackerConfig::DEFAULT
};

#[test]
fn a_neighbour_beside_the_person_no_longer_fails_every_proposal() {
    let pair = scene(6.0, &PAIR);
    let on_target = proposal(0.05, 0.0, 0.9);
    let on_neighbour = proposal(0.0, 0.875, 0.8);
    let both: &[Proposal] = &[on_target, on_neighbour];

    // Without the exemption the window around the person holds the pair, too wide for one,
    // while the one around the neighbour reaches only half of the person: the answer jumps to
    // the neighbour. This is the switch seen on KITTI-resim scene 17.
    // (A negative or NaN radius exempts nothing either.)
    for radius in [0.0, -0.25, f32::NAN] {
        let strict = PvTrackerConfig {
            footprint_exempt_radius: radius,
            ..RAW
        };
        let out = conclude_scans(strict, &pair, &[both]);
        assert_eq!(out[0].state, TrackState::Tracking, "{radius}: {out:?}");
        assert!(
            (out[0].bbox.center[1] - 0.875).abs() < 1e-4,
            "{radius}: {out:?}"
        );
    }

    // With it the proposal where the person was passes by height; the answer stays on them.
    let out = conclude_scans(RAW, &pair, &[both]);
    assert_eq!(out[0].state, TrackState::Tracking, "{out:?}");
    let [x, y, _] = out[0].bbox.center;
    assert!((x - 6.05).abs() < 1e-4 && y.abs() < 1e-4, "{out:?}");

    // Only within the radius (0.25 m): the same person 0.3 m off the last position has to
    // be person-sized again, and fails.
    let off = [proposal(0.3, 0.0, 0.95), on_neighbour];
    let out = conclude_scans(RAW, &pair, &[&off]);
    assert!((out[0].bbox.center[1] - 0.875).abs() < 1e-4, "{out:?}");
}

#[test]
fn a_found_centre_takes_part_of_the_way_from_the_paced_prediction() {
    let person = scene(6.0, &PERSON);
    let still = proposal(0.0, 0.0, 0.9);
    let ahead = proposal(0.1, 0.0, 0.9);
    let x_of = |out: &[TrackOutput]| out.iter().map(|o| o.bbox.center[0]).collect::<Vec<_>>();

    // The first update has no pace yet: the network's centre as it is. The second is
    // predicted still (one centre so far) and takes 0.8 of its 0.1 m.
    let gain = PvTrackerConfig {
        centre_gain: 0.8,
        ..RAW
    };
    let smoothed = x_of(&conclude_scans(gain, &person, &[&[still], &[ahead]]));
    assert!((smoothed[0] - 6.0).abs() < 1e-4, "{smoothed:?}");
    assert!((smoothed[1] - 6.08).abs() < 1e-4, "{smoothed:?}");
    // Gain 1, and gains outside [0, 1) or NaN, leave the network's centre as it is.
    for gain in [1.0, 1.5, -0.5, f32::NAN] {
        let config = PvTrackerConfig {
            centre_gain: gain,
            ..RAW
        };
        let raw = x_of(&conclude_scans(config, &person, &[&[still], &[ahead]]));
        assert!((raw[1] - 6.1).abs() < 1e-4, "{gain}: {raw:?}");
    }

    // Right after a missed scan the pace is a guess: the network's centre is taken whole.
    // The box is carried 0.08 m (the one step so far) into the scan after the miss, and the
    // proposal 0.1 m ahead of that is the answer (smoothed, it would be 6.256).
    let out = conclude_scans(gain, &person, &[&[still], &[ahead], &[], &[ahead]]);
    assert_eq!(out[2].state, TrackState::Compensating, "{out:?}");
    assert_eq!(out[3].state, TrackState::Tracking, "{out:?}");
    assert!((out[3].bbox.center[0] - 6.26).abs() < 1e-4, "{out:?}");
}

#[test]
fn a_range_offset_moves_the_found_centre_along_the_line_from_the_sensor() {
    // The person is 6 m ahead of the LiDAR (at the origin): away from it is +x.
    let person = scene(6.0, &PERSON);
    let side = proposal(0.0, 0.2, 0.9);
    for (offset, expected) in [(0.04, 6.04), (-0.04, 5.96), (0.0, 6.0), (f32::NAN, 6.0)] {
        let config = PvTrackerConfig {
            range_offset: offset,
            ..RAW
        };
        let out = conclude_scans(config, &person, &[&[proposal(0.0, 0.0, 0.9)]]);
        assert!(
            (out[0].bbox.center[0] - expected).abs() < 1e-4,
            "{offset}: {out:?}"
        );
        assert!(out[0].bbox.center[1].abs() < 1e-4, "{offset}: {out:?}");
    }
    // A centre off the axis moves along its own line from the sensor, by the same length.
    let config = PvTrackerConfig {
        range_offset: 0.05,
        ..RAW
    };
    let out = conclude_scans(config, &person, &[&[side]])[0].bbox.center;
    let plain = conclude_scans(RAW, &person, &[&[side]])[0].bbox.center;
    let (r, r0) = (out[0].hypot(out[1]), plain[0].hypot(plain[1]));
    assert!((r - r0 - 0.05).abs() < 1e-4, "{out:?} vs {plain:?}");
    assert!((out[1] / out[0] - plain[1] / plain[0]).abs() < 1e-5);
}

#[test]
fn a_person_too_close_for_the_lidar_to_show_their_height_is_still_found() {
    use network_support::{vlp16_scan, MAST};
    // 1.6 m from a VLP-16 on a 0.65 m mast the rings span 0.22–1.08 m of a 1.7 m person:
    // shorter than a person, but all of them the LiDAR can see there.
    let person = vlp16_scan(1.6, 1.7);
    let at = [1.6, 0.0, 0.85 - MAST];
    let sight = Sight::of(&person);
    assert!(
        !person_sized(&person, &at, 0.0, &Sight::UNBOUNDED),
        "shorter than a person"
    );
    assert!(person_sized(&person, &at, 0.0, &sight));
    // Low clutter is no taller for being close (the tree behind shows the band's top).
    let low = vlp16_scan(1.6, 0.6);
    assert_eq!(Sight::of(&low), sight);
    assert!(!person_sized(&low, &at, 0.0, &sight));

    // The tracker finds them there (the answer 0.05 m on), where it found nobody before.
    let first = Box3::new([1.6, 0.0, 0.85 - MAST], 0.5, 0.6, 1.7, 0.0);
    let on_person = proposal(0.05, 0.0, 0.9);
    let out = conclude_from(RAW, first, &person, &[&[on_person]]);
    assert_eq!(out[0].state, TrackState::Tracking, "{out:?}");
    assert!((out[0].bbox.center[0] - 1.65).abs() < 1e-4, "{out:?}");
    let out = conclude_from(RAW, first, &low, &[&[on_person]]);
    assert_eq!(out[0].state, TrackState::Compensating, "{out:?}");
}

#[test]
fn the_exemption_follows_a_fast_walker_past_their_last_position() {
    // Someone jogging at 2.8 m/s leaves their last position by 0.28 m a scan, more than the
    // exemption's 0.25 m. Alone for four scans, then a neighbour jogs beside them.
    let step = 0.28;
    let scans: Vec<(Vec<Point>, Vec<Proposal>)> = (1..=8)
        .map(|k| {
            let x = 6.0 + step * k as f32;
            let people: &[f32] = if k <= 4 { &PERSON } else { &PAIR };
            // Region frame: centred on the last answer, one step behind the person.
            let mut given = vec![proposal(step, 0.0, 0.9)];
            if k > 4 {
                given.push(proposal(step, 0.875, 0.8));
            }
            (scene(x, people), given)
        })
        .collect();
    let first = Box3::new([6.0, 0.0, -0.85], 0.5, 0.6, 1.7, 0.0);
    let start = scene(first.center[0], &PERSON);
    let each = scans.iter().map(|(p, g)| (p.as_slice(), g.as_slice()));
    let out = conclude_each(RAW, first, &start, each);
    // Where the pace puts them, the proposal on the person passes by height, as it would
    // standing still; measured from where they were, it would have to be person-sized, fail
    // with the neighbour in the window, and the answer would jump to the neighbour.
    for (k, o) in out.iter().enumerate() {
        let x = 6.0 + step * (k + 1) as f32;
        assert_eq!(o.state, TrackState::Tracking, "scan {}: {o:?}", k + 1);
        let [cx, cy, _] = o.bbox.center;
        assert!(
            (cx - x).abs() < 1e-3 && cy.abs() < 1e-3,
            "scan {}: {o:?}",
            k + 1
        );
    }
}
