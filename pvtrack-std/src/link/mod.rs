//! The robot link on Linux: the core crate's [`SerialLink`] and [`CanLink`]
//! over a serial port (or a pseudo-terminal) and over SocketCAN.
//!
//! A link is named by a [`LinkSpec`]: `serial:/dev/ttyUSB0[@115200]`,
//! `can:vcan0` (classic CAN, segmented), `canfd:vcan0`, or `pty` (a
//! pseudo-terminal pair made on the spot, for self-tests).

pub mod can;
pub mod self_test;
pub mod serial;

use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;

pub use pvtrack_link::{CanLink, LinkStats, Message, SerialLink};

/// Baud rate when a `serial:` spec names none.
pub const DEFAULT_BAUD: u32 = 115_200;

/// Where the link goes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum LinkSpec {
    /// A serial device at a baud rate.
    Serial {
        /// Device path, e.g. `/dev/ttyUSB0`.
        path: PathBuf,
        /// Baud rate.
        baud: u32,
    },
    /// Classic CAN on a SocketCAN interface, with the segmentation layer.
    Can {
        /// Interface name, e.g. `can0` or `vcan0`.
        iface: String,
    },
    /// CAN FD on a SocketCAN interface (64-byte segments).
    CanFd {
        /// Interface name.
        iface: String,
    },
    /// A fresh pseudo-terminal pair (runs anywhere; for self-tests).
    Pty,
}

impl FromStr for LinkSpec {
    type Err = LinkSetupError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || LinkSetupError::BadSpec(s.to_string());
        if s == "pty" {
            return Ok(Self::Pty);
        }
        let (kind, rest) = s.split_once(':').ok_or_else(bad)?;
        if rest.is_empty() {
            return Err(bad());
        }
        match kind {
            "serial" => {
                let (path, baud) = match rest.rsplit_once('@') {
                    Some((p, b)) => (p, b.parse().map_err(|_| bad())?),
                    None => (rest, DEFAULT_BAUD),
                };
                Ok(Self::Serial {
                    path: PathBuf::from(path),
                    baud,
                })
            }
            "can" => Ok(Self::Can {
                iface: rest.to_string(),
            }),
            "canfd" => Ok(Self::CanFd {
                iface: rest.to_string(),
            }),
            _ => Err(bad()),
        }
    }
}

impl fmt::Display for LinkSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Serial { path, baud } => write!(f, "serial:{}@{baud}", path.display()),
            Self::Can { iface } => write!(f, "can:{iface}"),
            Self::CanFd { iface } => write!(f, "canfd:{iface}"),
            Self::Pty => f.write_str("pty"),
        }
    }
}

/// Why a link could not be opened or used.
#[derive(Debug)]
#[non_exhaustive]
pub enum LinkSetupError {
    /// The spec is not `serial:PATH[@BAUD]`, `can:IFACE`, `canfd:IFACE` or `pty`.
    BadSpec(String),
    /// The serial device (or pty) could not be opened or configured.
    Serial {
        /// What was being opened.
        what: String,
        /// The driver's error.
        source: serialport::Error,
    },
    /// The CAN interface could not be opened or configured.
    Can {
        /// Interface name.
        iface: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// Sending or receiving failed on an open link.
    Transfer(String),
}

impl fmt::Display for LinkSetupError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::BadSpec(s) => write!(
                f,
                "bad link {s:?}: expected serial:/dev/ttyX[@BAUD], can:IFACE, canfd:IFACE or pty"
            ),
            Self::Serial { what, source } => write!(f, "serial link {what}: {source}"),
            Self::Can { iface, source } => write!(f, "CAN interface {iface}: {source}"),
            Self::Transfer(e) => write!(f, "link transfer failed: {e}"),
        }
    }
}

impl std::error::Error for LinkSetupError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Serial { source, .. } => Some(source),
            Self::Can { source, .. } => Some(source),
            _ => None,
        }
    }
}
