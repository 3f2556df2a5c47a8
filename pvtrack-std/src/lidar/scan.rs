//! Scan assembly: decoded packets → one 360° scan per revolution.
//!
//! A scan is cut where the firing azimuth ([`LidarPoint::sweep_cdeg`], which
//! grows with time) crosses [`ScanConfig::cut_cdeg`]; cutting on the firing
//! azimuth rather than each return's direction keeps a scan one contiguous
//! slice of time even when lasers have azimuth offsets (the QT64's reach
//! ±9°). Returns outside the range window or of an unwanted echo are dropped.

use super::{Decoder, LidarPoint, SkipStats, FULL_TURN_CDEG, HOUR_NS};

/// Which echoes of a dual-return sensor go into the scan.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ReturnSelection {
    /// Every echo (both of a dual pair, an identical pair once).
    #[default]
    All,
    /// Only what a strongest-return sensor would report.
    Strongest,
    /// Only what a last-return sensor would report.
    Last,
}

/// How packets become scans.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScanConfig {
    /// Azimuth where one scan ends and the next begins, hundredths of a degree.
    pub cut_cdeg: u16,
    /// Returns nearer than this are dropped, metres (exclusive).
    pub min_range_m: f32,
    /// Returns farther than this are dropped, metres (exclusive).
    pub max_range_m: f32,
    /// Which echoes to keep.
    pub returns: ReturnSelection,
    /// Keep only returns whose azimuth is in `[from, to]` (hundredths of a
    /// degree, inclusive; `from > to` wraps through 0°); `None` keeps all.
    pub azimuth_window: Option<(u16, u16)>,
}

impl Default for ScanConfig {
    /// Cut at 0°, keep 0.3 m … 300 m, all echoes, all azimuths.
    fn default() -> Self {
        Self {
            cut_cdeg: 0,
            min_range_m: 0.3,
            max_range_m: 300.0,
            returns: ReturnSelection::All,
            azimuth_window: None,
        }
    }
}

/// One assembled scan.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Scan {
    /// Time of the scan's first return, ns since the Unix epoch (as the
    /// packets were stamped: capture or receive time).
    pub stamp_ns: u64,
    /// The returns, in firing order; `time_ns` counts from `stamp_ns`.
    pub points: Vec<LidarPoint>,
    /// Firing azimuth of the first and last return, counted from the cut
    /// (hundredths of a degree, `0..36000`).
    pub sweep_span_cdeg: (u16, u16),
}

impl Scan {
    /// True when the scan covers the whole turn (within 2°): false for the
    /// pieces at the start and end of a capture.
    pub fn is_full_turn(&self) -> bool {
        let (first, last) = self.sweep_span_cdeg;
        !self.points.is_empty() && last.saturating_sub(first) >= FULL_TURN_CDEG - 200
    }
}

/// Collects packets into scans; see the module doc.
#[derive(Debug)]
pub struct ScanAssembler {
    config: ScanConfig,
    current: Scan,
    /// Sweep of the last return seen, counted from the cut.
    last_sweep: Option<u16>,
    /// A scan completed in the middle of the packet being decoded.
    completed: Option<Scan>,
    clock: SensorClock,
}

/// Packet times: the sensor's clock for the spacing between packets (µs
/// exact, where capture times jitter), the capture clock for the epoch.
#[derive(Debug, Default)]
struct SensorClock {
    /// (capture time, sensor time past the hour) of the reference packet.
    anchor: Option<(u64, u64)>,
}

impl SensorClock {
    /// Re-anchor when the two clocks disagree by more than this (a sensor
    /// without time sync drifts, or the capture paused for an hour).
    const MAX_DISAGREEMENT_NS: u64 = 50_000_000;

    fn packet_time(&mut self, capture_ns: u64, sensor_ns: Option<u64>) -> u64 {
        let Some(sensor_ns) = sensor_ns else {
            return capture_ns;
        };
        if let Some((capture0, sensor0)) = self.anchor {
            let elapsed = (sensor_ns + HOUR_NS - sensor0) % HOUR_NS;
            if elapsed == 0 {
                return capture_ns; // a clock that does not run (zeroed field)
            }
            let time = capture0 + elapsed;
            if time.abs_diff(capture_ns) <= Self::MAX_DISAGREEMENT_NS {
                return time;
            }
        }
        self.anchor = Some((capture_ns, sensor_ns));
        capture_ns
    }
}

impl ScanAssembler {
    /// An assembler with nothing collected.
    pub fn new(config: ScanConfig) -> Self {
        Self {
            config,
            current: Scan::default(),
            last_sweep: None,
            completed: None,
            clock: SensorClock::default(),
        }
    }

    /// Its configuration.
    pub fn config(&self) -> &ScanConfig {
        &self.config
    }

    /// Decode `payload` (stamped `packet_time_ns`) into the current scan;
    /// returns the scan that this packet completed, if any. A bad packet is
    /// counted in `stats` and skipped.
    pub fn push_packet(
        &mut self,
        decoder: &Decoder,
        payload: &[u8],
        packet_time_ns: u64,
        stats: &mut SkipStats,
    ) -> Option<Scan> {
        let packet_time_ns = self
            .clock
            .packet_time(packet_time_ns, decoder.sensor_time_ns(payload));
        match decoder.decode(payload, |p| self.push_point(p, packet_time_ns)) {
            Ok(()) => stats.packets += 1,
            Err(reason) => stats.record(reason),
        }
        self.completed.take()
    }

    /// The partly collected scan, if it has any points (at end of input).
    pub fn finish(&mut self) -> Option<Scan> {
        self.last_sweep = None;
        let scan = std::mem::take(&mut self.current);
        (!scan.points.is_empty()).then_some(scan)
    }

    fn push_point(&mut self, mut point: LidarPoint, packet_time_ns: u64) {
        let turn = FULL_TURN_CDEG as u32;
        let sweep =
            ((point.sweep_cdeg as u32 + turn - self.config.cut_cdeg as u32 % turn) % turn) as u16;
        // The sweep only moves forward: a drop of more than half a turn is the cut.
        if self
            .last_sweep
            .is_some_and(|last| sweep + FULL_TURN_CDEG / 2 < last)
        {
            let done = std::mem::take(&mut self.current);
            if !done.points.is_empty() {
                self.completed = Some(done);
            }
        }
        self.last_sweep = Some(sweep);
        let c = &self.config;
        let wanted = match c.returns {
            ReturnSelection::All => true,
            ReturnSelection::Strongest => point.return_type.is_strongest(),
            ReturnSelection::Last => point.return_type.is_last(),
        };
        let in_window = match c.azimuth_window {
            None => true,
            Some((from, to)) if from <= to => (from..=to).contains(&point.azimuth_cdeg),
            Some((from, to)) => point.azimuth_cdeg >= from || point.azimuth_cdeg <= to,
        };
        let in_range = point.distance > c.min_range_m && point.distance < c.max_range_m;
        if !(wanted && in_window && in_range) {
            return;
        }
        let time = packet_time_ns + point.time_ns as u64;
        let scan = &mut self.current;
        if scan.points.is_empty() {
            scan.stamp_ns = time;
            scan.sweep_span_cdeg = (sweep, sweep);
        }
        point.time_ns = u32::try_from(time.saturating_sub(scan.stamp_ns)).unwrap_or(u32::MAX);
        scan.sweep_span_cdeg.1 = sweep;
        scan.points.push(point);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lidar::rs16;

    fn rs16_decoder() -> Decoder {
        Decoder::Rs16(rs16::Rs16Calibration::nominal())
    }

    #[test]
    fn cuts_at_configured_azimuth_and_filters_range() {
        let decoder = rs16_decoder();
        let config = ScanConfig {
            cut_cdeg: 9000,
            min_range_m: 1.0,
            max_range_m: 50.0,
            ..ScanConfig::default()
        };
        let mut asm = ScanAssembler::new(config);
        let mut stats = SkipStats::default();
        let mut scans = Vec::new();
        // 2.5 turns of packets, 12 blocks × 20 cdeg = 2.4° per packet.
        for k in 0..375u32 {
            // Channel 0 at 0.5 m (dropped: too near), channel 1 at 100 m (too far).
            let p = rs16::build_packet((k * 240 % 36_000) as u16, 20, |_, ch| match ch {
                0 => 100,
                1 => 20_000,
                _ => 1000,
            });
            if let Some(s) = asm.push_packet(&decoder, &p, k as u64 * 1_333_000, &mut stats) {
                scans.push(s);
            }
        }
        scans.extend(asm.finish());
        assert_eq!(stats.packets, 375);
        // 900° of sweep cut at 90°, 450°, 810°: two pieces and two full turns.
        assert_eq!(scans.len(), 4);
        let full: Vec<bool> = scans.iter().map(Scan::is_full_turn).collect();
        assert_eq!(full, [false, true, true, false]);
        let full = &scans[1];
        assert_eq!(full.points.len(), 150 * 12 * 30);
        assert!(full
            .points
            .iter()
            .all(|p| p.distance > 1.0 && p.distance < 50.0));
        assert!(full.points.first().unwrap().sweep_cdeg >= 9000);
        assert!(full.points.first().unwrap().sweep_cdeg < 9000 + 20);
        // Per-point time counts from the stamp and grows across the scan.
        assert_eq!(full.points[0].time_ns, 0);
        let last = full.points.last().unwrap().time_ns;
        assert!(last > 190_000_000 && last < 201_000_000, "{last}");
        let total: usize = scans.iter().map(|s| s.points.len()).sum();
        assert_eq!(total, 375 * 12 * 30);
    }

    #[test]
    fn azimuth_window_keeps_inclusive_range_and_wraps() {
        let decoder = rs16_decoder();
        let mut stats = SkipStats::default();
        // Block b spans azimuths [az0 + 20b, az0 + 20b + 19]: 16 firings per
        // half-block, 0.54 cdeg apart, rounded.
        for (az0, window) in [(0, (100, 200)), (35_900, (35_950, 50))] {
            let config = ScanConfig {
                cut_cdeg: 18_000, // far away: no cut inside the packet
                min_range_m: 0.0,
                azimuth_window: Some(window),
                ..ScanConfig::default()
            };
            let mut asm = ScanAssembler::new(config);
            let p = rs16::build_packet(az0, 20, |_, _| 1000);
            assert!(asm.push_packet(&decoder, &p, 0, &mut stats).is_none());
            let scan = asm.finish().unwrap();
            // 5 whole blocks, and one return exactly on the upper bound.
            assert_eq!(scan.points.len(), 5 * 32 + 1, "{window:?}");
            assert!(scan.points.iter().any(|p| p.azimuth_cdeg == window.1));
        }
    }

    #[test]
    fn sensor_clock_spaces_packets_and_reanchors_on_disagreement() {
        let mut clock = SensorClock::default();
        assert_eq!(clock.packet_time(1_000_000, None), 1_000_000);
        // First packet anchors; later ones follow the sensor, not the jitter.
        assert_eq!(
            clock.packet_time(5_000_000_000, Some(HOUR_NS - 1000)),
            5_000_000_000
        );
        assert_eq!(
            clock.packet_time(5_000_030_000, Some(326_000)),
            5_000_327_000
        ); // across the hour
           // A jump beyond 50 ms re-anchors on the capture clock.
        assert_eq!(
            clock.packet_time(9_000_000_000, Some(400_000)),
            9_000_000_000
        );
        assert_eq!(
            clock.packet_time(9_000_001_400, Some(401_000)),
            9_000_001_000
        );
    }

    /// A VLP-16 dual packet: every echo identical (2 m) except laser 0 of
    /// the first sequence, whose odd-block echo is farther (4 m) and weaker.
    fn vlp16_dual_packet() -> Vec<u8> {
        let mut p = vec![0u8; 1206];
        for b in 0..12 {
            let o = b * 100;
            p[o..o + 2].copy_from_slice(&[0xFF, 0xEE]);
            p[o + 2..o + 4].copy_from_slice(&(1000 + 40 * (b as u16 / 2)).to_le_bytes());
            for r in 0..32 {
                let (raw, intensity) = if r == 0 && b % 2 == 1 {
                    (2000u16, 5)
                } else {
                    (1000, 10)
                };
                p[o + 4 + r * 3..o + 6 + r * 3].copy_from_slice(&raw.to_le_bytes());
                p[o + 6 + r * 3] = intensity;
            }
        }
        p[1204] = 0x39;
        p
    }

    #[test]
    fn return_selection_keeps_the_wanted_echoes() {
        let decoder = Decoder::Vlp16(crate::lidar::vlp16::Vlp16Calibration::nominal());
        let mut stats = SkipStats::default();
        let far = |s: &Scan| s.points.iter().filter(|p| p.distance > 3.0).count();
        let mut kept = Vec::new();
        for returns in [
            ReturnSelection::All,
            ReturnSelection::Strongest,
            ReturnSelection::Last,
        ] {
            let mut asm = ScanAssembler::new(ScanConfig {
                returns,
                ..ScanConfig::default()
            });
            asm.push_packet(&decoder, &vlp16_dual_packet(), 0, &mut stats);
            let scan = asm.finish().unwrap();
            kept.push((scan.points.len(), far(&scan)));
        }
        // 6 pairs × 32: 186 identical + 6 (near, strong) + 6 (far, weak).
        assert_eq!(kept, [(198, 6), (192, 0), (192, 6)]);
        assert_eq!(stats.packets, 3);
    }

    #[test]
    fn bad_packets_are_counted_not_fatal() {
        let mut asm = ScanAssembler::new(ScanConfig::default());
        let mut stats = SkipStats::default();
        assert!(asm
            .push_packet(&rs16_decoder(), &[0u8; 10], 0, &mut stats)
            .is_none());
        assert_eq!((stats.packets, stats.wrong_length), (0, 1));
        assert!(asm.finish().is_none());
    }
}
