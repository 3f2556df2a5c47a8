//! Errors of the link: bad frames and failing transports.

use core::fmt;

/// Why a frame was rejected (or could not be built).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum FrameError {
    /// More bytes arrived before a delimiter than any valid frame has.
    Oversize,
    /// The COBS stuffing is inconsistent (a code byte points past the end).
    Cobs,
    /// Shorter than a version byte plus a CRC.
    TooShort,
    /// The CRC over version and payload does not match.
    Crc,
    /// The version byte names a protocol this build does not speak.
    Version(u8),
    /// CRC and version are fine but the payload is not a message (or has
    /// bytes left over).
    Payload,
    /// The output buffer given to an encoder is too small.
    BufferTooSmall,
    /// CAN: a segment arrived whose sequence number is not the next one.
    SegmentOutOfOrder,
    /// CAN: a continuation segment arrived with no transfer open.
    SegmentOrphan,
    /// CAN: a new transfer started before the open one finished.
    SegmentIncomplete,
    /// CAN: the open transfer went quiet for longer than the timeout.
    SegmentTimeout,
    /// CAN: a segment is empty, or the segments disagree with the length.
    SegmentMalformed,
}

impl fmt::Display for FrameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Oversize => f.write_str("frame longer than the decoder's capacity"),
            Self::Cobs => f.write_str("invalid COBS stuffing"),
            Self::TooShort => f.write_str("frame shorter than version + CRC"),
            Self::Crc => f.write_str("CRC mismatch"),
            Self::Version(v) => write!(
                f,
                "unknown protocol version {v} (this build speaks {})",
                super::PROTOCOL_VERSION
            ),
            Self::Payload => f.write_str("payload is not a valid message"),
            Self::BufferTooSmall => f.write_str("output buffer too small for the frame"),
            Self::SegmentOutOfOrder => f.write_str("CAN segment out of order"),
            Self::SegmentOrphan => f.write_str("CAN continuation segment without a first segment"),
            Self::SegmentIncomplete => f.write_str("CAN transfer interrupted by a new one"),
            Self::SegmentTimeout => f.write_str("CAN transfer timed out"),
            Self::SegmentMalformed => f.write_str("CAN segment malformed"),
        }
    }
}

impl core::error::Error for FrameError {}

/// A transport failure: the underlying I/O (or CAN driver) error `E`, or a
/// frame that could not be built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum LinkError<E> {
    /// The driver failed.
    Io(E),
    /// The reader reached end of stream (the peer closed).
    Closed,
    /// A frame could not be encoded.
    Frame(FrameError),
}

impl<E: fmt::Debug> fmt::Display for LinkError<E> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Io(e) => write!(f, "link I/O error: {e:?}"),
            Self::Closed => f.write_str("link closed by the peer"),
            Self::Frame(e) => write!(f, "link frame error: {e}"),
        }
    }
}

impl<E: fmt::Debug> core::error::Error for LinkError<E> {}

impl<E> From<FrameError> for LinkError<E> {
    fn from(e: FrameError) -> Self {
        Self::Frame(e)
    }
}
