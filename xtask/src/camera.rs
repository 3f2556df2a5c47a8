//! The camera side of the firmware's recording: one image per recorded scan (the camera frame
//! nearest to it) and the calibration, in a flat little-endian layout the firmware reads in
//! place from flash (`examples/firmware-cortex-m7/src/camera.rs` is the reader there).
//!
//! ```text
//! offset 0    magic b"PVCM"
//! offset 4    frames, u32
//! offset 8    width, height, u16 each
//! offset 12   calibration: P2 (3×4), R0_rect (3×3), Tr_velo_to_cam (3×4), f32 row-major
//! offset 144  frames × width × height × 3 bytes of RGB8, row-major
//! ```
//!
//! Flash on mps2-an500 is 4 MiB and a 640×480 frame is 900 KiB, so the sim's images are box-
//! filtered down by [`DOWNSCALE`] per axis (160×120, 56 KiB a frame) and the intrinsics are
//! scaled to match: the tracker only ever resamples a 64×64 search crop and a 32×32 template
//! crop out of them.

use pvtrack_geometry::Calib;

pub const MAGIC: [u8; 4] = *b"PVCM";
/// Bytes before the first image.
pub const HEADER_BYTES: usize = 12 + 33 * 4;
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
    for v in calib_floats(calib) {
        out.extend_from_slice(&v.to_le_bytes());
    }
    for image in images {
        out.extend_from_slice(image);
    }
    out
}

/// The calibration's 33 numbers in the file's order.
fn calib_floats(c: &Calib) -> Vec<f32> {
    let mut v = Vec::with_capacity(33);
    for r in 0..3 {
        v.extend((0..4).map(|k| c.p2[(r, k)]));
    }
    for r in 0..3 {
        v.extend((0..3).map(|k| c.r0_rect[(r, k)]));
    }
    for r in 0..3 {
        v.extend((0..4).map(|k| c.tr_velo_to_cam[(r, k)]));
    }
    v
}

/// A decoded camera file, borrowing the images.
pub struct Camera<'a> {
    pub calib: Calib,
    pub width: u16,
    pub height: u16,
    frames: usize,
    images: &'a [u8],
}

impl<'a> Camera<'a> {
    pub fn parse(bytes: &'a [u8]) -> Result<Self, String> {
        if bytes.len() < HEADER_BYTES || bytes[..4] != MAGIC {
            return Err("camera file: bad magic or truncated header".into());
        }
        let u32_at =
            |i: usize| u32::from_le_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
        let u16_at = |i: usize| u16::from_le_bytes([bytes[i], bytes[i + 1]]);
        let f = |k: usize| f32::from_bits(u32_at(12 + 4 * k));
        let frames = u32_at(4) as usize;
        let (width, height) = (u16_at(8), u16_at(10));
        let calib = Calib {
            p2: nalgebra::Matrix3x4::from_fn(|r, c| f(4 * r + c)),
            r0_rect: nalgebra::Matrix3::from_fn(|r, c| f(12 + 3 * r + c)),
            tr_velo_to_cam: nalgebra::Matrix3x4::from_fn(|r, c| f(21 + 4 * r + c)),
        };
        let images = &bytes[HEADER_BYTES..];
        if images.len() != frames * width as usize * height as usize * 3 {
            return Err(format!(
                "camera file: {} image bytes for {frames} frames of {width}×{height}",
                images.len()
            ));
        }
        Ok(Self {
            calib,
            width,
            height,
            frames,
            images,
        })
    }

    /// Frame `i`'s RGB bytes.
    pub fn image(&self, i: usize) -> Option<&'a [u8]> {
        let n = self.width as usize * self.height as usize * 3;
        (i < self.frames).then(|| &self.images[i * n..(i + 1) * n])
    }
}
