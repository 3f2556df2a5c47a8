//! Hesai Pandar QT64 point-cloud packets (protocol 3.x).
//!
//! Layout (Hesai's QT64 user manual): a 12-byte header (`EE FF`, protocol
//! version, 2 reserved, laser count 64, block count 4, reserved, distance
//! unit in mm, echo count, flags), 4 blocks of (azimuth u16 LE in hundredths
//! of a degree + 64 × (distance u16 LE, reflectivity, reserved)), a 24-byte
//! tail (10 reserved, motor speed, timestamp µs, return mode, factory info,
//! date and time) and, in most captures, a u32 UDP sequence number.
//!
//! Each laser's direction is the block azimuth plus its calibrated azimuth
//! offset, its elevation the calibrated one (`PandarQT64.csv`). In dual-return
//! modes blocks (0, 1) and (2, 3) are the two echoes of one firing.
//! Timing: a block fires every 166.67 µs (600 rpm, 600 firings per turn),
//! 25.71 µs after its nominal start, each laser at its offset from the
//! manual's firing table.

use std::path::Path;

use super::{
    cdeg_to_rad, polar_to_xy, rings_by_elevation, LidarError, LidarPoint, ReturnType, SkipReason,
    FULL_TURN_CDEG,
};

/// Bytes in a packet without the trailing UDP sequence number.
pub const PACKET_LEN: usize = 1068;
/// Bytes in a packet with it (what the sensor sends by default).
pub const PACKET_LEN_WITH_SEQUENCE: usize = 1072;
/// Lasers (rings).
pub const LASERS: usize = 64;
const HEADER_LEN: usize = 12;
const BLOCKS: usize = 4;
const BLOCK_LEN: usize = 2 + LASERS * 4;
const TAIL_AT: usize = HEADER_LEN + BLOCKS * BLOCK_LEN;
const RETURN_MODE_AT: usize = TAIL_AT + 16;
const BLOCK_START_NS: u32 = 25_710;
const BLOCK_PERIOD_NS: u32 = 166_667;

/// When each laser fires after its block starts, ns (QT64 manual's table;
/// laser 56 reads 129 600 here where some transcriptions drop a digit).
const FIRING_NS: [u32; LASERS] = [
    12310, 14370, 16430, 18490, 20540, 22600, 24660, 26710, 29160, 31220, 33280, 35340, 37390,
    39450, 41500, 43560, 46610, 48670, 50730, 52780, 54840, 56900, 58950, 61010, 63450, 65520,
    67580, 69630, 71690, 73740, 75800, 77860, 80900, 82970, 85020, 87080, 89140, 91190, 93250,
    95300, 97750, 99820, 101870, 103930, 105980, 108040, 110100, 112150, 115200, 117260, 119320,
    121380, 123430, 125490, 127540, 129600, 132050, 134110, 136170, 138220, 140280, 142340, 144390,
    146450,
];

/// Per-laser angles from the sensor's calibration CSV.
#[derive(Clone, Debug, PartialEq)]
pub struct Qt64Calibration {
    /// Elevation of each laser, radians.
    pub elevation: [f32; LASERS],
    /// Azimuth offset of each laser, hundredths of a degree (added).
    pub azimuth_offset_cdeg: [f32; LASERS],
    /// Ring of each laser (rank by elevation).
    pub ring: [u16; LASERS],
}

impl Qt64Calibration {
    /// Read Hesai's calibration CSV: a header line, then
    /// `laser id (1-based),elevation°,azimuth°` for each of the 64 lasers.
    pub fn from_file(path: &Path) -> Result<Self, LidarError> {
        super::read_calibration(path, Self::parse)
    }

    /// Parse the text of [`Qt64Calibration::from_file`]; an error is
    /// (1-based line, message).
    pub fn parse(text: &str) -> Result<Self, (usize, String)> {
        let mut elevation = [0f32; LASERS];
        let mut offset = [0f32; LASERS];
        let mut seen = [false; LASERS];
        for (i, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with(|c: char| c.is_ascii_alphabetic()) {
                continue; // the header line
            }
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            let parsed = match fields.as_slice() {
                [id, e, a] => (id.parse::<usize>(), e.parse::<f32>(), a.parse::<f32>()),
                _ => {
                    return Err((
                        i + 1,
                        format!("expected `id,elevation,azimuth`, got `{line}`"),
                    ))
                }
            };
            let (id, e, a) = match parsed {
                (Ok(id), Ok(e), Ok(a))
                    if (1..=LASERS).contains(&id) && e.is_finite() && a.is_finite() =>
                {
                    (id - 1, e, a)
                }
                _ => {
                    return Err((
                        i + 1,
                        format!("bad laser line `{line}` (id 1..={LASERS}, degrees)"),
                    ))
                }
            };
            if std::mem::replace(&mut seen[id], true) {
                return Err((i + 1, format!("laser {} given twice", id + 1)));
            }
            elevation[id] = e.to_radians();
            offset[id] = a * 100.0;
        }
        if let Some(missing) = seen.iter().position(|&s| !s) {
            return Err((0, format!("laser {} missing", missing + 1)));
        }
        Ok(Self {
            ring: rings_by_elevation(&elevation),
            elevation,
            azimuth_offset_cdeg: offset,
        })
    }
}

/// Echoes per firing of a return-mode byte, with the single-mode type.
fn echoes(mode: u8) -> Option<(usize, ReturnType)> {
    match mode {
        0x33 => Some((1, ReturnType::First)),
        0x37 => Some((1, ReturnType::Strongest)),
        0x38 => Some((1, ReturnType::Last)),
        0x39 | 0x3B | 0x3C => Some((2, ReturnType::Unknown)),
        _ => None,
    }
}

/// The tail's timestamp (date-time to the second + µs) as ns past the
/// hour; `None` if a field is out of range.
pub fn sensor_time_ns(payload: &[u8]) -> Option<u64> {
    if payload.len() != PACKET_LEN && payload.len() != PACKET_LEN_WITH_SEQUENCE {
        return None;
    }
    let us = u32::from_le_bytes(payload[TAIL_AT + 12..TAIL_AT + 16].try_into().ok()?) as u64;
    let (minute, second) = (payload[TAIL_AT + 22] as u64, payload[TAIL_AT + 23] as u64);
    if minute >= 60 || second >= 60 || us >= 1_000_000 {
        return None;
    }
    Some((minute * 60 + second) * 1_000_000_000 + us * 1000)
}

/// Decode one QT64 packet, calling `sink` for every non-zero return (in
/// dual mode, the second echo of a pair is dropped when it equals the first).
pub fn decode(
    payload: &[u8],
    calib: &Qt64Calibration,
    mut sink: impl FnMut(LidarPoint),
) -> Result<(), SkipReason> {
    if payload.len() != PACKET_LEN && payload.len() != PACKET_LEN_WITH_SEQUENCE {
        return Err(SkipReason::WrongLength {
            len: payload.len(),
            expected: PACKET_LEN_WITH_SEQUENCE,
        });
    }
    if payload[..2] != [0xEE, 0xFF] {
        return Err(SkipReason::WrongHeader { offset: 0 });
    }
    let (lasers, blocks, unit_mm) = (payload[6], payload[7], payload[9]);
    if lasers as usize != LASERS || blocks as usize != BLOCKS || unit_mm == 0 {
        return Err(SkipReason::WrongLayout);
    }
    let mode = payload[RETURN_MODE_AT];
    let (n_echoes, single_type) =
        echoes(mode).ok_or(SkipReason::UnknownReturnMode { code: mode })?;
    let block = |b: usize| &payload[HEADER_LEN + b * BLOCK_LEN..HEADER_LEN + (b + 1) * BLOCK_LEN];
    for b in 0..BLOCKS {
        let az = u16::from_le_bytes([block(b)[0], block(b)[1]]);
        if az >= FULL_TURN_CDEG {
            return Err(SkipReason::BadAzimuth { cdeg: az });
        }
    }
    let unit_m = unit_mm as f32 / 1000.0;
    for b in 0..BLOCKS {
        let data = block(b);
        let azimuth = u16::from_le_bytes([data[0], data[1]]);
        let partner = if n_echoes == 2 {
            Some(block(b ^ 1))
        } else {
            None
        };
        let block_ns = BLOCK_START_NS + BLOCK_PERIOD_NS * (b / n_echoes) as u32;
        for (laser, &firing_ns) in FIRING_NS.iter().enumerate() {
            let at = 2 + laser * 4;
            let raw = u16::from_le_bytes([data[at], data[at + 1]]);
            if raw == 0 {
                continue;
            }
            let intensity = data[at + 2];
            let return_type = match partner {
                None => single_type,
                Some(other) => {
                    let other_raw = u16::from_le_bytes([other[at], other[at + 1]]);
                    if b % 2 == 1 && other_raw == raw {
                        continue; // the same echo, already reported by the even block
                    }
                    ReturnType::of_pair(raw, intensity, other_raw, other[at + 2])
                }
            };
            let direction = (azimuth as f32 + calib.azimuth_offset_cdeg[laser])
                .rem_euclid(FULL_TURN_CDEG as f32);
            let distance = raw as f32 * unit_m;
            let (sin_el, cos_el) = calib.elevation[laser].sin_cos();
            let (x, y) = polar_to_xy(distance * cos_el, cdeg_to_rad(direction));
            sink(LidarPoint {
                x,
                y,
                z: distance * sin_el,
                distance,
                intensity,
                ring: calib.ring[laser],
                azimuth_cdeg: (direction.round() as u32 % FULL_TURN_CDEG as u32) as u16,
                sweep_cdeg: azimuth,
                time_ns: block_ns + firing_ns,
                return_type,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn calib() -> Qt64Calibration {
        let text: String = std::iter::once("Laser id,Elevation,Azimuth\n".to_owned())
            .chain((1..=64).map(|i| {
                format!(
                    "{i},{},{}\n",
                    30.0 - i as f32,
                    if i % 2 == 0 { 1.0 } else { -1.0 }
                )
            }))
            .collect();
        Qt64Calibration::parse(&text).unwrap()
    }

    fn packet(mode: u8, az: [u16; 4], raw: impl Fn(usize, usize) -> u16) -> Vec<u8> {
        let mut p = vec![0u8; PACKET_LEN_WITH_SEQUENCE];
        p[..12].copy_from_slice(&[0xEE, 0xFF, 3, 1, 0, 0, 64, 4, 0, 4, 2, 0]);
        for (b, azimuth) in az.iter().enumerate() {
            let o = HEADER_LEN + b * BLOCK_LEN;
            p[o..o + 2].copy_from_slice(&azimuth.to_le_bytes());
            for l in 0..64 {
                p[o + 2 + l * 4..o + 4 + l * 4].copy_from_slice(&raw(b, l).to_le_bytes());
                p[o + 4 + l * 4] = l as u8;
            }
        }
        p[RETURN_MODE_AT] = mode;
        p
    }

    fn collect(p: &[u8]) -> Result<Vec<LidarPoint>, SkipReason> {
        let mut v = Vec::new();
        decode(p, &calib(), |pt| v.push(pt)).map(|()| v)
    }

    #[test]
    fn single_mode_angles_and_timing() {
        let pts = collect(&packet(0x37, [0, 60, 120, 180], |_, _| 250)).unwrap();
        assert_eq!(pts.len(), 256);
        // Laser 1 (index 0): elevation 29°, azimuth offset −1° → 359°.
        let p = pts[0];
        assert_eq!(p.azimuth_cdeg, 35_900);
        assert!((p.distance - 1.0).abs() < 1e-6);
        assert!((p.z - 29f32.to_radians().sin()).abs() < 1e-5);
        assert!(p.y > 0.0, "azimuth −1° (counter-clockwise) is to the left");
        assert_eq!(p.ring, 63);
        assert_eq!(p.time_ns, 25_710 + 12_310);
        assert_eq!(pts[64].time_ns, 25_710 + 166_667 + 12_310);
        assert_eq!(p.return_type, ReturnType::Strongest);
    }

    #[test]
    fn dual_mode_pairs_blocks() {
        let p = packet(0x3B, [100, 100, 160, 160], |b, l| {
            if b == 1 && l == 5 {
                500
            } else {
                250
            }
        });
        let pts = collect(&p).unwrap();
        assert_eq!(pts.len(), 2 * 64 + 1);
        let five: Vec<_> = pts
            .iter()
            .filter(|q| q.ring == 58 && q.sweep_cdeg == 100)
            .collect();
        assert_eq!(five.len(), 2);
        assert_eq!(five[0].time_ns, five[1].time_ns);
        assert!(
            five[0].return_type == ReturnType::FirstWeak
                || five[0].return_type == ReturnType::FirstStrongest
        );
    }

    #[test]
    fn bad_packets_skip() {
        let good = packet(0x37, [0; 4], |_, _| 1);
        assert!(matches!(
            collect(&good[..1000]),
            Err(SkipReason::WrongLength { .. })
        ));
        assert!(collect(&good[..PACKET_LEN]).is_ok());
        let mut p = good.clone();
        p[1] = 0;
        assert_eq!(collect(&p), Err(SkipReason::WrongHeader { offset: 0 }));
        let mut p = good.clone();
        p[6] = 32;
        assert_eq!(collect(&p), Err(SkipReason::WrongLayout));
        let mut p = good.clone();
        p[RETURN_MODE_AT] = 0x99;
        assert_eq!(
            collect(&p),
            Err(SkipReason::UnknownReturnMode { code: 0x99 })
        );
        let mut p = good;
        p[HEADER_LEN + BLOCK_LEN..HEADER_LEN + BLOCK_LEN + 2]
            .copy_from_slice(&36_001u16.to_le_bytes());
        assert_eq!(collect(&p), Err(SkipReason::BadAzimuth { cdeg: 36_001 }));
    }

    #[test]
    fn calibration_errors_name_the_line() {
        assert_eq!(
            Qt64Calibration::parse("Laser id,Elevation,Azimuth\n1,2\n")
                .unwrap_err()
                .0,
            2
        );
        assert_eq!(Qt64Calibration::parse("1,2,3\n1,2,3\n").unwrap_err().0, 2);
        assert!(Qt64Calibration::parse("1,2,3\n")
            .unwrap_err()
            .1
            .contains("laser 2 missing"));
    }
}
