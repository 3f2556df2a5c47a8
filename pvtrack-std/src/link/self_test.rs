//! A loopback self-test of a link (what `pvtrack link-test` runs).
//!
//! It sends N target states and reads each back before sending the next,
//! timing every round trip. What echoes them depends on the link:
//! - `serial:` — a loopback plug (TX wired to RX) on the port;
//! - `pty` — a thread on the pair's other end writes back what it reads;
//! - `can:`/`canfd:` — a second socket on the same interface receives what
//!   the first sends (SocketCAN delivers a host's frames to its other
//!   sockets; on a real bus the tracker and a listener share it the same way).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread;
use std::time::{Duration, Instant};

use embedded_can::blocking::Can;
use pvtrack_link::{
    CanLink, LinkError, LinkStats, Message, SerialLink, TargetState, TrackState, WireBox,
};
use serialport::{SerialPort, TTYPort};

use super::can::{open_can, open_can_fd, standard_id, MonotonicClock, TRACKER_TX_ID};
use super::serial::{link_over, open_serial, pty_pair, StdSerialLink};
use super::{LinkSetupError, LinkSpec};

/// What a self-test measured.
#[derive(Clone, Debug, Default)]
pub struct LinkTestReport {
    /// Target states sent.
    pub sent: u32,
    /// Echoes received equal to what was sent.
    pub received: u32,
    /// Echoes not seen within the timeout.
    pub lost: u32,
    /// Valid messages that were not the expected echo.
    pub mismatched: u32,
    /// Round-trip time of every received echo, microseconds, sorted.
    pub rtt_us: Vec<u64>,
    /// The receiving decoder's counters.
    pub stats: LinkStats,
}

impl LinkTestReport {
    /// The `q` quantile (0..=1) of the round-trip times, microseconds.
    pub fn rtt_quantile(&self, q: f64) -> Option<u64> {
        let last = self.rtt_us.len().checked_sub(1)?;
        let at = ((last as f64) * q.clamp(0.0, 1.0)).round() as usize;
        self.rtt_us.get(at).copied()
    }
}

impl std::fmt::Display for LinkTestReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "sent {}, received {}, lost {}, mismatched {}, frames rejected {}",
            self.sent,
            self.received,
            self.lost,
            self.mismatched,
            self.stats.rejected()
        )?;
        let q = |p| self.rtt_quantile(p).unwrap_or(0);
        write!(
            f,
            "round trip (us): min {}, median {}, p99 {}, max {}",
            q(0.0),
            q(0.5),
            q(0.99),
            q(1.0)
        )
    }
}

/// One end that sends target states and hears them back.
trait Loopback {
    fn send(&mut self, msg: &Message) -> Result<(), String>;
    /// The next message, or `None` after the read timeout.
    fn receive(&mut self) -> Result<Option<Message>, String>;
    fn stats(&self) -> LinkStats;
}

fn is_timeout(e: &std::io::Error) -> bool {
    matches!(
        e.kind(),
        std::io::ErrorKind::TimedOut | std::io::ErrorKind::WouldBlock
    )
}

impl Loopback for StdSerialLink {
    fn send(&mut self, msg: &Message) -> Result<(), String> {
        SerialLink::send(self, msg).map_err(|e| e.to_string())
    }

    fn receive(&mut self) -> Result<Option<Message>, String> {
        match SerialLink::receive(self) {
            Ok(m) => Ok(Some(m)),
            Err(LinkError::Io(e)) if is_timeout(&e) => Ok(None),
            Err(e) => Err(e.to_string()),
        }
    }

    fn stats(&self) -> LinkStats {
        *SerialLink::stats(self)
    }
}

/// Two CAN links on one interface: one sends, the other listens.
struct CanLoop<C> {
    tx: CanLink<C, MonotonicClock>,
    rx: CanLink<C, MonotonicClock>,
}

impl<C: Can<Error = socketcan::Error>> Loopback for CanLoop<C> {
    fn send(&mut self, msg: &Message) -> Result<(), String> {
        self.tx.send(msg).map_err(|e| e.to_string())
    }

    fn receive(&mut self) -> Result<Option<Message>, String> {
        match self.rx.receive() {
            Ok(m) => Ok(Some(m)),
            Err(LinkError::Io(socketcan::Error::Io(e))) if is_timeout(&e) => Ok(None),
            Err(e) => Err(e.to_string()),
        }
    }

    fn stats(&self) -> LinkStats {
        *self.rx.stats()
    }
}

/// The `seq`th test message: a plausible walking person.
pub fn test_target(seq: u32) -> Message {
    let t = seq as f32 * 0.1;
    Message::Target(TargetState {
        seq,
        time_us: u64::from(seq) * 100_000,
        bbox: WireBox {
            center: [3.0 + 0.1 * t, t.sin(), -0.6],
            w: 0.5,
            l: 0.6,
            h: 1.75,
            yaw: 0.1 * t,
        },
        velocity: [1.0, 0.0, 0.0],
        confidence: 0.9,
        state: TrackState::Tracking,
    })
}

/// Runs the self-test on `spec` and answers what it measured.
pub fn self_test(
    spec: &LinkSpec,
    count: u32,
    timeout: Duration,
) -> Result<LinkTestReport, LinkSetupError> {
    match spec {
        LinkSpec::Serial { path, baud } => {
            round_trips(&mut open_serial(path, *baud, timeout)?, count, timeout)
        }
        LinkSpec::Pty => {
            let (near, far) = pty_pair(Duration::from_millis(20).min(timeout))?;
            let stop = Arc::new(AtomicBool::new(false));
            let echo = spawn_echo(far, stop.clone());
            let mut link = link_over(near);
            link.io_mut()
                .inner_mut()
                .set_timeout(timeout)
                .map_err(|source| LinkSetupError::Serial {
                    what: "pty".into(),
                    source,
                })?;
            let report = round_trips(&mut link, count, timeout);
            stop.store(true, Ordering::Relaxed);
            let _ = echo.join();
            report
        }
        LinkSpec::Can { iface } => {
            let id = standard_id(TRACKER_TX_ID);
            let mut pair = CanLoop {
                tx: open_can(iface, id, id, timeout)?,
                rx: open_can(iface, id, id, timeout)?,
            };
            round_trips(&mut pair, count, timeout)
        }
        LinkSpec::CanFd { iface } => {
            let id = standard_id(TRACKER_TX_ID);
            let mut pair = CanLoop {
                tx: open_can_fd(iface, id, id, timeout)?,
                rx: open_can_fd(iface, id, id, timeout)?,
            };
            round_trips(&mut pair, count, timeout)
        }
    }
}

/// Writes back every byte the far end of a pty reads, until `stop`.
fn spawn_echo(mut port: TTYPort, stop: Arc<AtomicBool>) -> thread::JoinHandle<()> {
    use std::io::{Read, Write};
    thread::spawn(move || {
        let mut buf = [0u8; 256];
        while !stop.load(Ordering::Relaxed) {
            match port.read(&mut buf) {
                Ok(0) => return,
                Ok(n) => {
                    if port.write_all(&buf[..n]).is_err() {
                        return;
                    }
                }
                Err(e) if is_timeout(&e) || e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(_) => return,
            }
        }
    })
}

fn round_trips(
    link: &mut dyn Loopback,
    count: u32,
    timeout: Duration,
) -> Result<LinkTestReport, LinkSetupError> {
    let mut report = LinkTestReport::default();
    for seq in 0..count {
        let msg = test_target(seq);
        let start = Instant::now();
        link.send(&msg).map_err(LinkSetupError::Transfer)?;
        report.sent += 1;
        loop {
            match link.receive().map_err(LinkSetupError::Transfer)? {
                Some(m) if m == msg => {
                    report.received += 1;
                    report.rtt_us.push(start.elapsed().as_micros() as u64);
                    break;
                }
                // A late echo of an earlier message, or something else.
                Some(_) => report.mismatched += 1,
                None => {}
            }
            if start.elapsed() >= timeout {
                report.lost += 1;
                break;
            }
        }
    }
    report.rtt_us.sort_unstable();
    report.stats = link.stats();
    Ok(report)
}
