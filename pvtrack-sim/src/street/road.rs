//! The street's road: a centreline of piecewise constant curvature, its cross
//! section (lanes, parking strips, sidewalks), and road coordinates (s along
//! the centreline, d to its left) that sidewalks and lanes are laid out in.

use core::f32::consts::PI;

use crate::shapes::Pose2;

/// Centreline samples are this far apart, metres.
const STEP: f32 = 0.5;

/// The centreline's shape.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RoadShape {
    /// Straight.
    Straight,
    /// One long curve of constant radius (metres), turning left when positive.
    Curve {
        /// Signed radius, metres (positive: turns left).
        radius: f32,
    },
    /// Straight, then a bend of `turn` radians (positive: left) on `radius`
    /// metres starting at `start` metres along, then straight again.
    Bend {
        /// Where the bend starts, metres along the centreline.
        start: f32,
        /// Radius of the bend, metres.
        radius: f32,
        /// How far the road turns, radians (positive: left).
        turn: f32,
    },
}

impl RoadShape {
    /// Curvature (1/m, positive: left) at `s` metres along.
    fn curvature(&self, s: f32) -> f32 {
        match *self {
            Self::Straight => 0.0,
            Self::Curve { radius } => 1.0 / radius,
            Self::Bend {
                start,
                radius,
                turn,
            } => {
                let length = turn.abs() * radius;
                if (start..start + length).contains(&s) {
                    turn.signum() / radius
                } else {
                    0.0
                }
            }
        }
    }

    /// How far the centreline turns from `a` to `b` metres along (`a` ≤ `b`),
    /// radians (positive: left): the curvature's exact integral, so a bend
    /// that ends between two samples still turns by its whole angle.
    fn turn_between(&self, a: f32, b: f32) -> f32 {
        match *self {
            Self::Straight => 0.0,
            Self::Curve { radius } => (b - a) / radius,
            Self::Bend {
                start,
                radius,
                turn,
            } => {
                let end = start + turn.abs() * radius;
                let overlap = (b.min(end) - a.max(start)).max(0.0);
                turn.signum() * overlap / radius
            }
        }
    }

    /// A one-word name and the shape's figures, for the scene description.
    pub fn describe(&self) -> String {
        match *self {
            Self::Straight => "straight".to_string(),
            Self::Curve { radius } => format!("curve (radius {radius:.0} m)"),
            Self::Bend {
                start,
                radius,
                turn,
            } => format!(
                "bend ({:.0} deg on radius {radius:.0} m, from {start:.0} m)",
                turn.to_degrees()
            ),
        }
    }
}

/// The road's cross section, metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CrossSection {
    /// Width of one lane.
    pub lane: f32,
    /// Lanes each way.
    pub lanes: u32,
    /// Width of the parking strip on each side (0: none).
    pub parking: f32,
    /// Width of each sidewalk, from the curb.
    pub sidewalk: f32,
}

impl CrossSection {
    /// Curb to curb over two: the road's half width.
    pub fn half_width(&self) -> f32 {
        self.lanes as f32 * self.lane + self.parking
    }

    /// The centre of lane `i` (0 = next to the centreline) on the right
    /// (`side` −1, driving along +s) or the left (+1, driving along −s).
    pub fn lane_center(&self, side: f32, i: u32) -> f32 {
        side * (i as f32 + 0.5) * self.lane
    }
}

/// A road: its centreline, sampled, and cross section.
#[derive(Clone, Debug)]
pub struct Road {
    /// The centreline's shape.
    pub shape: RoadShape,
    /// The cross section.
    pub section: CrossSection,
    /// `s` of the first sample.
    s0: f32,
    /// (x, y, heading) every [`STEP`] metres from `s0`.
    samples: Vec<(f32, f32, f32)>,
}

impl Road {
    /// The road of `shape` and `section`, sampled over `s0 … s1` metres along
    /// (widened to hold 0: the world origin is at s = 0, heading +x).
    pub fn new(shape: RoadShape, section: CrossSection, s0: f32, s1: f32) -> Self {
        let s0 = (s0.min(0.0) / STEP).floor() * STEP;
        let origin = (-s0 / STEP).round() as usize;
        let n = origin + (s1.max(0.0) / STEP).ceil() as usize + 1;
        let mut samples = vec![(0.0f32, 0.0f32, 0.0f32); n];
        // Integrate from s = 0 both ways: the heading exactly, the position
        // along the step's mean heading.
        let at = |i: usize| s0 + i as f32 * STEP;
        for i in origin + 1..n {
            let turn = shape.turn_between(at(i - 1), at(i));
            let (x, y, h) = samples[i - 1];
            let mid = h + 0.5 * turn;
            samples[i] = (x + STEP * mid.cos(), y + STEP * mid.sin(), h + turn);
        }
        for i in (0..origin).rev() {
            let turn = shape.turn_between(at(i), at(i + 1));
            let (x, y, h) = samples[i + 1];
            let mid = h - 0.5 * turn;
            samples[i] = (x - STEP * mid.cos(), y - STEP * mid.sin(), h - turn);
        }
        Self {
            shape,
            section,
            s0,
            samples,
        }
    }

    /// Curvature at `s`, 1/m.
    pub fn curvature(&self, s: f32) -> f32 {
        self.shape.curvature(s)
    }

    /// The world point `d` metres left of the centreline at `s` metres along,
    /// and the centreline's heading there; past the sampled range the end
    /// samples are continued straight.
    pub fn at(&self, s: f32, d: f32) -> (f32, f32, f32) {
        let f = (s - self.s0) / STEP;
        let last = self.samples.len() - 1;
        let i = (f.floor().max(0.0) as usize).min(last.saturating_sub(1));
        let t = f - i as f32;
        let (x0, y0, h0) = self.samples[i];
        let (x1, y1, h1) = self.samples[(i + 1).min(last)];
        let (x, y, h) = if (0.0..=1.0).contains(&t) || last == 0 {
            (x0 + t * (x1 - x0), y0 + t * (y1 - y0), h0 + t * (h1 - h0))
        } else {
            // Beyond an end: straight on from the nearer end sample.
            let (ex, ey, eh, over) = if t < 0.0 {
                (x0, y0, h0, t * STEP)
            } else {
                (x1, y1, h1, (t - 1.0) * STEP)
            };
            (ex + over * eh.cos(), ey + over * eh.sin(), eh)
        };
        (x - d * h.sin(), y + d * h.cos(), h)
    }

    /// The pose at (`s`, `d`) facing along +s (`forward`) or −s.
    pub fn pose(&self, s: f32, d: f32, forward: bool) -> Pose2 {
        let (x, y, h) = self.at(s, d);
        Pose2 {
            x,
            y,
            yaw: pvtrack_geometry::wrap_angle(if forward { h } else { h + PI }),
        }
    }

    /// Road coordinates (s, d) of a world point near the sampled range: the
    /// nearest sample, refined along its tangent.
    pub fn locate(&self, x: f32, y: f32) -> (f32, f32) {
        let (mut best, mut best_d2) = (0, f32::MAX);
        for (i, &(sx, sy, _)) in self.samples.iter().enumerate() {
            let d2 = (sx - x).powi(2) + (sy - y).powi(2);
            if d2 < best_d2 {
                (best, best_d2) = (i, d2);
            }
        }
        let (sx, sy, h) = self.samples[best];
        let (dx, dy) = (x - sx, y - sy);
        let along = dx * h.cos() + dy * h.sin();
        let left = -dx * h.sin() + dy * h.cos();
        (self.s0 + best as f32 * STEP + along, left)
    }

    /// Poses along the centreline every 2 m over `s0 … s1` (what the roadside is laid out along).
    pub fn centreline(&self, s0: f32, s1: f32) -> Vec<Pose2> {
        let n = ((s1 - s0) / 2.0).ceil().max(1.0) as usize;
        (0..=n)
            .map(|i| self.pose(s0 + 2.0 * i as f32, 0.0, true))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn section() -> CrossSection {
        CrossSection {
            lane: 3.5,
            lanes: 1,
            parking: 2.0,
            sidewalk: 3.0,
        }
    }

    #[test]
    fn a_bend_turns_by_its_angle_and_road_coordinates_invert() {
        let shape = RoadShape::Bend {
            start: 20.0,
            radius: 30.0,
            turn: PI / 2.0,
        };
        let road = Road::new(shape, section(), -50.0, 150.0);
        let (x, y, h) = road.at(0.0, 0.0);
        assert!(x.abs() < 1e-4 && y.abs() < 1e-4 && h.abs() < 1e-6);
        let (_, _, h_end) = road.at(120.0, 0.0);
        assert!((h_end - PI / 2.0).abs() < 1e-3, "{h_end}");
        // The bend's far end: 20 m straight, then a quarter circle of radius 30.
        let end = 20.0 + 30.0 * PI / 2.0;
        let (x, y, _) = road.at(end, 0.0);
        assert!(
            (x - 50.0).abs() < 0.05 && (y - 30.0).abs() < 0.05,
            "{x} {y}"
        );
        for (s, d) in [(-30.0, 4.0), (10.0, -6.0), (40.0, 5.5), (100.0, -3.0)] {
            let (x, y, _) = road.at(s, d);
            let (s2, d2) = road.locate(x, y);
            assert!(
                (s2 - s).abs() < 0.05 && (d2 - d).abs() < 0.05,
                "{s} {d}: {s2} {d2}"
            );
        }
        // Past the sampled range the road goes on straight.
        let (x, y, h) = road.at(-70.0, 0.0);
        assert!((x + 70.0).abs() < 1e-3 && y.abs() < 1e-3 && h.abs() < 1e-6);
        assert_eq!(section().half_width(), 5.5);
        assert_eq!(section().lane_center(-1.0, 0), -1.75);
    }
}
