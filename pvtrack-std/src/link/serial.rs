//! Serial ports and pseudo-terminals as `embedded-io` streams.

use std::path::Path;
use std::time::Duration;

use embedded_io_adapters::std::FromStd;
use pvtrack_link::SerialLink;
use serialport::{SerialPort, TTYPort};

use super::LinkSetupError;

/// A serial port seen through `embedded-io`.
pub type StdSerial = FromStd<TTYPort>;

/// The core [`SerialLink`] over a Linux serial port.
pub type StdSerialLink = SerialLink<StdSerial>;

/// Opens `path` at `baud`, 8N1, no flow control; reads give up after
/// `timeout` (they answer a `TimedOut` I/O error, and the link resumes on
/// the next call).
pub fn open_serial(
    path: &Path,
    baud: u32,
    timeout: Duration,
) -> Result<StdSerialLink, LinkSetupError> {
    let port = serialport::new(path.to_string_lossy(), baud)
        .timeout(timeout)
        .open_native()
        .map_err(|source| LinkSetupError::Serial {
            what: path.display().to_string(),
            source,
        })?;
    Ok(SerialLink::new(FromStd::new(port)))
}

/// A fresh pseudo-terminal pair in raw mode: what one end writes, the
/// other reads, exactly like two UARTs wired together.
pub fn pty_pair(timeout: Duration) -> Result<(TTYPort, TTYPort), LinkSetupError> {
    let serial_err = |source| LinkSetupError::Serial {
        what: "pty pair".into(),
        source,
    };
    let (mut a, mut b) = TTYPort::pair().map_err(serial_err)?;
    a.set_timeout(timeout).map_err(serial_err)?;
    b.set_timeout(timeout).map_err(serial_err)?;
    Ok((a, b))
}

/// A link over one end of a pty pair (or any already open port).
pub fn link_over(port: TTYPort) -> StdSerialLink {
    SerialLink::new(FromStd::new(port))
}
