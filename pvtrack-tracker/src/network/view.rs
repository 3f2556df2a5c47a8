//! Input preparation for PVAF: which token cell each point falls in, and the camera crop.
//!
//! A branch looks at a *view box* (a box-frame region: the search region shrunk to
//! `VIEW_OFFSET` past the scaled reference box, or the template crop). Only points inside it get
//! a cell. With a camera, the view box's 8 corners are projected into the image; their bounding
//! rectangle is the crop, cut into the G×G token grid, and a point's cell is where its own
//! projection lands. Without a usable camera (no image, no calibration, a corner behind the
//! camera) the grid is a *virtual view*: an orthographic view of the view box along the line of
//! sight from the sensor, so tokens keep the same layout (columns left → right, rows top →
//! bottom) and points-only tracking still works.

use pvtrack_geometry::{Box3, Calib, Isometry, Point, Projection, Rect, Vec3};

use super::NO_CELL;
use crate::ImageView;

/// How points of one branch map to its token grid.
#[derive(Clone, Copy, Debug)]
pub enum View {
    /// Through the camera into `rect` (pixels).
    Camera {
        /// The calibration.
        calib: Calib,
        /// The crop, pixels.
        rect: Rect,
        /// Box frame → sensor (LiDAR) frame.
        to_sensor: Isometry,
    },
    /// Orthographic along the line of sight, in the box frame.
    Virtual {
        /// Unit vector (box frame, xy) pointing to the viewer's right.
        right: [f32; 2],
        /// Half extent along `right`, metres.
        half_width: f32,
        /// Half extent along z, metres.
        half_height: f32,
    },
}

/// Half extents of a box-frame view box: (x = l/2, y = w/2, z = h/2).
fn half_extents(view: &Box3) -> [f32; 3] {
    [0.5 * view.l, 0.5 * view.w, 0.5 * view.h]
}

impl View {
    /// The camera view of `view_box` when every corner is in front of the camera and the crop
    /// has a positive area, else `None`. `to_sensor` maps the box frame to the sensor frame.
    pub fn camera(calib: &Calib, view_box: &Box3, to_sensor: &Isometry) -> Option<Self> {
        let [hx, hy, hz] = half_extents(view_box);
        let mut rect = Rect {
            left: f32::MAX,
            top: f32::MAX,
            right: f32::MIN,
            bottom: f32::MIN,
        };
        for corner in 0..8 {
            let sign = |bit: usize| if corner & bit == 0 { -1.0 } else { 1.0 };
            let local = Vec3::new(sign(1) * hx, sign(2) * hy, sign(4) * hz);
            let sensor = to_sensor.transform_point(&local.into()).coords;
            match calib.project(sensor) {
                Projection::InFront { u, v, .. } => {
                    rect.left = rect.left.min(u);
                    rect.right = rect.right.max(u);
                    rect.top = rect.top.min(v);
                    rect.bottom = rect.bottom.max(v);
                }
                Projection::BehindCamera => return None,
            }
        }
        let usable = rect.right - rect.left > 1.0 && rect.bottom - rect.top > 1.0;
        let finite = [rect.left, rect.right, rect.top, rect.bottom]
            .iter()
            .all(|v| v.is_finite());
        (usable && finite).then_some(Self::Camera {
            calib: *calib,
            rect,
            to_sensor: *to_sensor,
        })
    }

    /// The virtual view of `view_box`, seen from `sensor` (the sensor origin in the box frame).
    pub fn virtual_view(view_box: &Box3, sensor: &Point) -> Self {
        // Line of sight: from the sensor to the box centre (the box frame's origin).
        let (dx, dy) = (-sensor.x, -sensor.y);
        let norm = libm::sqrtf(dx * dx + dy * dy);
        let (dx, dy) = if norm.is_finite() && norm > 1e-3 {
            (dx / norm, dy / norm)
        } else {
            (1.0, 0.0)
        };
        let [hx, hy, hz] = half_extents(view_box);
        Self::Virtual {
            right: [dy, -dx],
            half_width: libm::sqrtf(hx * hx + hy * hy).max(1e-3),
            half_height: hz.max(1e-3),
        }
    }

    /// The cell (row-major in a `grid`×`grid` layout) of `p` (box frame), or [`NO_CELL`] when
    /// it is outside `view_box`, not finite, or projects outside the crop.
    pub fn cell(&self, view_box: &Box3, p: &Point, grid: usize) -> u16 {
        let [hx, hy, hz] = half_extents(view_box);
        let inside = p.x.abs() <= hx && p.y.abs() <= hy && p.z.abs() <= hz;
        if !p.is_finite() || !inside {
            return NO_CELL;
        }
        // (column, row) as fractions of the grid, 0..1.
        let (fx, fy) = match self {
            Self::Camera {
                calib,
                rect,
                to_sensor,
            } => {
                let sensor = to_sensor.transform_point(&p.position().into()).coords;
                match calib.project(sensor) {
                    Projection::InFront { u, v, .. } => (
                        (u - rect.left) / (rect.right - rect.left),
                        (v - rect.top) / (rect.bottom - rect.top),
                    ),
                    Projection::BehindCamera => return NO_CELL,
                }
            }
            Self::Virtual {
                right,
                half_width,
                half_height,
            } => {
                let across = p.x * right[0] + p.y * right[1];
                (
                    0.5 + 0.5 * across / half_width,
                    0.5 - 0.5 * p.z / half_height,
                )
            }
        };
        if !(0.0..=1.0).contains(&fx) || !(0.0..=1.0).contains(&fy) {
            return NO_CELL;
        }
        let g = grid as f32;
        let col = ((fx * g) as usize).min(grid - 1);
        let row = ((fy * g) as usize).min(grid - 1);
        (row * grid + col) as u16
    }

    /// The camera crop, if this is a camera view.
    pub fn rect(&self) -> Option<Rect> {
        match self {
            Self::Camera { rect, .. } => Some(*rect),
            Self::Virtual { .. } => None,
        }
    }
}

/// The standard deviation of a crop's luminance (the mean of its three channels), in grey
/// levels (0–255), from the crop as [`crop_image`] normalises it; 0 for an empty crop.
pub fn image_contrast(crop: &[f32]) -> f32 {
    let pixels = crop.chunks_exact(3);
    let n = pixels.len();
    if n == 0 {
        return 0.0;
    }
    let luminance = |px: &[f32]| (px[0] + px[1] + px[2]) / 3.0;
    let mean = pixels.clone().map(luminance).sum::<f32>() / n as f32;
    let squared = |px: &[f32]| {
        let d = luminance(px) - mean;
        d * d
    };
    let variance = pixels.map(squared).sum::<f32>() / n as f32;
    // Normalised units are (v / 255 − 0.5) / 0.25: one of them is 63.75 grey levels.
    libm::sqrtf(variance) * 63.75
}

/// Whether a camera crop shows something: its [`image_contrast`] is at least `min_contrast`
/// grey levels. A NaN threshold gates nothing.
pub fn shows_something(crop: &[f32], min_contrast: f32) -> bool {
    let too_flat = image_contrast(crop) < min_contrast;
    !too_flat
}

/// Resamples `rect` of `image` bilinearly to `out [side, side, 3]` (HWC), normalised to
/// `(v / 255 − 0.5) / 0.25`; pixels outside the image read as black.
pub fn crop_image(image: &ImageView<'_>, rect: &Rect, side: usize, out: &mut [f32]) {
    let (sx, sy) = (
        (rect.right - rect.left) / side as f32,
        (rect.bottom - rect.top) / side as f32,
    );
    let texel = |x: i32, y: i32| image.pixel(x, y).unwrap_or([0; 3]);
    // Row by row, so that each row's vertical coordinate is worked out once.
    let written = out.len().min(3 * side * side);
    let rows = out[..written].chunks_mut(3 * side.max(1));
    for (row, line) in rows.enumerate() {
        // Pixel centres at integer coordinates, as `pvtrack_nn::sample_bilinear`.
        let v = rect.top + (row as f32 + 0.5) * sy - 0.5;
        let v0 = libm::floorf(v);
        let fv = v - v0;
        // Saturating float → int keeps far-away crops in range; they read black.
        let y0 = v0 as i32;
        for (col, px) in line.chunks_exact_mut(3).enumerate() {
            let u = rect.left + (col as f32 + 0.5) * sx - 0.5;
            let u0 = libm::floorf(u);
            let fu = u - u0;
            let x0 = u0 as i32;
            let [p00, p01, p10, p11] = [
                texel(x0, y0),
                texel(x0.saturating_add(1), y0),
                texel(x0, y0.saturating_add(1)),
                texel(x0.saturating_add(1), y0.saturating_add(1)),
            ];
            for (k, o) in px.iter_mut().enumerate() {
                let top = p00[k] as f32 * (1.0 - fu) + p01[k] as f32 * fu;
                let bottom = p10[k] as f32 * (1.0 - fu) + p11[k] as f32 * fu;
                let v = top * (1.0 - fv) + bottom * fv;
                *o = (v / 255.0 - 0.5) / 0.25;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contrast_is_the_luminance_deviation_in_grey_levels() {
        let normalised = |grey: f32| (grey / 255.0 - 0.5) / 0.25;
        let flat = [normalised(40.0); 3 * 16];
        assert!(image_contrast(&flat).abs() < 1e-3);
        // Half the pixels at 100, half at 140 (channels averaged): deviation 20 levels.
        let halves: Vec<f32> = (0..16)
            .flat_map(|i| {
                let g = if i % 2 == 0 { 100.0 } else { 140.0 };
                [normalised(g - 30.0), normalised(g), normalised(g + 30.0)]
            })
            .collect();
        let contrast = image_contrast(&halves);
        assert!((contrast - 20.0).abs() < 1e-3, "{contrast}");
        assert_eq!(image_contrast(&[]), 0.0);
    }
}
