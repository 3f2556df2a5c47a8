//! RoboSense RS-LiDAR-16 MSOP packets.
//!
//! Layout, from RoboSense's RS-LiDAR-16 user guide (MSOP section): a
//! 1248-byte payload = a 42-byte header starting with the 8-byte sync
//! `55 AA 05 0A 5A A5 50 A0`, 12 blocks of 100 bytes (flag `FF EE`, azimuth
//! u16 **big-endian** in hundredths of a degree, 32 channels of distance u16
//! big-endian in 5 mm units + reflectivity: two firing sequences of the 16
//! lasers), then 4 reserved bytes and the tail `00 FF`. A sequence takes
//! 55.5 µs, one laser every 3 µs.
//!
//! No real RS-16 capture exists here: the tests build packets from that
//! documented layout, so this decoder is checked against the document, not
//! against a sensor. Only single-return mode is handled (the MSOP packet
//! does not say which echo it carries; the DIFOP packet does): the caller
//! says which via [`Rs16Calibration::return_type`].

use std::path::Path;

use super::{
    cdeg_to_rad, polar_to_xy, rings_by_elevation, LidarError, LidarPoint, ReturnType, SkipReason,
    FULL_TURN_CDEG,
};

/// Bytes in an MSOP payload.
pub const PACKET_LEN: usize = 1248;
/// Lasers (rings).
pub const LASERS: usize = 16;
/// The MSOP header's sync bytes.
pub const SYNC: [u8; 8] = [0x55, 0xAA, 0x05, 0x0A, 0x5A, 0xA5, 0x50, 0xA0];
const HEADER_LEN: usize = 42;
const BLOCKS: usize = 12;
const BLOCK_LEN: usize = 100;
const BLOCK_FLAG: [u8; 2] = [0xFF, 0xEE];
const DISTANCE_UNIT_M: f32 = 0.005;
const FIRING_US: f32 = 3.0;
const SEQUENCE_US: f32 = 55.5;

/// Elevations and azimuth offsets of the 16 lasers, in channel order.
#[derive(Clone, Debug, PartialEq)]
pub struct Rs16Calibration {
    /// Elevation of each channel, radians.
    pub elevation: [f32; LASERS],
    /// Azimuth offset of each channel, hundredths of a degree (added).
    pub azimuth_offset_cdeg: [f32; LASERS],
    /// Ring of each channel (rank by elevation).
    pub ring: [u16; LASERS],
    /// Which echo the sensor was set to send.
    pub return_type: ReturnType,
}

impl Rs16Calibration {
    /// The user guide's nominal table: channels 0–7 at −15° … −1°,
    /// channels 8–15 at +15° … +1°, no azimuth offsets; strongest return.
    pub fn nominal() -> Self {
        let mut elevation = [0f32; LASERS];
        for (ch, e) in elevation.iter_mut().enumerate() {
            let deg = if ch < 8 {
                -15 + 2 * ch as i32
            } else {
                15 - 2 * (ch as i32 - 8)
            };
            *e = (deg as f32).to_radians();
        }
        Self::new(elevation, [0.0; LASERS])
    }

    fn new(elevation: [f32; LASERS], azimuth_offset_cdeg: [f32; LASERS]) -> Self {
        Self {
            ring: rings_by_elevation(&elevation),
            elevation,
            azimuth_offset_cdeg,
            return_type: ReturnType::Strongest,
        }
    }

    /// Read rslidar's `angle.csv`: 16 lines `elevation,azimuth` in degrees.
    pub fn from_file(path: &Path) -> Result<Self, LidarError> {
        super::read_calibration(path, Self::parse)
    }

    /// Parse the text of [`Rs16Calibration::from_file`]; an error is
    /// (1-based line, message).
    pub fn parse(text: &str) -> Result<Self, (usize, String)> {
        let mut elevation = [0f32; LASERS];
        let mut offset = [0f32; LASERS];
        let mut n = 0;
        for (i, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() {
                continue;
            }
            if n == LASERS {
                return Err((i + 1, format!("more than {LASERS} lines")));
            }
            let mut fields = line.split(',').map(|f| f.trim().parse::<f32>());
            match (fields.next(), fields.next()) {
                (Some(Ok(e)), Some(Ok(a))) if e.is_finite() && a.is_finite() => {
                    elevation[n] = e.to_radians();
                    offset[n] = a * 100.0;
                }
                _ => {
                    return Err((
                        i + 1,
                        format!("expected `elevation,azimuth` in degrees, got `{line}`"),
                    ))
                }
            }
            n += 1;
        }
        if n != LASERS {
            return Err((0, format!("{n} lines, an RS-16 has {LASERS}")));
        }
        Ok(Self::new(elevation, offset))
    }
}

/// The header's timestamp (year, month, day, hour, minute, second, ms and
/// µs, big-endian) as ns past the hour; `None` if a field is out of range.
pub fn sensor_time_ns(payload: &[u8]) -> Option<u64> {
    let t = payload
        .get(20..30)
        .filter(|_| payload.len() == PACKET_LEN)?;
    let (minute, second) = (t[4] as u64, t[5] as u64);
    let ms = u16::from_be_bytes([t[6], t[7]]) as u64;
    let us = u16::from_be_bytes([t[8], t[9]]) as u64;
    if minute >= 60 || second >= 60 || ms >= 1000 || us >= 1000 {
        return None;
    }
    Some(((minute * 60 + second) * 1000 + ms) * 1_000_000 + us * 1000)
}

/// Decode one RS-16 MSOP packet, calling `sink` for every non-zero return.
pub fn decode(
    payload: &[u8],
    calib: &Rs16Calibration,
    mut sink: impl FnMut(LidarPoint),
) -> Result<(), SkipReason> {
    if payload.len() != PACKET_LEN {
        return Err(SkipReason::WrongLength {
            len: payload.len(),
            expected: PACKET_LEN,
        });
    }
    if payload[..8] != SYNC {
        return Err(SkipReason::WrongHeader { offset: 0 });
    }
    let block = |b: usize| &payload[HEADER_LEN + b * BLOCK_LEN..HEADER_LEN + (b + 1) * BLOCK_LEN];
    let mut azimuth = [0u16; BLOCKS];
    for (b, az) in azimuth.iter_mut().enumerate() {
        let data = block(b);
        if data[..2] != BLOCK_FLAG {
            return Err(SkipReason::WrongHeader {
                offset: HEADER_LEN + b * BLOCK_LEN,
            });
        }
        *az = u16::from_be_bytes([data[2], data[3]]);
        if *az >= FULL_TURN_CDEG {
            return Err(SkipReason::BadAzimuth { cdeg: *az });
        }
    }
    let mut gap = 0f32;
    for b in 0..BLOCKS {
        if let Some(&next) = azimuth.get(b + 1) {
            gap = super::azimuth_gap(azimuth[b], next);
        }
        let data = block(b);
        for sequence in 0..2 {
            for ch in 0..LASERS {
                let at = 4 + (sequence * LASERS + ch) * 3;
                let raw = u16::from_be_bytes([data[at], data[at + 1]]);
                if raw == 0 {
                    continue;
                }
                let time_us = (2 * b + sequence) as f32 * SEQUENCE_US + ch as f32 * FIRING_US;
                let fraction =
                    (ch as f32 * FIRING_US + sequence as f32 * SEQUENCE_US) / (2.0 * SEQUENCE_US);
                let sweep =
                    (azimuth[b] as f32 + gap * fraction).round() as u32 % FULL_TURN_CDEG as u32;
                let direction = (sweep as f32 + calib.azimuth_offset_cdeg[ch])
                    .rem_euclid(FULL_TURN_CDEG as f32);
                let distance = raw as f32 * DISTANCE_UNIT_M;
                let (sin_el, cos_el) = calib.elevation[ch].sin_cos();
                let (x, y) = polar_to_xy(distance * cos_el, cdeg_to_rad(direction));
                sink(LidarPoint {
                    x,
                    y,
                    z: distance * sin_el,
                    distance,
                    intensity: data[at + 2],
                    ring: calib.ring[ch],
                    azimuth_cdeg: (direction.round() as u32 % FULL_TURN_CDEG as u32) as u16,
                    sweep_cdeg: sweep as u16,
                    time_ns: (time_us * 1000.0).round() as u32,
                    return_type: calib.return_type,
                });
            }
        }
    }
    Ok(())
}

/// An MSOP packet with the documented layout: block `b` at azimuth
/// `az0 + step·b`, `distance(block, channel 0..32)` in 5 mm units and
/// intensity `channel`. For tests and fuzz seeds.
pub fn build_packet(az0: u16, step: u16, mut distance: impl FnMut(usize, usize) -> u16) -> Vec<u8> {
    let mut p = vec![0u8; PACKET_LEN];
    p[..8].copy_from_slice(&SYNC);
    for b in 0..BLOCKS {
        let o = HEADER_LEN + b * BLOCK_LEN;
        p[o..o + 2].copy_from_slice(&BLOCK_FLAG);
        let az = ((az0 as u32 + step as u32 * b as u32) % FULL_TURN_CDEG as u32) as u16;
        p[o + 2..o + 4].copy_from_slice(&az.to_be_bytes());
        for ch in 0..32 {
            p[o + 4 + ch * 3..o + 6 + ch * 3].copy_from_slice(&distance(b, ch).to_be_bytes());
            p[o + 6 + ch * 3] = ch as u8;
        }
    }
    p[PACKET_LEN - 2..].copy_from_slice(&[0x00, 0xFF]);
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    fn collect(p: &[u8]) -> Result<Vec<LidarPoint>, SkipReason> {
        let mut v = Vec::new();
        decode(p, &Rs16Calibration::nominal(), |pt| v.push(pt)).map(|()| v)
    }

    #[test]
    fn big_endian_fields_and_5mm_units() {
        // 2000 × 5 mm = 10 m; azimuth 0x2328 = 90.00° read big-endian.
        let p = build_packet(9000, 20, |_, _| 2000);
        assert_eq!(&p[42 + 2..42 + 4], &[0x23, 0x28]);
        let pts = collect(&p).unwrap();
        assert_eq!(pts.len(), 12 * 32);
        let first = pts[0]; // channel 0: −15°, pointing right (azimuth 90°, clockwise)
        assert!((first.distance - 10.0).abs() < 1e-5);
        assert!(first.x.abs() < 1e-4);
        assert!((first.y + 10.0 * 15f32.to_radians().cos()).abs() < 1e-4);
        assert!((first.z + 10.0 * 15f32.to_radians().sin()).abs() < 1e-4);
        assert_eq!(first.ring, 0);
        // Channel 8 is +15°: the top ring.
        assert_eq!(pts[8].ring, 15);
        // Second sequence: half a block later in time and azimuth.
        assert_eq!((pts[16].time_ns, pts[16].sweep_cdeg), (55_500, 9010));
    }

    #[test]
    fn zero_distance_is_no_return_and_bad_packets_skip() {
        let p = build_packet(0, 20, |b, ch| if b == 0 && ch < 4 { 0 } else { 100 });
        assert_eq!(collect(&p).unwrap().len(), 12 * 32 - 4);
        assert!(matches!(
            collect(&p[..1000]),
            Err(SkipReason::WrongLength { .. })
        ));
        let mut bad = p.clone();
        bad[0] = 0;
        assert_eq!(collect(&bad), Err(SkipReason::WrongHeader { offset: 0 }));
        let mut bad = p.clone();
        bad[42 + 100] = 0;
        assert_eq!(collect(&bad), Err(SkipReason::WrongHeader { offset: 142 }));
        let mut bad = p;
        bad[42 + 2..42 + 4].copy_from_slice(&40_000u16.to_be_bytes());
        assert_eq!(collect(&bad), Err(SkipReason::BadAzimuth { cdeg: 40_000 }));
    }

    #[test]
    fn angle_file_parses() {
        let text: String = (0..16)
            .map(|i| format!("{}, 0.5\n", i as f32 - 8.0))
            .collect();
        let c = Rs16Calibration::parse(&text).unwrap();
        assert_eq!(c.ring[0], 0);
        assert!((c.azimuth_offset_cdeg[3] - 50.0).abs() < 1e-4);
        assert_eq!(Rs16Calibration::parse("1,2\nx\n").unwrap_err().0, 2);
        assert!(Rs16Calibration::parse("1,2\n").is_err());
    }
}
