//! A noisy channel for testing links: seeded, reproducible bit errors and
//! garbage bursts, and a stream of frames that records which ones survived
//! intact — so a test can demand that exactly those are accepted.

use pvtrack_link::{encode_wire, Message, WIRE_CAPACITY};

/// SplitMix64: a tiny seeded generator (statistically fine for noise; not
/// for cryptography).
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator from `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in `0..n` (n > 0).
    pub fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n.max(1)
    }
}

/// How the channel damages the stream.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Noise {
    /// Probability that any one bit is flipped.
    pub bit_error_rate: f64,
    /// Probability that a frame is followed by a burst of random bytes.
    pub burst_rate: f64,
    /// Longest burst, bytes.
    pub max_burst: usize,
}

/// A byte stream of encoded frames after the channel, and what happened to
/// each frame.
#[derive(Clone, Debug, Default)]
pub struct NoisyStream {
    /// The bytes as the receiver sees them.
    pub bytes: Vec<u8>,
    /// Per frame: true when no bit of it (delimiters included) was flipped.
    pub intact: Vec<bool>,
    /// Per frame: true when a garbage burst came just before it.
    pub after_burst: Vec<bool>,
    /// Bits flipped in total.
    pub flipped_bits: u64,
}

/// Encodes `messages` for a stream and passes them through `noise`.
pub fn noisy_stream(messages: &[Message], noise: Noise, rng: &mut SplitMix64) -> NoisyStream {
    let mut out = NoisyStream::default();
    let mut wire = [0u8; WIRE_CAPACITY + 2];
    let mut burst_before = false;
    for msg in messages {
        // Every message here fits: WIRE_CAPACITY + 2 holds the largest.
        let len = encode_wire(msg, &mut wire).unwrap_or(0);
        let mut intact = true;
        for &byte in &wire[..len] {
            let mut b = byte;
            if noise.bit_error_rate > 0.0 {
                for bit in 0..8 {
                    if rng.next_f64() < noise.bit_error_rate {
                        b ^= 1 << bit;
                        out.flipped_bits += 1;
                        intact = false;
                    }
                }
            }
            out.bytes.push(b);
        }
        out.intact.push(intact);
        out.after_burst.push(burst_before);
        burst_before = rng.next_f64() < noise.burst_rate;
        if burst_before {
            let n = 1 + rng.below(noise.max_burst as u64) as usize;
            out.bytes.extend((0..n).map(|_| rng.next_u64() as u8));
        }
    }
    out
}
