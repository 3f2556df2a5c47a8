//! A live Linux camera through V4L2 (cargo feature `v4l2`).
//!
//! Asks for MJPEG (decoded with the `image` crate's JPEG decoder) and falls
//! back to YUYV 4:2:2 (converted here, BT.601). Frame times are the driver's
//! buffer timestamps (on most drivers `CLOCK_MONOTONIC`), in seconds.

use std::path::{Path, PathBuf};

use v4l::buffer::Type;
use v4l::io::mmap::Stream;
use v4l::io::traits::CaptureStream;
use v4l::video::Capture;
use v4l::{Device, FourCC};

use super::{CameraError, CameraFrame, CameraSource};

/// Capture buffers kept by the driver.
const BUFFERS: u32 = 4;

/// A V4L2 capture device streaming frames.
pub struct V4l2Camera {
    path: PathBuf,
    fourcc: FourCC,
    width: u32,
    height: u32,
    stream: Stream<'static>,
    // Kept open for the stream's lifetime.
    _device: Device,
    index: usize,
}

impl V4l2Camera {
    /// Opens `path` (e.g. `/dev/video0`) asking for `width`×`height`.
    /// The driver may pick another size; [`V4l2Camera::size`] says which.
    pub fn open(path: &Path, width: u32, height: u32) -> Result<Self, CameraError> {
        let io = |source| CameraError::Io {
            path: path.to_path_buf(),
            source,
        };
        let device = Device::with_path(path).map_err(io)?;
        let mut format = device.format().map_err(io)?;
        format.width = width;
        format.height = height;
        format.fourcc = FourCC::new(b"MJPG");
        let mut format = device.set_format(&format).map_err(io)?;
        if format.fourcc != FourCC::new(b"MJPG") {
            format.fourcc = FourCC::new(b"YUYV");
            format = device.set_format(&format).map_err(io)?;
        }
        if format.fourcc != FourCC::new(b"MJPG") && format.fourcc != FourCC::new(b"YUYV") {
            return Err(CameraError::Device {
                path: path.to_path_buf(),
                reason: format!("offers neither MJPG nor YUYV (got {})", format.fourcc),
            });
        }
        let stream = Stream::with_buffers(&device, Type::VideoCapture, BUFFERS).map_err(io)?;
        Ok(Self {
            path: path.to_path_buf(),
            fourcc: format.fourcc,
            width: format.width,
            height: format.height,
            stream,
            _device: device,
            index: 0,
        })
    }

    /// The negotiated frame size.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    fn decode(&self, data: &[u8]) -> Result<image::RgbImage, CameraError> {
        if self.fourcc == FourCC::new(b"MJPG") {
            return image::load_from_memory_with_format(data, image::ImageFormat::Jpeg)
                .map(|i| i.to_rgb8())
                .map_err(|source| CameraError::Image {
                    path: self.path.clone(),
                    source,
                });
        }
        yuyv_to_rgb(data, self.width, self.height).ok_or_else(|| CameraError::Device {
            path: self.path.clone(),
            reason: format!(
                "YUYV frame of {} bytes is short for {}x{}",
                data.len(),
                self.width,
                self.height
            ),
        })
    }
}

impl CameraSource for V4l2Camera {
    fn next_frame(&mut self) -> Option<Result<CameraFrame, CameraError>> {
        let (data, meta) = match self.stream.next() {
            Ok(x) => x,
            Err(source) => {
                return Some(Err(CameraError::Io {
                    path: self.path.clone(),
                    source,
                }))
            }
        };
        let used = (meta.bytesused as usize).min(data.len());
        let time_s = meta.timestamp.sec as f64 + meta.timestamp.usec as f64 * 1e-6;
        let data = data[..used].to_vec();
        let index = self.index;
        self.index += 1;
        Some(self.decode(&data).map(|image| CameraFrame {
            index,
            time_s,
            image,
        }))
    }
}

/// YUYV 4:2:2 → RGB (BT.601, limited range); `None` if `data` is short.
fn yuyv_to_rgb(data: &[u8], width: u32, height: u32) -> Option<image::RgbImage> {
    let needed = width as usize * height as usize * 2;
    let data = data.get(..needed)?;
    let mut out = image::RgbImage::new(width, height);
    let to_rgb = |y: u8, u: u8, v: u8| {
        let c = f32::from(y) - 16.0;
        let (d, e) = (f32::from(u) - 128.0, f32::from(v) - 128.0);
        let clamp = |x: f32| x.round().clamp(0.0, 255.0) as u8;
        image::Rgb([
            clamp(1.164 * c + 1.596 * e),
            clamp(1.164 * c - 0.392 * d - 0.813 * e),
            clamp(1.164 * c + 2.017 * d),
        ])
    };
    for (i, px) in data.chunks_exact(4).enumerate() {
        let x = (i * 2) as u32 % width;
        let y = (i * 2) as u32 / width;
        out.put_pixel(x, y, to_rgb(px[0], px[1], px[3]));
        if x + 1 < width {
            out.put_pixel(x + 1, y, to_rgb(px[2], px[1], px[3]));
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yuyv_white_black_and_short_frames() {
        // Two pixels per 4 bytes: white then black share U = V = 128.
        let img = yuyv_to_rgb(&[235, 128, 16, 128], 2, 1).unwrap();
        assert_eq!(img.get_pixel(0, 0).0, [255, 255, 255]);
        assert_eq!(img.get_pixel(1, 0).0, [0, 0, 0]);
        assert!(yuyv_to_rgb(&[0; 7], 2, 2).is_none());
    }

    #[test]
    fn a_missing_device_is_an_io_error_naming_it() {
        let err = V4l2Camera::open(Path::new("/dev/video-pvtrack-none"), 640, 480)
            .err()
            .expect("no such device");
        assert!(err.to_string().contains("/dev/video-pvtrack-none"), "{err}");
    }
}
