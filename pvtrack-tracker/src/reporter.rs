//! Turns the tracker's per-scan answers into the link's target-state
//! messages: numbers them and estimates the person's velocity from the
//! change of the box between scans. Firmware, the host replay and the CLI
//! all report through this, so the robot sees the same bytes from each.
//!
//! The link's messages are plain types of their own (`pvtrack-link` links
//! no geometry); the conversions between them and the tracker's types are
//! here.

use pvtrack_geometry::Box3;
use pvtrack_link::{Message, Odometry as WireOdometry, TargetState, WireBox};

use crate::{Odometry, TrackOutput, TrackState};

/// The link's form of a box: its fields, in [`Box3`]'s order.
pub fn wire_box(b: &Box3) -> WireBox {
    WireBox {
        center: b.center,
        w: b.w,
        l: b.l,
        h: b.h,
        yaw: b.yaw,
    }
}

/// The box a [`WireBox`] carries.
pub fn box_from_wire(b: &WireBox) -> Box3 {
    Box3::new(b.center, b.w, b.l, b.h, b.yaw)
}

impl From<TrackState> for pvtrack_link::TrackState {
    fn from(s: TrackState) -> Self {
        match s {
            TrackState::Tracking => Self::Tracking,
            TrackState::Compensating => Self::Compensating,
            TrackState::Lost => Self::Lost,
        }
    }
}

impl From<pvtrack_link::TrackState> for TrackState {
    fn from(s: pvtrack_link::TrackState) -> Self {
        match s {
            pvtrack_link::TrackState::Tracking => Self::Tracking,
            pvtrack_link::TrackState::Compensating => Self::Compensating,
            pvtrack_link::TrackState::Lost => Self::Lost,
        }
    }
}

impl From<WireOdometry> for Odometry {
    /// The planar motion and attitude the tracker uses (vertical velocity
    /// and the time stamp are the caller's to use).
    fn from(o: WireOdometry) -> Self {
        Self {
            vx: o.velocity[0],
            vy: o.velocity[1],
            yaw_rate: o.yaw_rate,
            roll: o.roll,
            pitch: o.pitch,
        }
    }
}

/// The message for one tracker answer: scan number `seq` taken at
/// `time_us`, with the target's estimated `velocity`.
pub fn target_state(
    seq: u32,
    time_us: u64,
    output: &TrackOutput,
    velocity: [f32; 3],
) -> TargetState {
    TargetState {
        seq,
        time_us,
        bbox: wire_box(&output.bbox),
        velocity,
        confidence: output.confidence,
        state: output.state.into(),
    }
}

/// Numbers target states and derives velocities.
#[derive(Clone, Copy, Debug, Default)]
pub struct TargetReporter {
    seq: u32,
    previous: Option<(u64, [f32; 3])>,
}

impl TargetReporter {
    /// A reporter whose first message has sequence number 0.
    pub const fn new() -> Self {
        Self {
            seq: 0,
            previous: None,
        }
    }

    /// The message for `output`, the tracker's answer for the scan taken
    /// at `time_us`. Velocity is the centre's change since the previous
    /// scan (zero for the first, after a clock that did not advance, and
    /// while Lost, where the box is only a guess).
    pub fn report(&mut self, time_us: u64, output: &TrackOutput) -> Message {
        let center = output.bbox.center;
        let mut velocity = [0.0; 3];
        if let Some((t0, c0)) = self.previous {
            let dt = time_us.saturating_sub(t0) as f32 * 1e-6;
            if dt > 0.0 && output.state != TrackState::Lost {
                for k in 0..3 {
                    velocity[k] = (center[k] - c0[k]) / dt;
                }
            }
        }
        if !velocity.iter().all(|v| v.is_finite()) {
            velocity = [0.0; 3];
        }
        self.previous = Some((time_us, center));
        let seq = self.seq;
        self.seq = self.seq.wrapping_add(1);
        Message::Target(target_state(seq, time_us, output, velocity))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pvtrack_link::TrackState as WireState;

    fn out(x: f32, state: TrackState) -> TrackOutput {
        TrackOutput {
            bbox: Box3::new([x, 0.0, 0.0], 0.5, 0.6, 1.7, 0.0),
            confidence: 0.9,
            state,
        }
    }

    #[test]
    fn numbers_messages_and_estimates_velocity() {
        let mut r = TargetReporter::new();
        let Message::Target(a) = r.report(0, &out(1.0, TrackState::Tracking)) else {
            panic!()
        };
        let Message::Target(b) = r.report(100_000, &out(1.15, TrackState::Tracking)) else {
            panic!()
        };
        assert_eq!((a.seq, b.seq), (0, 1));
        assert_eq!(a.velocity, [0.0; 3]);
        assert!((b.velocity[0] - 1.5).abs() < 1e-4, "{:?}", b.velocity);
        let Message::Target(c) = r.report(200_000, &out(5.0, TrackState::Lost)) else {
            panic!()
        };
        assert_eq!(c.velocity, [0.0; 3]);
        assert_eq!(c.state, WireState::Lost);
        // A clock that does not advance gives no velocity, not infinity.
        let Message::Target(d) = r.report(200_000, &out(6.0, TrackState::Tracking)) else {
            panic!()
        };
        assert_eq!(d.velocity, [0.0; 3]);
    }

    #[test]
    fn box_converts_both_ways() {
        let b = Box3::new([1.0, 2.0, 3.0], 0.5, 0.6, 1.8, 0.7);
        assert_eq!(box_from_wire(&wire_box(&b)), b);
    }

    #[test]
    fn tracker_types_convert_to_and_from_the_wire() {
        for s in [
            TrackState::Tracking,
            TrackState::Compensating,
            TrackState::Lost,
        ] {
            assert_eq!(TrackState::from(WireState::from(s)), s);
        }
        let out = TrackOutput {
            bbox: Box3::new([1.0, 2.0, 0.0], 0.5, 0.6, 1.7, 0.3),
            confidence: 0.8,
            state: TrackState::Compensating,
        };
        let t = target_state(4, 400_000, &out, [0.5, 0.0, 0.0]);
        assert_eq!(box_from_wire(&t.bbox), out.bbox);
        assert_eq!(
            (t.seq, t.state, t.confidence),
            (4, WireState::Compensating, 0.8)
        );
        let o = Odometry::from(WireOdometry {
            time_us: 1,
            velocity: [1.0, 0.2, 0.0],
            yaw_rate: 0.1,
            roll: 0.01,
            pitch: 0.02,
        });
        assert_eq!(
            (o.vx, o.vy, o.yaw_rate, o.roll, o.pitch),
            (1.0, 0.2, 0.1, 0.01, 0.02)
        );
    }
}
