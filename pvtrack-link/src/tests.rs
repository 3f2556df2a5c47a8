//! Unit tests of messages, framing and segmentation.

use super::can::{segment, Reassembler, CLASSIC_SEGMENT, FD_SEGMENT};
use super::*;

fn target(seq: u32) -> Message {
    Message::Target(TargetState {
        seq,
        time_us: 1_700_000_000_000_000 + u64::from(seq) * 100_000,
        bbox: WireBox {
            center: [8.75, -1.8, -0.6],
            w: 0.48,
            l: 1.2,
            h: 1.89,
            yaw: 0.2,
        },
        velocity: [1.1, -0.2, 0.0],
        confidence: 0.93,
        state: TrackState::Compensating,
    })
}

/// One message of every kind, with the largest field values.
fn every_kind() -> [Message; 9] {
    let bbox = WireBox {
        center: [f32::MAX; 3],
        w: 1.0,
        l: 2.0,
        h: 3.0,
        yaw: -3.1,
    };
    [
        Message::Target(TargetState {
            seq: u32::MAX,
            time_us: u64::MAX,
            bbox,
            velocity: [f32::MIN; 3],
            confidence: 1.0,
            state: TrackState::Lost,
        }),
        Message::Odometry(Odometry {
            time_us: u64::MAX,
            velocity: [0.5, 0.0, 0.0],
            yaw_rate: 0.3,
            roll: 0.05,
            pitch: -0.04,
        }),
        Message::Command(Command::StartTracking { bbox }),
        Message::Command(Command::Stop),
        Message::Command(Command::SetParameter(Parameter::SearchOffset(2.0))),
        Message::Command(Command::SetParameter(Parameter::LostAfterScans(u16::MAX))),
        Message::Heartbeat(Heartbeat {
            node: Node::Robot,
            seq: u32::MAX,
            time_us: u64::MAX,
        }),
        Message::Fault(FaultReport {
            time_us: u64::MAX,
            code: FaultCode::Other(u16::MAX),
            detail: u32::MAX,
        }),
        Message::Fault(FaultReport {
            time_us: 0,
            code: FaultCode::LinkErrors,
            detail: 3,
        }),
    ]
}

fn wire(msg: &Message) -> ([u8; WIRE_CAPACITY + 2], usize) {
    let mut out = [0u8; WIRE_CAPACITY + 2];
    let len = encode_wire(msg, &mut out).unwrap();
    (out, len)
}

#[test]
fn every_message_round_trips_within_the_capacity() {
    for msg in every_kind() {
        let mut raw = [0u8; MAX_FRAME_LEN];
        let len = encode_frame(&msg, &mut raw).unwrap();
        assert!(len <= MAX_FRAME_LEN);
        assert_eq!(decode_frame(&raw[..len]), Ok(msg));
        let (bytes, len) = wire(&msg);
        assert_eq!(bytes[0], 0);
        assert_eq!(bytes[len - 1], 0);
        assert!(
            bytes[1..len - 1].iter().all(|&b| b != 0),
            "COBS left a zero"
        );
        let mut decoder = FrameDecoder::new();
        let out: std::vec::Vec<_> = bytes[..len]
            .iter()
            .filter_map(|&b| decoder.push(b))
            .collect();
        assert_eq!(out, [Ok(msg)]);
    }
}

#[test]
fn largest_target_state_is_61_payload_bytes() {
    let msg = every_kind()[0];
    let mut raw = [0u8; MAX_FRAME_LEN];
    assert_eq!(encode_frame(&msg, &mut raw).unwrap(), 1 + 61 + 4);
}

#[test]
fn unknown_version_is_a_typed_error() {
    let mut raw = [0u8; MAX_FRAME_LEN];
    let len = encode_frame(&target(1), &mut raw).unwrap();
    raw[0] = PROTOCOL_VERSION + 1;
    let crc = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC).checksum(&raw[..len - 4]);
    raw[len - 4..len].copy_from_slice(&crc.to_le_bytes());
    assert_eq!(
        decode_frame(&raw[..len]),
        Err(FrameError::Version(PROTOCOL_VERSION + 1))
    );
}

#[test]
fn corrupted_and_short_frames_are_rejected() {
    let mut raw = [0u8; MAX_FRAME_LEN];
    let len = encode_frame(&target(5), &mut raw).unwrap();
    for i in 0..len {
        for bit in 0..8 {
            let mut bad = raw;
            bad[i] ^= 1 << bit;
            assert_eq!(
                decode_frame(&bad[..len]),
                Err(FrameError::Crc),
                "byte {i} bit {bit}"
            );
        }
    }
    assert_eq!(decode_frame(&raw[..4]), Err(FrameError::TooShort));
    assert_eq!(decode_frame(&[]), Err(FrameError::TooShort));
}

#[test]
fn valid_crc_over_a_non_message_is_a_payload_error() {
    let mut raw = [PROTOCOL_VERSION, 0xff, 0xff, 0, 0, 0, 0];
    let crc = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC).checksum(&raw[..3]);
    raw[3..].copy_from_slice(&crc.to_le_bytes());
    assert_eq!(decode_frame(&raw), Err(FrameError::Payload));
}

#[test]
fn small_output_buffers_are_refused() {
    let mut small = [0u8; 20];
    assert_eq!(
        encode_wire(&target(1), &mut small),
        Err(FrameError::BufferTooSmall)
    );
    assert_eq!(
        encode_frame(&target(1), &mut small),
        Err(FrameError::BufferTooSmall)
    );
    assert_eq!(
        encode_frame(&target(1), &mut []),
        Err(FrameError::BufferTooSmall)
    );
}

#[test]
fn decoder_resynchronises_after_garbage_and_oversize_runs() {
    let mut decoder = FrameDecoder::new();
    let mut stream = std::vec::Vec::new();
    stream.extend_from_slice(&[0x13, 0x37, 0xff, 0x01]); // garbage, no delimiter
    let (b, n) = wire(&target(1));
    stream.extend_from_slice(&b[..n]);
    stream.extend(core::iter::repeat_n(0xaa, 3 * WIRE_CAPACITY)); // oversize run
    let (b, n) = wire(&target(2));
    stream.extend_from_slice(&b[..n]);
    let mut got = std::vec::Vec::new();
    let mut rest = &stream[..];
    while !rest.is_empty() {
        let (used, out) = decoder.feed(rest);
        rest = &rest[used..];
        got.extend(out);
    }
    let accepted: std::vec::Vec<_> = got.iter().filter_map(|r| r.as_ref().ok()).collect();
    assert_eq!(accepted, [&target(1), &target(2)]);
    let stats = decoder.stats();
    assert_eq!(stats.accepted, 2);
    assert_eq!(stats.oversize, 1);
    assert_eq!(stats.rejected(), 2, "{stats:?}");
}

#[test]
fn frame_split_across_feeds_is_reassembled() {
    let (b, n) = wire(&target(9));
    let mut decoder = FrameDecoder::new();
    let mut got = None;
    for chunk in b[..n].chunks(3) {
        let (used, out) = decoder.feed(chunk);
        assert_eq!(used, chunk.len());
        got = got.or(out);
    }
    assert_eq!(got, Some(Ok(target(9))));
}

fn segments_of(msg: &Message, len: usize) -> std::vec::Vec<std::vec::Vec<u8>> {
    let mut raw = [0u8; MAX_FRAME_LEN];
    let n = encode_frame(msg, &mut raw).unwrap();
    let mut out = std::vec::Vec::new();
    segment::<()>(&raw[..n], len, len > CLASSIC_SEGMENT, |s| {
        out.push(s.to_vec());
        Ok(())
    })
    .unwrap();
    out
}

#[test]
fn classic_and_fd_segments_reassemble() {
    for msg in every_kind() {
        for seg_len in [CLASSIC_SEGMENT, FD_SEGMENT] {
            let segs = segments_of(&msg, seg_len);
            assert!(segs.iter().all(|s| s.len() <= seg_len));
            let mut r = Reassembler::new(50);
            let outs: std::vec::Vec<_> = segs.iter().filter_map(|s| r.push(s, 0)).collect();
            assert_eq!(outs, [Ok(msg)], "segment length {seg_len}");
        }
    }
}

#[test]
fn lost_duplicated_and_late_segments_drop_the_transfer() {
    let segs = segments_of(&target(3), CLASSIC_SEGMENT);
    assert!(segs.len() >= 4);
    // A lost middle segment.
    let mut r = Reassembler::new(50);
    for (i, s) in segs.iter().enumerate() {
        if i == 2 {
            continue;
        }
        let out = r.push(s, 0);
        assert!(!matches!(out, Some(Ok(_))));
        if i == 3 {
            assert_eq!(out, Some(Err(FrameError::SegmentOutOfOrder)));
        }
    }
    // A duplicated segment.
    let mut r = Reassembler::new(50);
    r.push(&segs[0], 0);
    r.push(&segs[1], 0);
    assert_eq!(
        r.push(&segs[1], 0),
        Some(Err(FrameError::SegmentOutOfOrder))
    );
    // Too slow: the rest arrives after the timeout.
    let mut r = Reassembler::new(50);
    r.push(&segs[0], 1000);
    assert_eq!(r.push(&segs[1], 1051), Some(Err(FrameError::SegmentOrphan)));
    assert_eq!(
        r.stats().segment_dropped,
        2,
        "timeout and orphan are both counted"
    );
    // A new first segment interrupts; the new transfer still completes.
    let mut r = Reassembler::new(50);
    r.push(&segs[0], 0);
    let outs: std::vec::Vec<_> = segs.iter().filter_map(|s| r.push(s, 1)).collect();
    assert_eq!(outs, [Ok(target(3))]);
    assert_eq!(r.stats().segment_dropped, 1);
    // Empty and short segments.
    assert_eq!(r.push(&[], 2), Some(Err(FrameError::SegmentMalformed)));
    assert_eq!(r.push(&[0x80], 2), Some(Err(FrameError::SegmentMalformed)));
    assert_eq!(
        r.push(&[0xc0, 200], 2),
        Some(Err(FrameError::SegmentMalformed))
    );
}

#[test]
fn clock_wrap_around_is_not_a_timeout() {
    let segs = segments_of(&target(4), CLASSIC_SEGMENT);
    let mut r = Reassembler::new(50);
    let start = u32::MAX - 5;
    let outs: std::vec::Vec<_> = segs
        .iter()
        .enumerate()
        .filter_map(|(i, s)| r.push(s, start.wrapping_add(i as u32 * 3)))
        .collect();
    assert_eq!(outs, [Ok(target(4))]);
}
