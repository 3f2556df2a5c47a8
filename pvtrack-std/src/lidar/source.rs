//! [`LidarSource`]: a packet source, a decoder and an assembler as one
//! iterator of scans. This is what `replay` and `live` consume.

use std::net::SocketAddr;
use std::path::Path;
use std::time::Duration;

use super::capture::{PacketSource, PcapSource, UdpSource};
use super::scan::{Scan, ScanAssembler, ScanConfig};
use super::{Decoder, LidarError, SkipStats, MAX_PAYLOAD};

/// Assembled scans from any [`PacketSource`]; the last, partial scan comes
/// out when the source ends. Bad packets never stop it: see [`Self::stats`].
pub struct LidarSource<S> {
    packets: S,
    decoder: Decoder,
    assembler: ScanAssembler,
    stats: SkipStats,
    payload: Vec<u8>,
    ended: bool,
}

impl LidarSource<PcapSource> {
    /// Replay a pcap/pcapng capture, keeping UDP to `port` (all UDP if `None`).
    pub fn from_pcap(
        path: &Path,
        port: Option<u16>,
        decoder: Decoder,
        config: ScanConfig,
    ) -> Result<Self, LidarError> {
        Ok(Self::new(PcapSource::open(path, port)?, decoder, config))
    }
}

impl LidarSource<UdpSource> {
    /// Listen for live packets on `address`; ends after `idle_timeout`
    /// without a packet (never, if `None`).
    pub fn from_udp(
        address: SocketAddr,
        idle_timeout: Option<Duration>,
        decoder: Decoder,
        config: ScanConfig,
    ) -> Result<Self, LidarError> {
        Ok(Self::new(
            UdpSource::bind(address, idle_timeout)?,
            decoder,
            config,
        ))
    }
}

impl<S: PacketSource> LidarSource<S> {
    /// Scans from `packets`, decoded by `decoder`, cut per `config`.
    pub fn new(packets: S, decoder: Decoder, config: ScanConfig) -> Self {
        Self {
            packets,
            decoder,
            assembler: ScanAssembler::new(config),
            stats: SkipStats::default(),
            payload: Vec::with_capacity(MAX_PAYLOAD),
            ended: false,
        }
    }

    /// Packets decoded and skipped so far.
    pub fn stats(&self) -> &SkipStats {
        &self.stats
    }

    /// The packet source (e.g. to ask a [`UdpSource`] its port).
    pub fn packets(&self) -> &S {
        &self.packets
    }

    /// The decoder in use.
    pub fn decoder(&self) -> &Decoder {
        &self.decoder
    }
}

impl<S: PacketSource> Iterator for LidarSource<S> {
    type Item = Result<Scan, LidarError>;

    fn next(&mut self) -> Option<Self::Item> {
        while !self.ended {
            match self.packets.next_packet(&mut self.payload, &mut self.stats) {
                Ok(Some(time_ns)) => {
                    let done = self.assembler.push_packet(
                        &self.decoder,
                        &self.payload,
                        time_ns,
                        &mut self.stats,
                    );
                    if done.is_some() {
                        return done.map(Ok);
                    }
                }
                Ok(None) => self.ended = true,
                Err(e) => {
                    self.ended = true;
                    return Some(Err(e));
                }
            }
        }
        self.assembler.finish().map(Ok)
    }
}
