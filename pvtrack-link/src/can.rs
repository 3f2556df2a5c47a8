//! The link over CAN: one frame per transfer, cut into CAN-frame segments.
//!
//! Segment layout: byte 0 is a header — bit 7 *first*, bit 6 *last*, bits
//! 0..=5 the segment's index in its transfer. The first segment's byte 1 is
//! the frame's length; the rest is the unstuffed frame of
//! [`super::encode_frame`] (version, postcard, CRC-32), whose
//! CRC also catches a lost segment the header missed. CAN needs no COBS: its
//! own framing delimits segments.
//!
//! CAN FD: embedded-can 0.4's `Frame` has no FD-specific API, but nothing in
//! it limits `data` to 8 bytes, so a driver whose frame type accepts 64 bytes
//! (Linux SocketCAN's FD frames, FDCAN HALs) carries 64-byte segments with
//! [`CanLink::new_fd`]. The last segment is padded up to a valid FD length;
//! the length byte tells the receiver where the frame ends.

use embedded_can::{blocking::Can, Frame, Id};

use super::framing::{decode_frame, encode_frame, LinkStats};
use super::{FrameError, LinkError, Message, MAX_FRAME_LEN};

/// Segment size of classic CAN.
pub const CLASSIC_SEGMENT: usize = 8;
/// Segment size of CAN FD.
pub const FD_SEGMENT: usize = 64;

const FIRST: u8 = 0x80;
const LAST: u8 = 0x40;
const INDEX_MASK: u8 = 0x3f;

// Every frame must fit the length byte, and (with that byte) the 64 indices
// of classic CAN's 7-byte segments.
const _: () = assert!(MAX_FRAME_LEN <= u8::MAX as usize);
const _: () = assert!(MAX_FRAME_LEN < (INDEX_MASK as usize + 1) * (CLASSIC_SEGMENT - 1));

/// The CAN FD data lengths, in order.
const FD_LENGTHS: [usize; 16] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64];

/// Cuts `frame` into segments of at most `segment_len` bytes and hands each
/// to `emit`, in order. With `pad_fd`, the last segment is zero-padded to a
/// valid CAN FD length.
pub fn segment<E>(
    frame: &[u8],
    segment_len: usize,
    pad_fd: bool,
    mut emit: impl FnMut(&[u8]) -> Result<(), E>,
) -> Result<(), LinkError<E>> {
    if frame.len() > MAX_FRAME_LEN || !(3..=FD_SEGMENT).contains(&segment_len) {
        return Err(LinkError::Frame(FrameError::BufferTooSmall));
    }
    // The length byte travels as if it were the frame's first byte.
    let total = frame.len() + 1;
    let per_segment = segment_len - 1;
    let mut seg = [0u8; FD_SEGMENT];
    let mut sent = 0;
    let mut index = 0u8;
    while sent < total {
        let take = per_segment.min(total - sent);
        let mut header = index & INDEX_MASK;
        if sent == 0 {
            header |= FIRST;
        }
        if sent + take == total {
            header |= LAST;
        }
        seg[0] = header;
        for (k, slot) in seg[1..=take].iter_mut().enumerate() {
            let at = sent + k;
            *slot = if at == 0 {
                frame.len() as u8
            } else {
                frame[at - 1]
            };
        }
        let mut len = 1 + take;
        if pad_fd {
            let padded = FD_LENGTHS
                .iter()
                .copied()
                .find(|&l| l >= len)
                .unwrap_or(FD_SEGMENT);
            seg[len..padded].fill(0);
            len = padded;
        }
        emit(&seg[..len]).map_err(LinkError::Io)?;
        sent += take;
        index = index.wrapping_add(1);
    }
    Ok(())
}

/// Puts segments back together; drops broken transfers and counts them.
#[derive(Clone, Debug)]
pub struct Reassembler {
    buf: heapless::Vec<u8, MAX_FRAME_LEN>,
    /// Length announced by the open transfer's first segment.
    expected: usize,
    next_index: u8,
    open: bool,
    last_ms: u32,
    timeout_ms: u32,
    stats: LinkStats,
}

impl Reassembler {
    /// A reassembler that drops a transfer quiet for more than `timeout_ms`.
    pub const fn new(timeout_ms: u32) -> Self {
        Self {
            buf: heapless::Vec::new(),
            expected: 0,
            next_index: 0,
            open: false,
            last_ms: 0,
            timeout_ms,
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

    /// What has been accepted and dropped so far.
    pub fn stats(&self) -> &LinkStats {
        &self.stats
    }

    /// Counts a CAN frame that was not for this link.
    pub fn count_foreign(&mut self) {
        self.stats.foreign = self.stats.foreign.wrapping_add(1);
    }

    /// Closes an open transfer that has been quiet too long. Call it from a
    /// periodic tick when no frame arrives; [`Reassembler::push`] checks too.
    pub fn expire(&mut self, now_ms: u32) -> Option<FrameError> {
        if self.open && now_ms.wrapping_sub(self.last_ms) > self.timeout_ms {
            Some(self.drop_open(FrameError::SegmentTimeout))
        } else {
            None
        }
    }

    /// Feeds one segment received at `now_ms` (any monotonic millisecond
    /// clock; wrap-around is fine). Answers a message when a transfer
    /// completes, or the reason a transfer was dropped.
    pub fn push(&mut self, segment: &[u8], now_ms: u32) -> Option<Result<Message, FrameError>> {
        // A stale transfer is closed (and counted) before this segment is seen.
        let _ = self.expire(now_ms);
        let Some((&header, data)) = segment.split_first() else {
            return Some(Err(self.drop_open(FrameError::SegmentMalformed)));
        };
        let index = header & INDEX_MASK;
        let data = if header & FIRST != 0 {
            if self.open {
                self.drop_open(FrameError::SegmentIncomplete);
            }
            let Some((&len, rest)) = data.split_first() else {
                return Some(Err(self.drop_open(FrameError::SegmentMalformed)));
            };
            if index != 0 || len as usize > MAX_FRAME_LEN {
                return Some(Err(self.drop_open(FrameError::SegmentMalformed)));
            }
            self.open = true;
            self.expected = len as usize;
            self.next_index = 0;
            rest
        } else if !self.open {
            return Some(Err(self.drop_open(FrameError::SegmentOrphan)));
        } else {
            data
        };
        if index != self.next_index {
            return Some(Err(self.drop_open(FrameError::SegmentOutOfOrder)));
        }
        self.next_index = (index + 1) & INDEX_MASK;
        self.last_ms = now_ms;
        let room = self.expected - self.buf.len();
        let last = header & LAST != 0;
        // Only the last segment may carry padding past the announced length.
        if (!last && data.len() > room) || (last && data.len() < room) {
            return Some(Err(self.drop_open(FrameError::SegmentMalformed)));
        }
        let take = data.len().min(room);
        // Cannot fail: `expected` <= MAX_FRAME_LEN was checked at the start.
        let _ = self.buf.extend_from_slice(&data[..take]);
        if !last {
            return None;
        }
        let outcome = decode_frame(&self.buf);
        self.buf.clear();
        self.open = false;
        self.stats.record(&outcome);
        Some(outcome)
    }

    /// Closes the open transfer (if any) and counts `reason`.
    fn drop_open(&mut self, reason: FrameError) -> FrameError {
        self.buf.clear();
        self.open = false;
        self.stats.record(&Err(reason));
        reason
    }
}

/// A source of milliseconds for reassembly timeouts.
pub trait Clock {
    /// Milliseconds on a monotonic clock; wrapping is fine.
    fn now_ms(&mut self) -> u32;
}

impl<F: FnMut() -> u32> Clock for F {
    fn now_ms(&mut self) -> u32 {
        self()
    }
}

/// Why one segment could not be sent.
enum SendFailure<E> {
    Bus(E),
    /// The driver's frame type cannot hold the segment.
    Refused,
}

/// Messages over a CAN driver that implements `embedded_can::blocking::Can`.
pub struct CanLink<C, K> {
    bus: C,
    clock: K,
    tx_id: Id,
    rx_id: Id,
    segment_len: usize,
    reassembler: Reassembler,
}

impl<C: Can, K: Clock> CanLink<C, K> {
    /// Classic CAN (8-byte segments): sends with `tx_id`, listens to `rx_id`,
    /// drops a transfer quiet for `timeout_ms`.
    pub fn new_classic(bus: C, clock: K, tx_id: Id, rx_id: Id, timeout_ms: u32) -> Self {
        Self::with_segment(bus, clock, tx_id, rx_id, timeout_ms, CLASSIC_SEGMENT)
    }

    /// CAN FD (64-byte segments); the driver's frame type must accept them.
    pub fn new_fd(bus: C, clock: K, tx_id: Id, rx_id: Id, timeout_ms: u32) -> Self {
        Self::with_segment(bus, clock, tx_id, rx_id, timeout_ms, FD_SEGMENT)
    }

    fn with_segment(bus: C, clock: K, tx_id: Id, rx_id: Id, timeout: u32, len: usize) -> Self {
        Self {
            bus,
            clock,
            tx_id,
            rx_id,
            segment_len: len,
            reassembler: Reassembler::new(timeout),
        }
    }

    /// Transfers accepted and dropped so far.
    pub fn stats(&self) -> &LinkStats {
        self.reassembler.stats()
    }

    /// The driver, e.g. to change its filters.
    pub fn bus_mut(&mut self) -> &mut C {
        &mut self.bus
    }

    /// Sends one message as a run of segments. A driver whose frame type
    /// refuses a segment's size answers `Frame(BufferTooSmall)`.
    pub fn send(&mut self, msg: &Message) -> Result<(), LinkError<C::Error>> {
        let mut raw = [0u8; MAX_FRAME_LEN];
        let len = encode_frame(msg, &mut raw)?;
        let (bus, id) = (&mut self.bus, self.tx_id);
        let pad = self.segment_len > CLASSIC_SEGMENT;
        segment(&raw[..len], self.segment_len, pad, |seg| {
            let frame = C::Frame::new(id, seg).ok_or(SendFailure::Refused)?;
            bus.transmit(&frame).map_err(SendFailure::Bus)
        })
        .map_err(|e| match e {
            LinkError::Io(SendFailure::Bus(e)) => LinkError::Io(e),
            LinkError::Io(SendFailure::Refused) => LinkError::Frame(FrameError::BufferTooSmall),
            LinkError::Frame(f) => LinkError::Frame(f),
            LinkError::Closed => LinkError::Closed,
        })
    }

    /// Receives until a transfer completes. Dropped transfers and frames for
    /// other ids are skipped and counted.
    pub fn receive(&mut self) -> Result<Message, LinkError<C::Error>> {
        loop {
            let frame = self.bus.receive().map_err(LinkError::Io)?;
            if frame.id() != self.rx_id || frame.is_remote_frame() {
                self.reassembler.count_foreign();
                continue;
            }
            let now = self.clock.now_ms();
            if let Some(Ok(msg)) = self.reassembler.push(frame.data(), now) {
                return Ok(msg);
            }
        }
    }
}
