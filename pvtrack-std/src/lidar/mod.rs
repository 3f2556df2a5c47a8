//! LiDAR drivers: packet decoders, scan assembly, pcap replay and live UDP.
//!
//! The decoders ([`vlp16`], [`rs16`], [`qt64`]) are pure functions over one
//! UDP payload: they allocate nothing and hand each return to a closure.
//! [`scan::ScanAssembler`] turns a stream of packets into 360° scans, and
//! [`source::LidarSource`] ties a packet source (pcap file or UDP socket) to a
//! decoder and an assembler as an iterator of scans.
//!
//! Coordinates (all sensors): the ROS convention, x forward (azimuth 0), y
//! left, z up, metres. Azimuths are the sensor's own: clockwise seen from
//! above, in hundredths of a degree, so `x = r·cos(el)·cos(az)` and
//! `y = −r·cos(el)·sin(az)` (what Velodyne's manual calls Y and −X).

pub mod capture;
pub mod qt64;
pub mod rs16;
pub mod scan;
pub mod source;
pub mod vlp16;

use std::fmt;
use std::path::PathBuf;

/// Hundredths of a degree in one revolution.
pub const FULL_TURN_CDEG: u16 = 36_000;

/// Nanoseconds in an hour: sensors stamp packets with the time past the hour.
pub const HOUR_NS: u64 = 3_600_000_000_000;

/// Largest UDP payload any supported sensor sends (RS-16 MSOP, 1248 bytes).
pub const MAX_PAYLOAD: usize = 1248;

/// What kind of echo a return is.
///
/// Single-return sensors report [`ReturnType::Strongest`], [`ReturnType::Last`]
/// or [`ReturnType::First`]. In a dual-return packet the two echoes of one
/// firing are compared: the nearer is "first", the other "last"; the one with
/// the higher intensity is "strong" (on a tie, the first). A pair with
/// equal distances is one
/// [`ReturnType::Identical`] point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ReturnType {
    /// Not known (a dual packet whose pairing could not be resolved).
    Unknown,
    /// Single-return mode, strongest echo.
    Strongest,
    /// Single-return mode, last echo.
    Last,
    /// Single-return mode, first echo.
    First,
    /// Dual mode, both echoes at the same distance: reported once.
    Identical,
    /// Dual mode: the nearer echo, also the stronger.
    FirstStrongest,
    /// Dual mode: the nearer echo, the weaker.
    FirstWeak,
    /// Dual mode: the farther echo, also the stronger.
    LastStrongest,
    /// Dual mode: the farther echo, the weaker.
    LastWeak,
}

impl ReturnType {
    /// The code nebula (tier4's ROS 2 driver) writes in its `return_type`
    /// field, so our clouds compare field for field with its output.
    pub const fn nebula_code(self) -> u8 {
        match self {
            Self::Unknown => 0,
            Self::Last => 1,
            Self::First => 2,
            Self::Strongest => 3,
            Self::FirstWeak => 4,
            Self::LastWeak => 5,
            Self::Identical => 6,
            Self::FirstStrongest => 9,
            Self::LastStrongest => 10,
        }
    }

    /// Classify one echo of a dual-return pair against its partner.
    pub(crate) fn of_pair(
        distance: u16,
        intensity: u8,
        other_distance: u16,
        other_intensity: u8,
    ) -> Self {
        if other_distance == 0 || other_distance == distance {
            return Self::Identical;
        }
        let first = distance < other_distance;
        let strong = match intensity.cmp(&other_intensity) {
            core::cmp::Ordering::Greater => true,
            core::cmp::Ordering::Less => false,
            core::cmp::Ordering::Equal => first,
        };
        match (first, strong) {
            (true, true) => Self::FirstStrongest,
            (true, false) => Self::FirstWeak,
            (false, true) => Self::LastStrongest,
            (false, false) => Self::LastWeak,
        }
    }

    /// True for the echo a "strongest" single-return sensor would report.
    pub const fn is_strongest(self) -> bool {
        matches!(
            self,
            Self::Strongest | Self::Identical | Self::FirstStrongest | Self::LastStrongest
        )
    }

    /// True for the echo a "last" single-return sensor would report.
    pub const fn is_last(self) -> bool {
        matches!(
            self,
            Self::Last | Self::Identical | Self::LastStrongest | Self::LastWeak
        )
    }
}

/// One decoded return.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LidarPoint {
    /// Forward, metres.
    pub x: f32,
    /// Left, metres.
    pub y: f32,
    /// Up, metres.
    pub z: f32,
    /// Range along the beam after calibration, metres.
    pub distance: f32,
    /// Sensor intensity / reflectivity, 0–255.
    pub intensity: u8,
    /// Row of the beam counted from the lowest elevation (0) upwards.
    pub ring: u16,
    /// Direction of the return: the firing azimuth plus the laser's
    /// azimuth offset, hundredths of a degree in `0..36000`.
    pub azimuth_cdeg: u16,
    /// Where the head pointed when the laser fired (no per-laser offset),
    /// hundredths of a degree: grows with time, so scans are cut on it.
    pub sweep_cdeg: u16,
    /// Nanoseconds: since the packet's first firing in decoder output, since
    /// the scan's stamp in an assembled [`scan::Scan`].
    pub time_ns: u32,
    /// Which echo this is.
    pub return_type: ReturnType,
}

/// Why a packet (or a captured frame) was skipped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum SkipReason {
    /// Payload length is not the sensor's packet length.
    WrongLength {
        /// Bytes received.
        len: usize,
        /// Bytes the format has.
        expected: usize,
    },
    /// A magic number (packet or block header) is wrong.
    WrongHeader {
        /// Byte offset of the bad header in the payload.
        offset: usize,
    },
    /// An azimuth field is ≥ 36000.
    BadAzimuth {
        /// The value read, hundredths of a degree.
        cdeg: u16,
    },
    /// The return-mode byte is not one the decoder knows.
    UnknownReturnMode {
        /// The byte read.
        code: u8,
    },
    /// The header announces a layout (lasers, blocks, units) this decoder
    /// does not handle.
    WrongLayout,
    /// A captured frame is not IPv4 + UDP (ARP, IPv6, TCP, …).
    NotUdp,
    /// A UDP datagram to a port we are not listening to.
    OtherPort {
        /// Its destination port.
        port: u16,
    },
    /// A captured frame whose headers or lengths are cut short, or an IP
    /// fragment.
    TruncatedFrame,
    /// A capture of a link type we cannot unwrap.
    UnsupportedLinkType {
        /// The pcap link-type number.
        linktype: i32,
    },
    /// The capture file ends inside a record (the rest is lost).
    TruncatedRecord,
}

impl fmt::Display for SkipReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::WrongLength { len, expected } => {
                write!(f, "payload of {len} bytes, expected {expected}")
            }
            Self::WrongHeader { offset } => write!(f, "wrong header at byte {offset}"),
            Self::BadAzimuth { cdeg } => write!(f, "azimuth {cdeg} out of range (0..36000)"),
            Self::UnknownReturnMode { code } => write!(f, "unknown return mode 0x{code:02x}"),
            Self::WrongLayout => f.write_str("packet layout not handled by this decoder"),
            Self::NotUdp => f.write_str("frame is not IPv4/UDP"),
            Self::OtherPort { port } => write!(f, "UDP to port {port}"),
            Self::TruncatedFrame => f.write_str("truncated or fragmented frame"),
            Self::UnsupportedLinkType { linktype } => write!(f, "unsupported link type {linktype}"),
            Self::TruncatedRecord => f.write_str("capture ends inside a record"),
        }
    }
}

/// Counters of skipped packets and frames, one per reason.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SkipStats {
    /// Packets decoded.
    pub packets: u64,
    /// [`SkipReason::WrongLength`].
    pub wrong_length: u64,
    /// [`SkipReason::WrongHeader`].
    pub wrong_header: u64,
    /// [`SkipReason::BadAzimuth`].
    pub bad_azimuth: u64,
    /// [`SkipReason::UnknownReturnMode`].
    pub unknown_return_mode: u64,
    /// [`SkipReason::WrongLayout`].
    pub wrong_layout: u64,
    /// [`SkipReason::NotUdp`].
    pub not_udp: u64,
    /// [`SkipReason::OtherPort`].
    pub other_port: u64,
    /// [`SkipReason::TruncatedFrame`].
    pub truncated_frame: u64,
    /// [`SkipReason::UnsupportedLinkType`].
    pub unsupported_link_type: u64,
    /// [`SkipReason::TruncatedRecord`].
    pub truncated_record: u64,
}

impl SkipStats {
    /// Count one skip.
    pub fn record(&mut self, reason: SkipReason) {
        let counter = match reason {
            SkipReason::WrongLength { .. } => &mut self.wrong_length,
            SkipReason::WrongHeader { .. } => &mut self.wrong_header,
            SkipReason::BadAzimuth { .. } => &mut self.bad_azimuth,
            SkipReason::UnknownReturnMode { .. } => &mut self.unknown_return_mode,
            SkipReason::WrongLayout => &mut self.wrong_layout,
            SkipReason::NotUdp => &mut self.not_udp,
            SkipReason::OtherPort { .. } => &mut self.other_port,
            SkipReason::TruncatedFrame => &mut self.truncated_frame,
            SkipReason::UnsupportedLinkType { .. } => &mut self.unsupported_link_type,
            SkipReason::TruncatedRecord => &mut self.truncated_record,
        };
        *counter += 1;
    }

    /// All skips, whatever the reason.
    pub fn skipped(&self) -> u64 {
        self.wrong_length
            + self.wrong_header
            + self.bad_azimuth
            + self.unknown_return_mode
            + self.wrong_layout
            + self.not_udp
            + self.other_port
            + self.truncated_frame
            + self.unsupported_link_type
            + self.truncated_record
    }
}

impl fmt::Display for SkipStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "packets {} | skipped: wrong_length {} wrong_header {} bad_azimuth {} \
             unknown_return_mode {} wrong_layout {} not_udp {} other_port {} \
             truncated_frame {} unsupported_link_type {} truncated_record {}",
            self.packets,
            self.wrong_length,
            self.wrong_header,
            self.bad_azimuth,
            self.unknown_return_mode,
            self.wrong_layout,
            self.not_udp,
            self.other_port,
            self.truncated_frame,
            self.unsupported_link_type,
            self.truncated_record
        )
    }
}

/// The sensor models we decode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LidarModel {
    /// Velodyne VLP-16 (Puck).
    Vlp16,
    /// RoboSense RS-LiDAR-16.
    Rs16,
    /// Hesai Pandar QT64.
    Qt64,
}

impl LidarModel {
    /// The UDP port the sensor sends data packets to by default.
    pub const fn default_port(self) -> u16 {
        match self {
            Self::Vlp16 => 2368,
            Self::Rs16 => 6699,
            Self::Qt64 => 2368,
        }
    }
}

/// A decoder for one of the [`LidarModel`]s with its calibration.
// Made once per sensor and never moved in a loop: the QT64's 64-laser
// table inline is simpler than a box.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
pub enum Decoder {
    /// Velodyne VLP-16.
    Vlp16(vlp16::Vlp16Calibration),
    /// RoboSense RS-16.
    Rs16(rs16::Rs16Calibration),
    /// Hesai Pandar QT64.
    Qt64(qt64::Qt64Calibration),
}

/// Reads a calibration file and parses it with `parse`, whose error is
/// (1-based line, message); both failures name the file.
fn read_calibration<T>(
    path: &std::path::Path,
    parse: impl FnOnce(&str) -> Result<T, (usize, String)>,
) -> Result<T, LidarError> {
    let text = std::fs::read_to_string(path).map_err(|source| LidarError::Io {
        path: path.to_owned(),
        source,
    })?;
    parse(&text).map_err(|(line, message)| LidarError::Calibration {
        path: path.to_owned(),
        line,
        message,
    })
}

impl Decoder {
    /// The decoder for `model`, calibrated from `calib` (a file in the
    /// sensor's own format) or, where the sensor has one, the nominal
    /// factory table. The QT64 has no nominal table: it needs its file.
    pub fn new(model: LidarModel, calib: Option<&std::path::Path>) -> Result<Self, LidarError> {
        Ok(match (model, calib) {
            (LidarModel::Vlp16, Some(p)) => Self::Vlp16(vlp16::Vlp16Calibration::from_file(p)?),
            (LidarModel::Vlp16, None) => Self::Vlp16(vlp16::Vlp16Calibration::nominal()),
            (LidarModel::Rs16, Some(p)) => Self::Rs16(rs16::Rs16Calibration::from_file(p)?),
            (LidarModel::Rs16, None) => Self::Rs16(rs16::Rs16Calibration::nominal()),
            (LidarModel::Qt64, Some(p)) => Self::Qt64(qt64::Qt64Calibration::from_file(p)?),
            (LidarModel::Qt64, None) => return Err(LidarError::CalibrationRequired { model }),
        })
    }

    /// Decode one UDP payload, calling `sink` for every return.
    pub fn decode(&self, payload: &[u8], sink: impl FnMut(LidarPoint)) -> Result<(), SkipReason> {
        match self {
            Self::Vlp16(c) => vlp16::decode(payload, c, sink),
            Self::Rs16(c) => rs16::decode(payload, c, sink),
            Self::Qt64(c) => qt64::decode(payload, c, sink),
        }
    }

    /// The packet's own clock, ns past the hour, if it carries a valid one.
    pub fn sensor_time_ns(&self, payload: &[u8]) -> Option<u64> {
        match self {
            Self::Vlp16(_) => vlp16::sensor_time_ns(payload),
            Self::Rs16(_) => rs16::sensor_time_ns(payload),
            Self::Qt64(_) => qt64::sensor_time_ns(payload),
        }
    }

    /// Number of rings (beams) of the sensor.
    pub fn rings(&self) -> u16 {
        match self {
            Self::Vlp16(_) => vlp16::LASERS as u16,
            Self::Rs16(_) => rs16::LASERS as u16,
            Self::Qt64(_) => qt64::LASERS as u16,
        }
    }
}

/// Errors of the LiDAR drivers (files, sockets); bad packets are not errors
/// but [`SkipReason`]s.
#[derive(Debug)]
#[non_exhaustive]
pub enum LidarError {
    /// Reading a file or socket failed.
    Io {
        /// The file or socket address.
        path: PathBuf,
        /// What failed.
        source: std::io::Error,
    },
    /// A calibration file is malformed.
    Calibration {
        /// The file.
        path: PathBuf,
        /// 1-based line (0 when the problem is the file as a whole).
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The model needs a calibration file and none was given.
    CalibrationRequired {
        /// The model.
        model: LidarModel,
    },
    /// The file is not a pcap / pcapng capture.
    NotACapture {
        /// The file.
        path: PathBuf,
        /// The parser's complaint.
        message: String,
    },
}

impl fmt::Display for LidarError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Io { path, source } => write!(f, "{}: {source}", path.display()),
            Self::Calibration {
                path,
                line,
                message,
            } => {
                write!(f, "{}:{line}: {message}", path.display())
            }
            Self::CalibrationRequired { model } => {
                write!(f, "{model:?} needs a calibration file (--calib)")
            }
            Self::NotACapture { path, message } => {
                write!(f, "{}: not a pcap capture: {message}", path.display())
            }
        }
    }
}

impl std::error::Error for LidarError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}

/// `r·cos(el)`, `az` → the ROS-frame (x, y) of a return; see the module doc.
#[inline]
pub(crate) fn polar_to_xy(xy_distance: f32, azimuth_rad: f32) -> (f32, f32) {
    let (sin_az, cos_az) = azimuth_rad.sin_cos();
    (xy_distance * cos_az, -xy_distance * sin_az)
}

/// Forward angle from `from` to `to`, hundredths of a degree, `0..36000`.
#[inline]
pub(crate) fn azimuth_gap(from: u16, to: u16) -> f32 {
    ((FULL_TURN_CDEG as u32 + to as u32 - from as u32) % FULL_TURN_CDEG as u32) as f32
}

/// Hundredths of a degree → radians.
#[inline]
pub(crate) fn cdeg_to_rad(cdeg: f32) -> f32 {
    (cdeg / 100.0).to_radians()
}

/// Ring number of each laser: its rank by elevation, lowest first.
pub(crate) fn rings_by_elevation<const N: usize>(elevation: &[f32; N]) -> [u16; N] {
    let mut rings = [0u16; N];
    for (i, ring) in rings.iter_mut().enumerate() {
        let below = elevation
            .iter()
            .enumerate()
            .filter(|&(j, &e)| e < elevation[i] || (e == elevation[i] && j < i))
            .count();
        *ring = below as u16;
    }
    rings
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pair_classification_follows_distance_and_intensity() {
        assert_eq!(ReturnType::of_pair(100, 50, 100, 9), ReturnType::Identical);
        assert_eq!(ReturnType::of_pair(100, 50, 0, 0), ReturnType::Identical);
        assert_eq!(
            ReturnType::of_pair(100, 50, 200, 9),
            ReturnType::FirstStrongest
        );
        assert_eq!(ReturnType::of_pair(200, 9, 100, 50), ReturnType::LastWeak);
        assert_eq!(ReturnType::of_pair(100, 5, 200, 9), ReturnType::FirstWeak);
        assert_eq!(
            ReturnType::of_pair(200, 9, 100, 5),
            ReturnType::LastStrongest
        );
        // A tie in intensity makes the first echo the strong one.
        assert_eq!(ReturnType::of_pair(200, 7, 100, 7), ReturnType::LastWeak);
        assert_eq!(
            ReturnType::of_pair(100, 7, 200, 7),
            ReturnType::FirstStrongest
        );
    }

    #[test]
    fn rings_rank_elevations() {
        assert_eq!(rings_by_elevation(&[-15.0, 1.0, -13.0, 3.0]), [0, 2, 1, 3]);
        assert_eq!(rings_by_elevation(&[0.0, 0.0]), [0, 1]);
    }

    #[test]
    fn stats_count_each_reason() {
        let mut s = SkipStats::default();
        s.record(SkipReason::NotUdp);
        s.record(SkipReason::NotUdp);
        s.record(SkipReason::BadAzimuth { cdeg: 40000 });
        assert_eq!((s.not_udp, s.bad_azimuth, s.skipped()), (2, 1, 3));
    }
}
