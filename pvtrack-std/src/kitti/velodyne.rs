//! Velodyne scans: little-endian f32 records (x, y, z, reflectance), 16 bytes each.

use std::path::Path;

use pvtrack_geometry::Point;

use super::error::KittiError;
use super::io::{read_bytes, write_bytes};

/// Bytes per point in a `.bin` scan.
pub const POINT_BYTES: usize = 16;

/// Decodes a scan's bytes; `path` only names the file in errors.
///
/// Values are kept as stored, non-finite ones included: consumers filter
/// with [`Point::is_finite`].
pub fn parse_velodyne(bytes: &[u8], path: &Path) -> Result<Vec<Point>, KittiError> {
    if !bytes.len().is_multiple_of(POINT_BYTES) {
        return Err(KittiError::VelodyneLength {
            path: path.to_path_buf(),
            len: bytes.len() as u64,
        });
    }
    let f = |b: &[u8]| f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
    Ok(bytes
        .chunks_exact(POINT_BYTES)
        .map(|r| Point::new(f(&r[0..4]), f(&r[4..8]), f(&r[8..12]), f(&r[12..16])))
        .collect())
}

/// Reads a `.bin` scan.
pub fn read_velodyne(path: &Path) -> Result<Vec<Point>, KittiError> {
    parse_velodyne(&read_bytes(path)?, path)
}

/// The bytes of a `.bin` scan.
pub fn encode_velodyne(points: &[Point]) -> Vec<u8> {
    let mut out = Vec::with_capacity(points.len() * POINT_BYTES);
    for p in points {
        for v in [p.x, p.y, p.z, p.intensity] {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

/// Writes a `.bin` scan, creating its folder.
pub fn write_velodyne(path: &Path, points: &[Point]) -> Result<(), KittiError> {
    write_bytes(path, &encode_velodyne(points))
}
