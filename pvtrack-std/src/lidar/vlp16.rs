//! Velodyne VLP-16 data packets.
//!
//! A 1206-byte UDP payload: 12 blocks of 100 bytes (flag `FF EE`, azimuth
//! u16 LE in hundredths of a degree, 32 returns of distance u16 LE in 2 mm
//! units + reflectivity), then a u32 LE timestamp (µs past the hour), the
//! return-mode byte (0x37 strongest, 0x38 last, 0x39 dual) and the product
//! byte. Each block holds two firing sequences of the 16 lasers; in dual mode
//! blocks come in pairs (even: last echo, odd: strongest or second-strongest)
//! that share one azimuth and one firing time.
//!
//! Timing (VLP-16 manual): a laser fires every 2.304 µs, a sequence of 16
//! takes 55.296 µs. The azimuth of each firing is interpolated between the
//! block's azimuth and the next block's (the previous gap for the last block).
//! The product byte is not checked: real VLP-16 captures carry 0x22 or 0x21.

use std::path::Path;

use super::{
    azimuth_gap, cdeg_to_rad, polar_to_xy, rings_by_elevation, LidarError, LidarPoint, ReturnType,
    SkipReason, FULL_TURN_CDEG,
};

/// Bytes in a data packet payload.
pub const PACKET_LEN: usize = 1206;
/// Lasers (rings).
pub const LASERS: usize = 16;
const BLOCKS: usize = 12;
const BLOCK_LEN: usize = 100;
const BLOCK_FLAG: [u8; 2] = [0xFF, 0xEE];
const RETURN_MODE_AT: usize = 1204;
const FIRING_US: f64 = 2.304;
const SEQUENCE_US: f64 = 55.296;
const BLOCK_US: f32 = 110.592;

/// Return modes of the return-mode byte.
const STRONGEST: u8 = 0x37;
const LAST: u8 = 0x38;
const DUAL: u8 = 0x39;

/// Per-laser corrections, in the order the lasers fire (laser id 0..15).
#[derive(Clone, Debug, PartialEq)]
pub struct Vlp16Calibration {
    /// Elevation of each laser, radians.
    pub vert_correction: [f32; LASERS],
    /// Azimuth offset of each laser, radians (subtracted from the azimuth).
    pub rot_correction: [f32; LASERS],
    /// Constant range offset of each laser, metres.
    pub dist_correction: [f32; LASERS],
    /// Vertical offset of each laser's origin, metres.
    pub vert_offset: [f32; LASERS],
    /// Horizontal offset of each laser's origin, metres.
    pub horiz_offset: [f32; LASERS],
    /// Metres per distance unit (0.002 for the VLP-16).
    pub distance_resolution: f32,
    /// Ring of each laser (rank by elevation).
    pub ring: [u16; LASERS],
    /// How firing azimuths are interpolated.
    pub interpolation: Interpolation,
}

/// How the azimuth of each firing is interpolated inside a packet.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Interpolation {
    /// The VLP-16 manual: from the block's azimuth towards the next firing
    /// block's, at the rate of the previous gap for the last one.
    #[default]
    Manual,
    /// What nebula's VLP-16 decoder does, so clouds compare point for point:
    /// no interpolation in the last firing block, and in dual mode the odd
    /// (second-echo) block takes the *next* pair's azimuth, uninterpolated.
    Nebula,
}

impl Interpolation {
    /// (azimuth to start from, gap to the next firing block) of block `b`,
    /// hundredths of a degree; `step` is 2 in dual mode (pairs), else 1.
    fn block_azimuth(self, azimuth: &[u16; BLOCKS], b: usize, step: usize) -> (u16, f32) {
        let first = b - b % step; // first block of b's pair
        match self {
            Self::Manual => match azimuth.get(first + step) {
                Some(&next) => (azimuth[b], azimuth_gap(azimuth[first], next)),
                None => (
                    azimuth[b],
                    azimuth_gap(azimuth[first - step], azimuth[first]),
                ),
            },
            Self::Nebula if b + step >= BLOCKS => (azimuth[b], 0.0),
            Self::Nebula if b % step == 1 => (azimuth[b + 1], 0.0),
            Self::Nebula => (azimuth[b], azimuth_gap(azimuth[b], azimuth[b + step])),
        }
    }
}

impl Vlp16Calibration {
    /// The manual's nominal table: −15° … +15° in 2° steps, interleaved
    /// (laser 0 at −15°, laser 1 at +1°, …), no offsets.
    pub fn nominal() -> Self {
        let mut vert = [0f32; LASERS];
        for (id, v) in vert.iter_mut().enumerate() {
            let deg = if id % 2 == 0 {
                -15 + id as i32
            } else {
                id as i32
            };
            *v = (deg as f32).to_radians();
        }
        Self::from_parts(
            vert,
            [0.0; LASERS],
            [0.0; LASERS],
            [0.0; LASERS],
            [0.0; LASERS],
            0.002,
        )
    }

    fn from_parts(
        vert: [f32; LASERS],
        rot: [f32; LASERS],
        dist: [f32; LASERS],
        vert_offset: [f32; LASERS],
        horiz_offset: [f32; LASERS],
        distance_resolution: f32,
    ) -> Self {
        Self {
            interpolation: Interpolation::Manual,
            ring: rings_by_elevation(&vert),
            vert_correction: vert,
            rot_correction: rot,
            dist_correction: dist,
            vert_offset,
            horiz_offset,
            distance_resolution,
        }
    }

    /// Read a calibration in the velodyne_pointcloud / nebula YAML layout
    /// (`lasers:` list of `{laser_id, vert_correction, rot_correction,
    /// dist_correction, vert_offset_correction, horiz_offset_correction}`,
    /// angles in radians, `distance_resolution` in metres).
    pub fn from_file(path: &Path) -> Result<Self, LidarError> {
        super::read_calibration(path, Self::parse)
    }

    /// Parse the YAML text of [`Vlp16Calibration::from_file`]; an error is
    /// (1-based line, message).
    ///
    /// Only the flat `key: value` pairs of this layout are understood (flow
    /// `{…}` or block style), which is all these files contain.
    pub fn parse(text: &str) -> Result<Self, (usize, String)> {
        #[derive(Default)]
        struct Laser {
            line: usize,
            id: Option<usize>,
            values: [f32; 5],
        }
        let keys = [
            "vert_correction",
            "rot_correction",
            "dist_correction",
            "vert_offset_correction",
            "horiz_offset_correction",
        ];
        let mut lasers: Vec<Laser> = Vec::new();
        let mut resolution = 0.002f32;
        for (n, raw) in text.lines().enumerate() {
            let line_no = n + 1;
            let line = raw.split('#').next().unwrap_or("").trim();
            let line = match line.strip_prefix('-') {
                Some(rest) => {
                    lasers.push(Laser {
                        line: line_no,
                        ..Laser::default()
                    });
                    rest
                }
                None => line,
            };
            for pair in line.split([',', '{', '}']) {
                let Some((key, value)) = pair.split_once(':') else {
                    continue;
                };
                let (key, value) = (key.trim(), value.trim());
                if value.is_empty() {
                    continue; // `lasers:` opens the list
                }
                let number = || {
                    value
                        .parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| {
                            (line_no, format!("{key}: `{value}` is not a finite number"))
                        })
                };
                match key {
                    "distance_resolution" => resolution = number()? as f32,
                    "num_lasers" if number()? != LASERS as f64 => {
                        return Err((
                            line_no,
                            format!("num_lasers {value}, a VLP-16 has {LASERS}"),
                        ));
                    }
                    "laser_id"
                    | "vert_correction"
                    | "rot_correction"
                    | "dist_correction"
                    | "vert_offset_correction"
                    | "horiz_offset_correction" => {
                        let laser = lasers
                            .last_mut()
                            .ok_or_else(|| (line_no, format!("{key} outside a laser entry")))?;
                        let v = number()?;
                        if key == "laser_id" {
                            if v < 0.0 || v >= LASERS as f64 || v.fract() != 0.0 {
                                return Err((
                                    line_no,
                                    format!("laser_id {value} not in 0..{LASERS}"),
                                ));
                            }
                            laser.id = Some(v as usize);
                        } else if let Some(k) = keys.iter().position(|&k| k == key) {
                            laser.values[k] = v as f32;
                        }
                    }
                    _ => {}
                }
            }
        }
        if lasers.len() != LASERS {
            return Err((
                0,
                format!("{} laser entries, a VLP-16 has {LASERS}", lasers.len()),
            ));
        }
        if resolution.is_nan() || resolution <= 0.0 {
            return Err((
                0,
                format!("distance_resolution {resolution} must be positive"),
            ));
        }
        let mut table = [[0f32; LASERS]; 5];
        let mut seen = [false; LASERS];
        for laser in &lasers {
            let id = laser
                .id
                .ok_or((laser.line, "laser entry without laser_id".to_owned()))?;
            if std::mem::replace(&mut seen[id], true) {
                return Err((laser.line, format!("laser_id {id} given twice")));
            }
            for (column, &v) in table.iter_mut().zip(&laser.values) {
                column[id] = v;
            }
        }
        let [vert, rot, dist, vert_offset, horiz_offset] = table;
        Ok(Self::from_parts(
            vert,
            rot,
            dist,
            vert_offset,
            horiz_offset,
            resolution,
        ))
    }
}

/// The packet's own timestamp: its first firing, ns past the hour (`None`
/// for a payload of the wrong length or a value past the hour).
pub fn sensor_time_ns(payload: &[u8]) -> Option<u64> {
    let bytes = payload
        .get(1200..1204)
        .filter(|_| payload.len() == PACKET_LEN)?;
    let us = u32::from_le_bytes(bytes.try_into().ok()?) as u64;
    (us < super::HOUR_NS / 1000).then_some(us * 1000)
}

/// Decode one VLP-16 data packet, calling `sink` for every return with a
/// non-zero distance (in dual mode, the second echo of a pair is dropped
/// when it equals the first). No range filter: that is the assembler's job.
pub fn decode(
    payload: &[u8],
    calib: &Vlp16Calibration,
    mut sink: impl FnMut(LidarPoint),
) -> Result<(), SkipReason> {
    if payload.len() != PACKET_LEN {
        return Err(SkipReason::WrongLength {
            len: payload.len(),
            expected: PACKET_LEN,
        });
    }
    let dual = match payload[RETURN_MODE_AT] {
        STRONGEST | LAST => false,
        DUAL => true,
        code => return Err(SkipReason::UnknownReturnMode { code }),
    };
    let single_type = if payload[RETURN_MODE_AT] == LAST {
        ReturnType::Last
    } else {
        ReturnType::Strongest
    };
    let block = |b: usize| &payload[b * BLOCK_LEN..(b + 1) * BLOCK_LEN];
    let mut azimuth = [0u16; BLOCKS];
    for (b, az) in azimuth.iter_mut().enumerate() {
        let data = block(b);
        if data[..2] != BLOCK_FLAG {
            return Err(SkipReason::WrongHeader {
                offset: b * BLOCK_LEN,
            });
        }
        *az = u16::from_le_bytes([data[2], data[3]]);
        if *az >= FULL_TURN_CDEG {
            return Err(SkipReason::BadAzimuth { cdeg: *az });
        }
    }
    // Blocks that fire at distinct times: all of them, or one of each pair.
    let step = if dual { 2 } else { 1 };
    for b in 0..BLOCKS {
        let (base, gap) = calib.interpolation.block_azimuth(&azimuth, b, step);
        let data = block(b);
        let partner = if dual { Some(block(b ^ 1)) } else { None };
        let fired = (b / step) * 2; // index of its first firing sequence
        for sequence in 0..2 {
            for laser in 0..LASERS {
                let at = 4 + (sequence * LASERS + laser) * 3;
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
                let time_us = (fired + sequence) as f64 * SEQUENCE_US + laser as f64 * FIRING_US;
                let fraction = (laser as f32 * FIRING_US as f32
                    + sequence as f32 * SEQUENCE_US as f32)
                    / BLOCK_US;
                let sweep = (base as f32 + gap * fraction).round() as u32 % FULL_TURN_CDEG as u32;
                sink(point(
                    calib,
                    laser,
                    raw,
                    intensity,
                    sweep as u16,
                    time_us,
                    return_type,
                ));
            }
        }
    }
    Ok(())
}

/// Calibrated Cartesian point of one return (velodyne_pointcloud's model
/// without the two-point distance correction, which these files leave at 0).
fn point(
    calib: &Vlp16Calibration,
    laser: usize,
    raw: u16,
    intensity: u8,
    sweep_cdeg: u16,
    time_us: f64,
    return_type: ReturnType,
) -> LidarPoint {
    let distance = raw as f32 * calib.distance_resolution + calib.dist_correction[laser];
    let (sin_vert, cos_vert) = calib.vert_correction[laser].sin_cos();
    let rotation = cdeg_to_rad(sweep_cdeg as f32) - calib.rot_correction[laser];
    let (vert_offset, horiz_offset) = (calib.vert_offset[laser], calib.horiz_offset[laser]);
    let xy_distance = distance * cos_vert - vert_offset * sin_vert;
    let (mut x, mut y) = polar_to_xy(xy_distance, rotation);
    // The horizontal offset moves the origin sideways, perpendicular to the beam.
    let (sin_rot, cos_rot) = rotation.sin_cos();
    x += horiz_offset * sin_rot;
    y += horiz_offset * cos_rot;
    let z = distance * sin_vert + vert_offset * cos_vert;
    let azimuth = rotation.to_degrees().rem_euclid(360.0) * 100.0;
    LidarPoint {
        x,
        y,
        z,
        distance,
        intensity,
        ring: calib.ring[laser],
        azimuth_cdeg: (azimuth.round() as u32 % FULL_TURN_CDEG as u32) as u16,
        sweep_cdeg,
        time_ns: (time_us * 1000.0).round() as u32,
        return_type,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A packet in `mode` whose block `b` has azimuth `az0 + 20·b` (dual:
    /// per pair) and every return at `raw` distance.
    fn packet(mode: u8, az0: u16, raw: u16) -> Vec<u8> {
        let mut p = vec![0u8; PACKET_LEN];
        for b in 0..BLOCKS {
            let firing = if mode == DUAL { b / 2 } else { b };
            let az = (az0 + 20 * firing as u16) % FULL_TURN_CDEG;
            let o = b * BLOCK_LEN;
            p[o..o + 2].copy_from_slice(&BLOCK_FLAG);
            p[o + 2..o + 4].copy_from_slice(&az.to_le_bytes());
            for r in 0..32 {
                p[o + 4 + r * 3..o + 6 + r * 3].copy_from_slice(&raw.to_le_bytes());
                p[o + 6 + r * 3] = 10 + r as u8;
            }
        }
        p[RETURN_MODE_AT] = mode;
        p[RETURN_MODE_AT + 1] = 0x22;
        p
    }

    fn collect(p: &[u8], c: &Vlp16Calibration) -> Result<Vec<LidarPoint>, SkipReason> {
        let mut v = Vec::new();
        decode(p, c, |pt| v.push(pt)).map(|()| v)
    }

    #[test]
    fn single_mode_geometry_timing_and_interpolation() {
        let c = Vlp16Calibration::nominal();
        let pts = collect(&packet(STRONGEST, 9000, 5000), &c).unwrap();
        assert_eq!(pts.len(), BLOCKS * 32);
        // Laser 0 (−15°) of block 0, at azimuth 90°: straight to the right (−y).
        let p = pts[0];
        assert!((p.distance - 10.0).abs() < 1e-5);
        assert!(p.x.abs() < 1e-4 && (p.y + 10.0 * 15f32.to_radians().cos()).abs() < 1e-4);
        assert!((p.z + 10.0 * 15f32.to_radians().sin()).abs() < 1e-4);
        assert_eq!(
            (p.ring, p.time_ns, p.return_type),
            (0, 0, ReturnType::Strongest)
        );
        // Second sequence of block 0: half way to block 1 (20 cdeg later).
        let q = pts[16];
        assert_eq!(q.sweep_cdeg, 9010);
        assert_eq!(q.time_ns, 55_296);
        // Last laser of the last block: 11 blocks + 1 sequence + 15 firings.
        let last = pts[pts.len() - 1];
        assert_eq!(
            last.time_ns,
            ((23.0 * SEQUENCE_US + 15.0 * FIRING_US) * 1000.0).round() as u32
        );
        assert_eq!(last.ring, 15);
    }

    #[test]
    fn dual_mode_reports_identical_echo_once_and_pairs_share_time() {
        let c = Vlp16Calibration::nominal();
        let mut p = packet(DUAL, 100, 5000);
        // Block 1, laser 2: a farther, weaker second echo.
        let at = BLOCK_LEN + 4 + 2 * 3;
        p[at..at + 2].copy_from_slice(&6000u16.to_le_bytes());
        p[at + 2] = 1;
        let pts = collect(&p, &c).unwrap();
        assert_eq!(pts.len(), 6 * 32 + 1);
        let pair: Vec<_> = pts
            .iter()
            .filter(|q| q.time_ns == 2 * 2304 && q.ring == 1)
            .collect();
        assert_eq!(pair.len(), 2);
        assert_eq!(pair[0].return_type, ReturnType::FirstStrongest);
        assert_eq!(pair[1].return_type, ReturnType::LastWeak);
        assert_eq!(
            pts.iter()
                .filter(|q| q.return_type == ReturnType::Identical)
                .count(),
            6 * 32 - 1
        );
    }

    #[test]
    fn bad_packets_are_typed_skips() {
        let c = Vlp16Calibration::nominal();
        let good = packet(LAST, 0, 100);
        assert!(matches!(
            collect(&good[..1205], &c),
            Err(SkipReason::WrongLength { len: 1205, .. })
        ));
        let mut p = good.clone();
        p[300] = 0;
        assert_eq!(
            collect(&p, &c),
            Err(SkipReason::WrongHeader { offset: 300 })
        );
        let mut p = good.clone();
        p[RETURN_MODE_AT] = 0x40;
        assert_eq!(
            collect(&p, &c),
            Err(SkipReason::UnknownReturnMode { code: 0x40 })
        );
        let mut p = good.clone();
        p[502..504].copy_from_slice(&36_000u16.to_le_bytes());
        assert_eq!(
            collect(&p, &c),
            Err(SkipReason::BadAzimuth { cdeg: 36_000 })
        );
        assert_eq!(collect(&good, &c).unwrap()[0].return_type, ReturnType::Last);
    }

    #[test]
    fn wraps_azimuth_across_zero() {
        let c = Vlp16Calibration::nominal();
        let pts = collect(&packet(STRONGEST, 35_990, 100), &c).unwrap();
        assert!(pts.iter().all(|p| p.sweep_cdeg < FULL_TURN_CDEG));
        assert_eq!(pts[16].sweep_cdeg, 0);
    }

    #[test]
    fn calibration_yaml_parses_and_rejects_bad_files() {
        let mut text = String::from("lasers:\n");
        for id in (0..16).rev() {
            text += &format!(
                "    - {{dist_correction: 0.01, laser_id: {id}, rot_correction: 0.0,\n       vert_correction: {}, vert_offset_correction: 0.0}}\n",
                (id as f64 - 8.0) * 0.01
            );
        }
        text += "num_lasers: 16\ndistance_resolution: 0.002\n";
        let c = Vlp16Calibration::parse(&text).unwrap();
        assert!((c.vert_correction[3] + 0.05).abs() < 1e-7);
        assert_eq!(c.ring[3], 3);
        assert!((c.dist_correction[15] - 0.01).abs() < 1e-7);
        let bad = text.replacen("laser_id: 4,", "laser_id: 5,", 1);
        assert!(Vlp16Calibration::parse(&bad)
            .unwrap_err()
            .1
            .contains("given twice"));
        let bad = text.replacen("vert_correction: 0.07", "vert_correction: x", 1);
        assert_eq!(Vlp16Calibration::parse(&bad).unwrap_err().0, 3);
        assert!(Vlp16Calibration::parse("lasers:\n").is_err());
    }

    #[test]
    fn nominal_table_matches_manual() {
        let c = Vlp16Calibration::nominal();
        assert!((c.vert_correction[1].to_degrees() - 1.0).abs() < 1e-5);
        assert!((c.vert_correction[14].to_degrees() + 1.0).abs() < 1e-5);
        assert_eq!((c.ring[0], c.ring[1], c.ring[15]), (0, 8, 15));
    }
}
