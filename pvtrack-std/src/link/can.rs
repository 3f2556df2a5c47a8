//! SocketCAN sockets as `embedded-can` buses for the core [`CanLink`].
//!
//! socketcan's `CanSocket` (classic) and `CanFdSocket` implement
//! `embedded_can::blocking::Can` themselves; this module opens them, sets a
//! read timeout, and supplies the millisecond clock the reassembler needs.

use std::time::{Duration, Instant};

use embedded_can::{Id, StandardId};
use pvtrack_link::{CanLink, Clock};
use socketcan::{CanFdSocket, CanSocket, Socket};

use super::LinkSetupError;

/// CAN id of frames the tracker sends (target states, heartbeats, faults).
pub const TRACKER_TX_ID: u16 = 0x110;
/// CAN id of frames the robot sends (odometry, commands, heartbeats).
pub const ROBOT_TX_ID: u16 = 0x120;
/// A transfer quiet for this long is dropped by the reassembler.
pub const REASSEMBLY_TIMEOUT_MS: u32 = 50;

/// Milliseconds since this clock was made, from `Instant` (monotonic).
#[derive(Clone, Copy, Debug)]
pub struct MonotonicClock(Instant);

impl MonotonicClock {
    /// A clock starting at zero now.
    pub fn new() -> Self {
        Self(Instant::now())
    }
}

impl Default for MonotonicClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for MonotonicClock {
    fn now_ms(&mut self) -> u32 {
        // Truncation is the point: the reassembler works modulo 2^32 ms.
        self.0.elapsed().as_millis() as u32
    }
}

/// A standard (11-bit) CAN id; ids above 0x7ff are clamped to 0x7ff.
pub fn standard_id(raw: u16) -> Id {
    Id::Standard(StandardId::new(raw.min(0x7ff)).unwrap_or(StandardId::MAX))
}

fn can_err(iface: &str) -> impl Fn(std::io::Error) -> LinkSetupError + '_ {
    move |source| LinkSetupError::Can {
        iface: iface.to_string(),
        source,
    }
}

/// Classic CAN on `iface`: sends with `tx_id`, accepts `rx_id`.
pub fn open_can(
    iface: &str,
    tx_id: Id,
    rx_id: Id,
    read_timeout: Duration,
) -> Result<CanLink<CanSocket, MonotonicClock>, LinkSetupError> {
    let socket = CanSocket::open(iface).map_err(can_err(iface))?;
    socket
        .set_read_timeout(read_timeout)
        .map_err(can_err(iface))?;
    Ok(CanLink::new_classic(
        socket,
        MonotonicClock::new(),
        tx_id,
        rx_id,
        REASSEMBLY_TIMEOUT_MS,
    ))
}

/// CAN FD on `iface` (the interface must have FD enabled, e.g. a `vcan`
/// with `mtu 72`).
pub fn open_can_fd(
    iface: &str,
    tx_id: Id,
    rx_id: Id,
    read_timeout: Duration,
) -> Result<CanLink<CanFdSocket, MonotonicClock>, LinkSetupError> {
    let socket = CanFdSocket::open(iface).map_err(can_err(iface))?;
    socket
        .set_read_timeout(read_timeout)
        .map_err(can_err(iface))?;
    Ok(CanLink::new_fd(
        socket,
        MonotonicClock::new(),
        tx_id,
        rx_id,
        REASSEMBLY_TIMEOUT_MS,
    ))
}
