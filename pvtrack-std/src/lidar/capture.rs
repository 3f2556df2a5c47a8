//! Packet sources: UDP payloads from a pcap/pcapng file or a live socket.
//!
//! The capture file is read by `pcap-parser`; this module only unwraps the
//! link layer (Ethernet with optional 802.1Q tags, Linux cooked v1/v2, raw
//! IP, BSD loopback), IPv4 and UDP. Frames that are something else are
//! counted in [`SkipStats`] and skipped.

use std::fs::File;
use std::io::Read;
use std::net::{SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use pcap_parser::pcapng::Block;
use pcap_parser::traits::PcapReaderIterator;
use pcap_parser::{create_reader, Linktype, PcapBlockOwned, PcapError};

use super::{LidarError, SkipReason, SkipStats};

/// Something that yields UDP payloads with their arrival time.
pub trait PacketSource {
    /// Copy the next payload into `payload` and return its time (ns since
    /// the Unix epoch), or `None` at the end of the input. Frames that are
    /// not sensor packets are counted in `stats` and passed over.
    fn next_packet(
        &mut self,
        payload: &mut Vec<u8>,
        stats: &mut SkipStats,
    ) -> Result<Option<u64>, LidarError>;
}

/// The UDP payload of one captured link-layer frame, or why there is none.
/// `port` keeps only datagrams to that destination port.
pub fn udp_payload(
    linktype: Linktype,
    frame: &[u8],
    port: Option<u16>,
) -> Result<&[u8], SkipReason> {
    let ip = match linktype {
        Linktype::ETHERNET => {
            let mut at = 12;
            loop {
                let ethertype = be16(frame, at).ok_or(SkipReason::TruncatedFrame)?;
                match ethertype {
                    0x8100 | 0x88A8 => at += 4, // VLAN tag
                    0x0800 => break frame.get(at + 2..),
                    _ => return Err(SkipReason::NotUdp),
                }
            }
        }
        Linktype::LINUX_SLL => match be16(frame, 14).ok_or(SkipReason::TruncatedFrame)? {
            0x0800 => frame.get(16..),
            _ => return Err(SkipReason::NotUdp),
        },
        Linktype::LINUX_SLL2 => match be16(frame, 0).ok_or(SkipReason::TruncatedFrame)? {
            0x0800 => frame.get(20..),
            _ => return Err(SkipReason::NotUdp),
        },
        Linktype::RAW | Linktype::IPV4 => Some(frame),
        Linktype::NULL => {
            let family = frame.get(..4).ok_or(SkipReason::TruncatedFrame)?;
            // AF_INET = 2, in the capturing host's byte order.
            if family != [2, 0, 0, 0] && family != [0, 0, 0, 2] {
                return Err(SkipReason::NotUdp);
            }
            frame.get(4..)
        }
        Linktype(other) => return Err(SkipReason::UnsupportedLinkType { linktype: other }),
    }
    .ok_or(SkipReason::TruncatedFrame)?;
    let &first = ip.first().ok_or(SkipReason::TruncatedFrame)?;
    if first >> 4 != 4 {
        return Err(SkipReason::NotUdp);
    }
    let header_len = (first & 0x0F) as usize * 4;
    let total_len = be16(ip, 2).ok_or(SkipReason::TruncatedFrame)? as usize;
    let fragment = be16(ip, 6).ok_or(SkipReason::TruncatedFrame)?;
    if header_len < 20 || total_len < header_len || ip.len() < total_len {
        return Err(SkipReason::TruncatedFrame);
    }
    if *ip.get(9).ok_or(SkipReason::TruncatedFrame)? != 17 {
        return Err(SkipReason::NotUdp);
    }
    if fragment & 0x3FFF != 0 {
        return Err(SkipReason::TruncatedFrame); // more fragments or a later one
    }
    let udp = &ip[header_len..total_len];
    let dst_port = be16(udp, 2).ok_or(SkipReason::TruncatedFrame)?;
    let udp_len = be16(udp, 4).ok_or(SkipReason::TruncatedFrame)? as usize;
    if udp_len < 8 || udp.len() < udp_len {
        return Err(SkipReason::TruncatedFrame);
    }
    if port.is_some_and(|p| p != dst_port) {
        return Err(SkipReason::OtherPort { port: dst_port });
    }
    Ok(&udp[8..udp_len])
}

fn be16(b: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_be_bytes([*b.get(at)?, *b.get(at + 1)?]))
}

/// Bytes of capture buffered: more than any frame (64 KiB snap length).
const CAPTURE_BUFFER: usize = 1 << 18;

/// Per-interface facts a pcapng file gives once.
#[derive(Clone, Copy)]
struct Interface {
    linktype: Linktype,
    /// Timestamp units per second.
    resolution: u64,
}

/// UDP payloads from a pcap or pcapng file.
pub struct PcapSource {
    path: PathBuf,
    reader: Box<dyn PcapReaderIterator + Send>,
    framing: Framing,
    done: bool,
}

/// What the file said about its frames so far.
struct Framing {
    port: Option<u16>,
    /// Legacy pcap: one interface; pcapng: one per interface block.
    interfaces: Vec<Interface>,
    nanosecond: bool,
}

impl PcapSource {
    /// Open `path`; `port` keeps only UDP datagrams to that port.
    pub fn open(path: &Path, port: Option<u16>) -> Result<Self, LidarError> {
        let file = File::open(path).map_err(|source| LidarError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::from_reader(path, file, port)
    }

    /// Read a capture from any reader; `name` is what errors call it.
    pub fn from_reader(
        name: &Path,
        reader: impl Read + Send + 'static,
        port: Option<u16>,
    ) -> Result<Self, LidarError> {
        let reader =
            create_reader(CAPTURE_BUFFER, reader).map_err(|e| LidarError::NotACapture {
                path: name.to_owned(),
                message: format!("{e:?}"),
            })?;
        let framing = Framing {
            port,
            interfaces: Vec::new(),
            nanosecond: false,
        };
        Ok(Self {
            path: name.to_owned(),
            reader,
            framing,
            done: false,
        })
    }
}

impl Framing {
    /// Handle one block: `Some(time)` when it held a payload, now in `payload`.
    fn on_block(
        &mut self,
        block: PcapBlockOwned<'_>,
        payload: &mut Vec<u8>,
        stats: &mut SkipStats,
    ) -> Option<u64> {
        let (iface, time_ns, data, truncated) = match block {
            PcapBlockOwned::LegacyHeader(h) => {
                self.nanosecond = h.is_nanosecond_precision();
                let resolution = if self.nanosecond {
                    1_000_000_000
                } else {
                    1_000_000
                };
                self.interfaces = vec![Interface {
                    linktype: h.network,
                    resolution,
                }];
                return None;
            }
            PcapBlockOwned::Legacy(b) => {
                let iface = *self.interfaces.first()?;
                let sub_ns = b.ts_usec as u64 * (1_000_000_000 / iface.resolution);
                (
                    iface,
                    b.ts_sec as u64 * 1_000_000_000 + sub_ns,
                    b.data,
                    b.caplen < b.origlen,
                )
            }
            PcapBlockOwned::NG(Block::SectionHeader(_)) => {
                self.interfaces.clear();
                return None;
            }
            PcapBlockOwned::NG(Block::InterfaceDescription(idb)) => {
                let resolution = idb.ts_resolution().unwrap_or(1_000_000).max(1);
                self.interfaces.push(Interface {
                    linktype: idb.linktype,
                    resolution,
                });
                return None;
            }
            PcapBlockOwned::NG(Block::EnhancedPacket(epb)) => {
                let Some(&iface) = self.interfaces.get(epb.if_id as usize) else {
                    stats.record(SkipReason::TruncatedFrame); // a packet of an undeclared interface
                    return None;
                };
                let ticks = ((epb.ts_high as u64) << 32) | epb.ts_low as u64;
                let time_ns = (ticks as u128 * 1_000_000_000 / iface.resolution as u128) as u64;
                let data = epb.data.get(..epb.caplen as usize).unwrap_or(epb.data);
                (iface, time_ns, data, epb.caplen < epb.origlen)
            }
            PcapBlockOwned::NG(_) => return None,
        };
        if truncated {
            stats.record(SkipReason::TruncatedFrame); // snaplen cut the frame
            return None;
        }
        match udp_payload(iface.linktype, data, self.port) {
            Ok(udp) => {
                payload.clear();
                payload.extend_from_slice(udp);
                Some(time_ns)
            }
            Err(reason) => {
                stats.record(reason);
                None
            }
        }
    }
}

impl PacketSource for PcapSource {
    fn next_packet(
        &mut self,
        payload: &mut Vec<u8>,
        stats: &mut SkipStats,
    ) -> Result<Option<u64>, LidarError> {
        while !self.done {
            let (consumed, found) = match self.reader.next() {
                Ok((offset, block)) => (offset, self.framing.on_block(block, payload, stats)),
                Err(PcapError::Eof) => {
                    self.done = true;
                    break;
                }
                Err(PcapError::Incomplete(_)) => {
                    self.reader.refill().map_err(|e| LidarError::NotACapture {
                        path: self.path.clone(),
                        message: format!("{e:?}"),
                    })?;
                    continue;
                }
                Err(PcapError::UnexpectedEof) => {
                    stats.record(SkipReason::TruncatedRecord);
                    self.done = true;
                    break;
                }
                Err(e) => {
                    return Err(LidarError::NotACapture {
                        path: self.path.clone(),
                        message: format!("{e:?}"),
                    });
                }
            };
            self.reader.consume(consumed);
            if found.is_some() {
                return Ok(found);
            }
        }
        Ok(None)
    }
}

/// UDP payloads from a live socket.
pub struct UdpSource {
    socket: UdpSocket,
    address: SocketAddr,
    buffer: Box<[u8; 65_536]>,
}

impl UdpSource {
    /// Listen on `address` (e.g. `0.0.0.0:2368`). With `idle_timeout`, the
    /// source ends when no datagram arrives for that long; without, it waits
    /// for ever.
    pub fn bind(address: SocketAddr, idle_timeout: Option<Duration>) -> Result<Self, LidarError> {
        let io = |source| LidarError::Io {
            path: PathBuf::from(address.to_string()),
            source,
        };
        let socket = UdpSocket::bind(address).map_err(io)?;
        socket.set_read_timeout(idle_timeout).map_err(io)?;
        let address = socket.local_addr().map_err(io)?;
        Ok(Self {
            socket,
            address,
            buffer: Box::new([0; 65_536]),
        })
    }

    /// The address actually bound (the port, when 0 was asked for).
    pub fn local_addr(&self) -> SocketAddr {
        self.address
    }
}

impl PacketSource for UdpSource {
    fn next_packet(
        &mut self,
        payload: &mut Vec<u8>,
        stats: &mut SkipStats,
    ) -> Result<Option<u64>, LidarError> {
        let _ = stats; // a socket delivers only UDP to our port
        match self.socket.recv(&mut self.buffer[..]) {
            Ok(n) => {
                let now = SystemTime::now()
                    .duration_since(UNIX_EPOCH)
                    .unwrap_or_default();
                payload.clear();
                payload.extend_from_slice(&self.buffer[..n]);
                Ok(Some(now.as_nanos() as u64))
            }
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                Ok(None)
            }
            Err(source) => Err(LidarError::Io {
                path: PathBuf::from(self.address.to_string()),
                source,
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An Ethernet/IPv4/UDP frame to `port` carrying `payload`.
    pub(crate) fn ethernet_udp(port: u16, payload: &[u8]) -> Vec<u8> {
        let mut f = vec![0xFF; 12];
        f.extend_from_slice(&[0x08, 0x00]);
        f.extend_from_slice(&ipv4_udp(port, payload));
        f
    }

    pub(crate) fn ipv4_udp(port: u16, payload: &[u8]) -> Vec<u8> {
        let total = (20 + 8 + payload.len()) as u16;
        let mut ip = vec![
            0x45, 0, 0, 0, 0, 0, 0x40, 0, 64, 17, 0, 0, 192, 168, 1, 201, 255, 255, 255, 255,
        ];
        ip[2..4].copy_from_slice(&total.to_be_bytes());
        ip.extend_from_slice(&2368u16.to_be_bytes());
        ip.extend_from_slice(&port.to_be_bytes());
        ip.extend_from_slice(&(8 + payload.len() as u16).to_be_bytes());
        ip.extend_from_slice(&[0, 0]);
        ip.extend_from_slice(payload);
        ip
    }

    #[test]
    fn unwraps_ethernet_vlan_and_cooked_frames() {
        let data = [1u8, 2, 3];
        let eth = ethernet_udp(2368, &data);
        assert_eq!(
            udp_payload(Linktype::ETHERNET, &eth, Some(2368)),
            Ok(&data[..])
        );
        assert_eq!(
            udp_payload(Linktype::ETHERNET, &eth, Some(9)),
            Err(SkipReason::OtherPort { port: 2368 })
        );
        let mut vlan = eth[..12].to_vec();
        vlan.extend_from_slice(&[0x81, 0x00, 0x00, 0x05]);
        vlan.extend_from_slice(&eth[12..]);
        assert_eq!(udp_payload(Linktype::ETHERNET, &vlan, None), Ok(&data[..]));
        let mut sll = vec![0u8; 14];
        sll.extend_from_slice(&[0x08, 0x00]);
        sll.extend_from_slice(&ipv4_udp(2368, &data));
        assert_eq!(udp_payload(Linktype::LINUX_SLL, &sll, None), Ok(&data[..]));
        let mut sll2 = vec![0x08, 0x00];
        sll2.extend_from_slice(&[0u8; 18]);
        sll2.extend_from_slice(&ipv4_udp(2368, &data));
        assert_eq!(
            udp_payload(Linktype::LINUX_SLL2, &sll2, None),
            Ok(&data[..])
        );
        assert_eq!(
            udp_payload(Linktype::RAW, &ipv4_udp(1, &data), None),
            Ok(&data[..])
        );
    }

    #[test]
    fn rejects_other_frames_with_reasons() {
        let eth = ethernet_udp(2368, &[9; 40]);
        let mut arp = eth.clone();
        arp[12..14].copy_from_slice(&[0x08, 0x06]);
        assert_eq!(
            udp_payload(Linktype::ETHERNET, &arp, None),
            Err(SkipReason::NotUdp)
        );
        let mut tcp = eth.clone();
        tcp[14 + 9] = 6;
        assert_eq!(
            udp_payload(Linktype::ETHERNET, &tcp, None),
            Err(SkipReason::NotUdp)
        );
        let mut frag = eth.clone();
        frag[14 + 6] = 0x20; // more fragments
        assert_eq!(
            udp_payload(Linktype::ETHERNET, &frag, None),
            Err(SkipReason::TruncatedFrame)
        );
        for cut in 0..eth.len() - 40 {
            assert!(
                udp_payload(Linktype::ETHERNET, &eth[..cut], None).is_err(),
                "cut {cut}"
            );
        }
        assert_eq!(
            udp_payload(Linktype(147), &eth, None),
            Err(SkipReason::UnsupportedLinkType { linktype: 147 })
        );
    }
}
