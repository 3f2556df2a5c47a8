//! Frames on a byte stream: `0x00 | COBS(version | postcard | CRC-32) | 0x00`.
//!
//! The CRC (CRC-32/ISO-HDLC, little-endian) covers the version byte and the
//! postcard payload; its algorithm is the same for every protocol version,
//! so a frame from a newer peer is recognised as such rather than as noise.
//! COBS removes every zero byte from the frame, so `0x00` only ever means
//! "frame boundary". The encoder writes a delimiter *before* the frame as
//! well as after it: whatever garbage preceded it on the wire, the clean
//! frame starts on a fresh boundary and is accepted.

use super::{FrameError, Message, MAX_FRAME_LEN, PROTOCOL_VERSION, WIRE_CAPACITY};
use heapless::Vec;

/// Bytes a CRC-32 adds to a frame.
const CRC_LEN: usize = 4;

const CRC32: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);

/// Encodes `msg` as an unstuffed frame (`version | postcard | CRC-32`) into
/// `out`, returning its length. CAN carries this form; streams add COBS.
pub fn encode_frame(msg: &Message, out: &mut [u8]) -> Result<usize, FrameError> {
    let (version, rest) = out.split_first_mut().ok_or(FrameError::BufferTooSmall)?;
    *version = PROTOCOL_VERSION;
    let payload_len = postcard::to_slice(msg, rest)
        .map_err(|_| FrameError::BufferTooSmall)?
        .len();
    let body = 1 + payload_len;
    let crc = CRC32.checksum(&out[..body]);
    out.get_mut(body..body + CRC_LEN)
        .ok_or(FrameError::BufferTooSmall)?
        .copy_from_slice(&crc.to_le_bytes());
    Ok(body + CRC_LEN)
}

/// Checks and decodes an unstuffed frame (the inverse of [`encode_frame`]).
pub fn decode_frame(frame: &[u8]) -> Result<Message, FrameError> {
    if frame.len() < 1 + CRC_LEN {
        return Err(FrameError::TooShort);
    }
    let (body, crc) = frame.split_at(frame.len() - CRC_LEN);
    let crc = u32::from_le_bytes([crc[0], crc[1], crc[2], crc[3]]);
    if CRC32.checksum(body) != crc {
        return Err(FrameError::Crc);
    }
    if body[0] != PROTOCOL_VERSION {
        return Err(FrameError::Version(body[0]));
    }
    match postcard::take_from_bytes::<Message>(&body[1..]) {
        Ok((msg, [])) => Ok(msg),
        _ => Err(FrameError::Payload),
    }
}

/// Encodes `msg` for a byte stream (delimiter, COBS frame, delimiter) into
/// `out`, returning the number of bytes to send. [`WIRE_CAPACITY`] always
/// suffices.
pub fn encode_wire(msg: &Message, out: &mut [u8]) -> Result<usize, FrameError> {
    let mut raw = [0u8; MAX_FRAME_LEN];
    let raw_len = encode_frame(msg, &mut raw)?;
    if out.len() < 2 {
        return Err(FrameError::BufferTooSmall);
    }
    let end = out.len() - 1;
    out[0] = 0;
    let stuffed = cobs::try_encode(&raw[..raw_len], &mut out[1..end])
        .map_err(|_| FrameError::BufferTooSmall)?;
    out[1 + stuffed] = 0;
    Ok(stuffed + 2)
}

/// How many frames a decoder or reassembler accepted and rejected, by reason.
///
/// Counters wrap; empty frames (two delimiters in a row, as between every
/// pair of frames) are not counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct LinkStats {
    /// Frames that decoded to a message.
    pub accepted: u32,
    /// Frames discarded for exceeding the capacity.
    pub oversize: u32,
    /// Frames with broken COBS stuffing.
    pub cobs: u32,
    /// Frames shorter than version + CRC.
    pub too_short: u32,
    /// Frames failing the CRC.
    pub crc: u32,
    /// Frames of an unknown protocol version.
    pub version: u32,
    /// Frames whose payload is not a message.
    pub payload: u32,
    /// CAN transfers dropped by the segmentation layer (any reason).
    pub segment_dropped: u32,
    /// CAN frames that were not ours (other id, remote frames).
    pub foreign: u32,
}

impl LinkStats {
    /// Counts one outcome.
    pub fn record(&mut self, outcome: &Result<Message, FrameError>) {
        let counter = match outcome {
            Ok(_) => &mut self.accepted,
            Err(FrameError::Oversize) => &mut self.oversize,
            Err(FrameError::Cobs) => &mut self.cobs,
            Err(FrameError::TooShort) => &mut self.too_short,
            Err(FrameError::Crc) => &mut self.crc,
            Err(FrameError::Version(_)) => &mut self.version,
            Err(FrameError::Payload | FrameError::BufferTooSmall) => &mut self.payload,
            Err(_) => &mut self.segment_dropped,
        };
        *counter = counter.wrapping_add(1);
    }

    /// Every rejected frame, whatever the reason (foreign CAN frames aside).
    pub fn rejected(&self) -> u32 {
        self.oversize
            .wrapping_add(self.cobs)
            .wrapping_add(self.too_short)
            .wrapping_add(self.crc)
            .wrapping_add(self.version)
            .wrapping_add(self.payload)
            .wrapping_add(self.segment_dropped)
    }
}

/// A streaming decoder: bytes in, messages out, in a fixed buffer.
///
/// It never allocates and never gives up: after garbage, an oversize run or
/// a corrupted frame it is ready again at the next delimiter.
#[derive(Clone, Debug, Default)]
pub struct FrameDecoder {
    buf: Vec<u8, WIRE_CAPACITY>,
    /// Set while the bytes since the last delimiter overflowed `buf`.
    discarding: bool,
    stats: LinkStats,
}

impl FrameDecoder {
    /// An empty decoder.
    pub const fn new() -> Self {
        Self {
            buf: Vec::new(),
            discarding: false,
            stats: LinkStats {
                accepted: 0,
                oversize: 0,
                cobs: 0,
                too_short: 0,
                crc: 0,
                version: 0,
                payload: 0,
                segment_dropped: 0,
                foreign: 0,
            },
        }
    }

    /// Feeds one byte; at a delimiter that closes a frame, answers the frame.
    pub fn push(&mut self, byte: u8) -> Option<Result<Message, FrameError>> {
        if byte != 0 {
            if !self.discarding && self.buf.push(byte).is_err() {
                self.discarding = true;
            }
            return None;
        }
        let outcome = if self.discarding {
            self.discarding = false;
            Err(FrameError::Oversize)
        } else if self.buf.is_empty() {
            return None;
        } else {
            match cobs::decode_in_place(&mut self.buf) {
                Ok(len) => decode_frame(&self.buf[..len]),
                Err(_) => Err(FrameError::Cobs),
            }
        };
        self.buf.clear();
        self.stats.record(&outcome);
        Some(outcome)
    }

    /// Feeds bytes until one frame closes. Answers how many bytes were
    /// consumed and that frame, if any; feed the rest in the next call.
    pub fn feed(&mut self, bytes: &[u8]) -> (usize, Option<Result<Message, FrameError>>) {
        for (i, &b) in bytes.iter().enumerate() {
            if let Some(outcome) = self.push(b) {
                return (i + 1, Some(outcome));
            }
        }
        (bytes.len(), None)
    }

    /// Drops a partial frame (e.g. after the port was reopened).
    pub fn reset(&mut self) {
        self.buf.clear();
        self.discarding = false;
    }

    /// What this decoder has accepted and rejected so far.
    pub fn stats(&self) -> &LinkStats {
        &self.stats
    }
}
