//! Training samples as Open3DSOT makes them, with the network's inputs built by the tracker's
//! own code (`PvTracker::prepare_at`), so training sees exactly what tracking feeds it:
//! - the template is the first box's crop plus the previous box's crop (the previous box
//!   slightly perturbed, as the tracker's own previous answer would be);
//! - the search region is centred on a box perturbed around the truth: half the samples by
//!   Gaussian noise around the current truth, half around the previous truth carried over by
//!   the odometry, or without odometry by the world's motion around it as the loop measures it
//!   (`world_motion`): the offset the tracker really meets from one scan to the next;
//! - augmentation: a small tilt of the scan about the target (platform shake), point dropout,
//!   colour jitter of the camera crops, and whole inputs or stages dropped so the runtime
//!   ablation switches meet inputs the model has seen; optionally the whole sample mirrored
//!   left-right (`Augment::mirror`, [`super::flip`]); optionally a second person pasted beside
//!   the target (`Augment::distractor`, [`super::distractor`]).

use pvtrack_geometry::{wrap_angle, Box3, Isometry, Point};
use pvtrack_nn::Weights;
use pvtrack_tracker::network::{
    container_len, random_init, write_container, BranchInput, Network, Stages,
};
use pvtrack_tracker::pvtrack::{world_motion, PvStorage, PvTracker, PvTrackerConfig};
use pvtrack_tracker::{Frame, ImageView, SingleTracker};

use super::data::{TrackFrame, Tracklet};
use super::distractor;
use super::flip::mirrored_frame;
use super::TrainError;
use crate::network::{BranchKind, BranchTensors};
use crate::rng::SplitMix64;
use crate::weights_file::AlignedBytes;

/// The truth in the search region's canonical frame: what the losses aim at.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Target {
    /// The box centre.
    pub center: [f32; 3],
    /// Heading relative to the region's (the network answers a yaw relative to it).
    pub yaw: f32,
    /// `d = √(w² + l²)`, the scale of horizontal offsets in the losses.
    pub diagonal: f32,
    /// The box height, the scale of vertical offsets.
    pub height: f32,
    /// The box itself, in the region's frame.
    pub bbox: Box3,
}

/// One sample: both branches' inputs, the stages to run, the truth.
#[derive(Debug)]
pub struct Sample {
    /// Search branch inputs.
    pub search: BranchTensors,
    /// Template branch inputs.
    pub template: BranchTensors,
    /// Stages this sample runs.
    pub stages: Stages,
    /// What the losses aim at.
    pub target: Target,
}

/// How samples are drawn and augmented.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Augment {
    /// σ of the search box's offset from the truth: x and y (m), yaw (rad).
    pub offset_sigma: [f32; 2],
    /// σ of the template's previous box around the truth (m).
    pub template_sigma: f32,
    /// Largest tilt of the scan about the target (rad).
    pub tilt: f32,
    /// Largest fraction of points dropped.
    pub dropout: f32,
    /// Colour jitter: largest relative gain change and offset (normalised units).
    pub jitter: [f32; 2],
    /// Probability that a sample has no camera at all.
    pub no_image: f32,
    /// Probability that a sample runs without the point stage.
    pub no_points: f32,
    /// Probability that a sample runs without the SPVT.
    pub no_spvt: f32,
    /// Probability that a sample's frames are mirrored left-right ([`super::flip`]). At 0 no
    /// draw is made, so the samples are those of a run without the option.
    pub mirror: f32,
    /// Probability that a second person is pasted 0.55–1.2 m beside the target in the search
    /// scan: another tracklet's, from a frame where the LiDAR saw it with about as many points
    /// ([`super::distractor`]). At 0 no draw is made.
    pub distractor: f32,
}

impl Augment {
    /// Training.
    pub const TRAIN: Self = Self {
        offset_sigma: [0.3, 0.09],
        template_sigma: 0.05,
        tilt: 0.05,
        dropout: 0.3,
        jitter: [0.2, 0.2],
        no_image: 0.2,
        no_points: 0.1,
        no_spvt: 0.1,
        mirror: 0.0,
        distractor: 0.0,
    };

    /// Validation: the same perturbation of the search box, nothing else.
    pub const VALIDATE: Self = Self {
        offset_sigma: [0.3, 0.09],
        template_sigma: 0.0,
        tilt: 0.0,
        dropout: 0.0,
        jitter: [0.0, 0.0],
        no_image: 0.0,
        no_points: 0.0,
        no_spvt: 0.0,
        mirror: 0.0,
        distractor: 0.0,
    };
}

/// A uniform draw in `[0, 1)`.
pub(super) fn unit(rng: &mut SplitMix64) -> f32 {
    rng.uniform(0.5) + 0.5
}

/// A standard normal draw (Box–Muller).
fn normal(rng: &mut SplitMix64) -> f32 {
    let u1 = unit(rng).max(1e-7);
    let u2 = unit(rng);
    libm::sqrtf(-2.0 * libm::logf(u1)) * libm::cosf(core::f32::consts::TAU * u2)
}

/// Whether a draw in `[0, 1)` falls under `p`.
fn chance(rng: &mut SplitMix64, p: f32) -> bool {
    unit(rng) < p
}

fn perturbed(b: &Box3, rng: &mut SplitMix64, xy: f32, yaw: f32) -> Box3 {
    Box3 {
        center: [
            b.center[0] + xy * normal(rng),
            b.center[1] + xy * normal(rng),
            b.center[2],
        ],
        yaw: wrap_angle(b.yaw + yaw * normal(rng)),
        ..*b
    }
}

/// The frame's points and `extra`, after dropout and a tilt about the target's centre.
fn augmented_points(
    f: &TrackFrame,
    extra: &[Point],
    rng: &mut SplitMix64,
    a: &Augment,
) -> Vec<Point> {
    let keep = 1.0 - unit(rng) * a.dropout;
    let (roll, pitch) = (rng.uniform(a.tilt), rng.uniform(a.tilt));
    let c = f.truth.center;
    let about = Isometry::translation(c[0], c[1], c[2])
        * Isometry::rotation(nalgebra::Vector3::new(roll, pitch, 0.0))
        * Isometry::translation(-c[0], -c[1], -c[2]);
    let mut out = Vec::with_capacity(f.points.len() + extra.len());
    for p in f.points.iter().chain(extra) {
        if keep < 1.0 && unit(rng) >= keep {
            continue;
        }
        out.push(p.transformed(&about));
    }
    out
}

fn frame_of<'a>(f: &'a TrackFrame, points: &'a [Point]) -> Frame<'a> {
    Frame {
        points,
        image: f
            .image
            .as_ref()
            .and_then(|im| ImageView::new(im.width, im.height, &im.pixels).ok()),
        calib: f.calib.as_ref(),
        timestamp_us: f.timestamp_us,
    }
}

fn jittered(image: &[f32], rng: &mut SplitMix64, jitter: [f32; 2]) -> Vec<f32> {
    let gain: [f32; 3] = core::array::from_fn(|_| 1.0 + rng.uniform(jitter[0]));
    let offset: [f32; 3] = core::array::from_fn(|_| rng.uniform(jitter[1]));
    image
        .iter()
        .enumerate()
        .map(|(i, v)| v * gain[i % 3] + offset[i % 3])
        .collect()
}

/// Makes samples with a tracker over throw-away weights (only its input preparation runs).
pub struct SampleMaker<'w, 'a> {
    tracker: Box<PvTracker<'w, 'a>>,
}

/// Runs `f` with a [`SampleMaker`] (one per worker thread: it holds about 450 KiB).
pub fn with_sample_maker<R>(
    f: impl FnOnce(&mut SampleMaker<'_, '_>) -> R,
) -> Result<R, TrainError> {
    let mut bytes = vec![0u8; container_len()];
    let len = write_container(&mut bytes, random_init(0)).map_err(TrainError::network)?;
    let aligned = AlignedBytes::new(&bytes[..len]);
    let weights = Weights::open(aligned.as_bytes()).map_err(TrainError::network)?;
    let network = Network::load(&weights).map_err(TrainError::network)?;
    let mut storage = Box::new(PvStorage::new());
    let tracker = Box::new(PvTracker::new(
        network,
        &mut storage,
        PvTrackerConfig::DEFAULT,
    ));
    Ok(f(&mut SampleMaker { tracker }))
}

impl SampleMaker<'_, '_> {
    /// The sample for frame `t ≥ 1` of `tracklet`; `None` when the tracker refuses its first
    /// box or there is no such frame. `donors` are the tracklets a pasted neighbour may come
    /// from (`Augment::distractor`).
    pub fn make(
        &mut self,
        tracklet: &Tracklet,
        t: usize,
        donors: &[Tracklet],
        rng: &mut SplitMix64,
        augment: &Augment,
    ) -> Result<Option<Sample>, TrainError> {
        let (Some(first), Some(previous), Some(current)) = (
            tracklet.frames.first(),
            t.checked_sub(1).and_then(|p| tracklet.frames.get(p)),
            tracklet.frames.get(t),
        ) else {
            return Ok(None);
        };
        let mirrored;
        let (first, previous, current) = if augment.mirror > 0.0 && chance(rng, augment.mirror) {
            mirrored = [first, previous, current].map(mirrored_frame);
            (&mirrored[0], &mirrored[1], &mirrored[2])
        } else {
            (first, previous, current)
        };
        if self
            .tracker
            .init(&frame_of(first, &first.points), first.truth)
            .is_err()
        {
            return Ok(None);
        }
        let template_box = perturbed(&previous.truth, rng, augment.template_sigma, 0.0);
        self.tracker
            .set_latest_template(&previous.points, &template_box);

        let [xy, yaw] = augment.offset_sigma;
        let reference = if chance(rng, 0.5) {
            perturbed(&current.truth, rng, xy, yaw)
        } else {
            // Where the tracker would look: the previous truth, moved by the ego-motion, or
            // without odometry by the world's motion around it, as the loop does.
            let dt = current.timestamp_us.saturating_sub(previous.timestamp_us) as f32 * 1e-6;
            let motion = match &current.odometry {
                Some(odom) => Some(odom.previous_to_current(dt)),
                None => world_motion(
                    &previous.points,
                    &current.points,
                    &previous.truth,
                    PvTrackerConfig::DEFAULT.match_ambiguity,
                ),
            };
            let carried = motion.map_or(previous.truth, |m| previous.truth.transformed(&m));
            perturbed(&carried, rng, xy / 3.0, yaw / 3.0)
        };
        let neighbour = if augment.distractor > 0.0 && chance(rng, augment.distractor) {
            distractor::neighbour(donors, tracklet, current, rng)
        } else {
            Vec::new()
        };
        let points = augmented_points(current, &neighbour, rng, augment);
        let frame = frame_of(current, &points);
        let prepared = self
            .tracker
            .prepare_at(&frame, reference, current.odometry.as_ref());

        let stages = Stages {
            points: !chance(rng, augment.no_points),
            spvt: !chance(rng, augment.no_spvt),
        };
        let with_image = !chance(rng, augment.no_image);
        let (search, template) = self.tracker.inputs();
        let jitter = |image: Option<&[f32]>, rng: &mut SplitMix64| {
            image
                .filter(|_| with_image)
                .map(|im| jittered(im, rng, augment.jitter))
        };
        let (search_image, template_image) =
            (jitter(search.image, rng), jitter(template.image, rng));
        let search = BranchInput {
            image: search_image.as_deref(),
            ..search
        };
        let template = BranchInput {
            image: template_image.as_deref(),
            ..template
        };
        let search = BranchTensors::prepare(&search, BranchKind::Search, stages.points)?;
        let template = BranchTensors::prepare(&template, BranchKind::Template, stages.points)?;

        let to_local = prepared.local_to_sensor().inverse();
        let truth = current.truth;
        let c = Point::new(truth.center[0], truth.center[1], truth.center[2], 0.0)
            .transformed(&to_local);
        let rel_yaw = wrap_angle(truth.yaw - prepared.region().yaw);
        let target = Target {
            center: [c.x, c.y, c.z],
            yaw: rel_yaw,
            diagonal: libm::sqrtf(truth.w * truth.w + truth.l * truth.l).max(1e-3),
            height: truth.h.max(1e-3),
            bbox: Box3 {
                center: [c.x, c.y, c.z],
                yaw: rel_yaw,
                ..truth
            },
        };
        Ok(Some(Sample {
            search,
            template,
            stages,
            target,
        }))
    }
}
