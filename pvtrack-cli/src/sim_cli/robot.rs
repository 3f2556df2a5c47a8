//! `pvtrack sim robot`: a quadruped following a walking person, written in the KITTI tracking
//! layout plus the robot's camera stream, odometry and scenario.

use std::path::{Path, PathBuf};

use pvtrack_sim::robot::{Odometry, CAMERA_PERIOD, LIDAR_PERIOD, TARGET_ID};
use pvtrack_sim::{OdometryNoise, RobotLidar, RobotSim, Scenario};
use rayon::prelude::*;

use super::{
    compose_preview, finish_partial, io_error, progress_bar, refuse_occupied, start_partial,
    SimCliError, SimReport,
};
use pvtrack_std::kitti::{
    write_calib, write_image, write_label_02, write_velodyne, Category, KittiError, Label,
    Rectification, TrackLabel, TrackingDir,
};

/// Arguments of `pvtrack sim robot`.
#[derive(Clone, Debug, clap::Args)]
pub struct SimRobotArgs {
    /// One of: open-field, slope, grove, corridor, crowd-crossing, night, stairs.
    #[arg(long)]
    pub scenario: String,
    /// Seed of everything random.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The output folder (must not exist yet, or be empty).
    #[arg(long)]
    pub out: PathBuf,
    /// LiDAR pattern: vlp16 (16 beams) or qt64 (64 beams).
    #[arg(long, default_value = "vlp16")]
    pub lidar: RobotLidar,
    /// LiDAR frames (10 Hz) to simulate.
    #[arg(long, default_value_t = 100)]
    pub frames: usize,
    /// Also write `preview/0000.png`.
    #[arg(long)]
    pub preview: bool,
    /// The trot shake's roll amplitude instead of the scenario's, degrees (0–30; pitch swings
    /// 0.6 of it): a harsher platform, the scene otherwise the same seed for seed.
    #[arg(long)]
    pub shake_deg: Option<f32>,
    /// The trot shake's frequency instead of the scenario's, Hz (above 0, at most 10).
    #[arg(long)]
    pub shake_hz: Option<f32>,
    /// Odometry written: exact, or noisy (the speed-scale, gyro-bias, tilt and latency errors
    /// of a real robot's, drawn from the seed and written into scenario.txt).
    #[arg(long, value_enum, default_value = "exact")]
    pub odometry: RobotOdometry,
}

/// The odometry `pvtrack sim robot` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum RobotOdometry {
    /// The true motion and attitude.
    Exact,
    /// With a real robot's errors ([`pvtrack_sim::odometry`]).
    Noisy,
}

/// The robot scene's only sequence number in the KITTI layout.
const ROBOT_SCENE: u32 = 0;

/// What `odometry/0000.txt` holds, written as its header.
const ODOMETRY_HEADER: &str = "\
# Robot odometry and IMU, one line per LiDAR frame (10 Hz) of the KITTI folder beside it.
# frame: LiDAR frame index; time_s: seconds since the start; dropped: 1 if the LiDAR lost
#   this frame (no velodyne file, no labels); vx_mps, vy_mps: body-frame velocity (forward,
#   left); yaw_rate_rps: rad/s about +z; roll_rad (about +x), pitch_rad (about +y, positive =
#   nose down): IMU attitude of the LiDAR, rigidly mounted on the body; x_m y_m z_m yaw_rad:
#   world pose of the LiDAR (the world is fixed and gravity-aligned).
# Scans (velodyne/) are in the tilted sensor frame: R = Rz(yaw)·Ry(pitch)·Rx(roll) maps them
#   into the world; labels (label_02/) are yaw-only boxes in the same sensor frame.
# frame time_s dropped vx_mps vy_mps yaw_rate_rps roll_rad pitch_rad x_m y_m z_m yaw_rad
";

/// One line of an odometry log (the columns [`ODOMETRY_HEADER`] names).
pub(super) fn odometry_line(k: usize, dropped: bool, o: &Odometry) -> String {
    let [x, y, z, yaw] = o.pose;
    format!(
        "{k} {:.4} {} {:.4} {:.4} {:.4} {:.5} {:.5} {x:.4} {y:.4} {z:.4} {yaw:.5}\n",
        o.time, dropped as u8, o.vx, o.vy, o.yaw_rate, o.roll, o.pitch
    )
}

/// Simulates a robot scene into `args.out`: the KITTI tracking layout for
/// scene 0000 (`velodyne/`, `image_02/` = the camera frame nearest each scan,
/// `calib/`, `label_02/`), plus `camera_30hz/0000/` (every camera frame and
/// `timestamps.txt`), `odometry/0000.txt` and `scenario.txt`.
pub fn sim_robot(args: &SimRobotArgs, progress: bool) -> Result<SimReport, SimCliError> {
    let scenario = Scenario::named(&args.scenario)
        .and_then(|s| s.with_shake(args.shake_deg, args.shake_hz))
        .map_err(SimCliError::Robot)?;
    let noise = (args.odometry == RobotOdometry::Noisy).then(|| OdometryNoise::draw(args.seed));
    let sim = RobotSim::new(scenario, args.lidar, args.frames, args.seed)
        .map_err(SimCliError::Robot)?
        .with_odometry_noise(noise);
    refuse_occupied(&args.out)?;
    let partial = start_partial(&args.out)?;
    let out = TrackingDir::new(&partial);
    let calib = sim.calib();
    write_calib(&out.calib_path(ROBOT_SCENE), &calib)?;
    let cameras = sim.camera_frame_count();
    let bar = progress_bar(progress, args.frames + cameras);
    let cam_dir = partial
        .join("camera_30hz")
        .join(format!("{ROBOT_SCENE:04}"));
    (0..cameras)
        .into_par_iter()
        .try_for_each(|j| -> Result<(), SimCliError> {
            write_image(&cam_dir.join(format!("{j:06}.png")), &sim.camera_image(j))?;
            bar.inc(1);
            Ok(())
        })?;
    let stamps: String = (0..cameras)
        .map(|j| format!("{j:06}.png {:.6}\n", sim.camera_time(j)))
        .collect();
    write_text(&cam_dir.join("timestamps.txt"), &stamps)?;
    let frames: Vec<_> = (0..args.frames)
        .into_par_iter()
        .map(|k| -> Result<_, SimCliError> {
            let f = sim.lidar_frame(k);
            if let Some(scan) = &f.scan {
                write_velodyne(&out.velodyne_path(ROBOT_SCENE, k as u32), &scan.points)?;
                let from = cam_dir.join(format!("{:06}.png", sim.camera_frame_near(k)));
                let to = out.image_path(ROBOT_SCENE, k as u32);
                if let Some(dir) = to.parent() {
                    std::fs::create_dir_all(dir).map_err(io_error(dir))?;
                }
                std::fs::copy(&from, &to).map_err(io_error(&to))?;
            }
            bar.inc(1);
            Ok(f)
        })
        .collect::<Result<_, _>>()?;
    bar.finish_and_clear();
    let mut labels = Vec::new();
    let mut odometry = String::from(ODOMETRY_HEADER);
    let mut points = 0;
    for f in &frames {
        odometry.push_str(&odometry_line(f.index, f.scan.is_none(), &f.odometry));
        let Some(scan) = &f.scan else { continue };
        points += scan.points.len();
        for o in &f.objects {
            // Only people in front of the camera get a KITTI label (it needs a 2D box).
            let category = Category::Pedestrian;
            if let Ok(label) =
                Label::from_lidar_box(category, &o.bbox, &calib, Rectification::Ignore)
            {
                labels.push(TrackLabel {
                    frame: f.index as u32,
                    track_id: o.track_id,
                    label,
                });
            }
        }
    }
    write_label_02(&out.label_path(ROBOT_SCENE), &labels)?;
    write_text(&out.odometry_path(ROBOT_SCENE), &odometry)?;
    let dropped = frames.iter().filter(|f| f.scan.is_none()).count();
    let mut about = format!(
        "{}lidar = {:?}\nseed = {}\nlidar_frames = {}\ncamera_frames = {cameras}\n\
         lidar_period_s = {LIDAR_PERIOD}\ncamera_period_s = {CAMERA_PERIOD:.6}\ndropped_frames = {dropped}\n",
        sim.scenario().describe(),
        args.lidar,
        args.seed,
        args.frames,
    );
    // Exact odometry writes nothing more, so folders made before the option stay as they were.
    if let Some(noise) = sim.odometry_noise() {
        about.push_str("odometry = noisy\n");
        about.push_str(&noise.describe());
    }
    write_text(&partial.join("scenario.txt"), &about)?;
    let mut report = SimReport {
        frames: args.frames,
        points,
        previews: Vec::new(),
    };
    // The preview shows the first frame with a scan from the middle on.
    let middle = frames.iter().skip(frames.len() / 2).chain(frames.iter());
    if let Some((f, scan)) = middle
        .filter_map(|f| f.scan.as_ref().map(|s| (f, s)))
        .next()
        .filter(|_| args.preview)
    {
        let image = sim.camera_image(sim.camera_frame_near(f.index));
        let target = f.objects.iter().find(|o| o.track_id == TARGET_ID).copied();
        let picture = compose_preview(&image, &calib, scan, &f.objects, target, (0.5, 10.0));
        let name = format!("{ROBOT_SCENE:04}.png");
        write_image(&partial.join("preview").join(&name), &picture)?;
        report.previews.push(args.out.join("preview").join(name));
    }
    finish_partial(&partial, &args.out)?;
    Ok(report)
}

/// Writes a text file, creating its folder.
pub(super) fn write_text(path: &Path, text: &str) -> Result<(), SimCliError> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(io_error(dir))?;
    }
    std::fs::write(path, text).map_err(|e| SimCliError::Kitti(KittiError::io(path, e)))
}
