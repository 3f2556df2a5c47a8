//! The camera side of a recording: one image per recorded scan (the camera frame nearest to
//! it) and the calibration, in a flat little-endian layout read in place, so firmware can take
//! it from flash. `cargo xtask firmware` writes it (`xtask/src/camera.rs`); the firmware and
//! the xtask's host run both read it here.
//!
//! ```text
//! offset 0    magic b"PVCM"
//! offset 4    frames, u32
//! offset 8    width, height, u16 each
//! offset 12   calibration: P2 (3×4), R0_rect (3×3), Tr_velo_to_cam (3×4), f32 row-major
//! offset 144  frames × width × height × 3 bytes of RGB8, row-major
//! ```

use pvtrack_geometry::Calib;

use super::RecordingError;
use crate::ImageView;

/// First bytes of a camera file.
pub const MAGIC: [u8; 4] = *b"PVCM";
/// Numbers of the calibration, in [`calib_to_floats`]'s order.
pub const CALIB_FLOATS: usize = 33;
/// Bytes before the first image.
pub const HEADER_BYTES: usize = 12 + CALIB_FLOATS * 4;

/// The calibration's numbers in the file's order: P2, R0_rect, Tr_velo_to_cam, row-major.
pub fn calib_to_floats(c: &Calib) -> [f32; CALIB_FLOATS] {
    let mut out = [0.0; CALIB_FLOATS];
    for (k, v) in out.iter_mut().enumerate() {
        *v = match k {
            0..12 => c.p2[(k / 4, k % 4)],
            12..21 => c.r0_rect[((k - 12) / 3, (k - 12) % 3)],
            _ => c.tr_velo_to_cam[((k - 21) / 4, (k - 21) % 4)],
        };
    }
    out
}

/// The inverse of [`calib_to_floats`].
pub fn calib_from_floats(f: &[f32; CALIB_FLOATS]) -> Calib {
    Calib {
        p2: nalgebra::Matrix3x4::from_fn(|r, c| f[4 * r + c]),
        r0_rect: nalgebra::Matrix3::from_fn(|r, c| f[12 + 3 * r + c]),
        tr_velo_to_cam: nalgebra::Matrix3x4::from_fn(|r, c| f[21 + 4 * r + c]),
    }
}

/// A camera file being read, borrowing the images.
#[derive(Clone, Copy, Debug)]
pub struct CameraFrames<'a> {
    /// The calibration of every image.
    pub calib: Calib,
    /// Image width, pixels.
    pub width: u16,
    /// Image height, pixels.
    pub height: u16,
    frames: usize,
    images: &'a [u8],
}

impl<'a> CameraFrames<'a> {
    /// Checks the magic and that the image bytes are exactly frames × width × height × 3.
    pub fn parse(bytes: &'a [u8]) -> Result<Self, RecordingError> {
        if bytes.len() < HEADER_BYTES {
            return Err(RecordingError::Corrupt { frame: u32::MAX });
        }
        if bytes[..4] != MAGIC {
            return Err(RecordingError::BadMagic);
        }
        let u32_at =
            |i: usize| u32::from_le_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
        let u16_at = |i: usize| u16::from_le_bytes([bytes[i], bytes[i + 1]]);
        let frames = u32_at(4) as usize;
        let (width, height) = (u16_at(8), u16_at(10));
        let floats = core::array::from_fn(|k| f32::from_bits(u32_at(12 + 4 * k)));
        let images = &bytes[HEADER_BYTES..];
        let expected = frames
            .checked_mul(width as usize)
            .and_then(|n| n.checked_mul(height as usize))
            .and_then(|n| n.checked_mul(3))
            .ok_or(RecordingError::ImageBytes)?;
        if images.len() != expected {
            return Err(RecordingError::ImageBytes);
        }
        Ok(Self {
            calib: calib_from_floats(&floats),
            width,
            height,
            frames,
            images,
        })
    }

    /// The image paired with scan `i`, if there is one.
    pub fn image(&self, i: usize) -> Option<ImageView<'a>> {
        if i >= self.frames {
            return None;
        }
        // At least one frame: parse checked that this product fits.
        let n = self.width as usize * self.height as usize * 3;
        ImageView::new(self.width, self.height, &self.images[i * n..(i + 1) * n]).ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn calib() -> Calib {
        Calib {
            p2: nalgebra::Matrix3x4::from_fn(|r, c| (4 * r + c) as f32),
            r0_rect: nalgebra::Matrix3::from_fn(|r, c| (100 + 3 * r + c) as f32),
            tr_velo_to_cam: nalgebra::Matrix3x4::from_fn(|r, c| (200 + 4 * r + c) as f32),
        }
    }

    fn file(frames: u32, width: u16, height: u16, image_bytes: usize) -> Vec<u8> {
        let mut out = MAGIC.to_vec();
        out.extend_from_slice(&frames.to_le_bytes());
        out.extend_from_slice(&width.to_le_bytes());
        out.extend_from_slice(&height.to_le_bytes());
        for v in calib_to_floats(&calib()) {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.extend((0..image_bytes).map(|i| i as u8));
        out
    }

    #[test]
    fn round_trip() {
        let bytes = file(2, 3, 2, 2 * 3 * 2 * 3);
        let cam = CameraFrames::parse(&bytes).unwrap();
        assert_eq!(cam.calib, calib());
        assert_eq!((cam.width, cam.height), (3, 2));
        let second = cam.image(1).unwrap();
        assert_eq!(second.bytes()[0], 18);
        assert!(cam.image(2).is_none());
    }

    #[test]
    fn bad_bytes_are_typed_errors() {
        assert_eq!(
            CameraFrames::parse(&file(1, 2, 2, 12)[..HEADER_BYTES - 1]).err(),
            Some(RecordingError::Corrupt { frame: u32::MAX })
        );
        let mut wrong = file(1, 2, 2, 12);
        wrong[0] = b'X';
        assert_eq!(
            CameraFrames::parse(&wrong).err(),
            Some(RecordingError::BadMagic)
        );
        assert_eq!(
            CameraFrames::parse(&file(1, 2, 2, 11)).err(),
            Some(RecordingError::ImageBytes)
        );
        assert_eq!(
            CameraFrames::parse(&file(u32::MAX, u16::MAX, u16::MAX, 0)).err(),
            Some(RecordingError::ImageBytes)
        );
    }
}
