//! Arbitrary bytes into the link's stream decoder, its frame checker and the
//! CAN reassembler: none may panic, and any message they accept must
//! survive a re-encode and decode unchanged.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pvtrack_link::{
    decode_frame, encode_frame, encode_wire, FrameDecoder, Message, Reassembler, MAX_FRAME_LEN,
    WIRE_CAPACITY,
};

/// Encode → decode → encode must give the same bytes (compared as bytes, so
/// NaN payloads count as equal to themselves).
fn check_round_trip(msg: &Message) {
    let mut wire = [0u8; WIRE_CAPACITY + 2];
    let len = encode_wire(msg, &mut wire).expect("an accepted message re-encodes");
    let mut decoder = FrameDecoder::new();
    let back: Vec<_> = wire[..len]
        .iter()
        .filter_map(|&b| decoder.push(b))
        .collect();
    let [Ok(again)] = back.as_slice() else {
        panic!("re-encoded frame rejected: {back:?}");
    };
    let mut wire2 = [0u8; WIRE_CAPACITY + 2];
    let len2 = encode_wire(again, &mut wire2).expect("re-encodes");
    assert_eq!(&wire[..len], &wire2[..len2]);
}

fuzz_target!(|data: &[u8]| {
    let mut decoder = FrameDecoder::new();
    for &b in data {
        if let Some(Ok(msg)) = decoder.push(b) {
            check_round_trip(&msg);
        }
    }
    let stats = decoder.stats();
    assert!(stats.accepted as usize + stats.rejected() as usize <= data.len());

    if let Ok(msg) = decode_frame(data) {
        let mut raw = [0u8; MAX_FRAME_LEN];
        encode_frame(&msg, &mut raw).expect("an accepted frame re-encodes");
        check_round_trip(&msg);
    }

    // The same bytes as CAN segments, of a length picked by the first byte.
    let seg_len = 1 + usize::from(data.first().copied().unwrap_or(7)) % 64;
    let mut reassembler = Reassembler::new(10);
    for (i, segment) in data.chunks(seg_len).enumerate() {
        if let Some(Ok(msg)) = reassembler.push(segment, i as u32 * 4) {
            check_round_trip(&msg);
        }
    }
});
