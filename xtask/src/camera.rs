//! Writes the camera side of the firmware's recording, whose layout and reader are
//! `pvtrack_tracker::recording::camera`.
//!
//! Flash on mps2-an500 is 4 MiB and a 640×480 frame is 900 KiB, so the sim's images are box-
//! filtered down by [`DOWNSCALE`] per axis (160×120, 56 KiB a frame) and the intrinsics are
//! scaled to match: the tracker only ever resamples a 64×64 search crop and a 32×32 template
//! crop out of them.

use pvtrack_geometry::Calib;
use pvtrack_tracker::recording::camera::{calib_to_floats, HEADER_BYTES, MAGIC};
/// Per axis, full-resolution pixels averaged into one recorded pixel.
pub const DOWNSCALE: u32 = 4;

/// Box-filters `rgb` (`width × height`) by `factor` per axis (a partial last block is dropped).
pub fn downscale(rgb: &[u8], width: u32, height: u32, factor: u32) -> (u32, u32, Vec<u8>) {
    let (w, h) = (width / factor, height / factor);
    let mut out = Vec::with_capacity((w * h * 3) as usize);
    let area = factor * factor;
    for y in 0..h {
        for x in 0..w {
            for k in 0..3 {
                let mut sum = 0u32;
                for dy in 0..factor {
                    for dx in 0..factor {
                        let (px, py) = (x * factor + dx, y * factor + dy);
                        sum += rgb[((py * width + px) * 3 + k) as usize] as u32;
                    }
                }
                out.push(((sum + area / 2) / area) as u8);
            }
        }
    }
    (w, h, out)
}

/// The calibration of an image downscaled by `factor` with [`downscale`]: pixel centres sit at
/// integer coordinates, so recorded pixel `i` is centred on full-resolution `factor·i +
/// (factor − 1)/2`, i.e. `u' = (u − (factor − 1)/2) / factor`.
pub fn downscaled_calib(calib: &Calib, factor: u32) -> Calib {
    let f = factor as f32;
    let shift = (f - 1.0) / 2.0;
    let mut p2 = calib.p2;
    for row in 0..2 {
        for col in 0..4 {
            p2[(row, col)] = (calib.p2[(row, col)] - shift * calib.p2[(2, col)]) / f;
        }
    }
    Calib { p2, ..*calib }
}

/// Encodes the header and the images (each `width × height × 3` bytes).
pub fn encode(calib: &Calib, width: u32, height: u32, images: &[Vec<u8>]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER_BYTES + images.iter().map(Vec::len).sum::<usize>());
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&(images.len() as u32).to_le_bytes());
    out.extend_from_slice(&(width as u16).to_le_bytes());
    out.extend_from_slice(&(height as u16).to_le_bytes());
    for v in calib_to_floats(calib) {
        out.extend_from_slice(&v.to_le_bytes());
    }
    for image in images {
        out.extend_from_slice(image);
    }
    out
}
