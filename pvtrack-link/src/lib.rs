//! The robot link: messages between the tracker and the robot controller,
//! their framing, and transports over any HAL's serial or CAN driver. A
//! controller links this crate alone: no geometry, no network, no heap.
//!
//! - [`Message`] and its parts: serde types, fixed-size, no heap.
//! - Framing: a protocol version byte, the postcard encoding, a CRC-32.
//!   Byte streams add COBS with `0x00` delimiters ([`encode_wire`],
//!   [`FrameDecoder`]); CAN cuts the frame into segments ([`can`]).
//! - Transports: [`SerialLink`] over `embedded-io`, [`CanLink`] over
//!   `embedded-can`.
//! - The Linux ends of both (serial ports and pseudo-terminals, SocketCAN)
//!   are `pvtrack-std`'s `link` module.
//!
//! ```
//! use pvtrack_link::{encode_wire, FrameDecoder, Message, Heartbeat, Node, WIRE_CAPACITY};
//! let msg = Message::Heartbeat(Heartbeat { node: Node::Tracker, seq: 7, time_us: 1_000 });
//! let mut wire = [0u8; WIRE_CAPACITY + 2];
//! let len = encode_wire(&msg, &mut wire).unwrap();
//! let mut decoder = FrameDecoder::new();
//! let decoded: Vec<_> = wire[..len].iter().filter_map(|&b| decoder.push(b)).collect();
//! assert_eq!(decoded, [Ok(msg)]);
//! ```
#![cfg_attr(not(test), no_std)]

pub mod can;
mod error;
mod framing;
mod message;
mod serial;

pub use can::{CanLink, Clock, Reassembler};
pub use error::{FrameError, LinkError};
pub use framing::{decode_frame, encode_frame, encode_wire, FrameDecoder, LinkStats};
pub use message::{
    Command, FaultCode, FaultReport, Heartbeat, Message, Node, Odometry, Parameter, TargetState,
    TrackState, WireBox,
};
pub use serial::SerialLink;

/// The protocol version this build speaks; the first byte of every frame.
pub const PROTOCOL_VERSION: u8 = 1;

/// The largest postcard payload of any [`Message`], bytes (a target state
/// with worst-case varints is 61; the rest is headroom for new fields).
pub const MAX_PAYLOAD_LEN: usize = 80;

/// The largest unstuffed frame: version byte, payload, CRC-32.
pub const MAX_FRAME_LEN: usize = 1 + MAX_PAYLOAD_LEN + 4;

/// The stream decoder's buffer: the largest COBS-stuffed frame. Longer runs
/// between delimiters are discarded and counted as oversize. A wire frame is
/// this plus its two delimiters.
pub const WIRE_CAPACITY: usize = cobs::max_encoding_length(MAX_FRAME_LEN);

/// Bytes a [`SerialLink`] asks its driver for per read.
pub const SERIAL_READ_CHUNK: usize = 64;

#[cfg(test)]
mod tests;
