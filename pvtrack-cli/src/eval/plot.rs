//! The success and precision curves as PNG charts: the pooled curve over a
//! grid with a line every tenth of the axis. No text is drawn (no font is
//! bundled); the file names and the JSON report carry the numbers.

use std::path::{Path, PathBuf};

use image::{Rgb, RgbImage};
use pvtrack_tracker::metrics::THRESHOLDS;

use super::EvalReport;
use crate::picture::draw_line;

const WIDTH: u32 = 480;
const HEIGHT: u32 = 360;
const MARGIN: f32 = 30.0;

/// Draws one curve (`y` over evenly spaced x from 0 to the axis end).
fn chart(y: &[f32]) -> RgbImage {
    let mut img = RgbImage::from_pixel(WIDTH, HEIGHT, Rgb([255, 255, 255]));
    let (w, h) = (WIDTH as f32 - 2.0 * MARGIN, HEIGHT as f32 - 2.0 * MARGIN);
    let to_px = |fx: f32, fy: f32| (MARGIN + fx * w, HEIGHT as f32 - MARGIN - fy * h);
    for k in 0..=10 {
        let f = k as f32 / 10.0;
        let grey = if k == 0 {
            Rgb([0, 0, 0])
        } else {
            Rgb([220, 220, 220])
        };
        draw_line(&mut img, to_px(f, 0.0), to_px(f, 1.0), 0, grey);
        draw_line(&mut img, to_px(0.0, f), to_px(1.0, f), 0, grey);
    }
    for (i, pair) in y.windows(2).enumerate() {
        let x0 = i as f32 / (THRESHOLDS - 1) as f32;
        let x1 = (i + 1) as f32 / (THRESHOLDS - 1) as f32;
        draw_line(
            &mut img,
            to_px(x0, pair[0]),
            to_px(x1, pair[1]),
            1,
            Rgb([200, 30, 30]),
        );
    }
    img
}

/// Writes `success.png` (fraction of frames with IoU ≥ t, t over 0..1) and
/// `precision.png` (fraction with distance ≤ t, t over 0..2 m) into `dir`.
pub fn write_curves(
    dir: &Path,
    report: &EvalReport,
) -> Result<Vec<PathBuf>, Box<dyn std::error::Error>> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut written = Vec::new();
    for (name, curve) in [
        ("success.png", &report.success_curve),
        ("precision.png", &report.precision_curve),
    ] {
        let path = dir.join(name);
        chart(curve)
            .save(&path)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        written.push(path);
    }
    Ok(written)
}
