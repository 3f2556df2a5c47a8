//! The PVTrack tracking loop around the [`Network`]: predict, crop, template, camera crop,
//! network, human size priors, anti-shake compensation, template update.
//!
//! Frames: the tracker's box lives in the current LiDAR frame. With odometry, the previous box
//! is moved by the ego-motion and the scan is levelled by the IMU's roll and pitch before the
//! region is cropped, so the region (and the person in it) stands upright; answers go back to
//! the LiDAR frame. The network sees the region in the reference box's canonical frame.

use pvtrack_geometry::crop::{crop_template, resample};
use pvtrack_geometry::{wrap_angle, Box3, Calib, Isometry, Point};

use crate::anti_shake::{AntiShake, AntiShakeConfig};
use crate::baseline::scan_interval;
use crate::config::*;
use crate::network::view::{crop_image, View};
use crate::network::{BranchInput, Network, NetworkArena, Proposal, Stages, NO_CELL};
use crate::{Frame, Odometry, SingleTracker, TrackError, TrackOutput, TrackState};

const SEARCH_PIXELS: usize = SEARCH_IMAGE_SIDE * SEARCH_IMAGE_SIDE * 3;
const TEMPLATE_PIXELS: usize = TEMPLATE_IMAGE_SIDE * TEMPLATE_IMAGE_SIDE * 3;
const ORIGIN: Point = Point::new(0.0, 0.0, 0.0, 0.0);

/// What the ablations switch off (all `true`: the full tracker).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Ablation {
    /// Use the camera (off: points only).
    pub image: bool,
    /// Run the point branch (off: image + depth only).
    pub points: bool,
    /// Run the SPVT.
    pub spvt: bool,
    /// Apply the human size priors to the proposals.
    pub priors: bool,
    /// Anti-shake compensation (off: the best proposal is always taken, the region never grows).
    pub anti_shake: bool,
}

impl Ablation {
    /// The full tracker.
    pub const NONE: Self = Self {
        image: true,
        points: true,
        spvt: true,
        priors: true,
        anti_shake: true,
    };
}

/// Tunables of [`PvTracker`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PvTrackerConfig {
    /// Compensation when the response drops.
    pub anti_shake: AntiShakeConfig,
    /// Stages switched off.
    pub ablation: Ablation,
}

impl PvTrackerConfig {
    /// The defaults, usable in a `static`.
    pub const DEFAULT: Self = Self {
        anti_shake: AntiShakeConfig::DEFAULT,
        ablation: Ablation::NONE,
    };
}

impl Default for PvTrackerConfig {
    fn default() -> Self {
        Self::DEFAULT
    }
}

#[derive(Clone, Copy, Debug)]
struct Tracked {
    /// Last answer, LiDAR frame.
    bbox: Box3,
    last_time_us: u64,
}

/// A branch's points, cells and camera crop.
struct Branch<const N: usize, const PIXELS: usize> {
    points: [Point; N],
    cells: [u16; N],
    image: [f32; PIXELS],
    has_image: bool,
}

impl<const N: usize, const PIXELS: usize> Branch<N, PIXELS> {
    const fn new() -> Self {
        Self {
            points: [ORIGIN; N],
            cells: [NO_CELL; N],
            image: [0.0; PIXELS],
            has_image: false,
        }
    }

    fn input(&self) -> BranchInput<'_> {
        BranchInput {
            points: &self.points,
            cells: &self.cells,
            image: self.has_image.then_some(&self.image[..]),
        }
    }

    /// Resamples `points` into the branch (zeros without cells when there are none) and
    /// assigns cells; answers the distinct points drawn from.
    fn fill(&mut self, points: &[Point], view: &View, view_box: &Box3, grid: usize) -> usize {
        match resample(points, &mut self.points) {
            Ok(distinct) => {
                for (cell, p) in self.cells.iter_mut().zip(&self.points) {
                    *cell = view.cell(view_box, p, grid);
                }
                distinct
            }
            Err(_) => {
                self.points = [ORIGIN; N];
                self.cells = [NO_CELL; N];
                0
            }
        }
    }
}

/// The network tracker. Buffers are inline (about 190 KiB) and the activations live in a
/// borrowed [`NetworkArena`] (256 KiB): keep both in `static`s on firmware.
pub struct PvTracker<'w, 'a> {
    network: Network<'w>,
    arena: &'a mut NetworkArena,
    config: PvTrackerConfig,
    anti_shake: AntiShake,
    state: Option<Tracked>,
    /// The first box (LiDAR frame of the first scan) and its calibration, for the template view.
    first: Box3,
    first_calib: Option<Calib>,
    /// The region's crop, in the region's frame.
    crop: [Point; PV_CROP_POINTS],
    search: Branch<NET_SEARCH_POINTS, SEARCH_PIXELS>,
    template: Branch<NET_TEMPLATE_POINTS, TEMPLATE_PIXELS>,
    /// First-box template and latest-prediction template (template box frames), merged.
    first_points: [Point; NET_TEMPLATE_POINTS],
    latest_points: [Point; NET_TEMPLATE_POINTS],
    merged: [Point; 2 * NET_TEMPLATE_POINTS],
    first_valid: bool,
    latest_valid: bool,
}

impl<'w, 'a> PvTracker<'w, 'a> {
    /// A tracker over a loaded network; call [`SingleTracker::init`] before `update`.
    pub fn new(network: Network<'w>, arena: &'a mut NetworkArena, config: PvTrackerConfig) -> Self {
        Self {
            network,
            arena,
            config,
            anti_shake: AntiShake::new(config.anti_shake),
            state: None,
            first: Box3::new([0.0; 3], 1.0, 1.0, 1.0, 0.0),
            first_calib: None,
            crop: [ORIGIN; PV_CROP_POINTS],
            search: Branch::new(),
            template: Branch::new(),
            first_points: [ORIGIN; NET_TEMPLATE_POINTS],
            latest_points: [ORIGIN; NET_TEMPLATE_POINTS],
            merged: [ORIGIN; 2 * NET_TEMPLATE_POINTS],
            first_valid: false,
            latest_valid: false,
        }
    }

    /// The settings.
    pub fn config(&self) -> &PvTrackerConfig {
        &self.config
    }

    /// Crops the points of `frame` (mapped by `to_local`, sensor → region frame) inside the
    /// region's half extents into `crop`, keeping an even subset when more than fit. Answers
    /// how many were written.
    fn crop_region(&mut self, points: &[Point], to_local: &Isometry, region: &Box3) -> usize {
        let half = [0.5 * region.l, 0.5 * region.w, 0.5 * region.h];
        let inside = |p: &Point| -> Option<Point> {
            let q = p.transformed(to_local);
            let ok = q.is_finite()
                && q.x.abs() <= half[0]
                && q.y.abs() <= half[1]
                && q.z.abs() <= half[2];
            ok.then_some(q)
        };
        let total = points.iter().filter(|p| inside(p).is_some()).count();
        let cap = PV_CROP_POINTS;
        let mut written = 0;
        for (rank, q) in points.iter().filter_map(inside).enumerate() {
            // Even pick: rank r is kept when ⌊r·cap/total⌋ steps (always, when all fit).
            let keep = total <= cap || (rank * cap / total) != ((rank + 1) * cap / total);
            if keep && written < cap {
                self.crop[written] = q;
                written += 1;
            }
        }
        written
    }

    /// Rebuilds the network's template from the first and the latest template crops.
    fn refresh_template(&mut self) {
        let mut n = 0;
        for (valid, part) in [
            (self.first_valid, &self.first_points),
            (self.latest_valid, &self.latest_points),
        ] {
            if valid {
                self.merged[n..n + NET_TEMPLATE_POINTS].copy_from_slice(part);
                n += NET_TEMPLATE_POINTS;
            }
        }
        let template_box = self.first.enlarged(
            pvtrack_geometry::config::TEMPLATE_SCALE,
            pvtrack_geometry::config::TEMPLATE_OFFSET,
        );
        let view = self.template_view(&template_box);
        self.template.fill(
            &self.merged[..n],
            &view,
            &template_box.in_frame_of(&self.first),
            TEMPLATE_GRID,
        );
    }

    /// The template's view: through the first scan's camera when it had a crop, else virtual.
    fn template_view(&self, template_box: &Box3) -> View {
        let local_box = template_box.in_frame_of(&self.first);
        let camera = self
            .first_calib
            .filter(|_| self.template.has_image)
            .and_then(|calib| View::camera(&calib, &local_box, &self.first.pose()));
        camera.unwrap_or_else(|| {
            let sensor = self.first.to_local(&ORIGIN);
            View::virtual_view(&local_box, &sensor)
        })
    }

    /// Crops the template points of `b` (LiDAR frame) into `out`; false when there are none.
    fn template_crop(&mut self, points: &[Point], b: &Box3, latest: bool) -> bool {
        let written = crop_template(points, b, &mut self.crop).written;
        let out = if latest {
            &mut self.latest_points
        } else {
            &mut self.first_points
        };
        resample(&self.crop[..written], out).is_ok()
    }
}

/// Whether the supporting points of a proposal are person-sized: the points of `crop` (region
/// frame) in a [`PRIOR_WINDOW`] footprint around `center`, above the local ground (the window's
/// lowest point plus [`PRIOR_GROUND_CLEARANCE`], when the column is person-tall) and below a
/// person's height over it. Partial scans (few points) only have to respect the upper limits.
pub fn person_sized(crop: &[Point], center: &[f32; 3], yaw: f32) -> bool {
    let (s, c) = (libm::sinf(yaw), libm::cosf(yaw));
    let half = 0.5 * PRIOR_WINDOW;
    // (along the heading, across it, height) of `p` if it is in the footprint.
    let footprint = |p: &Point| {
        let (dx, dy) = (p.x - center[0], p.y - center[1]);
        let along = c * dx + s * dy;
        let across = -s * dx + c * dy;
        (along.abs() <= half && across.abs() <= half).then_some([along, across, p.z])
    };
    let (lowest, highest) = crop
        .iter()
        .filter_map(footprint)
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), p| {
            (l.min(p[2]), h.max(p[2]))
        });
    // Only a column as tall as a person can stand on visible ground; a thin band of points
    // (a partial scan) keeps all its points.
    let clearance = if highest - lowest >= PRIOR_HEIGHT.0 {
        PRIOR_GROUND_CLEARANCE
    } else {
        0.0
    };
    let (bottom, top) = (
        lowest + clearance,
        lowest + clearance + PRIOR_HEIGHT.1 + PRIOR_SLACK,
    );
    let mut count = 0usize;
    let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
    for q in crop.iter().filter_map(footprint) {
        if q[2] < bottom || q[2] > top {
            continue;
        }
        count += 1;
        for k in 0..3 {
            lo[k] = lo[k].min(q[k]);
            hi[k] = hi[k].max(q[k]);
        }
    }
    if count == 0 {
        return false;
    }
    let extent = |k: usize| hi[k] - lo[k];
    // The narrower footprint extent is the width, whatever the proposal's heading.
    let (width, length, tall) = (
        extent(0).min(extent(1)),
        extent(0).max(extent(1)),
        extent(2),
    );
    let upper = width <= PRIOR_WIDTH.1 + PRIOR_FOOTPRINT_SLACK
        && length <= PRIOR_LENGTH.1 + PRIOR_FOOTPRINT_SLACK
        && tall <= PRIOR_HEIGHT.1 + PRIOR_SLACK;
    let full_scan = count >= PRIOR_FULL_SCAN_POINTS;
    // The lowest clearance is cut away with the ground: allow for it in the height.
    let lower = length >= PRIOR_WIDTH.0 && tall + clearance >= PRIOR_HEIGHT.0;
    upper && (!full_scan || lower)
}

impl SingleTracker for PvTracker<'_, '_> {
    fn init(&mut self, frame: &Frame<'_>, target: Box3) -> Result<(), TrackError> {
        target.validate().map_err(|_| TrackError::InvalidBox)?;
        self.anti_shake.reset();
        self.first = target;
        self.first_calib = frame.calib.copied();
        self.first_valid = self.template_crop(frame.points, &target, false);
        self.latest_valid = false;

        // The image template: the camera crop of the first box's template region.
        let template_box = target.enlarged(
            pvtrack_geometry::config::TEMPLATE_SCALE,
            pvtrack_geometry::config::TEMPLATE_OFFSET,
        );
        self.template.has_image = false;
        if let (true, Some(image), Some(calib)) =
            (self.config.ablation.image, frame.image, frame.calib)
        {
            let local_box = template_box.in_frame_of(&target);
            if let Some(rect) =
                View::camera(calib, &local_box, &target.pose()).and_then(|v| v.rect())
            {
                crop_image(&image, &rect, TEMPLATE_IMAGE_SIDE, &mut self.template.image);
                self.template.has_image = true;
            }
        }
        self.refresh_template();
        self.state = Some(Tracked {
            bbox: target,
            last_time_us: frame.timestamp_us,
        });
        Ok(())
    }

    fn update(&mut self, frame: &Frame<'_>, odometry: Option<&Odometry>) -> TrackOutput {
        let Some(mut t) = self.state else {
            return TrackOutput {
                bbox: Box3::new([0.0; 3], 0.1, 0.1, 0.1, 0.0),
                confidence: 0.0,
                state: TrackState::Lost,
            };
        };
        let dt = scan_interval(t.last_time_us, frame.timestamp_us);
        t.last_time_us = frame.timestamp_us;
        let mut level = Isometry::identity();
        if let Some(odom) = odometry {
            let ego = odom.previous_to_current(dt);
            let moved = t.bbox.transformed(&ego);
            // Absurd (finite but huge) velocities must not push the box to infinity.
            if moved.validate().is_ok() {
                t.bbox = moved;
                self.anti_shake.transform(&ego);
                level = odom.gravity_alignment();
            }
        }

        // The region, in the levelled frame; its canonical frame is what the network sees.
        let centre = level.transform_point(&t.bbox.center_vec().into()).coords;
        let reference = Box3 {
            center: [centre.x, centre.y, centre.z],
            ..t.bbox
        };
        let normal = reference.enlarged(SEARCH_SCALE, SEARCH_OFFSET);
        let compensating = self.config.ablation.anti_shake && self.anti_shake.missing() > 0;
        let region = if compensating {
            self.anti_shake.region(&reference, &normal)
        } else {
            normal
        };
        let local_to_sensor = level.inverse() * region.pose();
        let sensor_to_local = local_to_sensor.inverse();
        let cropped = self.crop_region(frame.points, &sensor_to_local, &region);

        // The token grid's view box: the region less (SEARCH_OFFSET − VIEW_OFFSET) per face,
        // or all of it while compensating (the grown region is where the person may be).
        let shrink = if compensating {
            0.0
        } else {
            2.0 * (SEARCH_OFFSET - VIEW_OFFSET)
        };
        let floor = reference.enlarged(SEARCH_SCALE, 0.0);
        let view_box = Box3 {
            center: [0.0; 3],
            yaw: 0.0,
            w: (region.w - shrink).max(floor.w),
            l: (region.l - shrink).max(floor.l),
            h: (region.h - shrink).max(floor.h),
        };
        let camera = match (self.config.ablation.image, frame.image, frame.calib) {
            (true, Some(image), Some(calib)) => {
                View::camera(calib, &view_box, &local_to_sensor).map(|v| (v, image))
            }
            _ => None,
        };
        let view = match camera {
            Some((view, image)) => {
                if let Some(rect) = view.rect() {
                    crop_image(&image, &rect, SEARCH_IMAGE_SIDE, &mut self.search.image);
                }
                self.search.has_image = true;
                view
            }
            None => {
                self.search.has_image = false;
                let sensor = Point::new(0.0, 0.0, 0.0, 0.0).transformed(&sensor_to_local);
                View::virtual_view(&view_box, &sensor)
            }
        };
        let crop = &self.crop[..cropped];
        self.search.fill(crop, &view, &view_box, SEARCH_GRID);

        let ablation = self.config.ablation;
        let stages = Stages {
            points: ablation.points,
            spvt: ablation.spvt,
        };
        let proposals = self
            .network
            .forward(
                &self.search.input(),
                &self.template.input(),
                stages,
                self.arena,
            )
            .unwrap_or([Proposal::EMPTY; PROPOSALS]);

        // Best proposal inside the region that passes the priors.
        let half = [0.5 * region.l, 0.5 * region.w, 0.5 * region.h];
        let mut best: Option<Proposal> = None;
        for p in proposals {
            let finite = p.center.iter().all(|v| v.is_finite()) && p.yaw.is_finite();
            let inside = finite && (0..3).all(|k| p.center[k].abs() <= half[k]);
            if !(inside && p.score.is_finite() && p.score > 0.0) {
                continue;
            }
            if ablation.priors && !person_sized(&self.crop[..cropped], &p.center, p.yaw) {
                continue;
            }
            if best.is_none_or(|b| p.score > b.score) {
                best = Some(p);
            }
        }
        let response = best.map_or(0.0, |p| p.score);
        let accepted = match best {
            Some(_) if ablation.anti_shake => self.anti_shake.accepts(response),
            Some(_) => true,
            None => false,
        };

        let found = best.filter(|_| accepted).and_then(|p| {
            let local = Point::new(p.center[0], p.center[1], p.center[2], 0.0);
            let c = local.transformed(&local_to_sensor);
            let moved = Box3 {
                center: [c.x, c.y, c.z],
                yaw: wrap_angle(t.bbox.yaw + p.yaw),
                ..t.bbox
            };
            moved.validate().is_ok().then_some(moved)
        });
        let output = match found {
            Some(moved) => {
                t.bbox = moved;
                self.anti_shake.record_found(moved.center_vec(), response);
                self.latest_valid = self.template_crop(frame.points, &t.bbox, true);
                self.refresh_template();
                TrackOutput {
                    bbox: t.bbox,
                    confidence: response.clamp(0.0, 1.0),
                    state: TrackState::Tracking,
                }
            }
            None => {
                self.anti_shake.record_missing();
                let state = if self.anti_shake.is_lost() {
                    TrackState::Lost
                } else {
                    TrackState::Compensating
                };
                TrackOutput {
                    bbox: t.bbox,
                    confidence: response.clamp(0.0, 1.0),
                    state,
                }
            }
        };
        self.state = Some(t);
        output
    }
}
