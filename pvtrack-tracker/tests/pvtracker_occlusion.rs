//! The occlusion hold (`PvTrackerConfig::occlusion_radius`), driven by hand-made proposals
//! through `PvTracker::conclude`: a person walking toward the LiDAR with a neighbour beside
//! them is hidden for a few scans by something between them and the LiDAR, while the only
//! proposal is on the neighbour. The box is carried at the person's pace instead, and only
//! when the person's returns are gone *and* something stands in front of them. While only part
//! of them is hidden, the network's answer counts for less against the pace.

#[path = "network_support.rs"]
mod network_support;

use network_support::{columns, lidar_frame, with_tracker};
use pvtrack_geometry::{Box3, Point};
use pvtrack_tracker::config::PROPOSALS;
use pvtrack_tracker::network::Proposal;
use pvtrack_tracker::pvtrack::occlusion::{MAX_HELD_SCANS, MIN_FOUND_IN_ROW};
use pvtrack_tracker::pvtrack::{Ablation, PvTrackerConfig};
use pvtrack_tracker::{Odometry, SingleTracker, TrackOutput, TrackState};

/// Metres the person walks toward the LiDAR each scan.
const PACE: f32 = 0.1;
/// Where the neighbour walks beside the person (y), metres.
const NEIGHBOUR: [f32; 3] = [0.5, 0.65, 0.8];

/// The person's three columns (y), metres.
const PERSON: [f32; 3] = [-0.35, 0.0, 0.35];

/// Scan `t`: the pair at x = 6 − PACE·t, the person left out when `hidden`, and a post 0.3 m
/// wide at x = 3 (between the LiDAR and them) when `occluder`.
fn scan(t: usize, hidden: bool, occluder: bool) -> Vec<Point> {
    scan_showing(t, if hidden { &[] } else { &PERSON }, occluder)
}

/// Scan `t` as [`scan`], with only the person's columns at `shown` (y) in sight.
fn scan_showing(t: usize, shown: &[f32], occluder: bool) -> Vec<Point> {
    let x = 6.0 - PACE * t as f32;
    let mut points = Vec::new();
    columns(&mut points, x, shown);
    columns(&mut points, x, &NEIGHBOUR);
    if occluder {
        columns(&mut points, 3.0, &[-0.15, -0.075, 0.0, 0.075, 0.15]);
    }
    points.extend(network_support::flat_ground());
    points
}

/// The proposal on the person (region frame: centred on the last box, one step behind them).
fn on_person() -> Proposal {
    Proposal {
        center: [-PACE, 0.0, 0.0],
        yaw: 0.0,
        score: 0.95,
    }
}

/// The proposal on the neighbour beside them.
fn on_neighbour() -> Proposal {
    Proposal {
        center: [-PACE, 0.65, 0.0],
        yaw: 0.0,
        score: 0.9,
    }
}

/// The network's centre as it is (no smoothing, no range offset), the heading kept (so the
/// region's frame stays the LiDAR's), the hold at 0.3 m.
const RAW: PvTrackerConfig = PvTrackerConfig {
    centre_gain: 1.0,
    walk_gain: 0.0,
    range_offset: 0.0,
    occlusion_radius: 0.3,
    ..PvTrackerConfig::DEFAULT
};

/// Starts on the person at x = 6 and concludes scans 1, 2, … with the given points and
/// proposals; the outputs.
fn run(config: PvTrackerConfig, scans: &[(Vec<Point>, Vec<Proposal>)]) -> Vec<TrackOutput> {
    let timed: Vec<_> = scans
        .iter()
        .enumerate()
        .map(|(k, (points, proposals))| (k + 1, points.clone(), proposals.clone()))
        .collect();
    run_at(config, &timed)
}

/// As [`run`], each scan with its number (its time in tenths of a second): the missing
/// numbers are scans that never arrived.
fn run_at(
    config: PvTrackerConfig,
    scans: &[(usize, Vec<Point>, Vec<Proposal>)],
) -> Vec<TrackOutput> {
    with_tracker(5, config, |tracker| {
        let first_points = scan(0, false, false);
        let first = Box3::new([6.0, 0.0, -0.85], 0.5, 0.6, 1.7, 0.0);
        tracker.init(&lidar_frame(&first_points, 0), first).unwrap();
        let mut outputs = Vec::new();
        for (t, points, given) in scans {
            let now = lidar_frame(points, *t as u64);
            let prepared = tracker.prepare(&now, Some(&Odometry::default())).unwrap();
            let mut all = [Proposal::EMPTY; PROPOSALS];
            all[..given.len()].copy_from_slice(given);
            outputs.push(tracker.conclude(&now, &prepared, &all));
        }
        outputs
    })
}

/// `seen` scans in sight, then `hidden` scans with the person hidden (behind the post when
/// `occluder`) and only the neighbour proposed, then one in sight again.
fn story(seen: usize, hidden: usize, occluder: bool) -> Vec<(Vec<Point>, Vec<Proposal>)> {
    (1..=seen + hidden + 1)
        .map(|t| {
            let gone = t > seen && t <= seen + hidden;
            let proposals = if gone {
                vec![on_neighbour()]
            } else {
                vec![on_person(), on_neighbour()]
            };
            (scan(t, gone, gone && occluder), proposals)
        })
        .collect()
}

fn x_at(t: usize) -> f32 {
    6.0 - PACE * t as f32
}

#[test]
fn a_person_hidden_behind_someone_is_carried_at_their_pace_not_moved_to_the_neighbour() {
    let seen = MIN_FOUND_IN_ROW as usize + 1;
    let out = run(RAW, &story(seen, 4, true));
    for (k, o) in out[..seen].iter().enumerate() {
        assert_eq!(o.state, TrackState::Tracking, "{k}: {o:?}");
    }
    for (k, o) in out.iter().enumerate().skip(seen).take(4) {
        assert_eq!(o.state, TrackState::Compensating, "{k}: {o:?}");
        // Scan k + 1 is where the person walked to: the pace carried the box there.
        assert!((o.bbox.center[0] - x_at(k + 1)).abs() < 1e-3, "{k}: {o:?}");
        assert!(o.bbox.center[1].abs() < 1e-3, "{k}: {o:?}");
    }
    // In sight again, the person's proposal is the answer.
    let last = out.last().unwrap();
    assert_eq!(last.state, TrackState::Tracking, "{last:?}");
    assert!(
        (last.bbox.center[0] - x_at(out.len())).abs() < 1e-3,
        "{last:?}"
    );
    assert!(last.bbox.center[1].abs() < 1e-3, "{last:?}");
}

#[test]
fn the_pace_spans_scans_that_never_arrived_by_their_time() {
    // Scan 3 is dropped while the person is in sight, scan `seen + 3` while they are hidden:
    // the pace is the person's speed, not their step per scan received.
    let seen = MIN_FOUND_IN_ROW as usize + 2;
    let found = (1..=seen + 1).filter(|&t| t != 3);
    let hidden = [seen + 2, seen + 4, seen + 5];
    let mut last = 0;
    let mut scans = Vec::new();
    for t in found.chain(hidden) {
        // The region is centred on the last box, where the person was at scan `last`.
        let walked = -PACE * (t - last) as f32;
        let gone = hidden.contains(&t);
        let proposal = if gone {
            Proposal {
                center: [walked, 0.65, 0.0],
                ..on_neighbour()
            }
        } else {
            Proposal {
                center: [walked, 0.0, 0.0],
                ..on_person()
            }
        };
        scans.push((t, scan(t, gone, gone), vec![proposal]));
        last = t;
    }
    let out = run_at(RAW, &scans);
    for ((t, _, _), o) in scans.iter().zip(&out) {
        let expected = if hidden.contains(t) {
            TrackState::Compensating
        } else {
            TrackState::Tracking
        };
        assert_eq!(o.state, expected, "scan {t}: {o:?}");
        assert!(
            (o.bbox.center[0] - x_at(*t)).abs() < 1e-3,
            "scan {t}: {o:?}"
        );
        assert!(o.bbox.center[1].abs() < 1e-3, "scan {t}: {o:?}");
    }
}

/// Whether the first hidden scan of `out` (after `seen`) went to the neighbour.
fn went_to_neighbour(out: &[TrackOutput], seen: usize) -> bool {
    let o = &out[seen];
    o.state == TrackState::Tracking && (o.bbox.center[1] - 0.65).abs() < 1e-3
}

#[test]
fn without_anything_in_front_a_person_gone_from_their_place_may_have_walked_off() {
    let seen = MIN_FOUND_IN_ROW as usize + 1;
    let out = run(RAW, &story(seen, 2, false));
    assert!(went_to_neighbour(&out, seen), "{out:?}");
}

#[test]
fn the_hold_waits_for_a_pace_and_can_be_switched_off() {
    // Too few scans found in a row for the pace to say where the person is.
    let early = MIN_FOUND_IN_ROW as usize - 1;
    let out = run(RAW, &story(early, 2, true));
    assert!(went_to_neighbour(&out, early), "{out:?}");
    // Radius 0 or NaN, or no anti-shake: the neighbour's proposal stands.
    let seen = MIN_FOUND_IN_ROW as usize + 1;
    for config in [
        PvTrackerConfig {
            occlusion_radius: 0.0,
            ..RAW
        },
        PvTrackerConfig {
            occlusion_radius: f32::NAN,
            ..RAW
        },
        PvTrackerConfig {
            ablation: Ablation {
                anti_shake: false,
                ..Ablation::NONE
            },
            ..RAW
        },
    ] {
        let out = run(config, &story(seen, 2, true));
        assert!(went_to_neighbour(&out, seen), "{config:?}: {out:?}");
    }
    // A winner within the radius of where the pace puts the person stands: the hold is for
    // answers elsewhere.
    let near = PvTrackerConfig {
        occlusion_radius: 0.7,
        ..RAW
    };
    let out = run(near, &story(seen, 2, true));
    assert!(went_to_neighbour(&out, seen), "{out:?}");
}

#[test]
fn a_hold_ends_after_its_longest_run() {
    let seen = MIN_FOUND_IN_ROW as usize + 1;
    let held = MAX_HELD_SCANS as usize;
    let out = run(RAW, &story(seen, held + 1, true));
    for o in &out[seen..seen + held] {
        assert_eq!(o.state, TrackState::Compensating, "{o:?}");
    }
    assert!(went_to_neighbour(&out, seen + held), "{out:?}");
}

#[test]
fn one_miss_in_a_run_keeps_the_pace_trusted_two_do_not() {
    let seen = MIN_FOUND_IN_ROW as usize + 1;
    // `seen` scans found, `misses` with nothing proposed, then two with the person hidden.
    let story = |misses: usize| -> Vec<(Vec<Point>, Vec<Proposal>)> {
        let mut scans = story(seen, 0, true);
        scans.truncate(seen);
        for t in seen + 1..=seen + misses {
            scans.push((scan(t, false, false), vec![]));
        }
        for t in seen + misses + 1..=seen + misses + 2 {
            scans.push((scan(t, true, true), vec![on_neighbour()]));
        }
        scans
    };
    let out = run(RAW, &story(1));
    assert_eq!(out[seen].state, TrackState::Compensating, "{out:?}");
    let hidden = &out[seen + 1];
    assert_eq!(hidden.state, TrackState::Compensating, "{hidden:?}");
    assert!(hidden.bbox.center[1].abs() < 1e-3, "{hidden:?}");
    let out = run(RAW, &story(2));
    assert!(went_to_neighbour(&out, seen + 2), "{out:?}");
}

#[test]
fn a_person_partly_hidden_leans_on_the_pace_by_the_share_missing() {
    // Smoothing on, so the network's centre counts for `centre_gain` of the way from the pace.
    let smoothed = PvTrackerConfig {
        centre_gain: 0.8,
        ..RAW
    };
    let seen = MIN_FOUND_IN_ROW as usize + 1;
    // Then one scan with the person's answer 0.2 m to the side (within the hold's radius),
    // with one of their three columns in sight.
    let lean = |config: PvTrackerConfig, occluder: bool| {
        let mut scans = story(seen, 0, true);
        scans.truncate(seen);
        let aside = Proposal {
            center: [-PACE, -0.2, 0.0],
            ..on_person()
        };
        scans.push((scan_showing(seen + 1, &PERSON[..1], occluder), vec![aside]));
        let out = run(config, &scans);
        let o = out[seen];
        assert_eq!(o.state, TrackState::Tracking, "{o:?}");
        // Along the walk, the smoothing's lag from the start (a few centimetres).
        assert!((o.bbox.center[0] - x_at(seen + 1)).abs() < 0.05, "{o:?}");
        -o.bbox.center[1]
    };
    // Nothing in front: thinned is not hidden, the answer counts as usual.
    let open = lean(smoothed, false);
    assert!((open - 0.8 * 0.2).abs() < 1e-3, "{open}");
    // Behind the post with a third of their returns: the answer counts for about a third.
    let behind = lean(smoothed, true);
    assert!(
        behind > 0.0 && behind < 0.5 * open,
        "{behind} against {open}"
    );
    // Switched off, or without the anti-shake compensation: as usual.
    for config in [
        PvTrackerConfig {
            occlusion_radius: 0.0,
            ..smoothed
        },
        PvTrackerConfig {
            ablation: Ablation {
                anti_shake: false,
                ..Ablation::NONE
            },
            ..smoothed
        },
    ] {
        let as_usual = lean(config, true);
        assert!((as_usual - open).abs() < 1e-3, "{config:?}: {as_usual}");
    }
}
