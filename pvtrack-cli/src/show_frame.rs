//! `pvtrack show-frame`: one real KITTI frame drawn two ways — the camera image
//! with the LiDAR points projected onto it and the labelled 3D boxes, and a
//! bird's-eye view of the scan with the boxes' footprints.

use std::path::{Path, PathBuf};

use image::Rgb;
use pvtrack_geometry::Box3;

use crate::picture::{depth_colour, draw_projected_box, draw_projected_points, draw_rect, Bev};
use pvtrack_std::kitti::{write_image, Category, KittiError, ObjectDir, Rectification};

/// The frame `show-frame` shows.
pub const SHOWN_FRAME: u32 = 0;

/// The bird's-eye view: 15 m behind to 35 m ahead, 25 m to each side.
pub const FRAME_BEV: Bev = Bev {
    x_range: (-15.0, 35.0),
    y_range: (-25.0, 25.0),
    pixels_per_metre: 16.0,
};

/// Depths coloured from red (near) to blue (far), metres.
const DEPTH_RANGE: (f32, f32) = (4.0, 40.0);

const PEDESTRIAN: Rgb<u8> = Rgb([0, 255, 64]);
const OTHER_OBJECT: Rgb<u8> = Rgb([255, 200, 0]);
const LABEL_RECT: Rgb<u8> = Rgb([255, 255, 255]);
const INSIDE_BOX: Rgb<u8> = Rgb([255, 255, 255]);

/// Arguments of `pvtrack show-frame`.
#[derive(Clone, Debug, clap::Args)]
pub struct ShowFrameArgs {
    /// A KITTI object folder; default `$PVTRACK_DATA/kitti/object/training`.
    #[arg(long)]
    pub kitti: Option<PathBuf>,
    /// Where to write the pictures.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
}

/// What `show-frame` drew and where.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameReport {
    /// The camera image with points and boxes.
    pub camera_png: PathBuf,
    /// The bird's-eye view.
    pub bev_png: PathBuf,
    /// Points in the scan.
    pub points: usize,
    /// Points that landed inside the camera image.
    pub points_in_image: usize,
    /// The labelled boxes (LiDAR frame) with their categories.
    pub boxes: Vec<(Category, Box3)>,
    /// Per box, the points inside it.
    pub points_in_boxes: Vec<usize>,
}

fn box_colour(category: &Category) -> Rgb<u8> {
    if *category == Category::Pedestrian {
        PEDESTRIAN
    } else {
        OTHER_OBJECT
    }
}

/// Draws frame [`SHOWN_FRAME`] of the object folder `kitti` into `out`
/// (`demo_camera.png`, `demo_bev.png`).
pub fn show_frame(kitti: &Path, out: &Path) -> Result<FrameReport, KittiError> {
    let dir = ObjectDir::new(kitti);
    let points = dir.points(SHOWN_FRAME)?;
    let calib = dir.calib(SHOWN_FRAME)?;
    let labels = dir.labels(SHOWN_FRAME)?;
    let mut camera = dir.image(SHOWN_FRAME)?;

    let boxes: Vec<(Category, Box3)> = labels
        .iter()
        .map(|l| {
            (
                l.category.clone(),
                l.to_lidar_box(&calib, Rectification::Ignore),
            )
        })
        .collect();
    let inside = |p: &pvtrack_geometry::Point| boxes.iter().any(|(_, b)| b.contains(p, 1.0, 0.0));
    let points_in_boxes = boxes
        .iter()
        .map(|(_, b)| points.iter().filter(|p| b.contains(p, 1.0, 0.0)).count())
        .collect();

    let points_in_image = draw_projected_points(&mut camera, &points, &calib, 1, |_, depth| {
        depth_colour(depth, DEPTH_RANGE.0, DEPTH_RANGE.1)
    });
    for (label, (category, b)) in labels.iter().zip(&boxes) {
        draw_rect(&mut camera, &label.bbox, 0, LABEL_RECT);
        draw_projected_box(&mut camera, b, &calib, 1, box_colour(category));
    }

    let bev = FRAME_BEV;
    let mut top = bev.canvas(10.0);
    bev.draw_points(&mut top, &points, 0, |p| {
        if inside(p) {
            INSIDE_BOX
        } else {
            depth_colour(p.x.hypot(p.y), DEPTH_RANGE.0, DEPTH_RANGE.1)
        }
    });
    for (category, b) in &boxes {
        bev.draw_box(&mut top, b, 1, box_colour(category));
    }
    bev.draw_ego(&mut top, 1.5, Rgb([255, 255, 255]));

    let camera_png = out.join("frame_camera.png");
    let bev_png = out.join("frame_bev.png");
    write_image(&camera_png, &camera)?;
    write_image(&bev_png, &top)?;
    Ok(FrameReport {
        camera_png,
        bev_png,
        points: points.len(),
        points_in_image,
        boxes,
        points_in_boxes,
    })
}

/// Runs `pvtrack show-frame`, printing what it drew and where.
pub fn run_show_frame(args: &ShowFrameArgs) -> Result<(), Box<dyn std::error::Error>> {
    let kitti = args
        .kitti
        .clone()
        .unwrap_or_else(|| crate::data_dir::data_root().join("kitti/object/training"));
    let report = show_frame(&kitti, &args.out)?;
    println!(
        "frame {SHOWN_FRAME:06} of {}: {} points, {} in the camera image",
        kitti.display(),
        report.points,
        report.points_in_image
    );
    for ((category, b), n) in report.boxes.iter().zip(&report.points_in_boxes) {
        let [x, y, z] = b.center;
        println!(
            "  {category}: centre ({x:.3}, {y:.3}, {z:.3}) m, w {:.2} l {:.2} h {:.2} m, yaw {:.3} rad, {n} points inside",
            b.w, b.l, b.h, b.yaw
        );
    }
    println!("wrote {}", report.camera_png.display());
    println!("wrote {}", report.bev_png.display());
    Ok(())
}
