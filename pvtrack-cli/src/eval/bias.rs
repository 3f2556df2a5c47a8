//! Where the tracker's centre sits relative to the person's, on average: the systematic part of
//! the centre error, which Success punishes as hard as noise (a 5 cm lean costs a pedestrian's
//! box a fifth of its overlap).

use pvtrack_geometry::Box3;
use serde::Serialize;

use super::TrackletRun;

/// Frames whose horizontal centre error is at least this (metres) are failures, not bias: they
/// are left out of the mean.
pub const ON_TARGET: f32 = 0.5;

/// The mean horizontal centre error (answer − truth) over the frames on target, in metres.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct CentreBias {
    /// Frames averaged (after the first of each tracklet, error below [`ON_TARGET`]).
    pub frames: usize,
    /// Along the heading the tracker held before the scan (the frame the network answers in):
    /// positive ahead of the person.
    pub along: f32,
    /// Across that heading: positive to the person's left.
    pub across: f32,
    /// Toward the sensor, along the line from the person to the LiDAR: positive nearer to it.
    pub toward_sensor: f32,
}

impl CentreBias {
    /// The bias over every frame of `runs` but each tracklet's first (the given box).
    pub fn of_runs(runs: &[TrackletRun]) -> Self {
        let mut sum = Self::default();
        for run in runs {
            for (pair, truth) in run.outputs.windows(2).zip(run.truth.iter().skip(1)) {
                if let Some(e) = frame_error(&pair[0].bbox, &pair[1].bbox, truth) {
                    sum.frames += 1;
                    sum.along += e[0];
                    sum.across += e[1];
                    sum.toward_sensor += e[2];
                }
            }
        }
        let n = sum.frames.max(1) as f32;
        Self {
            along: sum.along / n,
            across: sum.across / n,
            toward_sensor: sum.toward_sensor / n,
            ..sum
        }
    }
}

/// One frame's error [along, across, toward the sensor] of `answer` against `truth`, the
/// heading taken from `previous` (the answer before); `None` off target or not finite.
fn frame_error(previous: &Box3, answer: &Box3, truth: &Box3) -> Option<[f32; 3]> {
    let ex = answer.center[0] - truth.center[0];
    let ey = answer.center[1] - truth.center[1];
    let distance = ex.hypot(ey);
    if distance.is_nan() || distance >= ON_TARGET || !previous.yaw.is_finite() {
        return None;
    }
    let (sin, cos) = previous.yaw.sin_cos();
    let range = truth.center[0].hypot(truth.center[1]);
    // The sensor is the frame's origin; a person on top of it has no direction to it.
    let toward_sensor = if range > 1e-3 {
        -(ex * truth.center[0] + ey * truth.center[1]) / range
    } else {
        0.0
    };
    Some([ex * cos + ey * sin, -ex * sin + ey * cos, toward_sensor])
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use pvtrack_std::kitti::{Category, Tracklet};
    use pvtrack_tracker::{TrackOutput, TrackState};
    use std::time::Duration;

    /// A pedestrian-sized box at (x, y) facing `yaw`.
    pub(in crate::eval) fn person(x: f32, y: f32, yaw: f32) -> Box3 {
        Box3 {
            center: [x, y, -0.9],
            w: 0.6,
            l: 0.8,
            h: 1.7,
            yaw,
        }
    }

    /// A run that answered `answers` (every one Tracking, confidence 1) to `truth`.
    pub(in crate::eval) fn run(truth: Vec<Box3>, answers: Vec<Box3>) -> TrackletRun {
        TrackletRun {
            tracklet: Tracklet {
                scene: 0,
                track_id: 1,
                category: Category::Pedestrian,
                frames: Vec::new(),
            },
            in_view: vec![false; truth.len()],
            truth,
            outputs: answers
                .into_iter()
                .map(|bbox| TrackOutput {
                    bbox,
                    confidence: 1.0,
                    state: TrackState::Tracking,
                })
                .collect(),
            tracker_time: Duration::ZERO,
        }
    }

    #[test]
    fn a_lean_behind_and_right_is_measured_in_the_heading_frame() {
        // Walking along +y (heading π/2) away from the sensor at the origin; every answer 4 cm
        // behind (−y) and 3 cm to the right (+x) of the person.
        let yaw = core::f32::consts::FRAC_PI_2;
        let truth: Vec<_> = (0..5)
            .map(|i| person(0.0, 5.0 + 0.1 * i as f32, yaw))
            .collect();
        let answers = truth
            .iter()
            .map(|t| person(t.center[0] + 0.03, t.center[1] - 0.04, yaw))
            .collect();
        let bias = CentreBias::of_runs(&[run(truth, answers)]);
        assert_eq!(bias.frames, 4);
        assert!((bias.along + 0.04).abs() < 1e-5, "{bias:?}");
        assert!((bias.across + 0.03).abs() < 1e-5, "{bias:?}");
        assert!((bias.toward_sensor - 0.04).abs() < 1e-5, "{bias:?}");
    }

    #[test]
    fn failures_and_the_given_box_are_left_out() {
        let truth: Vec<_> = (0..4).map(|i| person(10.0, i as f32, 0.0)).collect();
        let mut answers = truth.clone();
        answers[0].center[0] += 0.2; // the given box: never counted
        answers[1].center[0] += 0.1;
        answers[2].center[0] += 3.0; // lost: not bias
        answers[3].center[1] = f32::NAN;
        let bias = CentreBias::of_runs(&[run(truth, answers)]);
        assert_eq!(bias.frames, 1);
        assert!((bias.along - 0.1).abs() < 1e-5, "{bias:?}");
        assert!((bias.toward_sensor + 0.1 * 10.0 / 10.0f32.hypot(1.0)).abs() < 1e-5);
    }

    #[test]
    fn no_frame_on_target_is_a_zero_bias_of_zero_frames() {
        let truth = vec![person(5.0, 0.0, 0.0); 3];
        let answers = vec![person(9.0, 0.0, 0.0); 3];
        assert_eq!(
            CentreBias::of_runs(&[run(truth, answers)]),
            CentreBias::default()
        );
    }
}
