//! The PVTrack tracking loop around the [`Network`]: predict, crop, template, camera crop,
//! network, human size priors, anti-shake compensation, template update.
//!
//! Frames: the tracker's box lives in the current LiDAR frame. With odometry, the previous box
//! is moved by the ego-motion and the scan is levelled by the IMU's roll and pitch before the
//! region is cropped, so the region (and the person in it) stands upright; answers go back to
//! the LiDAR frame. The network sees the region in the reference box's canonical frame.

use pvtrack_geometry::crop::{crop_template, resample};
use pvtrack_geometry::scan_match::{match_shift, Occupancy};
use pvtrack_geometry::{Box3, Calib, Isometry, Point};

use crate::anti_shake::{AntiShake, AntiShakeConfig};
use crate::config::*;
use crate::network::view::{crop_image, shows_something, View};
use crate::network::{BranchInput, Network, NetworkArena, NO_CELL};
use crate::{Frame, Odometry, SingleTracker, TrackError, TrackOutput, TrackState};

mod blend;
pub mod occlusion;
mod priors;
mod stages;

pub use blend::blend_nearby;
pub use priors::{ground_under, person_sized, person_tall, Sight};
pub use stages::Prepared;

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
    /// How much of the network's heading change a found target takes (0: keep the first
    /// box's heading, 1: all of it). Each frame's change adds to the last, so its noise
    /// accumulates: with the shipped model on KITTI-resim scene 17, gain 1 scores Success
    /// 25.3 and gain 0 scores 43.3, hence the default 0.
    pub yaw_gain: f32,
    /// How far a found target's heading turns toward its walking direction each scan (0:
    /// never), once it walks faster than [`MIN_WALKING_SPEED`] (the velocity over the
    /// anti-shake history).
    pub walk_gain: f32,
    /// The winner's centre is the score-weighted mean of the candidates within this distance
    /// of it (metres; 0: the winner alone), see [`blend_nearby`]. Measured with the shipped
    /// model: 0.4 m lifted KITTI-resim scene 17 from 52.5 to 56.7 Success and the 21 robot
    /// validation scenes (seeds 1–3 of each scenario) from 67.4 to 68.5 on average (single
    /// runs, before the fields below); with them, mean of six runs: 0 m 58.0 / 68.6, 0.4 m
    /// 60.5 / 70.8. With the occlusion hold (range offset 0.027 m): 0 → 70.2 / 70.4, 0.2 →
    /// 74.0 / 72.6, 0.25 → 64.9 / 72.4, 0.3 → 74.1 / 72.5, 0.35 → 74.2 / 72.0, 0.4 → 64.1 /
    /// 72.1: KITTI-resim's track 7 comes out of its occlusion beside a neighbour either on the
    /// person or on the neighbour (ten points), and a wide blend pulls the centre toward the
    /// neighbour's proposals.
    pub blend_radius: f32,
    /// A proposal within this distance (metres) of where the recent pace puts the person passes
    /// the size priors by height alone ([`person_tall`], not [`person_sized`]): someone walking
    /// beside the person puts both in the priors' window, too wide for one, and every proposal
    /// on the target failed while those on the neighbour passed. Measured with the shipped
    /// model, mean of six runs (as is and `--perturb 1e-5` seeds 1–5), KITTI-resim scene 17 /
    /// the 21 robot validation scenes, around the last position (before `centre_gain` and
    /// `min_image_contrast`): 0 m 54.4 / 68.0, 0.15 m 58.0 / 68.5, 0.2 m 59.1 / 68.8, 0.25 m
    /// 59.3 / 68.9, 0.3 m 58.6 / 69.0, 0.4 m 58.5 / 69.1. Around the paced place instead (a
    /// walker leaves the last position by a step a scan): 75.2 (74.4–75.7) / 73.6 → 75.2
    /// (74.9–75.6) / 74.1, held-out seeds 4–6 72.9 → 73.4; 0.2 m 75.2 / 74.0, 0.3 m 75.3 / 74.1.
    /// A wall this near passes too.
    pub footprint_exempt_radius: f32,
    /// How much of the gap between where the recent pace puts a found person and the network's
    /// centre the answer takes (1: the network's centre as it is). The network's centre
    /// scatters by a few centimetres from scan to scan; a person does not. Measured as for
    /// `footprint_exempt_radius` (with 0.25 m): 1 → 59.3 / 68.9, 0.8 → 60.5 / 69.3, 0.7 → 59.6
    /// / 69.8, 0.6 → 58.1 / 70.0, 0.5 → 57.0 / 70.0.
    pub centre_gain: f32,
    /// A camera crop whose luminance deviates by less than this (grey levels, 0–255; see
    /// [`image_contrast`](crate::network::view::image_contrast)) shows nothing and is not fed to
    /// the network: the template or search branch runs as without a camera (a dark night; the
    /// network trained on 20 % of samples without one). Measured as for `footprint_exempt_radius`
    /// (robot mean; crowd / night): 0 → 69.3 (53.8 / 71.0), 16 → 70.8 (58.9 / 76.2), 20 → 70.8
    /// (58.4 / 76.2); KITTI-resim 17 unchanged. Night's Success changes between 10 and 14,
    /// crowd-crossing's from 6 on, the other scenes' not below 25.
    pub min_image_contrast: f32,
    /// Metres the found centre moves away from the sensor, along the horizontal line from the LiDAR
    /// to it (0 or NaN: not moved). A LiDAR sees the near side of a person only, and the shipped
    /// model's centre sits short of the true one along that line: 3.4 cm over the 14 robot training
    /// folders. `pvtrack calibrate` fits the offset that takes that lean to zero there: 0.027 m
    /// with the loop's other defaults (`models/calibrate.log`; 0.028 m before the previous box
    /// was levelled by the attitude it was seen at, 0.029 m before the view box
    /// kept its margin until the region grows, 0.028 m before the footprint exemption followed
    /// the pace, 0.029 m before the pace spanned time and the priors the
    /// LiDAR's sight, 0.030 m before the partial-occlusion lean on the
    /// pace, 0.027 m with the blend radius 0.4 m). The KITTI-resim training scenes are
    /// left out of the fit: their car drives and no odometry says so, and the lag adds up to 11 cm
    /// of lean the other way (with them: 0.013 m). Measured as for `footprint_exempt_radius`, with
    /// the blend radius 0.4 m and no occlusion hold: 0 → 60.5 / 70.8, 0.013 → 61.9 / 71.7, 0.02 →
    /// 62.4 / 71.9, 0.027 → 63.3 / 72.0, 0.03 → 63.6 / 71.9, 0.04 → 64.0 / 71.6, 0.05 → 63.3 /
    /// 70.6; with the occlusion hold and blend radius 0.3 m: 0.027 → 74.1 / 72.5, 0.030 → 72.4 /
    /// 72.3 (one of the six draws loses KITTI-resim's track 7 at its occlusion); with the partial
    /// occlusion lean: 0.029 → 75.2 / 72.7, 0.030 → 75.3 / 72.6; with the pace over time and
    /// the sight: 0.028 → 75.2 / 73.6, 0.029 → 75.4 / 73.6; with the defaults: 0.028 → 75.2 /
    /// 74.1, 0.029 → 75.6 / 74.0; with the view box's margin kept until the region grows:
    /// 0.028 → 75.4 / 74.2, 0.029 → 75.5 / 74.1; with the previous box levelled by its own
    /// attitude: 0.027 → 75.5 / 73.8, 0.028 → 75.4 / 73.5 (the fit on the training folders
    /// decides, not these).
    pub range_offset: f32,
    /// While the person is hidden where their pace puts them (fewer returns there than
    /// usual, [`occlusion::thinned`], and returns in front of it along the same lines of
    /// sight, [`occlusion::covered`]), a winner farther than this from there (metres,
    /// horizontally) is refused: the box is carried at the person's pace (state Compensating)
    /// and the template kept, for at most [`occlusion::MAX_HELD_SCANS`] scans. A winner within
    /// it counts for less against the pace, by the share of the returns that is missing (the
    /// `centre_gain` times the share left). 0 or NaN: neither. Part of the anti-shake
    /// compensation, so `no-anti-shake` switches it off too.
    /// Measured as for `footprint_exempt_radius` (blend radius 0.4 m, range offset 0.027 m):
    /// off 63.3 / 72.0, 0.1 → 64.1 / 72.0, 0.15 → 64.0 / 72.0, 0.3 → 64.1 / 72.1
    /// (crowd-crossing 60.6 → 61.2, the other robot scenes unchanged); with the blend radius
    /// 0.3 m: off 63.4 / 72.5, 0.3 → 74.1 / 72.5. With the lean on the pace and the rule that
    /// one miss leaves the pace trusted ([`occlusion::MIN_FOUND_IN_ROW`]; range offset 0.030 m):
    /// 75.3 / 72.6; without the lean 73.2 / 72.5; without the rule 75.3 / 72.3 (crowd-crossing
    /// 63.0 → 61.2).
    pub occlusion_radius: f32,
    /// Without odometry, the previous box is moved by how the world around it moved since the
    /// previous scan ([`pvtrack_geometry::scan_match`]): a car-mounted LiDAR sees a pedestrian
    /// jump by the car's own motion. A match is used when its second-best peak scores less than
    /// this share of the best (1: any match; 0 or NaN: never matched, the box stays where it
    /// was).
    pub match_ambiguity: f32,
}

impl PvTrackerConfig {
    /// The defaults, usable in a `static`.
    pub const DEFAULT: Self = Self {
        anti_shake: AntiShakeConfig::DEFAULT,
        ablation: Ablation::NONE,
        yaw_gain: 0.0,
        walk_gain: 0.1,
        blend_radius: 0.3,
        footprint_exempt_radius: 0.25,
        centre_gain: 0.8,
        min_image_contrast: 16.0,
        range_offset: 0.029,
        occlusion_radius: 0.3,
        match_ambiguity: 0.9,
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
    /// The levelling (IMU roll and pitch) of the scan `bbox` is in, when the odometry gave it.
    attitude: Option<Isometry>,
    /// Without odometry: the world's step around the target kept as the car's pace (x, y,
    /// metres a scan), and the one measured at the last scan ([`ego_step`]).
    ego_step: Option<[f32; 2]>,
    measured_step: Option<[f32; 2]>,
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
            // Every fill writes all cells before the network reads them; zeros keep a
            // `static` PvStorage in `.bss` (NO_CELL would put 443 KiB into `.data`).
            cells: [0; N],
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

/// The tracker's large buffers: the region's crop, the network's two branch inputs and the
/// template crops (about 187 KiB). Part of [`PvStorage`].
struct Buffers {
    /// The region's crop, in the region's frame.
    crop: [Point; PV_CROP_POINTS],
    search: Branch<NET_SEARCH_POINTS, SEARCH_PIXELS>,
    template: Branch<NET_TEMPLATE_POINTS, TEMPLATE_PIXELS>,
    /// First-box template and latest-prediction template (template box frames), merged.
    first_points: [Point; NET_TEMPLATE_POINTS],
    latest_points: [Point; NET_TEMPLATE_POINTS],
    merged: [Point; 2 * NET_TEMPLATE_POINTS],
    /// The previous scan's bird's-eye occupancy around the target, for scan matching.
    world: Occupancy,
}

/// Everything large a [`PvTracker`] works in: the network's activation arena (256 KiB) and the
/// tracker's buffers (187 KiB). `const`-constructible, so firmware keeps it in a `static`
/// (zero-initialised `.bss`) and the tracker itself stays a few KiB, built on any stack.
pub struct PvStorage {
    arena: NetworkArena,
    buffers: Buffers,
}

impl PvStorage {
    /// Zeroed storage, usable in a `static`.
    pub const fn new() -> Self {
        Self {
            arena: NetworkArena::new(),
            buffers: Buffers {
                crop: [ORIGIN; PV_CROP_POINTS],
                search: Branch::new(),
                template: Branch::new(),
                first_points: [ORIGIN; NET_TEMPLATE_POINTS],
                latest_points: [ORIGIN; NET_TEMPLATE_POINTS],
                merged: [ORIGIN; 2 * NET_TEMPLATE_POINTS],
                world: Occupancy::EMPTY,
            },
        }
    }
}

impl Default for PvStorage {
    fn default() -> Self {
        Self::new()
    }
}

/// The network tracker. Its buffers and the activations live in a borrowed [`PvStorage`]
/// (443 KiB: keep it in a `static` on firmware, in a `Box` on Linux); the tracker itself is the
/// network's layer views and a little state.
pub struct PvTracker<'w, 'a> {
    network: Network<'w>,
    arena: &'a mut NetworkArena,
    buf: &'a mut Buffers,
    config: PvTrackerConfig,
    anti_shake: AntiShake,
    state: Option<Tracked>,
    /// The first box (LiDAR frame of the first scan) and its calibration, for the template view.
    first: Box3,
    first_calib: Option<Calib>,
    first_valid: bool,
    latest_valid: bool,
    /// How many returns the found person has had lately (region-crop units; 0 before the
    /// first found scan), for [`occlusion::thinned`].
    usual_support: f32,
    /// Scans in a row carried through a hole ([`occlusion::MAX_HELD_SCANS`]).
    held: u32,
    /// Scans found in a row (a carried scan neither counts nor breaks the row), see
    /// [`occlusion::MIN_FOUND_IN_ROW`].
    found_in_row: u32,
}

impl<'w, 'a> PvTracker<'w, 'a> {
    /// A tracker over a loaded network, working in `storage`; call [`SingleTracker::init`]
    /// before `update`.
    pub fn new(network: Network<'w>, storage: &'a mut PvStorage, config: PvTrackerConfig) -> Self {
        let PvStorage { arena, buffers } = storage;
        Self {
            network,
            arena,
            buf: buffers,
            config,
            anti_shake: AntiShake::new(config.anti_shake),
            state: None,
            first: Box3::new([0.0; 3], 1.0, 1.0, 1.0, 0.0),
            first_calib: None,
            first_valid: false,
            latest_valid: false,
            usual_support: 0.0,
            held: 0,
            found_in_row: 0,
        }
    }

    /// The settings.
    pub fn config(&self) -> &PvTrackerConfig {
        &self.config
    }

    /// Rebuilds the network's template from the first and the latest template crops.
    fn refresh_template(&mut self) {
        let mut n = 0;
        for (valid, part) in [
            (self.first_valid, &self.buf.first_points),
            (self.latest_valid, &self.buf.latest_points),
        ] {
            if valid {
                self.buf.merged[n..n + NET_TEMPLATE_POINTS].copy_from_slice(part);
                n += NET_TEMPLATE_POINTS;
            }
        }
        let template_box = self.first.enlarged(
            pvtrack_geometry::config::TEMPLATE_SCALE,
            pvtrack_geometry::config::TEMPLATE_OFFSET,
        );
        let view = self.template_view(&template_box);
        self.buf.template.fill(
            &self.buf.merged[..n],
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
            .filter(|_| self.buf.template.has_image)
            .and_then(|calib| View::camera(&calib, &local_box, &self.first.pose()));
        camera.unwrap_or_else(|| {
            let sensor = self.first.to_local(&ORIGIN);
            View::virtual_view(&local_box, &sensor)
        })
    }

    /// Crops the template points of `b` (LiDAR frame) into `out`; false when there are none.
    fn template_crop(&mut self, points: &[Point], b: &Box3, latest: bool) -> bool {
        let written = crop_template(points, b, &mut self.buf.crop).written;
        let out = if latest {
            &mut self.buf.latest_points
        } else {
            &mut self.buf.first_points
        };
        resample(&self.buf.crop[..written], out).is_ok()
    }
}

impl SingleTracker for PvTracker<'_, '_> {
    fn init(&mut self, frame: &Frame<'_>, target: Box3) -> Result<(), TrackError> {
        crate::frame::check_start(&target)?;
        self.anti_shake.reset();
        self.usual_support = 0.0;
        self.held = 0;
        self.found_in_row = 0;
        self.first = target;
        self.first_calib = frame.calib.copied();
        self.first_valid = self.template_crop(frame.points, &target, false);
        self.buf.world = world_around(frame.points, &target);
        self.latest_valid = false;

        // The image template: the camera crop of the first box's template region.
        let template_box = target.enlarged(
            pvtrack_geometry::config::TEMPLATE_SCALE,
            pvtrack_geometry::config::TEMPLATE_OFFSET,
        );
        self.buf.template.has_image = false;
        if let (true, Some(image), Some(calib)) =
            (self.config.ablation.image, frame.image, frame.calib)
        {
            let local_box = template_box.in_frame_of(&target);
            if let Some(rect) =
                View::camera(calib, &local_box, &target.pose()).and_then(|v| v.rect())
            {
                crop_image(
                    &image,
                    &rect,
                    TEMPLATE_IMAGE_SIDE,
                    &mut self.buf.template.image,
                );
                self.buf.template.has_image =
                    shows_something(&self.buf.template.image, self.config.min_image_contrast);
            }
        }
        self.refresh_template();
        self.state = Some(Tracked {
            bbox: target,
            last_time_us: frame.timestamp_us,
            attitude: None,
            ego_step: None,
            measured_step: None,
        });
        Ok(())
    }

    fn update(&mut self, frame: &Frame<'_>, odometry: Option<&Odometry>) -> TrackOutput {
        let Some(prepared) = self.prepare(frame, odometry) else {
            return TrackOutput {
                bbox: Box3::new([0.0; 3], 0.1, 0.1, 0.1, 0.0),
                confidence: 0.0,
                state: TrackState::Lost,
            };
        };
        let proposals = self.infer();
        self.conclude(frame, &prepared, &proposals)
    }
}

/// Where the scan matcher looks for the world's motion around `b` (sensor frame): returns from
/// 0.3 to 3 m above the box's bottom (walls, poles, cars, trunks; not the ground, whose rings
/// move with the sensor), outside 1 m of the box (the person and whoever walks beside them).
fn world_around(points: &[Point], b: &Box3) -> Occupancy {
    let bottom = b.center[2] - 0.5 * b.h;
    Occupancy::around(
        points,
        [b.center[0], b.center[1]],
        bottom + 0.3,
        bottom + 3.0,
        1.0,
    )
}

/// How the world around `b` moved from the scan `earlier` to the scan `later` (both in the
/// sensor frame), as the loop measures it when no odometry is given: a horizontal translation
/// in metres, `None` when the match is refused ([`match_shift`], `max_ambiguity` as
/// [`PvTrackerConfig::match_ambiguity`]). The trainer carries its previous box by it so that
/// training meets the offsets the loop meets.
pub fn world_motion(
    earlier: &[Point],
    later: &[Point],
    b: &Box3,
    max_ambiguity: f32,
) -> Option<Isometry> {
    if !(max_ambiguity > 0.0) {
        return None;
    }
    let [dx, dy] = world_step(
        &world_around(earlier, b),
        &world_around(later, b),
        max_ambiguity,
    )?;
    Some(Isometry::translation(dx, dy, 0.0))
}

/// The translation (x, y, metres) the world made between the grids `earlier` and `later`:
/// `None` when the match is refused, zero when standing still scores within `max_ambiguity`
/// of the best match (the sensor barely moved; the network's view covers the person's own
/// step, and a sub-cell shift would only add the matcher's noise).
fn world_step(earlier: &Occupancy, later: &Occupancy, max_ambiguity: f32) -> Option<[f32; 2]> {
    let shift = match_shift(earlier, later, max_ambiguity)?;
    Some(if shift.at_rest < max_ambiguity {
        shift.metres
    } else {
        [0.0; 2]
    })
}

/// The scan's world step given what was measured now (`measured`, [`world_step`]) and the
/// pace kept so far (`kept`) and measured last (`last`): the measurement when it is the first,
/// or within [`MAX_EGO_STEP_CHANGE`] of the pace or of the last measurement (two in a row
/// confirm a new pace); otherwise, and when the match was refused, the pace kept (a car does
/// not stop or start between two scans).
fn ego_step(
    measured: Option<[f32; 2]>,
    kept: Option<[f32; 2]>,
    last: Option<[f32; 2]>,
) -> Option<[f32; 2]> {
    let near = |a: [f32; 2], b: Option<[f32; 2]>| {
        b.is_some_and(|b| libm::hypotf(a[0] - b[0], a[1] - b[1]) <= MAX_EGO_STEP_CHANGE)
    };
    match measured {
        Some(m) if kept.is_none() || near(m, kept) || near(m, last) => Some(m),
        _ => kept,
    }
}

/// Crops `points` (mapped by `to_local`, sensor → region frame) inside the region's half
/// extents into `out`, keeping an even subset when more than fit. Answers how many were
/// written.
fn crop_region(points: &[Point], to_local: &Isometry, region: &Box3, out: &mut [Point]) -> usize {
    let half = [0.5 * region.l, 0.5 * region.w, 0.5 * region.h];
    // The box that holds the region, axis-aligned in the sensor frame, with a margin for
    // rounding: most of a scan lies outside it and is rejected without the rotation. Only
    // what passes takes the exact test, so the crop is the same.
    let centre = to_local.inverse_transform_point(&nalgebra::Point3::origin());
    let rotation = to_local.rotation.to_rotation_matrix();
    let margin = 0.01 + 1e-5 * (centre.x.abs() + centre.y.abs() + centre.z.abs());
    // Sensor axis i spans Σ_j |R_ji| · half_j of the region (R maps sensor → region).
    let reach: [f32; 3] = core::array::from_fn(|i| {
        (0..3)
            .map(|j| rotation[(j, i)].abs() * half[j])
            .sum::<f32>()
            + margin
    });
    let inside = |p: &Point| -> Option<Point> {
        // NaN or infinite coordinates fail these compares too.
        let near = (p.x - centre.x).abs() <= reach[0]
            && (p.y - centre.y).abs() <= reach[1]
            && (p.z - centre.z).abs() <= reach[2];
        if !near {
            return None;
        }
        let q = p.transformed(to_local);
        let ok =
            q.is_finite() && q.x.abs() <= half[0] && q.y.abs() <= half[1] && q.z.abs() <= half[2];
        ok.then_some(q)
    };
    let total = points.iter().filter(|p| inside(p).is_some()).count();
    let cap = out.len();
    let mut written = 0;
    for (rank, q) in points.iter().filter_map(inside).enumerate() {
        // Even pick: rank r is kept when ⌊r·cap/total⌋ steps (always, when all fit).
        let keep = total <= cap || (rank * cap / total) != ((rank + 1) * cap / total);
        if keep && written < cap {
            out[written] = q;
            written += 1;
        }
    }
    written
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The crop as the exact test alone makes it (no box in front).
    fn crop_exact(points: &[Point], to_local: &Isometry, region: &Box3) -> ([Point; 400], usize) {
        let half = [0.5 * region.l, 0.5 * region.w, 0.5 * region.h];
        let mut out = [Point::default(); 400];
        let mut n = 0;
        for p in points {
            let q = p.transformed(to_local);
            if q.is_finite() && q.x.abs() <= half[0] && q.y.abs() <= half[1] && q.z.abs() <= half[2]
            {
                out[n] = q;
                n += 1;
            }
        }
        (out, n)
    }

    #[test]
    fn the_ego_pace_ignores_one_wrong_match_and_takes_two_that_agree() {
        let pace = Some([1.0, 0.0]);
        // The first measurement sets the pace; a refused match keeps it.
        assert_eq!(ego_step(Some([1.0, 0.0]), None, None), pace);
        assert_eq!(ego_step(None, pace, Some([1.0, 0.0])), pace);
        // One outlier is ignored, a second one next to it confirms the new pace.
        assert_eq!(ego_step(Some([0.0, 1.5]), pace, Some([1.1, 0.0])), pace);
        assert_eq!(
            ego_step(Some([0.1, 1.4]), pace, Some([0.0, 1.5])),
            Some([0.1, 1.4])
        );
        // A small change of pace is followed at once.
        assert_eq!(ego_step(Some([1.2, 0.1]), pace, None), Some([1.2, 0.1]));
    }

    #[test]
    fn the_box_in_front_of_the_crop_never_drops_a_point_inside() {
        // A tilted sensor and a region far away, where rounding is largest; points on a grid
        // from 0.9 to 1.1 times each half extent, so that corners and faces are exactly on the
        // boundary of what is kept.
        let level = crate::Odometry {
            roll: 0.12,
            pitch: -0.08,
            ..Default::default()
        }
        .gravity_alignment();
        let region = Box3::new([70.0, -40.0, 1.5], 1.9, 2.3, 2.9, 0.7);
        let local_to_sensor = level.inverse() * region.pose();
        let to_local = local_to_sensor.inverse();
        let half = [0.5 * region.l, 0.5 * region.w, 0.5 * region.h];
        let steps = [-1.1f32, -1.0, -0.9, 0.0, 0.9, 1.0, 1.1];
        let mut points = [Point::default(); 7 * 7 * 7 + 3];
        let mut i = 0;
        for a in steps {
            for b in steps {
                for c in steps {
                    let local = Point::new(a * half[0], b * half[1], c * half[2], 0.5);
                    points[i] = local.transformed(&local_to_sensor);
                    i += 1;
                }
            }
        }
        points[i] = Point::new(f32::NAN, -40.0, 1.5, 0.0);
        points[i + 1] = Point::new(f32::INFINITY, 0.0, 0.0, 0.0);
        points[i + 2] = Point::new(0.0, 0.0, 0.0, 0.0);

        let (expected, n) = crop_exact(&points, &to_local, &region);
        let mut out = [Point::default(); 400];
        let written = crop_region(&points, &to_local, &region, &mut out);
        // Rounding decides the boundary points either way; the 27 of 0 and ±0.9 are inside for sure.
        assert!(n >= 27, "{n}");
        assert_eq!(written, n);
        assert_eq!(out[..written], expected[..n]);
    }
}
