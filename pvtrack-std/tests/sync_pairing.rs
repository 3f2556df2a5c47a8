//! LiDAR–camera pairing on synthetic timestamps: a 10 Hz LiDAR and a 30 Hz
//! camera on one clock, with jitter, dropped frames and an offset.

use pvtrack_std::sync::{pair_nearest, Pairing, SyncError, Synchronizer, DEFAULT_TOLERANCE_S};
use pvtrack_testkit::rng::SplitMix64;

fn jitter(rng: &mut SplitMix64, amplitude_s: f64) -> f64 {
    (rng.next_f64() * 2.0 - 1.0) * amplitude_s
}

#[test]
fn every_scan_pairs_with_the_frame_nearest_to_it() {
    let mut rng = SplitMix64::new(1);
    let scans: Vec<f64> = (0..600)
        .map(|i| 0.1 * i as f64 + jitter(&mut rng, 0.002))
        .collect();
    // Camera starts 7 ms after the LiDAR, 30 Hz, ±3 ms jitter.
    let frames: Vec<f64> = (0..1800)
        .map(|i| 0.007 + i as f64 / 30.0 + jitter(&mut rng, 0.003))
        .collect();
    let (pairs, stats) = pair_nearest(&scans, &frames, DEFAULT_TOLERANCE_S).unwrap();
    assert_eq!((stats.scans, stats.paired, stats.dropped), (600, 600, 0));
    for (s, p) in scans.iter().zip(&pairs) {
        let chosen = p.expect("paired");
        let best = frames
            .iter()
            .enumerate()
            .min_by(|a, b| (a.1 - s).abs().total_cmp(&(b.1 - s).abs()))
            .unwrap()
            .0;
        assert_eq!(chosen, best, "scan at {s}");
        assert!((frames[chosen] - s).abs() <= DEFAULT_TOLERANCE_S);
    }
}

#[test]
fn scans_without_a_frame_in_tolerance_are_dropped_and_counted() {
    let scans: Vec<f64> = (0..100).map(|i| 0.1 * i as f64).collect();
    // Camera frames exist only near even scans; around odd scans the camera
    // stalled. One frame sits 25 ms off scan 2 (outside 20 ms) too.
    let mut frames = Vec::new();
    for i in (0..100).step_by(2) {
        let t = 0.1 * i as f64;
        frames.push(if i == 2 { t + 0.025 } else { t + 0.004 });
    }
    let (pairs, stats) = pair_nearest(&scans, &frames, DEFAULT_TOLERANCE_S).unwrap();
    assert_eq!(stats.scans, 100);
    assert_eq!(stats.dropped, 51, "50 odd scans and scan 2");
    assert_eq!(stats.paired, 49);
    assert_eq!(pairs[1], None);
    assert_eq!(pairs[2], None);
    assert_eq!(pairs[4], Some(2));
    // A looser tolerance takes the 25 ms frame.
    let (pairs, _) = pair_nearest(&scans, &frames, 0.030).unwrap();
    assert_eq!(pairs[2], Some(1));
}

#[test]
fn bad_timestamps_are_typed_errors() {
    assert_eq!(
        pair_nearest(&[0.0, 0.2, 0.1], &[0.0], 0.02).unwrap_err(),
        SyncError::Unsorted {
            series: "scan",
            index: 2
        }
    );
    assert_eq!(
        pair_nearest(&[0.0], &[0.0, f64::NAN], 0.02).unwrap_err(),
        SyncError::NotFinite {
            series: "frame",
            index: 1
        }
    );
    assert!(pair_nearest(&[0.0], &[0.0], -1.0).is_err());
    assert!(pair_nearest(&[], &[], 0.02).unwrap().0.is_empty());
    assert_eq!(pair_nearest(&[1.0], &[], 0.02).unwrap().1.dropped, 1);
}

#[test]
fn live_synchronizer_matches_the_batch_answer() {
    let mut rng = SplitMix64::new(2);
    let scans: Vec<f64> = (0..300)
        .map(|i| 0.1 * i as f64 + jitter(&mut rng, 0.002))
        .collect();
    // 30 Hz with 10 % of frames dropped at random.
    let mut frames = Vec::new();
    for i in 0..900 {
        let t = 0.012 + i as f64 / 30.0 + jitter(&mut rng, 0.004);
        if rng.next_f64() > 0.1 {
            frames.push(t);
        }
    }
    let (batch, batch_stats) = pair_nearest(&scans, &frames, DEFAULT_TOLERANCE_S).unwrap();

    // Interleave arrivals by time; each scan is asked about until it is
    // decided (frames carry their index as payload).
    let mut sync = Synchronizer::new(DEFAULT_TOLERANCE_S).unwrap();
    let mut live = Vec::new();
    let mut next_frame = 0;
    for &s in &scans {
        loop {
            let last = next_frame == frames.len();
            match sync.pair(s, last).unwrap() {
                Pairing::Paired(i) => break live.push(Some(i)),
                Pairing::Dropped => break live.push(None),
                Pairing::Pending => {
                    sync.push_frame(frames[next_frame], next_frame).unwrap();
                    next_frame += 1;
                }
            }
        }
    }
    assert_eq!(live, batch);
    assert_eq!(sync.stats(), batch_stats);
    assert!(
        batch_stats.dropped > 0 && batch_stats.paired > 200,
        "{batch_stats:?}"
    );
    assert!(
        sync.push_frame(-1.0, 0).is_err(),
        "frames must come in order"
    );
}
