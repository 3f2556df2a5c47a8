//! Shared by the mirror tests: seeded weights in one container, scenes, the tracker's input
//! preparation, per-stage `pvtrack-nn` references and the comparison.
#![allow(dead_code)]

use candle_core::Tensor;
use pvtrack_geometry::crop::{crop_template, resample};
use pvtrack_geometry::{Box3, Calib, Isometry, Point};
use pvtrack_nn::Weights;
use pvtrack_tracker::config::*;
use pvtrack_tracker::network::view::{crop_image, View};
use pvtrack_tracker::network::{
    container_len, random_init, write_container, BranchInput, ModelConfig, NO_CELL,
};
use pvtrack_tracker::ImageView;
use pvtrack_train::mirror::values;
use pvtrack_train::network::CandleNetwork;
use pvtrack_train::rng::SplitMix64;
use pvtrack_train::weights_file::AlignedBytes;

/// Largest relative error a stage may show between candle and the `pvtrack-nn` reference.
pub const TOLERANCE: f32 = 1e-4;
const ORIGIN: Point = Point::new(0.0, 0.0, 0.0, 0.0);

/// One container of `random_init(seed)` weights.
pub struct SeededWeights {
    /// The container as written.
    pub bytes: Vec<u8>,
    aligned: AlignedBytes,
}

impl SeededWeights {
    /// The container of `random_init(seed)`.
    pub fn new(seed: u64) -> Self {
        let mut bytes = vec![0u8; container_len()];
        let len = write_container(&mut bytes, random_init(seed)).unwrap();
        bytes.truncate(len);
        let aligned = AlignedBytes::new(&bytes);
        Self { bytes, aligned }
    }

    /// The weights as the tracker opens them.
    pub fn weights(&self) -> Weights<'_, ModelConfig> {
        Weights::open(self.aligned.as_bytes()).unwrap()
    }

    /// The same weights in candle's mirror.
    pub fn candle(&self) -> CandleNetwork {
        CandleNetwork::from_container(&self.bytes).unwrap()
    }
}

/// One scan with an optional camera.
pub struct FrameData {
    /// The scan, sensor frame.
    pub points: Vec<Point>,
    /// The camera image: width, height, RGB bytes.
    pub image: Option<(u16, u16, Vec<u8>)>,
    /// The camera's calibration.
    pub calib: Option<Calib>,
}

/// A first frame with the target's box, and the next frame tracked from `previous`.
pub struct Scene {
    /// The first frame.
    pub first: FrameData,
    /// The target's box in the first frame.
    pub target: Box3,
    /// The frame tracked.
    pub current: FrameData,
    /// The box it is tracked from.
    pub previous: Box3,
}

/// A robot-like scene without a camera: ground, a wall, clutter and a person (a column of
/// points) who steps 0.25 m between the frames.
pub fn synthetic_scene() -> Scene {
    let mut rng = SplitMix64::new(5);
    let frame = |rng: &mut SplitMix64, person: [f32; 2]| {
        let mut points = Vec::new();
        for i in 0..60 {
            for j in 0..60 {
                let (x, y) = (i as f32 * 0.25 - 2.0, j as f32 * 0.25 - 7.5);
                points.push(Point::new(x, y, -1.7 + rng.uniform(0.02), 0.3));
            }
        }
        for i in 0..400 {
            let y = -5.0 + i as f32 * 0.025;
            points.push(Point::new(
                9.0 + rng.uniform(0.02),
                y,
                rng.uniform(1.5) - 0.5,
                0.5,
            ));
        }
        for _ in 0..300 {
            let (x, y) = (4.0 + rng.uniform(4.0), rng.uniform(6.0));
            points.push(Point::new(x, y, rng.uniform(1.0) - 0.7, 0.1));
        }
        for k in 0..700 {
            let angle = k as f32 * 0.37;
            let (r, z) = (0.2 + rng.uniform(0.04), -1.65 + (k as f32 / 700.0) * 1.7);
            let (x, y) = (person[0] + r * angle.cos(), person[1] + r * angle.sin());
            points.push(Point::new(x, y, z, 0.8));
        }
        FrameData {
            points,
            image: None,
            calib: None,
        }
    };
    let first = frame(&mut rng, [6.0, 1.0]);
    let current = frame(&mut rng, [6.2, 1.15]);
    let target = Box3::new([6.0, 1.0, -0.8], 0.5, 0.6, 1.75, 0.3);
    Scene {
        first,
        current,
        previous: target,
        target,
    }
}

/// KITTI object 000000 and its pedestrian (label → LiDAR the Open3DSOT way), tracked from a box
/// 0.3 m off so the search region is not centred on the person.
pub fn kitti_scene() -> Option<Scene> {
    use pvtrack_std::kitti;
    use pvtrack_testkit::data::require;
    let base = "kitti/object/training";
    let points = kitti::read_velodyne(&require(&format!("{base}/velodyne/000000.bin"))?).unwrap();
    let calib = kitti::read_calib(&require(&format!("{base}/calib/000000.txt"))?).unwrap();
    let labels = kitti::read_label_2(&require(&format!("{base}/label_2/000000.txt"))?).unwrap();
    let image = kitti::read_image(&require(&format!("{base}/image_2/000000.png"))?).unwrap();
    let label = labels
        .iter()
        .find(|l| l.category.name() == "Pedestrian")
        .expect("000000 has a pedestrian");
    let target = label.to_lidar_box(&calib, kitti::Rectification::Ignore);
    let (w, h) = (image.width() as u16, image.height() as u16);
    let frame = || FrameData {
        points: points.clone(),
        image: Some((w, h, image.as_raw().clone())),
        calib: Some(calib),
    };
    let mut previous = target;
    previous.center[0] += 0.3;
    previous.center[1] -= 0.2;
    Some(Scene {
        first: frame(),
        current: frame(),
        target,
        previous,
    })
}

/// A branch's inputs, owned.
pub struct OwnedBranch {
    /// The resampled points.
    pub points: Vec<Point>,
    /// Each point's image cell (`NO_CELL` for none).
    pub cells: Vec<u16>,
    /// The image crop's values, when there is a camera.
    pub image: Option<Vec<f32>>,
}

impl OwnedBranch {
    /// Borrowed, as the network takes it.
    pub fn input(&self) -> BranchInput<'_> {
        BranchInput {
            points: &self.points,
            cells: &self.cells,
            image: self.image.as_deref(),
        }
    }

    /// `PvTracker`'s `Branch::fill`: resample, then a cell per point (zeros, no cells, when
    /// there are no points).
    fn fill(points: &[Point], n: usize, view: &View, view_box: &Box3, grid: usize) -> Self {
        let mut out = vec![ORIGIN; n];
        let cells = match resample(points, &mut out) {
            Ok(_) => out.iter().map(|p| view.cell(view_box, p, grid)).collect(),
            Err(_) => vec![NO_CELL; n],
        };
        Self {
            points: out,
            cells,
            image: None,
        }
    }
}

/// Both branches' inputs for one update.
pub struct Inputs {
    /// The search region's.
    pub search: OwnedBranch,
    /// The template's.
    pub template: OwnedBranch,
}

fn view_of(f: &FrameData) -> Option<(ImageView<'_>, Calib)> {
    match (&f.image, &f.calib) {
        (Some((w, h, rgb)), Some(c)) => Some((ImageView::new(*w, *h, rgb).unwrap(), *c)),
        _ => None,
    }
}

/// The inputs `PvTracker` hands its network on the first `update` after `init` (no odometry,
/// not compensating, every stage on): the same calls in the same order as `pvtrack.rs`.
pub fn prepare(scene: &Scene) -> Inputs {
    // init: the first box's template crop and camera crop.
    let target = scene.target;
    let mut crop = vec![ORIGIN; PV_CROP_POINTS];
    let written = crop_template(&scene.first.points, &target, &mut crop).written;
    let mut first_points = vec![ORIGIN; NET_TEMPLATE_POINTS];
    let first_valid = resample(&crop[..written], &mut first_points).is_ok();
    let template_box = target.enlarged(
        pvtrack_geometry::config::TEMPLATE_SCALE,
        pvtrack_geometry::config::TEMPLATE_OFFSET,
    );
    let local_template = template_box.in_frame_of(&target);
    let mut template_image = None;
    if let Some((image, calib)) = view_of(&scene.first) {
        if let Some(rect) =
            View::camera(&calib, &local_template, &target.pose()).and_then(|v| v.rect())
        {
            let mut px = vec![0.0; TEMPLATE_IMAGE_SIDE * TEMPLATE_IMAGE_SIDE * 3];
            crop_image(&image, &rect, TEMPLATE_IMAGE_SIDE, &mut px);
            template_image = Some(px);
        }
    }
    let merged: &[Point] = if first_valid { &first_points } else { &[] };
    let camera = scene
        .first
        .calib
        .filter(|_| template_image.is_some())
        .and_then(|calib| View::camera(&calib, &local_template, &target.pose()));
    let view =
        camera.unwrap_or_else(|| View::virtual_view(&local_template, &target.to_local(&ORIGIN)));
    let mut template = OwnedBranch::fill(
        merged,
        NET_TEMPLATE_POINTS,
        &view,
        &local_template,
        TEMPLATE_GRID,
    );
    template.image = template_image;

    // update: the region around the previous box, its crop, view box and camera crop.
    let reference = scene.previous;
    let region = reference.enlarged(SEARCH_SCALE, SEARCH_OFFSET);
    let local_to_sensor: Isometry = region.pose();
    let sensor_to_local = local_to_sensor.inverse();
    let half = [0.5 * region.l, 0.5 * region.w, 0.5 * region.h];
    let inside: Vec<Point> = scene
        .current
        .points
        .iter()
        .map(|p| p.transformed(&sensor_to_local))
        .filter(|q| {
            q.is_finite() && q.x.abs() <= half[0] && q.y.abs() <= half[1] && q.z.abs() <= half[2]
        })
        .collect();
    let total = inside.len();
    let cropped: Vec<Point> = inside
        .into_iter()
        .enumerate()
        .filter(|(r, _)| {
            total <= PV_CROP_POINTS
                || (r * PV_CROP_POINTS / total) != ((r + 1) * PV_CROP_POINTS / total)
        })
        .map(|(_, q)| q)
        .take(PV_CROP_POINTS)
        .collect();
    let shrink = 2.0 * (SEARCH_OFFSET - VIEW_OFFSET);
    let floor = reference.enlarged(SEARCH_SCALE, 0.0);
    let view_box = Box3 {
        center: [0.0; 3],
        yaw: 0.0,
        w: (region.w - shrink).max(floor.w),
        l: (region.l - shrink).max(floor.l),
        h: (region.h - shrink).max(floor.h),
    };
    let camera = view_of(&scene.current).and_then(|(image, calib)| {
        View::camera(&calib, &view_box, &local_to_sensor).map(|v| (v, image))
    });
    let (view, search_image) = match camera {
        Some((view, image)) => {
            let mut px = vec![0.0; SEARCH_IMAGE_SIDE * SEARCH_IMAGE_SIDE * 3];
            if let Some(rect) = view.rect() {
                crop_image(&image, &rect, SEARCH_IMAGE_SIDE, &mut px);
            }
            (view, Some(px))
        }
        None => {
            let sensor = ORIGIN.transformed(&sensor_to_local);
            (View::virtual_view(&view_box, &sensor), None)
        }
    };
    let mut search = OwnedBranch::fill(&cropped, NET_SEARCH_POINTS, &view, &view_box, SEARCH_GRID);
    search.image = search_image;
    Inputs { search, template }
}

/// Largest `|a − b| / max(1, |b|)`; non-finite anywhere counts as infinite.
pub fn max_error(ours: &[f32], theirs: &[f32]) -> f32 {
    assert_eq!(ours.len(), theirs.len(), "length");
    ours.iter()
        .zip(theirs)
        .map(|(a, b)| {
            if a.is_finite() && b.is_finite() {
                (a - b).abs() / b.abs().max(1.0)
            } else {
                f32::INFINITY
            }
        })
        .fold(0.0, f32::max)
}

/// Records and checks one stage.
pub struct Report {
    name: String,
    lines: Vec<(String, f32)>,
}

impl Report {
    /// An empty report for the check `name`.
    pub fn new(name: &str) -> Self {
        Self {
            name: name.to_owned(),
            lines: Vec::new(),
        }
    }

    /// Records a stage's largest error, candle against the reference.
    pub fn stage(&mut self, stage: &str, candle: &[f32], reference: &[f32]) {
        self.lines
            .push((stage.to_owned(), max_error(candle, reference)));
    }

    /// [`Report::stage`] for a candle tensor.
    pub fn tensor(&mut self, stage: &str, candle: &Tensor, reference: &[f32]) {
        self.stage(stage, &values(candle).unwrap(), reference);
    }

    /// Prints every stage's error and fails naming the first stage over the tolerance.
    pub fn finish(self) {
        for (stage, err) in &self.lines {
            eprintln!("{}: {stage}: max error {err:.3e}", self.name);
        }
        if let Some((stage, err)) = self.lines.iter().find(|(_, e)| *e > TOLERANCE) {
            panic!(
                "{}: first mismatch at {stage}: {err:e} > {TOLERANCE:e}",
                self.name
            );
        }
    }
}

/// Proposals flattened: centre, yaw and score of each.
pub fn proposal_values(p: &[pvtrack_tracker::network::Proposal]) -> Vec<f32> {
    p.iter()
        .flat_map(|p| [p.center[0], p.center[1], p.center[2], p.yaw, p.score])
        .collect()
}
