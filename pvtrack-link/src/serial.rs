//! The link over any byte stream: a UART, a USB CDC port, a pseudo-terminal.

use embedded_io::{ErrorType, Read, Write};

use super::framing::{encode_wire, FrameDecoder, LinkStats};
use super::{LinkError, Message, SERIAL_READ_CHUNK, WIRE_CAPACITY};

/// Messages over an `embedded-io` stream, framed by [`encode_wire`].
///
/// Any HAL's UART that implements `embedded_io::{Read, Write}` plugs in; on
/// Linux, pvtrack-std wraps a serial port or a pty.
pub struct SerialLink<T> {
    io: T,
    decoder: FrameDecoder,
    /// Bytes read but not yet fed to the decoder (a read may carry the end of
    /// one frame and the start of the next).
    rx: [u8; SERIAL_READ_CHUNK],
    rx_start: usize,
    rx_end: usize,
}

impl<T: ErrorType> SerialLink<T> {
    /// A link over `io`.
    pub fn new(io: T) -> Self {
        Self {
            io,
            decoder: FrameDecoder::new(),
            rx: [0; SERIAL_READ_CHUNK],
            rx_start: 0,
            rx_end: 0,
        }
    }

    /// Frames accepted and rejected by the receiving side so far.
    pub fn stats(&self) -> &LinkStats {
        self.decoder.stats()
    }

    /// The stream, e.g. to change its settings.
    pub fn io_mut(&mut self) -> &mut T {
        &mut self.io
    }

    /// Gives the stream back.
    pub fn into_inner(self) -> T {
        self.io
    }
}

impl<T: Write> SerialLink<T> {
    /// Sends one message and flushes.
    pub fn send(&mut self, msg: &Message) -> Result<(), LinkError<T::Error>> {
        let mut wire = [0u8; WIRE_CAPACITY + 2];
        let len = encode_wire(msg, &mut wire)?;
        self.io.write_all(&wire[..len]).map_err(LinkError::Io)?;
        self.io.flush().map_err(LinkError::Io)
    }
}

impl<T: Read> SerialLink<T> {
    /// Reads until the next valid message. Rejected frames are skipped and
    /// counted in [`SerialLink::stats`]. A driver error (a read timeout, say)
    /// is returned as is; calling again resumes where it stopped.
    pub fn receive(&mut self) -> Result<Message, LinkError<T::Error>> {
        loop {
            if self.rx_start == self.rx_end {
                let n = self.io.read(&mut self.rx).map_err(LinkError::Io)?;
                if n == 0 {
                    return Err(LinkError::Closed);
                }
                self.rx_start = 0;
                self.rx_end = n;
            }
            let (used, outcome) = self.decoder.feed(&self.rx[self.rx_start..self.rx_end]);
            self.rx_start += used;
            if let Some(Ok(msg)) = outcome {
                return Ok(msg);
            }
        }
    }
}
