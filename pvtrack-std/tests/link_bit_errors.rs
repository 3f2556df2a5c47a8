//! The stream framing under a noisy channel, 10^5 frames per regime:
//! no corrupted frame is ever accepted, and every frame that arrived intact
//! (garbage before it or not) is.

use pvtrack_link::{
    Command, FaultCode, FaultReport, FrameDecoder, Heartbeat, Message, Node, Odometry, Parameter,
    TargetState, TrackState, WireBox,
};
use pvtrack_testkit::link_noise::{noisy_stream, Noise};
use pvtrack_testkit::rng::SplitMix64;

const FRAMES: usize = 100_000;

/// Distinct messages of every kind (the index is in each, so any two differ).
fn messages(n: usize, rng: &mut SplitMix64) -> Vec<Message> {
    (0..n)
        .map(|i| {
            let f = |rng: &mut SplitMix64| (rng.next_f64() * 20.0 - 10.0) as f32;
            let bbox = WireBox {
                center: [f(rng), f(rng), f(rng)],
                w: 0.5,
                l: 0.6,
                h: 1.8,
                yaw: f(rng),
            };
            let time_us = i as u64 * 33_333;
            match i % 8 {
                0..=3 => Message::Target(TargetState {
                    seq: i as u32,
                    time_us,
                    bbox,
                    velocity: [f(rng), f(rng), 0.0],
                    confidence: rng.next_f64() as f32,
                    state: [
                        TrackState::Tracking,
                        TrackState::Compensating,
                        TrackState::Lost,
                    ][i % 3],
                }),
                4 => Message::Odometry(Odometry {
                    time_us,
                    velocity: [f(rng), f(rng), 0.0],
                    yaw_rate: f(rng),
                    roll: f(rng),
                    pitch: f(rng),
                }),
                5 => Message::Command(if i % 3 == 0 {
                    Command::StartTracking { bbox }
                } else {
                    Command::SetParameter(Parameter::SearchOffset(f(rng)))
                }),
                6 => Message::Heartbeat(Heartbeat {
                    node: Node::Robot,
                    seq: i as u32,
                    time_us,
                }),
                _ => Message::Fault(FaultReport {
                    time_us,
                    code: FaultCode::Other(i as u16),
                    detail: i as u32,
                }),
            }
        })
        .collect()
}

/// Decodes the whole stream; checks every accepted message against what was
/// sent, in order, and that exactly the intact frames were accepted.
fn run(noise: Noise, seed: u64) -> (usize, usize, usize) {
    let mut rng = SplitMix64::new(seed);
    let sent = messages(FRAMES, &mut rng);
    let stream = noisy_stream(&sent, noise, &mut rng);
    let mut decoder = FrameDecoder::new();
    let accepted: Vec<Message> = stream
        .bytes
        .iter()
        .filter_map(|&b| decoder.push(b))
        .filter_map(Result::ok)
        .collect();
    let expected: Vec<Message> = sent
        .iter()
        .zip(&stream.intact)
        .filter(|(_, &ok)| ok)
        .map(|(m, _)| *m)
        .collect();
    // Equal sequences: nothing corrupted got in, nothing intact was lost.
    assert_eq!(
        accepted.len(),
        expected.len(),
        "stats: {:?}",
        decoder.stats()
    );
    assert!(
        accepted == expected,
        "an accepted frame differs from what was sent"
    );
    assert_eq!(decoder.stats().accepted as usize, expected.len());
    let intact_after_burst = stream
        .after_burst
        .iter()
        .zip(&stream.intact)
        .filter(|(&b, &ok)| b && ok)
        .count();
    let corrupted = FRAMES - expected.len();
    eprintln!(
        "{noise:?}: {FRAMES} frames, {} bits flipped, {corrupted} corrupted (all rejected: {} by \
         CRC, {} COBS, {} short, {} oversize, {} payload), {} intact accepted ({intact_after_burst} \
         right after a garbage burst)",
        stream.flipped_bits,
        decoder.stats().crc,
        decoder.stats().cobs,
        decoder.stats().too_short,
        decoder.stats().oversize,
        decoder.stats().payload,
        expected.len(),
    );
    (corrupted, expected.len(), intact_after_burst)
}

#[test]
fn one_percent_bit_error_rate_accepts_no_corrupted_frame() {
    // 1 % of all bits flipped: nearly every frame is hit, several times.
    let noise = Noise {
        bit_error_rate: 0.01,
        burst_rate: 0.0,
        max_burst: 0,
    };
    let (corrupted, intact, _) = run(noise, 0x5eed_0001);
    assert!(
        corrupted > 90_000,
        "the channel must actually corrupt frames"
    );
    assert!(intact > 100, "some frames must survive to be accepted");
}

#[test]
fn sparse_bit_errors_and_garbage_bursts_keep_every_clean_frame() {
    // About 1 % of frames hit by a bit error, and 1 % followed by up to 300
    // bytes of garbage (longer than the decoder's buffer, so oversize too).
    let noise = Noise {
        bit_error_rate: 0.01 / (70.0 * 8.0),
        burst_rate: 0.01,
        max_burst: 300,
    };
    let (corrupted, intact, after_burst) = run(noise, 0x5eed_0002);
    assert!(corrupted > 500, "corrupted {corrupted}");
    assert!(intact > 98_000, "intact {intact}");
    assert!(
        after_burst > 900,
        "clean frames after a burst: {after_burst}"
    );
}
