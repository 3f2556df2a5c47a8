//! `pvtrack sim kitti`: re-senses real KITTI tracking labels with the
//! simulator and writes a KITTI tracking folder (`velodyne/`, `image_02/`,
//! `calib/`, `label_02/`), optionally with one preview picture per scene;
//! `pvtrack sim robot` and `pvtrack sim street` ([`sim_robot`], [`sim_street`]) write
//! generated scenes in the same layout.
//!
//! Output is built in `<out>.partial` and renamed to `<out>` only when every
//! scene is complete, so a folder named `<out>` is never half-written.

use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::atomic::{AtomicUsize, Ordering};

use image::{Rgb, RgbImage};
use indicatif::{ProgressBar, ProgressStyle};
use pvtrack_geometry::{Box3, Calib};
use pvtrack_sim::{KittiResim, LabelledObject, ObjectClass, Owner, Scan, SceneInput, SimError};
use rayon::prelude::*;

use crate::picture::{depth_colour, draw_dot, draw_projected_box, Bev};
use pvtrack_std::kitti::{
    read_calib, read_label_02, write_calib, write_image, write_velodyne, Category, KittiError,
    Rectification, SceneList, TrackLabel, TrackingDir,
};

mod robot;
mod street;

pub use robot::{sim_robot, RobotOdometry, SimRobotArgs};
pub use street::{sim_street, SimStreetArgs};

/// Arguments of `pvtrack sim`.
#[derive(Clone, Debug, clap::Args)]
pub struct SimArgs {
    /// What to simulate.
    #[command(subcommand)]
    pub target: SimTarget,
}

/// The simulations `pvtrack sim` runs.
#[derive(Clone, Debug, clap::Subcommand)]
pub enum SimTarget {
    /// Re-sense real KITTI tracking labels: LiDAR scans and camera images where the labels say.
    Kitti(SimKittiArgs),
    /// A quadruped robot following a walking person, in a named scenario.
    Robot(SimRobotArgs),
    /// Procedural street scenes: crowds, groups, crossers, traffic, from a car or a robot.
    Street(SimStreetArgs),
}

/// An inclusive frame range written `A-B` (or a single frame `A`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameRange {
    /// First frame.
    pub first: u32,
    /// Last frame (inclusive).
    pub last: u32,
}

impl FromStr for FrameRange {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let number = |t: &str| {
            t.trim()
                .parse::<u32>()
                .map_err(|_| format!("frame range {s:?}: {t:?} is not a frame number"))
        };
        let (first, last) = match s.split_once('-') {
            Some((a, b)) => (number(a)?, number(b)?),
            None => (number(s)?, number(s)?),
        };
        if first > last {
            return Err(format!("frame range {s:?} runs backwards"));
        }
        Ok(Self { first, last })
    }
}

/// Arguments of `pvtrack sim kitti`.
#[derive(Clone, Debug, clap::Args)]
pub struct SimKittiArgs {
    /// A KITTI tracking folder with `label_02/` and `calib/`, e.g. `…/kitti/tracking/training`.
    #[arg(long)]
    pub labels: PathBuf,
    /// Scenes, e.g. `0-18` or `17,18`.
    #[arg(long)]
    pub scenes: SceneList,
    /// Frames of each scene, e.g. `0-99` (labels are copied for this range only).
    #[arg(long)]
    pub frames: Option<FrameRange>,
    /// The output folder (must not exist yet, or be empty).
    #[arg(long)]
    pub out: PathBuf,
    /// Also write `preview/SSSS.png` per scene: one frame's image with points and boxes, and bird's-eye views.
    #[arg(long)]
    pub preview: bool,
    /// Seed of everything random (world, looks, noise).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// Everything `pvtrack sim` can fail on, naming what was wrong.
#[derive(Debug)]
#[non_exhaustive]
pub enum SimCliError {
    /// Reading the input or writing the output failed (names the file and line).
    Kitti(KittiError),
    /// The simulator refused a scene.
    Sim {
        /// The scene.
        scene: u32,
        /// Why.
        source: SimError,
    },
    /// The output folder exists and is not empty.
    OutputNotEmpty(PathBuf),
    /// A folder could not be created, renamed or removed.
    Io {
        /// The folder.
        path: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// The robot scene cannot be made (unknown scenario, bad frame count).
    Robot(SimError),
    /// The street scenes cannot be made (an option out of range, named).
    Street(SimError),
    /// The frame range selects no labelled frame of a scene.
    NoFrames {
        /// The scene.
        scene: u32,
        /// The scene's frame count.
        frames: usize,
    },
}

impl fmt::Display for SimCliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Kitti(e) => write!(f, "{e}"),
            Self::Sim { scene, source } => write!(f, "scene {scene:04}: {source}"),
            Self::Robot(e) | Self::Street(e) => write!(f, "{e}"),
            Self::OutputNotEmpty(p) => {
                write!(f, "output folder {} exists and is not empty", p.display())
            }
            Self::Io { path, source } => write!(f, "{}: {source}", path.display()),
            Self::NoFrames { scene, frames } => {
                write!(
                    f,
                    "scene {scene:04} has {frames} frames: the frame range selects none"
                )
            }
        }
    }
}

impl std::error::Error for SimCliError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Kitti(e) => Some(e),
            Self::Sim { source, .. } => Some(source),
            Self::Robot(e) | Self::Street(e) => Some(e),
            Self::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}

impl From<KittiError> for SimCliError {
    fn from(e: KittiError) -> Self {
        Self::Kitti(e)
    }
}

/// What a run wrote.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SimReport {
    /// Frames simulated, over all scenes.
    pub frames: usize,
    /// Points written, over all frames.
    pub points: usize,
    /// Preview pictures written.
    pub previews: Vec<PathBuf>,
}

/// Runs `pvtrack sim …`.
pub fn run_sim(args: &SimArgs) -> Result<(), Box<dyn std::error::Error>> {
    match &args.target {
        SimTarget::Kitti(a) => {
            let started = std::time::Instant::now();
            let report = sim_kitti(a, true)?;
            print_rate(&report, &a.out, started);
        }
        SimTarget::Street(a) => {
            let started = std::time::Instant::now();
            let report = sim_street(a, true)?;
            print_rate(&report, &a.out, started);
        }
        SimTarget::Robot(a) => {
            let report = sim_robot(a, true)?;
            println!(
                "{} LiDAR frames ({} points) into {}",
                report.frames,
                report.points,
                a.out.display()
            );
            for p in &report.previews {
                println!("preview: {}", p.display());
            }
        }
    }
    Ok(())
}

/// Prints what a run wrote and how fast, and its previews.
fn print_rate(report: &SimReport, out: &Path, started: std::time::Instant) {
    let secs = started.elapsed().as_secs_f64();
    println!(
        "{} frames, {} points into {} in {secs:.1} s ({:.2} frames/s)",
        report.frames,
        report.points,
        out.display(),
        report.frames as f64 / secs.max(1e-9)
    );
    for p in &report.previews {
        println!("preview: {}", p.display());
    }
}

/// The simulator's class for a KITTI category (`None`: nothing solid to draw).
fn object_class(c: &Category) -> ObjectClass {
    match c {
        Category::Car => ObjectClass::Car,
        Category::Van => ObjectClass::Van,
        Category::Truck => ObjectClass::Truck,
        Category::Pedestrian => ObjectClass::Pedestrian,
        Category::PersonSitting | Category::Person => ObjectClass::PersonSitting,
        Category::Cyclist => ObjectClass::Cyclist,
        Category::Tram => ObjectClass::Tram,
        _ => ObjectClass::Misc,
    }
}

/// The simulator's input for one scene's labels (frames 0 … last labelled frame);
/// refuses a frame number past [`pvtrack_sim::resim::MAX_FRAMES`].
pub fn scene_input(calib: Calib, labels: &[TrackLabel]) -> Result<SceneInput, SimError> {
    let count = labels
        .iter()
        .map(|t| t.frame as usize + 1)
        .max()
        .unwrap_or(0);
    if count > pvtrack_sim::resim::MAX_FRAMES {
        return Err(SimError::BadParameter {
            name: "frame",
            reason: format!(
                "frame {} is past the {}-frame limit",
                count - 1,
                pvtrack_sim::resim::MAX_FRAMES
            ),
        });
    }
    let mut frames = vec![Vec::new(); count];
    for t in labels {
        frames[t.frame as usize].push(LabelledObject {
            track_id: t.track_id,
            class: object_class(&t.label.category),
            bbox: t.label.to_lidar_box(&calib, Rectification::Ignore),
        });
    }
    Ok(SceneInput { calib, frames })
}

/// `<out>.partial`, next to `out`.
fn partial_path(out: &Path) -> PathBuf {
    let mut name = out
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_else(|| "sim".into());
    name.push(".partial");
    out.with_file_name(name)
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> SimCliError + '_ {
    move |source| SimCliError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Simulates the scenes `args` names into `args.out` (see the module docs).
pub fn sim_kitti(args: &SimKittiArgs, progress: bool) -> Result<SimReport, SimCliError> {
    refuse_occupied(&args.out)?;
    // Read and check every scene before simulating anything.
    let input = TrackingDir::new(&args.labels);
    let mut scenes = Vec::new();
    for &scene in &args.scenes.0 {
        let calib = read_calib(&input.calib_path(scene))?;
        let label_path = input.label_path(scene);
        let labels = read_label_02(&label_path)?;
        let raw =
            std::fs::read_to_string(&label_path).map_err(|e| KittiError::io(&label_path, e))?;
        let sim_input =
            scene_input(calib, &labels).map_err(|source| SimCliError::Sim { scene, source })?;
        let count = sim_input.frames.len();
        let range = args.frames.unwrap_or(FrameRange {
            first: 0,
            last: u32::MAX,
        });
        let frames: Vec<usize> = (0..count)
            .filter(|&k| (range.first..=range.last).contains(&(k as u32)))
            .collect();
        if frames.is_empty() {
            return Err(SimCliError::NoFrames {
                scene,
                frames: count,
            });
        }
        let sim = KittiResim::new(
            sim_input,
            pvtrack_sim::rng::hash(&[args.seed, scene as u64]),
        )
        .map_err(|source| SimCliError::Sim { scene, source })?;
        scenes.push((scene, calib, raw, frames, sim));
    }

    let partial = start_partial(&args.out)?;
    let out = TrackingDir::new(&partial);
    let total: usize = scenes.iter().map(|s| s.3.len()).sum();
    let bar = progress_bar(progress, total);
    let points = AtomicUsize::new(0);
    let mut report = SimReport::default();
    for (scene, calib, raw, frames, sim) in &scenes {
        bar.set_message(format!("scene {scene:04}"));
        write_calib(&out.calib_path(*scene), calib)?;
        write_label_range(&out.label_path(*scene), raw, frames)?;
        frames
            .par_iter()
            .try_for_each(|&k| -> Result<(), SimCliError> {
                let frame = sim.render(k);
                write_velodyne(&out.velodyne_path(*scene, k as u32), &frame.scan.points)?;
                write_image(&out.image_path(*scene, k as u32), &frame.image)?;
                points.fetch_add(frame.scan.points.len(), Ordering::Relaxed);
                bar.inc(1);
                Ok(())
            })?;
        if args.preview {
            let path = partial.join("preview").join(format!("{scene:04}.png"));
            write_image(&path, &preview(sim, calib, frames))?;
            report
                .previews
                .push(args.out.join("preview").join(format!("{scene:04}.png")));
        }
    }
    bar.finish_and_clear();
    finish_partial(&partial, &args.out)?;
    report.frames = total;
    report.points = points.into_inner();
    Ok(report)
}

fn refuse_occupied(out: &Path) -> Result<(), SimCliError> {
    if let Ok(mut entries) = std::fs::read_dir(out) {
        if entries.next().is_some() {
            return Err(SimCliError::OutputNotEmpty(out.to_path_buf()));
        }
    }
    Ok(())
}

/// A fresh `<out>.partial` to write into.
fn start_partial(out: &Path) -> Result<PathBuf, SimCliError> {
    let partial = partial_path(out);
    if partial.exists() {
        std::fs::remove_dir_all(&partial).map_err(io_error(&partial))?;
    }
    std::fs::create_dir_all(&partial).map_err(io_error(&partial))?;
    Ok(partial)
}

/// Renames the finished `<out>.partial` to `out` (empty or absent, checked before).
fn finish_partial(partial: &Path, out: &Path) -> Result<(), SimCliError> {
    if out.exists() {
        std::fs::remove_dir(out).map_err(io_error(out))?;
    }
    std::fs::rename(partial, out).map_err(io_error(out))
}

fn progress_bar(shown: bool, total: usize) -> ProgressBar {
    if !shown {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(total as u64);
    if let Ok(style) =
        ProgressStyle::with_template("{bar:40} {pos}/{len} frames  {per_sec}  eta {eta}  {msg}")
    {
        bar.set_style(style);
    }
    bar
}

/// Copies the lines of a `label_02` file whose frame is in `frames`, unchanged.
fn write_label_range(path: &Path, raw: &str, frames: &[usize]) -> Result<(), SimCliError> {
    let (first, last) = (frames[0], frames[frames.len() - 1]);
    let kept: String = raw
        .lines()
        .filter(|line| {
            let frame = line
                .split_whitespace()
                .next()
                .and_then(|f| f.parse::<usize>().ok());
            frame.is_some_and(|f| (first..=last).contains(&f))
        })
        .flat_map(|line| [line, "\n"])
        .collect();
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(io_error(dir))?;
    }
    std::fs::write(path, kept).map_err(|e| SimCliError::Kitti(KittiError::io(path, e)))
}

const TARGET: Rgb<u8> = Rgb([0, 255, 64]);
const OTHER: Rgb<u8> = Rgb([255, 200, 0]);

/// The frame a preview shows and its target: the nearest pedestrian well in
/// the camera's view over the range, else the nearest such object of any class.
fn preview_frame(sim: &KittiResim, frames: &[usize]) -> (usize, Option<LabelledObject>) {
    let mut best = (frames[frames.len() / 2], None, f32::MAX);
    for &k in frames {
        for o in sim.objects(k) {
            let c = o.bbox.center;
            // Ahead and inside the image, not so close that it is cut off.
            let ahead = c[0] > 5.0 && c[1].abs() < 0.6 * c[0];
            let penalty = if o.class == ObjectClass::Pedestrian {
                0.0
            } else {
                1000.0
            };
            let score = (c[0] * c[0] + c[1] * c[1]).sqrt() + penalty;
            if ahead && score < best.2 {
                best = (k, Some(*o), score);
            }
        }
    }
    (best.0, best.1)
}

/// One picture of one frame: camera image with points and boxes on top;
/// below, a bird's-eye view of the scan, a close bird's-eye view of the
/// target and a close-up of its pixels.
fn preview(sim: &KittiResim, calib: &Calib, frames: &[usize]) -> RgbImage {
    let (k, target) = preview_frame(sim, frames);
    let frame = sim.render(k);
    compose_preview(
        &frame.image,
        calib,
        &frame.scan,
        sim.objects(k),
        target,
        (4.0, 40.0),
    )
}

/// The preview picture of one frame (see [`preview`]); `depths` colour the
/// projected points from red (near) to blue (far).
fn compose_preview(
    image: &RgbImage,
    calib: &Calib,
    scan: &Scan,
    objects: &[LabelledObject],
    target: Option<LabelledObject>,
    depths: (f32, f32),
) -> RgbImage {
    let frame = scan;
    let mut camera = image.clone();
    let is_target =
        |o: &Owner| matches!((o, target), (Owner::Track(id), Some(t)) if *id == t.track_id);
    for (p, o) in frame.points.iter().zip(&frame.owners) {
        if let pvtrack_geometry::Projection::InFront { u, v, depth } = calib.project(p.position()) {
            let colour = if is_target(o) {
                Rgb([255, 255, 255])
            } else {
                depth_colour(depth, depths.0, depths.1)
            };
            draw_dot(&mut camera, u, v, 0, colour);
        }
    }
    for o in objects {
        let colour = if Some(o.track_id) == target.map(|t| t.track_id) {
            TARGET
        } else {
            OTHER
        };
        draw_projected_box(&mut camera, &o.bbox, calib, 1, colour);
    }
    let bev = Bev {
        x_range: (-10.0, 40.0),
        y_range: (-25.0, 25.0),
        pixels_per_metre: 8.0,
    };
    let mut overview = bev.canvas(10.0);
    bev.draw_points(&mut overview, &frame.points, 0, |p| {
        depth_colour(p.z, -1.8, 1.5)
    });
    for o in objects {
        let colour = if Some(o.track_id) == target.map(|t| t.track_id) {
            TARGET
        } else {
            OTHER
        };
        bev.draw_box(&mut overview, &o.bbox, 1, colour);
    }
    bev.draw_ego(&mut overview, 2.0, Rgb([255, 255, 255]));
    let mut panels = vec![overview];
    if let Some(t) = target {
        panels.push(close_bev(&t.bbox, &frame.points, &frame.owners, t.track_id));
        panels.push(close_up(image, calib, &t.bbox));
    }
    let below_h = panels.iter().map(|p| p.height()).max().unwrap_or(0);
    let below_w: u32 = panels.iter().map(|p| p.width()).sum();
    let width = camera.width().max(below_w);
    let mut out = RgbImage::from_pixel(width, camera.height() + below_h, Rgb([0, 0, 0]));
    image::imageops::replace(&mut out, &camera, 0, 0);
    let mut x = 0;
    for p in &panels {
        image::imageops::replace(&mut out, p, x, camera.height() as i64);
        x += p.width() as i64;
    }
    out
}

/// A 4 m × 4 m bird's-eye view centred on the target, target points white.
fn close_bev(b: &Box3, points: &[pvtrack_geometry::Point], owners: &[Owner], id: i32) -> RgbImage {
    let (cx, cy) = (b.center[0], b.center[1]);
    let bev = Bev {
        x_range: (cx - 2.0, cx + 2.0),
        y_range: (cy - 2.0, cy + 2.0),
        pixels_per_metre: 100.0,
    };
    let mut img = bev.canvas(1.0);
    for (p, o) in points.iter().zip(owners) {
        if (p.x - cx).abs() < 2.0 && (p.y - cy).abs() < 2.0 {
            let colour = if *o == Owner::Track(id) {
                Rgb([255, 255, 255])
            } else {
                depth_colour(p.z, -1.8, 1.5)
            };
            let (u, v) = bev.to_pixel(p.x, p.y);
            draw_dot(&mut img, u, v, 1, colour);
        }
    }
    bev.draw_box(&mut img, b, 1, TARGET);
    img
}

/// The target's pixels, enlarged to 400 px high.
fn close_up(image: &RgbImage, calib: &Calib, b: &Box3) -> RgbImage {
    let Ok(r) = calib.project_box(&b.enlarged(1.3, 0.0)) else {
        return RgbImage::new(1, 1);
    };
    let (w, h) = (image.width() as f32, image.height() as f32);
    let (l, t) = (r.left.clamp(0.0, w - 1.0), r.top.clamp(0.0, h - 1.0));
    let (rr, bb) = (r.right.clamp(l + 1.0, w), r.bottom.clamp(t + 1.0, h));
    let crop =
        image::imageops::crop_imm(image, l as u32, t as u32, (rr - l) as u32, (bb - t) as u32)
            .to_image();
    let scale = 400.0 / crop.height().max(1) as f32;
    let (nw, nh) = (((crop.width() as f32 * scale) as u32).clamp(1, 800), 400);
    image::imageops::resize(&crop, nw, nh, image::imageops::FilterType::Nearest)
}
