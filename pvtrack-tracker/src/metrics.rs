//! One Pass Evaluation (OPE) metrics, computed as Open3DSOT computes them.
//!
//! Success: the area under "fraction of frames with 3D IoU ≥ t" for 21
//! thresholds `t` evenly spaced over [0, 1], by the trapezoid rule, × 100.
//! Precision: the same over "fraction of frames with centre distance ≤ t" for
//! `t` over [0, 2 m], × 100 / 2. Frames are pooled over every tracklet fed in;
//! the caller feeds frame 0 too (the given box, IoU 1, distance 0).
//!
//! Instead of storing every frame's value, [`Ope`] keeps one counter per
//! threshold, so it needs no allocation and a fixed 2 × 21 words.

/// Number of thresholds on each curve (Open3DSOT's `n = 21`).
pub const THRESHOLDS: usize = 21;
/// Upper end of the IoU axis.
pub const MAX_OVERLAP: f32 = 1.0;
/// Upper end of the distance axis, metres.
pub const MAX_DISTANCE: f32 = 2.0;

/// The `i`-th of [`THRESHOLDS`] evenly spaced values over `[0, max]`.
pub fn threshold(i: usize, max: f32) -> f32 {
    max * i as f32 / (THRESHOLDS - 1) as f32
}

/// Accumulates Success and Precision over any number of frames.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Ope {
    frames: u32,
    /// `success_hits[i]`: frames whose IoU ≥ threshold i.
    success_hits: [u32; THRESHOLDS],
    /// `precision_hits[i]`: frames whose centre distance ≤ threshold i.
    precision_hits: [u32; THRESHOLDS],
}

impl Ope {
    /// An empty accumulator.
    pub const fn new() -> Self {
        Self {
            frames: 0,
            success_hits: [0; THRESHOLDS],
            precision_hits: [0; THRESHOLDS],
        }
    }

    /// Adds one frame's 3D IoU and centre distance (metres). A NaN counts as
    /// a miss on both curves (a NaN never compares true), as in Open3DSOT.
    pub fn add(&mut self, iou: f32, distance: f32) {
        self.frames = self.frames.saturating_add(1);
        for i in 0..THRESHOLDS {
            self.success_hits[i] += u32::from(iou >= threshold(i, MAX_OVERLAP));
            self.precision_hits[i] += u32::from(distance <= threshold(i, MAX_DISTANCE));
        }
    }

    /// Adds every frame counted by `other` (pooling tracklets).
    pub fn merge(&mut self, other: &Ope) {
        self.frames = self.frames.saturating_add(other.frames);
        for i in 0..THRESHOLDS {
            self.success_hits[i] = self.success_hits[i].saturating_add(other.success_hits[i]);
            self.precision_hits[i] = self.precision_hits[i].saturating_add(other.precision_hits[i]);
        }
    }

    /// Frames counted so far.
    pub fn frames(&self) -> u32 {
        self.frames
    }

    /// The success curve: fraction of frames with IoU ≥ each threshold.
    pub fn success_curve(&self) -> [f32; THRESHOLDS] {
        self.curve(&self.success_hits)
    }

    /// The precision curve: fraction of frames with distance ≤ each threshold.
    pub fn precision_curve(&self) -> [f32; THRESHOLDS] {
        self.curve(&self.precision_hits)
    }

    /// Success, 0–100 (0 when no frame was counted, as Open3DSOT answers).
    pub fn success(&self) -> f32 {
        trapezoid(&self.success_curve(), MAX_OVERLAP) * 100.0 / MAX_OVERLAP
    }

    /// Precision, 0–100 (0 when no frame was counted).
    pub fn precision(&self) -> f32 {
        trapezoid(&self.precision_curve(), MAX_DISTANCE) * 100.0 / MAX_DISTANCE
    }

    fn curve(&self, hits: &[u32; THRESHOLDS]) -> [f32; THRESHOLDS] {
        let mut out = [0.0; THRESHOLDS];
        if self.frames > 0 {
            for (o, &h) in out.iter_mut().zip(hits) {
                *o = h as f32 / self.frames as f32;
            }
        }
        out
    }
}

/// Trapezoid-rule integral of `y` sampled at evenly spaced points over `[0, max]`.
fn trapezoid(y: &[f32; THRESHOLDS], max: f32) -> f32 {
    let dx = max / (THRESHOLDS - 1) as f32;
    y.windows(2).map(|w| 0.5 * (w[0] + w[1]) * dx).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() < 1e-4
    }

    #[test]
    fn empty_is_zero() {
        let m = Ope::new();
        assert_eq!(m.success(), 0.0);
        assert_eq!(m.precision(), 0.0);
    }

    #[test]
    fn perfect_frames_score_100() {
        let mut m = Ope::new();
        for _ in 0..5 {
            m.add(1.0, 0.0);
        }
        assert!(close(m.success(), 100.0));
        assert!(close(m.precision(), 100.0));
    }

    #[test]
    fn single_frame_hand_computed() {
        // IoU 0.5: curve is 1 for t = 0..0.5 (11 points), 0 after.
        // Trapezoids: 10 full steps of 0.05 plus half of the step 0.5→0.55
        // = 0.5 + 0.025 = 0.525 → 52.5.
        // Distance 0.3 m: curve 0 at t = 0, 0.1, 0.2; 1 from 0.3 to 2.0.
        // Area = half step (0.2→0.3) 0.05 + 17 full steps × 0.1 = 1.75,
        // × 100 / 2 = 87.5.
        let mut m = Ope::new();
        m.add(0.5, 0.3);
        assert!(close(m.success(), 52.5), "{}", m.success());
        assert!(close(m.precision(), 87.5), "{}", m.precision());
    }

    #[test]
    fn pooled_frames_average_curves() {
        // Two frames: IoU 1.0 (area 1.0) and IoU 0.0 (curve 1 only at t = 0,
        // area 0.025). Pooled curve is their mean: (1.0 + 0.025) / 2.
        // Distances: 0 (area 2.0) and 3 m (curve 0 everywhere, area 0):
        // pooled area 1.0 → 50.
        let mut a = Ope::new();
        a.add(1.0, 0.0);
        let mut b = Ope::new();
        b.add(0.0, 3.0);
        a.merge(&b);
        assert_eq!(a.frames(), 2);
        assert!(close(a.success(), 51.25), "{}", a.success());
        assert!(close(a.precision(), 50.0), "{}", a.precision());
    }

    #[test]
    fn nan_counts_as_miss() {
        let mut m = Ope::new();
        m.add(f32::NAN, f32::NAN);
        assert_eq!(m.success(), 0.0);
        assert_eq!(m.precision(), 0.0);
        assert_eq!(m.frames(), 1);
    }

    #[test]
    fn boundary_thresholds_are_inclusive() {
        // IoU exactly 0.25 counts at t = 0.25; distance exactly 1.0 counts at t = 1.0.
        let mut m = Ope::new();
        m.add(0.25, 1.0);
        let s = m.success_curve();
        assert_eq!(s[5], 1.0);
        assert_eq!(s[6], 0.0);
        let p = m.precision_curve();
        assert_eq!(p[9], 0.0);
        assert_eq!(p[10], 1.0);
    }
}
