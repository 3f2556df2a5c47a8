//! Link framing speed, and the 10^6-frame noisy-channel check.
//!
//! `cargo bench -p pvtrack-std --bench link` first decodes 10^6 frames sent
//! through a channel flipping 1 % of bits and asserts that exactly the
//! intact frames were accepted (none corrupted), printing the counts; then
//! it times encoding and decoding.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use pvtrack_link::{encode_wire, FrameDecoder, Message, WIRE_CAPACITY};
use pvtrack_std::link::self_test::test_target;
use pvtrack_testkit::link_noise::{noisy_stream, Noise};
use pvtrack_testkit::rng::SplitMix64;

const NOISY_FRAMES: usize = 1_000_000;

fn decode_all(bytes: &[u8]) -> (FrameDecoder, Vec<Message>) {
    let mut decoder = FrameDecoder::new();
    let accepted = bytes
        .iter()
        .filter_map(|&b| decoder.push(b))
        .filter_map(Result::ok)
        .collect();
    (decoder, accepted)
}

fn framing(c: &mut Criterion) {
    let msg = test_target(12_345);
    let mut wire = [0u8; WIRE_CAPACITY + 2];
    let len = encode_wire(&msg, &mut wire).expect("fits");
    let mut group = c.benchmark_group("link");
    group.throughput(Throughput::Elements(1));
    group.bench_function("encode_target_state", |b| {
        b.iter(|| encode_wire(black_box(&msg), &mut wire).expect("fits"))
    });
    group.bench_function("decode_target_state", |b| {
        let mut decoder = FrameDecoder::new();
        b.iter(|| {
            let mut out = None;
            for &byte in &wire[..len] {
                out = out.or(decoder.push(black_box(byte)));
            }
            out
        })
    });
    group.finish();
}

fn noisy_million(c: &mut Criterion) {
    let messages: Vec<Message> = (0..NOISY_FRAMES as u32).map(test_target).collect();
    let mut rng = SplitMix64::new(0xbe4c_4001);
    let noise = Noise {
        bit_error_rate: 0.01,
        burst_rate: 0.0,
        max_burst: 0,
    };
    let stream = noisy_stream(&messages, noise, &mut rng);
    let (decoder, accepted) = decode_all(&stream.bytes);
    let expected: Vec<Message> = messages
        .iter()
        .zip(&stream.intact)
        .filter(|(_, &ok)| ok)
        .map(|(m, _)| *m)
        .collect();
    assert!(
        accepted == expected,
        "accepted frames differ from the intact ones"
    );
    println!(
        "noisy channel: {NOISY_FRAMES} frames, {} bits flipped, {} corrupted frames, 0 accepted; \
         {} intact frames, all accepted; decoder {:?}",
        stream.flipped_bits,
        NOISY_FRAMES - expected.len(),
        expected.len(),
        decoder.stats()
    );
    let mut group = c.benchmark_group("link");
    group.sample_size(10);
    group.throughput(Throughput::Bytes(stream.bytes.len() as u64));
    group.bench_function("decode_1e6_frames_1pct_ber", |b| {
        b.iter(|| decode_all(black_box(&stream.bytes)).1.len())
    });
    group.finish();
}

criterion_group!(benches, framing, noisy_million);
criterion_main!(benches);
