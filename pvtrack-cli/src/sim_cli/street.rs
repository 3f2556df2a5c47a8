//! `pvtrack sim street`: procedural street scenes ([`pvtrack_sim::street`]),
//! many per folder, written in the KITTI tracking layout with each scene's
//! parameters in `scenario/SSSS.txt` and, when asked for, `odometry/SSSS.txt`.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

use pvtrack_sim::street::StreetLabel;
use pvtrack_sim::{CameraKind, LidarKind, ObjectClass, OdometryMode, StreetOptions, StreetSim};
use rayon::prelude::*;

use super::robot::{odometry_line, write_text};
use super::{
    compose_preview, finish_partial, progress_bar, refuse_occupied, start_partial, SimCliError,
    SimReport,
};
use pvtrack_std::kitti::{
    write_calib, write_image, write_label_02, write_velodyne, Category, Label, Rectification,
    SceneList, TrackLabel, TrackingDir,
};

/// Arguments of `pvtrack sim street`. Every scene parameter left out is drawn
/// per scene from (seed, scene) and written into `scenario/SSSS.txt`.
#[derive(Clone, Debug, clap::Args)]
pub struct SimStreetArgs {
    /// Scenes to generate, e.g. `0-49` (each its own draw of every parameter).
    #[arg(long, default_value = "0")]
    pub scenes: SceneList,
    /// Seed of everything random.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The output folder (must not exist yet, or be empty).
    #[arg(long)]
    pub out: PathBuf,
    /// LiDAR frames (10 Hz) per scene.
    #[arg(long, default_value_t = 100)]
    pub frames: usize,
    /// LiDAR: hdl64e, pandar64, vlp16, rs16 or qt64 (default: drawn per scene).
    #[arg(long)]
    pub lidar: Option<LidarKind>,
    /// LiDAR height above the road, metres, 0.2–3 (default: drawn, 0.4–2.0).
    #[arg(long, allow_negative_numbers = true)]
    pub mount_m: Option<f32>,
    /// Camera: kitti, pandaset or robot (default: drawn per scene).
    #[arg(long)]
    pub camera: Option<CameraKind>,
    /// People per scene (default: drawn, 5–40).
    #[arg(long)]
    pub people: Option<usize>,
    /// The ego platform's speed, held all along, m/s (0: standing; default: a drawn drive, 0–15).
    #[arg(long, allow_negative_numbers = true)]
    pub ego_speed: Option<f32>,
    /// Odometry written: none, exact or noisy (default: none for a car, as KITTI; noisy for a robot).
    #[arg(long)]
    pub odometry: Option<OdometryMode>,
    /// Also write `preview/SSSS.png` per scene.
    #[arg(long)]
    pub preview: bool,
}

impl SimStreetArgs {
    /// The simulator's options.
    pub fn options(&self) -> StreetOptions {
        StreetOptions {
            frames: self.frames,
            lidar: self.lidar,
            mount_m: self.mount_m,
            camera: self.camera,
            people: self.people,
            ego_speed: self.ego_speed,
            odometry: self.odometry,
        }
    }
}

/// What `odometry/SSSS.txt` holds, written as its header.
const ODOMETRY_HEADER: &str = "\
# Street-scene odometry and IMU, one line per LiDAR frame (10 Hz) of the KITTI folder beside it
#   (`pvtrack sim street --odometry exact|noisy`; scenario/SSSS.txt gives a noisy log's errors).
# frame: LiDAR frame index; time_s: seconds since the start; dropped: always 0; vx_mps, vy_mps:
#   body-frame velocity (forward, left); yaw_rate_rps: rad/s about +z; roll_rad (about +x),
#   pitch_rad (about +y, positive = nose down): IMU attitude of the LiDAR; x_m y_m z_m yaw_rad:
#   the true world pose of the LiDAR (z: height above the road), also in a noisy log.
# Scans (velodyne/) are in the tilted sensor frame: R = Rz(yaw)·Ry(pitch)·Rx(roll) maps them
#   into the level frame; labels (label_02/) are yaw-only boxes in the same sensor frame.
# frame time_s dropped vx_mps vy_mps yaw_rate_rps roll_rad pitch_rad x_m y_m z_m yaw_rad
";

/// KITTI's category for a simulated class.
fn category(class: ObjectClass) -> Category {
    match class {
        ObjectClass::Pedestrian => Category::Pedestrian,
        ObjectClass::Car => Category::Car,
        ObjectClass::Van => Category::Van,
        ObjectClass::Cyclist => Category::Cyclist,
        ObjectClass::Truck => Category::Truck,
        ObjectClass::PersonSitting => Category::Person,
        ObjectClass::Tram => Category::Tram,
        ObjectClass::Misc => Category::Misc,
    }
}

/// One label row; `None` for a box the camera model cannot take (not in front of it).
fn label_row(sim: &StreetSim, frame: usize, l: &StreetLabel) -> Option<TrackLabel> {
    let o = &l.object;
    let mut label = Label::from_lidar_box(
        category(o.class),
        &o.bbox,
        sim.calib(),
        Rectification::Ignore,
    )
    .ok()?;
    label.occluded = i32::from(l.occluded);
    label.truncated = f32::from(l.truncated);
    label.bbox = l.rect;
    Some(TrackLabel {
        frame: frame as u32,
        track_id: o.track_id,
        label,
    })
}

/// Generates the scenes `args` names into `args.out` (built in `<out>.partial`).
pub fn sim_street(args: &SimStreetArgs, progress: bool) -> Result<SimReport, SimCliError> {
    let options = args.options();
    options.validate().map_err(SimCliError::Street)?;
    refuse_occupied(&args.out)?;
    let partial = start_partial(&args.out)?;
    let out = TrackingDir::new(&partial);
    let bar = progress_bar(progress, args.scenes.0.len() * args.frames);
    let points = AtomicUsize::new(0);
    let mut report = SimReport::default();
    for &scene in &args.scenes.0 {
        bar.set_message(format!("scene {scene:04}"));
        let sim = StreetSim::new(&options, args.seed, scene)
            .map_err(|source| SimCliError::Sim { scene, source })?;
        write_calib(&out.calib_path(scene), sim.calib())?;
        (0..sim.frame_count())
            .into_par_iter()
            .try_for_each(|k| -> Result<(), SimCliError> {
                let frame = sim.render(k);
                write_velodyne(&out.velodyne_path(scene, k as u32), &frame.scan.points)?;
                write_image(&out.image_path(scene, k as u32), &frame.image)?;
                points.fetch_add(frame.scan.points.len(), Ordering::Relaxed);
                bar.inc(1);
                Ok(())
            })?;
        let sim_ref = &sim;
        let rows: Vec<TrackLabel> = (0..sim.frame_count())
            .flat_map(|k| {
                sim_ref
                    .labels(k)
                    .iter()
                    .filter_map(move |l| label_row(sim_ref, k, l))
            })
            .collect();
        write_label_02(&out.label_path(scene), &rows)?;
        if sim.params().odometry != OdometryMode::None {
            let mut text = String::from(ODOMETRY_HEADER);
            for k in 0..sim.frame_count() {
                if let Some(o) = sim.odometry(k) {
                    text.push_str(&odometry_line(k, false, &o));
                }
            }
            write_text(&out.odometry_path(scene), &text)?;
        }
        let mut about = sim.describe();
        let _ = writeln!(about, "label_rows = {}", rows.len());
        let scenario = partial.join("scenario").join(format!("{scene:04}.txt"));
        write_text(&scenario, &about)?;
        if args.preview {
            let name = format!("{scene:04}.png");
            write_image(&partial.join("preview").join(&name), &preview(&sim))?;
            report.previews.push(args.out.join("preview").join(name));
        }
        report.frames += sim.frame_count();
    }
    bar.finish_and_clear();
    finish_partial(&partial, &args.out)?;
    report.points = points.into_inner();
    Ok(report)
}

/// The preview of a scene: the frame with the nearest labelled pedestrian
/// (the middle frame if none), that pedestrian as the target.
fn preview(sim: &StreetSim) -> image::RgbImage {
    let nearest = (0..sim.frame_count())
        .flat_map(|k| sim.labels(k).iter().map(move |l| (k, l)))
        .filter(|(_, l)| l.object.class == ObjectClass::Pedestrian && l.occluded < 2)
        .min_by(|a, b| {
            let d = |l: &StreetLabel| l.object.bbox.center_vec().xy().norm();
            d(a.1).total_cmp(&d(b.1))
        });
    let k = nearest.map_or(sim.frame_count() / 2, |(k, _)| k);
    let frame = sim.render(k);
    let objects: Vec<_> = sim.labels(k).iter().map(|l| l.object).collect();
    let target = nearest.map(|(_, l)| l.object);
    compose_preview(
        &frame.image,
        sim.calib(),
        &frame.scan,
        &objects,
        target,
        (2.0, 40.0),
    )
}
