//! A recorded input sequence — the initial box, then per scan its time,
//! points, odometry and optional camera input — postcard-encoded and read in
//! place, so firmware can replay it from flash (`include_bytes!`) with no heap
//! and the host can replay the very same bytes.
//!
//! Layout: `MAGIC`, then a postcard [`RecordingHeader`], then
//! `header.frames` postcard [`RecordedFrame`]s back to back.

use core::fmt;

use pvtrack_geometry::{Box3, Point};
use serde::{Deserialize, Serialize};

use crate::Odometry;

pub mod camera;

/// First bytes of every recording.
pub const MAGIC: [u8; 4] = *b"PVRC";
/// Format version this code reads and writes.
pub const VERSION: u16 = 1;
/// Bytes per point in [`RecordedFrame::points`]: x, y, z, intensity as f32 LE.
pub const POINT_BYTES: usize = 16;

/// What can be wrong with a recording.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum RecordingError {
    /// The bytes do not start with [`MAGIC`].
    BadMagic,
    /// A version this code does not read.
    UnsupportedVersion(u16),
    /// The header or a frame could not be decoded (truncated or corrupt).
    Corrupt {
        /// Index of the frame that failed (`u32::MAX` for the header).
        frame: u32,
    },
    /// A frame's point bytes are not a whole number of points.
    RaggedPoints {
        /// Index of the frame.
        frame: u32,
    },
    /// A camera file's image bytes are not frames × width × height × 3.
    ImageBytes,
}

impl fmt::Display for RecordingError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::BadMagic => f.write_str("not a PVTrack recording (bad magic)"),
            Self::UnsupportedVersion(v) => write!(
                f,
                "recording version {v} is not supported (expected {VERSION})"
            ),
            Self::Corrupt { frame: u32::MAX } => {
                f.write_str("recording header is truncated or corrupt")
            }
            Self::Corrupt { frame } => write!(f, "recording frame {frame} is truncated or corrupt"),
            Self::RaggedPoints { frame } => write!(
                f,
                "recording frame {frame}: point bytes not a multiple of {POINT_BYTES}"
            ),
            Self::ImageBytes => {
                f.write_str("camera file: image bytes do not match frames × width × height × 3")
            }
        }
    }
}

impl core::error::Error for RecordingError {}

/// The recording's header.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecordingHeader {
    /// Format version ([`VERSION`]).
    pub version: u16,
    /// The target's initial box: centre x, y, z, w, l, h, yaw.
    pub init: [f32; 7],
    /// Number of frames that follow.
    pub frames: u32,
}

impl RecordingHeader {
    /// The initial box.
    pub fn init_box(&self) -> Box3 {
        let b = self.init;
        Box3::new([b[0], b[1], b[2]], b[3], b[4], b[5], b[6])
    }

    /// Packs a box into the header's layout.
    pub fn pack_box(b: &Box3) -> [f32; 7] {
        [b.center[0], b.center[1], b.center[2], b.w, b.l, b.h, b.yaw]
    }
}

/// One recorded scan.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecordedFrame<'a> {
    /// Scan time, microseconds.
    pub timestamp_us: u64,
    /// Odometry since the previous scan: vx, vy, yaw rate, roll, pitch.
    pub odometry: Option<[f32; 5]>,
    /// Points, [`POINT_BYTES`] each (borrowed from the recording).
    #[serde(borrow)]
    pub points: &'a [u8],
}

impl RecordedFrame<'_> {
    /// Number of points in the frame.
    pub fn point_count(&self) -> usize {
        self.points.len() / POINT_BYTES
    }

    /// Decodes the points into `out`; answers how many were written (at
    /// most `out.len()`; the rest are dropped).
    pub fn points_into(&self, out: &mut [Point]) -> usize {
        let f = |b: &[u8]| f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
        let mut n = 0;
        for (chunk, slot) in self.points.chunks_exact(POINT_BYTES).zip(out.iter_mut()) {
            *slot = Point::new(
                f(&chunk[0..4]),
                f(&chunk[4..8]),
                f(&chunk[8..12]),
                f(&chunk[12..16]),
            );
            n += 1;
        }
        n
    }

    /// The odometry, if recorded.
    pub fn odometry(&self) -> Option<Odometry> {
        self.odometry.map(|o| Odometry {
            vx: o[0],
            vy: o[1],
            yaw_rate: o[2],
            roll: o[3],
            pitch: o[4],
        })
    }
}

/// A recording being read: the header and an iterator over its frames.
pub struct Recording<'a> {
    header: RecordingHeader,
    rest: &'a [u8],
    next: u32,
}

impl<'a> Recording<'a> {
    /// Checks the magic and version and decodes the header.
    pub fn parse(bytes: &'a [u8]) -> Result<Self, RecordingError> {
        let body = bytes
            .strip_prefix(&MAGIC[..])
            .ok_or(RecordingError::BadMagic)?;
        let (header, rest): (RecordingHeader, _) = postcard::take_from_bytes(body)
            .map_err(|_| RecordingError::Corrupt { frame: u32::MAX })?;
        if header.version != VERSION {
            return Err(RecordingError::UnsupportedVersion(header.version));
        }
        Ok(Self {
            header,
            rest,
            next: 0,
        })
    }

    /// The header.
    pub fn header(&self) -> &RecordingHeader {
        &self.header
    }
}

impl<'a> Iterator for Recording<'a> {
    type Item = Result<RecordedFrame<'a>, RecordingError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.next >= self.header.frames {
            return None;
        }
        let index = self.next;
        self.next += 1;
        let decoded = postcard::take_from_bytes::<RecordedFrame<'a>>(self.rest);
        Some(match decoded {
            Ok((frame, rest)) if frame.points.len() % POINT_BYTES == 0 => {
                self.rest = rest;
                Ok(frame)
            }
            Ok(_) => {
                self.next = self.header.frames; // stop after an error
                Err(RecordingError::RaggedPoints { frame: index })
            }
            Err(_) => {
                self.next = self.header.frames;
                Err(RecordingError::Corrupt { frame: index })
            }
        })
    }
}

/// Encodes a recording into `out`, answering the bytes used (`None` if
/// `out` is too small). Frames are given as (time, odometry, points).
pub fn write<'p>(
    init: &Box3,
    frames: impl ExactSizeIterator<Item = (u64, Option<Odometry>, &'p [Point])>,
    out: &mut [u8],
    scratch: &mut [u8],
) -> Option<usize> {
    let header = RecordingHeader {
        version: VERSION,
        init: RecordingHeader::pack_box(init),
        frames: frames.len() as u32,
    };
    out.get_mut(..4)?.copy_from_slice(&MAGIC);
    let mut used = 4 + postcard::to_slice(&header, out.get_mut(4..)?).ok()?.len();
    for (timestamp_us, odometry, points) in frames {
        let bytes = points.len() * POINT_BYTES;
        let raw = scratch.get_mut(..bytes)?;
        for (chunk, p) in raw.chunks_exact_mut(POINT_BYTES).zip(points) {
            for (k, v) in [p.x, p.y, p.z, p.intensity].into_iter().enumerate() {
                chunk[4 * k..4 * k + 4].copy_from_slice(&v.to_le_bytes());
            }
        }
        let odometry = odometry.map(|o| [o.vx, o.vy, o.yaw_rate, o.roll, o.pitch]);
        let frame = RecordedFrame {
            timestamp_us,
            odometry,
            points: raw,
        };
        used += postcard::to_slice(&frame, out.get_mut(used..)?).ok()?.len();
    }
    Some(used)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(out: &mut [u8]) -> usize {
        let init = Box3::new([5.0, 0.5, -0.9], 0.5, 0.7, 1.8, 0.1);
        let a = [
            Point::new(1.0, 2.0, 3.0, 0.5),
            Point::new(-1.0, 0.0, f32::NAN, 0.0),
        ];
        let b = [Point::new(4.0, 5.0, 6.0, 0.25)];
        let odom = Odometry {
            vx: 1.0,
            vy: 0.0,
            yaw_rate: 0.1,
            roll: 0.02,
            pitch: -0.03,
        };
        let frames = [(0u64, None, &a[..]), (100_000, Some(odom), &b[..])];
        let mut scratch = [0u8; 64];
        write(&init, frames.into_iter(), out, &mut scratch).unwrap()
    }

    #[test]
    fn round_trip() {
        let mut buf = [0u8; 512];
        let n = sample(&mut buf);
        let rec = Recording::parse(&buf[..n]).unwrap();
        assert_eq!(
            rec.header().init_box(),
            Box3::new([5.0, 0.5, -0.9], 0.5, 0.7, 1.8, 0.1)
        );
        let frames: Vec<_> = rec.map(|f| f.unwrap()).collect();
        assert_eq!(frames.len(), 2);
        let mut pts = [Point::default(); 4];
        assert_eq!(frames[0].points_into(&mut pts), 2);
        assert_eq!(pts[0], Point::new(1.0, 2.0, 3.0, 0.5));
        assert!(pts[1].z.is_nan());
        assert_eq!(frames[1].odometry().unwrap().yaw_rate, 0.1);
        assert_eq!(frames[1].timestamp_us, 100_000);
    }

    #[test]
    fn every_truncation_is_an_error_not_a_panic() {
        let mut buf = [0u8; 512];
        let n = sample(&mut buf);
        for cut in 0..n {
            let result: Result<Vec<_>, _> = Recording::parse(&buf[..cut]).and_then(|r| r.collect());
            assert!(result.is_err(), "cut at {cut} of {n} was accepted");
        }
    }

    #[test]
    fn wrong_magic_and_version() {
        let mut buf = [0u8; 512];
        let n = sample(&mut buf);
        let mut bad = buf;
        bad[0] = b'X';
        assert_eq!(
            Recording::parse(&bad[..n]).err(),
            Some(RecordingError::BadMagic)
        );
        let mut v2 = buf;
        v2[4] = 2; // the version is the header's first varint
        assert_eq!(
            Recording::parse(&v2[..n]).err(),
            Some(RecordingError::UnsupportedVersion(2))
        );
    }
}
