//! The recorded camera frames and calibration, read in place from flash. The layout is the
//! one `cargo xtask firmware` writes (`xtask/src/camera.rs`): magic `PVCM`, frames (u32),
//! width and height (u16), the calibration's 33 f32 (P2 3×4, R0_rect 3×3, Tr_velo_to_cam 3×4,
//! row-major), then one RGB8 image per recorded scan.

use pvtrack_geometry::Calib;
use pvtrack_tracker::ImageView;

const MAGIC: [u8; 4] = *b"PVCM";
const HEADER_BYTES: usize = 12 + 33 * 4;

/// Why the camera bytes were refused.
#[derive(Clone, Copy, Debug)]
pub enum CameraError {
    /// Not a camera file, or its header is cut short.
    BadHeader,
    /// The image bytes do not match frames × width × height × 3.
    Length,
}

impl core::fmt::Display for CameraError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::BadHeader => f.write_str("camera: bad magic or truncated header"),
            Self::Length => f.write_str("camera: image bytes do not match the header"),
        }
    }
}

/// The camera frames of a recording.
pub struct Camera {
    pub calib: Calib,
    width: u16,
    height: u16,
    frames: usize,
    images: &'static [u8],
}

impl Camera {
    pub fn parse(bytes: &'static [u8]) -> Result<Self, CameraError> {
        if bytes.len() < HEADER_BYTES || bytes[..4] != MAGIC {
            return Err(CameraError::BadHeader);
        }
        let u32_at =
            |i: usize| u32::from_le_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
        let u16_at = |i: usize| u16::from_le_bytes([bytes[i], bytes[i + 1]]);
        let f = |k: usize| f32::from_bits(u32_at(12 + 4 * k));
        let frames = u32_at(4) as usize;
        let (width, height) = (u16_at(8), u16_at(10));
        let images = &bytes[HEADER_BYTES..];
        if images.len() != frames * width as usize * height as usize * 3 {
            return Err(CameraError::Length);
        }
        Ok(Self {
            calib: Calib {
                p2: nalgebra::Matrix3x4::from_fn(|r, c| f(4 * r + c)),
                r0_rect: nalgebra::Matrix3::from_fn(|r, c| f(12 + 3 * r + c)),
                tr_velo_to_cam: nalgebra::Matrix3x4::from_fn(|r, c| f(21 + 4 * r + c)),
            },
            width,
            height,
            frames,
            images,
        })
    }

    /// The image paired with scan `i`, if there is one.
    pub fn image(&self, i: usize) -> Option<ImageView<'static>> {
        let n = self.width as usize * self.height as usize * 3;
        if i >= self.frames {
            return None;
        }
        ImageView::new(self.width, self.height, &self.images[i * n..(i + 1) * n]).ok()
    }
}
