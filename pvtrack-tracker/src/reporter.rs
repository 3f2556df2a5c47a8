//! Turns the tracker's per-scan answers into the link's target-state
//! messages: numbers them and estimates the person's velocity from the
//! change of the box between scans. Firmware, the host replay and the CLI
//! all report through this, so the robot sees the same bytes from each.

use crate::link::{Message, TargetState};
use crate::{TrackOutput, TrackState};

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
        Message::Target(TargetState::from_output(seq, time_us, output, velocity))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::TrackState as WireState;
    use pvtrack_geometry::Box3;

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
}
