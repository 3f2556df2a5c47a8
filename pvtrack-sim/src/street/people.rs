//! How the people of a street scene move: plans of legs (walk along the
//! sidewalk, cross the road, stand and turn) integrated in road coordinates,
//! so they follow the street round its bends; groups walking side by side;
//! passers on a straight line through a sight line.

use core::f32::consts::{FRAC_PI_2, PI};

use crate::shapes::Pose2;
use crate::street::road::Road;
use crate::street::FRAME_PERIOD;

/// Integration steps per frame.
const SUBSTEPS: usize = 5;
/// Fastest a person turns, rad/s.
const TURN_RATE: f32 = 2.0;
/// Fastest a person speeds up or slows down, m/s².
const ACCEL: f32 = 1.2;
/// How hard a walker steers back to its line on the sidewalk (rad per metre off).
const STEER: f32 = 0.6;

/// What a person does during one leg of its plan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Goal {
    /// Walk along the road (`forward`: towards +s) at `speed`, keeping `d`.
    Along {
        /// Towards +s.
        forward: bool,
        /// The line kept, road coordinate d.
        d: f32,
        /// m/s.
        speed: f32,
    },
    /// Walk at `psi` off the road's heading (±π/2: straight across) at
    /// `speed` until d passes `until_d`.
    Cross {
        /// Heading against the road's, radians.
        psi: f32,
        /// m/s.
        speed: f32,
        /// The leg ends where d passes this.
        until_d: f32,
    },
    /// Stand, turning to face `psi` off the road's heading (`None`: as it faces).
    Stand {
        /// The heading to turn to, against the road's.
        psi: Option<f32>,
    },
}

/// One leg: a goal until a time (seconds; a crossing may end sooner).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Leg {
    /// What it does.
    pub goal: Goal,
    /// When the leg ends, seconds.
    pub until: f32,
}

/// Where a person starts: road coordinates, heading against the road's, speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Start {
    /// Along the road, metres.
    pub s: f32,
    /// Left of the centreline, metres.
    pub d: f32,
    /// Heading against the road's, radians.
    pub psi: f32,
    /// Speed, m/s.
    pub speed: f32,
}

/// The world pose of a person following `legs` from `start`, at each of
/// `frames` frames (yaw = where the body faces).
pub fn follow(road: &Road, start: Start, legs: &[Leg], frames: usize) -> Vec<Pose2> {
    let dt = FRAME_PERIOD / SUBSTEPS as f32;
    let (mut s, mut d, mut psi, mut v) = (start.s, start.d, start.psi, start.speed);
    let mut leg = 0;
    let mut out = Vec::with_capacity(frames);
    for k in 0..frames {
        let (x, y, h) = road.at(s, d);
        out.push(Pose2 {
            x,
            y,
            yaw: pvtrack_geometry::wrap_angle(h + psi),
        });
        for sub in 0..SUBSTEPS {
            let t = (k * SUBSTEPS + sub) as f32 * dt;
            while leg + 1 < legs.len() && leg_done(&legs[leg], t, d) {
                leg += 1;
            }
            let (want_psi, want_v) = match legs.get(leg).map(|l| l.goal) {
                Some(Goal::Along {
                    forward,
                    d: line,
                    speed,
                }) => {
                    let (base, sign) = if forward { (0.0, 1.0) } else { (PI, -1.0) };
                    let steer = (STEER * (line - d)).clamp(-0.6, 0.6);
                    (base + sign * steer, speed)
                }
                Some(Goal::Cross { psi, speed, .. }) => (psi, speed),
                Some(Goal::Stand { psi: facing }) => (facing.unwrap_or(psi), 0.0),
                None => (psi, 0.0),
            };
            let turn = pvtrack_geometry::wrap_angle(want_psi - psi);
            psi = pvtrack_geometry::wrap_angle(psi + turn.clamp(-TURN_RATE * dt, TURN_RATE * dt));
            v += (want_v - v).clamp(-ACCEL * dt, ACCEL * dt);
            let stretch = (1.0 - road.curvature(s) * d).max(0.3);
            s += v * psi.cos() * dt / stretch;
            d += v * psi.sin() * dt;
        }
    }
    out
}

/// True once `leg` is over at time `t` with the person at road coordinate `d`.
fn leg_done(leg: &Leg, t: f32, d: f32) -> bool {
    if t >= leg.until {
        return true;
    }
    match leg.goal {
        Goal::Cross { psi, until_d, .. } => {
            if psi.sin() > 0.0 {
                d >= until_d
            } else {
                d <= until_d
            }
        }
        _ => false,
    }
}

/// The members of a group walking (or standing) beside a leader: each at
/// `offsets[i]` = (ahead, left) metres in the leader's body frame, facing as it
/// faces. The leader's own poses come first.
pub fn beside(leader: &[Pose2], offsets: &[(f32, f32)]) -> Vec<Vec<Pose2>> {
    offsets
        .iter()
        .map(|&(ahead, left)| {
            leader
                .iter()
                .map(|p| {
                    let (sin, cos) = p.yaw.sin_cos();
                    Pose2 {
                        x: p.x + cos * ahead - sin * left,
                        y: p.y + sin * ahead + cos * left,
                        yaw: p.yaw,
                    }
                })
                .collect()
        })
        .collect()
}

/// A passer's poses: a straight walk at `speed` along `heading` (world) that
/// passes `through` (world x, y) at time `t0`.
pub fn straight_line(
    through: (f32, f32),
    heading: f32,
    speed: f32,
    t0: f32,
    frames: usize,
) -> Vec<Pose2> {
    let (sin, cos) = heading.sin_cos();
    (0..frames)
        .map(|k| {
            let along = (k as f32 * FRAME_PERIOD - t0) * speed;
            Pose2 {
                x: through.0 + along * cos,
                y: through.1 + along * sin,
                yaw: heading,
            }
        })
        .collect()
}

/// The road-relative heading that faces across the road from the sidewalk on
/// `side` (+1: the left one) towards the other.
pub fn across_from(side: f32) -> f32 {
    -side * FRAC_PI_2
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::street::road::{CrossSection, RoadShape};

    fn road(shape: RoadShape) -> Road {
        let section = CrossSection {
            lane: 3.5,
            lanes: 1,
            parking: 0.0,
            sidewalk: 3.0,
        };
        Road::new(shape, section, -100.0, 200.0)
    }

    #[test]
    fn a_walker_keeps_its_line_round_a_bend_at_its_speed_then_stops() {
        let road = road(RoadShape::Curve { radius: 40.0 });
        let legs = [
            Leg {
                goal: Goal::Along {
                    forward: true,
                    d: -5.0,
                    speed: 1.4,
                },
                until: 5.0,
            },
            Leg {
                goal: Goal::Stand { psi: None },
                until: 100.0,
            },
        ];
        let start = Start {
            s: 0.0,
            d: -5.0,
            psi: 0.0,
            speed: 1.4,
        };
        let poses = follow(&road, start, &legs, 100);
        for k in 1..50 {
            let (a, b) = (poses[k - 1], poses[k]);
            let step = (b.x - a.x).hypot(b.y - a.y);
            assert!((step - 0.14).abs() < 0.01, "frame {k}: {step}");
            let (_, d) = road.locate(b.x, b.y);
            assert!((d + 5.0).abs() < 0.05, "{d}");
        }
        // Stopped within 1.4 / 1.2 s of the leg's end, and still since.
        let (a, b) = (poses[70], poses[99]);
        assert!((b.x - a.x).hypot(b.y - a.y) < 1e-4);
    }

    #[test]
    fn a_crosser_crosses_and_the_group_keeps_its_spacing() {
        let road = road(RoadShape::Straight);
        let legs = [
            Leg {
                goal: Goal::Stand {
                    psi: Some(across_from(1.0)),
                },
                until: 2.0,
            },
            Leg {
                goal: Goal::Cross {
                    psi: across_from(1.0),
                    speed: 1.3,
                    until_d: -4.5,
                },
                until: 100.0,
            },
            Leg {
                goal: Goal::Along {
                    forward: false,
                    d: -4.5,
                    speed: 1.0,
                },
                until: 100.0,
            },
        ];
        let start = Start {
            s: 10.0,
            d: 4.5,
            psi: across_from(1.0),
            speed: 0.0,
        };
        let poses = follow(&road, start, &legs, 150);
        assert!((poses[15].y - 4.5).abs() < 1e-4, "waits at the curb");
        let end = poses[149];
        assert!(end.y < -4.0 && end.x < 5.0, "{end:?}");
        let group = beside(&poses, &[(0.0, 0.8), (0.2, -0.7)]);
        for k in 0..150 {
            for g in &group {
                let dist = (g[k].x - poses[k].x).hypot(g[k].y - poses[k].y);
                assert!((0.5..=1.2).contains(&dist), "{dist}");
            }
        }
        let line = straight_line((0.0, 0.0), 0.5, 1.5, 2.0, 40);
        assert!(line[20].x.abs() < 1e-5 && line[20].y.abs() < 1e-5);
    }
}
