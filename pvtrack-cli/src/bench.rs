//! `pvtrack bench`: the speed of one `PvTracker::update` on this machine, as frames per second
//! and the paper's split (input preparation / network / post-processing, its 8 / 12.8 / 0.5 ms
//! on a GTX 1080 Ti), on a simulated robot scene (VLP-16 scans and the 640×480 camera,
//! N_s = 1024) it generates itself. [`robot_scene`] is public so the criterion bench in
//! `pvtrack-cli` (`benches/update.rs`) times the same frames.

use std::path::{Path, PathBuf};
use std::time::Instant;

use pvtrack_geometry::{Box3, Calib, Point};
use pvtrack_sim::robot::TARGET_ID;
use pvtrack_sim::{RobotLidar, RobotSim, Scenario};
use pvtrack_tracker::pvtrack::{PvStorage, PvTracker, PvTrackerConfig};
use pvtrack_tracker::{Frame, ImageView, Odometry, SingleTracker};

use pvtrack_std::model::{seeded_container, ModelFile, SHIPPED_MODEL};

/// The scene's scenario.
pub const SCENARIO: &str = "open-field";
/// The scene's seed.
pub const SEED: u64 = 7;
/// Seed of the random-init weights used when there is no model.
pub const RANDOM_SEED: u64 = 1;
const PERIOD_US: u64 = 100_000;

/// Arguments of `pvtrack bench`.
#[derive(Clone, Debug, clap::Args)]
pub struct BenchArgs {
    /// The weights container (default: the shipped model when it exists, else seeded
    /// random-init weights, which cost the same to run).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Updates to time (the scene has one more frame, the first box's).
    #[arg(long, default_value_t = 50)]
    pub frames: usize,
}

/// One simulated scan with its camera frame.
pub struct SceneFrame {
    /// The scan (empty when the LiDAR dropped it).
    pub points: Vec<Point>,
    /// Camera image width, pixels.
    pub width: u16,
    /// Camera image height, pixels.
    pub height: u16,
    /// The camera image, RGB8 row-major.
    pub rgb: Vec<u8>,
    /// The robot's motion since the previous scan (none on the first).
    pub odometry: Option<Odometry>,
    /// Scan time, microseconds.
    pub timestamp_us: u64,
}

impl SceneFrame {
    /// The tracker's view of this frame.
    pub fn frame<'a>(&'a self, calib: &'a Calib) -> Frame<'a> {
        Frame {
            points: &self.points,
            image: ImageView::new(self.width, self.height, &self.rgb).ok(),
            calib: Some(calib),
            timestamp_us: self.timestamp_us,
        }
    }
}

/// A robot following a person: the target's first box, the camera calibration, the frames.
pub struct Scene {
    /// The target's box in the first frame.
    pub init: Box3,
    /// LiDAR ↔ camera calibration.
    pub calib: Calib,
    /// The frames, 10 Hz.
    pub frames: Vec<SceneFrame>,
}

/// `frames` frames of `pvtrack sim robot`'s open-field scenario (seed 7, VLP-16), every scan
/// with the camera frame nearest to it.
pub fn robot_scene(frames: usize) -> Result<Scene, Box<dyn std::error::Error>> {
    let scenario = Scenario::named(SCENARIO)?;
    let sim = RobotSim::new(scenario, RobotLidar::Vlp16, frames.max(1), SEED)?;
    let mut init = None;
    let mut out = Vec::with_capacity(frames);
    for k in 0..frames.max(1) {
        let f = sim.lidar_frame(k);
        if k == 0 {
            init = f
                .objects
                .iter()
                .find(|o| o.track_id == TARGET_ID)
                .map(|o| o.bbox);
        }
        let image = sim.camera_image(sim.camera_frame_near(k));
        let o = f.odometry;
        out.push(SceneFrame {
            points: f.scan.map(|s| s.points).unwrap_or_default(),
            width: u16::try_from(image.width())?,
            height: u16::try_from(image.height())?,
            rgb: image.into_raw(),
            odometry: (k > 0).then_some(Odometry {
                vx: o.vx,
                vy: o.vy,
                yaw_rate: o.yaw_rate,
                roll: o.roll,
                pitch: o.pitch,
            }),
            timestamp_us: k as u64 * PERIOD_US,
        });
    }
    Ok(Scene {
        init: init.ok_or("the scene's first frame has no target")?,
        calib: sim.calib(),
        frames: out,
    })
}

/// The model `--model` names (it must exist), else the shipped one if present, else seeded
/// random-init weights; answers the file and how to name it.
pub fn bench_model(
    model: Option<&Path>,
) -> Result<(ModelFile, String), Box<dyn std::error::Error>> {
    let shipped = PathBuf::from(SHIPPED_MODEL);
    let path = match model {
        Some(p) => Some(p.to_path_buf()),
        None => shipped.exists().then_some(shipped),
    };
    match path {
        Some(p) => Ok((ModelFile::read(&p)?, p.display().to_string())),
        None => {
            let bytes = seeded_container(RANDOM_SEED)?;
            let name = format!("random-init weights (seed {RANDOM_SEED}, no model at {SHIPPED_MODEL}: NOT a trained model, same cost)");
            Ok((
                ModelFile::from_bytes(Path::new("random-init"), &bytes),
                name,
            ))
        }
    }
}

/// Milliseconds per stage of every timed update.
#[derive(Clone, Debug, Default)]
pub struct Timings {
    /// `PvTracker::prepare`: predict, crop, resample, camera crop.
    pub prepare: Vec<f64>,
    /// `PvTracker::infer`: the network.
    pub network: Vec<f64>,
    /// `PvTracker::conclude`: priors, anti-shake, template update.
    pub conclude: Vec<f64>,
    /// The three together.
    pub update: Vec<f64>,
}

/// The median of `v` (0 when empty).
pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s.get(s.len() / 2).copied().unwrap_or(0.0)
}

/// Tracks the scene from its first box, timing every update's three stages.
pub fn time_updates(
    model: &ModelFile,
    scene: &Scene,
) -> Result<Timings, Box<dyn std::error::Error>> {
    let network = model.network()?;
    let mut storage = Box::new(PvStorage::new());
    let mut tracker = Box::new(PvTracker::new(
        network,
        &mut storage,
        PvTrackerConfig::DEFAULT,
    ));
    let first = scene.frames.first().ok_or("the scene has no frames")?;
    tracker.init(&first.frame(&scene.calib), scene.init)?;
    let mut t = Timings::default();
    let ms = |a: Instant, b: Instant| (b - a).as_secs_f64() * 1e3;
    for f in &scene.frames[1..] {
        let frame = f.frame(&scene.calib);
        let t0 = Instant::now();
        let Some(prepared) = tracker.prepare(&frame, f.odometry.as_ref()) else {
            return Err("the tracker lost its state".into());
        };
        let t1 = Instant::now();
        let proposals = tracker.infer();
        let t2 = Instant::now();
        std::hint::black_box(tracker.conclude(&frame, &prepared, &proposals));
        let t3 = Instant::now();
        t.prepare.push(ms(t0, t1));
        t.network.push(ms(t1, t2));
        t.conclude.push(ms(t2, t3));
        t.update.push(ms(t0, t3));
    }
    Ok(t)
}

/// Runs `pvtrack bench`.
pub fn run_bench(args: &BenchArgs) -> Result<(), Box<dyn std::error::Error>> {
    if args.frames == 0 {
        return Err("--frames must be at least 1".into());
    }
    let (model, name) = bench_model(args.model.as_deref())?;
    let started = Instant::now();
    let scene = robot_scene(args.frames + 1)?;
    let (w, h) = scene.frames.first().map_or((0, 0), |f| (f.width, f.height));
    println!(
        "scene: sim robot {SCENARIO} (seed {SEED}, VLP-16, camera {w}×{h}), {} frames, generated in {:.1} s",
        scene.frames.len(),
        started.elapsed().as_secs_f64()
    );
    println!("model: {name}");
    let t = time_updates(&model, &scene)?;
    let update = median(&t.update);
    println!(
        "update: {} timed, one thread, median {update:.3} ms, {:.1} frames per second",
        t.update.len(),
        1e3 / update
    );
    println!(
        "split (median ms): prepare {:.3} / network {:.3} / conclude {:.3}  (paper, GTX 1080 Ti: 8 / 12.8 / 0.5)",
        median(&t.prepare),
        median(&t.network),
        median(&t.conclude)
    );
    Ok(())
}
