//! Per-frame overlays of a run (`pvtrack eval --render DIR`, and the demo): the camera image
//! with the true box (green) and the tracker's box (red, orange while compensating, grey when
//! lost), and beside it a close bird's-eye view of the scan around the target.

use std::path::{Path, PathBuf};

use image::{imageops, Rgb, RgbImage};
use pvtrack_geometry::{Box3, Calib};
use pvtrack_tracker::{TrackOutput, TrackState};

use super::TrackletRun;
use crate::picture::{depth_colour, draw_projected_box, draw_projected_points, Bev};
use pvtrack_std::kitti::{write_image, KittiError, TrackingDir};

const TRUTH: Rgb<u8> = Rgb([0, 230, 64]);
const INSIDE: Rgb<u8> = Rgb([255, 255, 255]);
/// Side of the close bird's-eye view (m) and its scale.
const CLOSE_SIDE: f32 = 12.0;
const CLOSE_SCALE: f32 = 30.0;

/// The colour of the tracker's box in `state`.
fn state_colour(state: TrackState) -> Rgb<u8> {
    match state {
        TrackState::Tracking => Rgb([255, 40, 40]),
        TrackState::Compensating => Rgb([255, 160, 0]),
        TrackState::Lost => Rgb([140, 140, 140]),
    }
}

/// One frame's overlay: camera (if the folder has one) left, bird's-eye view right; `calib`
/// is the scene's.
pub fn render_frame(
    dir: &TrackingDir,
    scene: u32,
    frame: u32,
    calib: &Calib,
    truth: &Box3,
    output: &TrackOutput,
) -> Result<RgbImage, KittiError> {
    let points = dir.points(scene, frame)?;
    let colour = state_colour(output.state);
    let half = 0.5 * CLOSE_SIDE;
    let [cx, cy, _] = truth.center;
    let bev = Bev {
        x_range: (cx - half, cx + half),
        y_range: (cy - half, cy + half),
        pixels_per_metre: CLOSE_SCALE,
    };
    let mut top = bev.canvas(1.0);
    bev.draw_points(&mut top, &points, 1, |p| {
        if truth.contains(p, 1.0, 0.0) {
            INSIDE
        } else {
            depth_colour(p.z, -1.5, 1.5)
        }
    });
    bev.draw_box(&mut top, truth, 1, TRUTH);
    bev.draw_box(&mut top, &output.bbox, 1, colour);

    let camera = if dir.image_path(scene, frame).exists() {
        let mut image = dir.image(scene, frame)?;
        draw_projected_points(&mut image, &points, calib, 0, |_, depth| {
            depth_colour(depth, 1.0, 20.0)
        });
        draw_projected_box(&mut image, truth, calib, 1, TRUTH);
        draw_projected_box(&mut image, &output.bbox, calib, 1, colour);
        Some(image)
    } else {
        None
    };
    let Some(camera) = camera else {
        return Ok(top);
    };
    let height = camera.height().max(top.height());
    let mut canvas = RgbImage::from_pixel(camera.width() + top.width(), height, Rgb([0, 0, 0]));
    imageops::replace(&mut canvas, &camera, 0, 0);
    imageops::replace(&mut canvas, &top, i64::from(camera.width()), 0);
    Ok(canvas)
}

/// Writes every frame of every run as `DIR/SSSS_TTTT_FFFFFF.png`; answers the files.
pub fn render_runs(
    out: &Path,
    dir: &TrackingDir,
    runs: &[TrackletRun],
) -> Result<Vec<PathBuf>, Box<dyn std::error::Error>> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut written = Vec::new();
    for run in runs {
        let t = &run.tracklet;
        let calib = dir.calib(t.scene)?;
        for ((label, truth), output) in t.frames.iter().zip(&run.truth).zip(&run.outputs) {
            let image = render_frame(dir, t.scene, label.frame, &calib, truth, output)?;
            let path = out.join(format!(
                "{:04}_{:04}_{:06}.png",
                t.scene, t.track_id, label.frame
            ));
            write_image(&path, &image)?;
            written.push(path);
        }
    }
    Ok(written)
}
