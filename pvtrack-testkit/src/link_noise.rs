//! A noisy channel for testing links: seeded, reproducible bit errors and
//! garbage bursts, and a stream of frames that records which ones survived
//! intact — so a test can demand that exactly those are accepted.

use pvtrack_link::{encode_wire, Message, WIRE_CAPACITY};

use crate::rng::SplitMix64;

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
