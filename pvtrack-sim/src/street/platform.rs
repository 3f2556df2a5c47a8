//! The ego platform of a street scene: a car in its lane (standing,
//! cruising, accelerating, braking, stopping and going, changing lanes) or a
//! slow robot on the sidewalk; its pose, true odometry and attitude at any time.

use core::f32::consts::TAU;

use crate::odometry::Odometry;
use crate::rng::Rng;
use crate::shapes::Pose2;
use crate::street::road::Road;

/// Kinematics step, seconds.
const DT: f64 = 0.01;

/// What carries the sensors.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Platform {
    /// A car in its lane.
    Car,
    /// A slow robot on the sidewalk (walking pace, a trot's shake).
    Robot,
}

impl Platform {
    /// The name written into the scene description.
    pub fn name(self) -> &'static str {
        match self {
            Self::Car => "car",
            Self::Robot => "robot",
        }
    }

    /// Footprint (length, width) and the clearance others keep from it, metres.
    pub fn footprint(self) -> (f32, f32, f32) {
        match self {
            Self::Car => (4.6, 1.85, 0.8),
            Self::Robot => (0.9, 0.6, 0.5),
        }
    }
}

/// How the platform's speed changes over the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SpeedProfile {
    /// Still all along (a car at a light).
    Standing,
    /// At `speed` throughout, give or take 3 %.
    Cruise,
    /// From `from` × speed, pulling away at `rate` m/s² from `at` seconds.
    Accelerate {
        /// Share of the speed it starts at.
        from: f32,
        /// When it starts to pull away, seconds.
        at: f32,
        /// Acceleration, m/s².
        rate: f32,
    },
    /// From the speed, braking at `rate` m/s² from `at` seconds down to `to` × speed.
    Brake {
        /// Share of the speed it ends at (0: a stop).
        to: f32,
        /// When it starts to brake, seconds.
        at: f32,
        /// Deceleration, m/s².
        rate: f32,
    },
    /// Braking to a stop at `at`, waiting `wait` seconds, pulling away again.
    StopAndGo {
        /// When it starts to brake, seconds.
        at: f32,
        /// How long it stands, seconds.
        wait: f32,
        /// Deceleration and acceleration, m/s².
        rate: f32,
    },
}

impl SpeedProfile {
    /// The name written into the scene description.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Standing => "standing",
            Self::Cruise => "cruise",
            Self::Accelerate { .. } => "accelerate",
            Self::Brake { .. } => "brake",
            Self::StopAndGo { .. } => "stop-and-go",
        }
    }

    /// The speed the platform is steered towards at time `t`, and the rate
    /// (m/s²) it may change by; `speed` is the scene's cruise speed.
    fn target(&self, speed: f32, t: f32) -> (f32, f32) {
        match *self {
            Self::Standing => (0.0, 1.0),
            Self::Cruise => (speed, 1.0),
            Self::Accelerate { from, at, rate } => {
                (if t < at { from * speed } else { speed }, rate)
            }
            Self::Brake { to, at, rate } => (if t < at { speed } else { to * speed }, rate),
            Self::StopAndGo { at, wait, rate } => {
                let stopped = at + speed / rate.max(0.1);
                let go = !(at..stopped + wait).contains(&t);
                (if go { speed } else { 0.0 }, rate)
            }
        }
    }

    /// The speed at time 0.
    fn initial(&self, speed: f32) -> f32 {
        match *self {
            Self::Standing => 0.0,
            Self::Accelerate { from, .. } => from * speed,
            _ => speed,
        }
    }
}

/// The platform's drive, as drawn for a scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drive {
    /// What it is.
    pub platform: Platform,
    /// How its speed changes.
    pub profile: SpeedProfile,
    /// Its cruise speed, m/s.
    pub speed: f32,
    /// Road coordinate d it starts at (its lane, or its place on the sidewalk).
    pub lateral: f32,
    /// A lane change: (start time, s; the lateral offset it moves to) over 3.5 s.
    pub lane_change: Option<(f32, f32)>,
    /// Shake amplitude (roll; pitch swings 0.6 of it at twice the rate), degrees.
    pub shake_deg: f32,
    /// Shake frequency, Hz.
    pub shake_hz: f32,
}

/// One kinematics step of the platform.
#[derive(Clone, Copy, Debug)]
struct State {
    s: f32,
    v: f32,
    accel: f32,
    pose: Pose2,
}

/// The platform's motion over a scene, integrated every 10 ms.
#[derive(Clone, Debug)]
pub struct EgoTrack {
    drive: Drive,
    seed: u64,
    states: Vec<State>,
    /// Road vibration of a car: (amplitude rad, frequency Hz, phase) for roll and pitch.
    vibration: [(f32, f32, f32); 2],
}

/// Pitch per m/s² of braking (nose down), degrees: a car dips about 1° under a firm stop.
const PITCH_PER_ACCEL_DEG: f32 = 0.25;
/// Roll per m/s² of lateral acceleration (leaning out of the turn), degrees.
const ROLL_PER_ACCEL_DEG: f32 = 0.4;
/// Time constant of the speed's smoothing (drive-train and brake lag), seconds.
const SPEED_LAG: f32 = 0.4;

impl EgoTrack {
    /// The drive over `duration` seconds along `road`; `seed` fixes its vibration.
    pub fn new(drive: Drive, road: &Road, duration: f64, seed: u64) -> Self {
        let steps = (duration / DT).ceil() as usize + 12;
        let mut rng = Rng::new(&[seed, 0xE60_71B]);
        let vibration = [
            (
                rng.range(0.03, 0.12).to_radians(),
                rng.range(1.2, 2.0),
                rng.range(0.0, TAU),
            ),
            (
                rng.range(0.03, 0.12).to_radians(),
                rng.range(2.2, 3.5),
                rng.range(0.0, TAU),
            ),
        ];
        let weave = (rng.range(0.2, 0.5), rng.range(0.0, TAU));
        let dt = DT as f32;
        let mut raw = drive.profile.initial(drive.speed);
        let mut v = raw;
        let mut s = 0.0f32;
        let mut states = Vec::with_capacity(steps);
        for i in 0..steps {
            let t = i as f32 * dt;
            let stretch = (1.0 - road.curvature(s) * drive.lateral).max(0.3);
            let d = lateral_at(&drive, t, s, weave);
            let ds = v * dt / stretch;
            let d_next = lateral_at(&drive, t + dt, s + ds, weave);
            let (x, y, h) = road.at(s, d);
            // Heading off the road's by the sideways motion (none when still).
            let yaw = h + (d_next - d).atan2((ds * stretch).max(1e-4));
            let cruise = if drive.profile == SpeedProfile::Cruise {
                1.0 + 0.03 * (0.4 * t + weave.1).sin()
            } else {
                1.0
            };
            let (target, rate) = drive.profile.target(drive.speed * cruise, t);
            raw += (target - raw).clamp(-rate * dt, rate * dt);
            let accel = (raw - v) / SPEED_LAG;
            states.push(State {
                s,
                v,
                accel,
                pose: Pose2 {
                    x,
                    y,
                    yaw: pvtrack_geometry::wrap_angle(yaw),
                },
            });
            v = (v + accel * dt).max(0.0);
            s += v * dt / (1.0 - road.curvature(s) * d).max(0.3);
        }
        Self {
            drive,
            seed,
            states,
            vibration,
        }
    }

    /// The drive.
    pub fn drive(&self) -> &Drive {
        &self.drive
    }

    fn state(&self, t: f64) -> &State {
        let i = (t.max(0.0) / DT).round() as usize;
        &self.states[i.min(self.states.len() - 1)]
    }

    /// The sensor's world pose at time `t` (the world: road coordinates' frame).
    pub fn pose(&self, t: f64) -> Pose2 {
        self.state(t).pose
    }

    /// Road coordinate s at time `t`.
    pub fn s(&self, t: f64) -> f32 {
        self.state(t).s
    }

    /// Speed at time `t`, m/s.
    pub fn speed(&self, t: f64) -> f32 {
        self.state(t).v
    }

    /// The body's roll and pitch at time `t`, radians (pitch positive = nose
    /// down): a car leans out of turns, dips when braking and squats when
    /// pulling away, over a little road vibration; a robot shakes with its trot.
    pub fn attitude(&self, t: f64) -> (f32, f32) {
        let tf = t as f32;
        if self.drive.platform == Platform::Robot {
            let w = TAU * self.drive.shake_hz;
            let amp = self.drive.shake_deg.to_radians();
            return (amp * (w * tf).sin(), 0.6 * amp * (2.0 * w * tf + 0.7).sin());
        }
        let st = self.state(t);
        let yaw_rate = self.true_odometry(t).yaw_rate;
        let lateral = st.v * yaw_rate;
        let [(ar, fr, pr), (ap, fp, pp)] = self.vibration;
        let roll = (ROLL_PER_ACCEL_DEG * lateral).to_radians() + ar * (TAU * fr * tf + pr).sin();
        let pitch =
            -(PITCH_PER_ACCEL_DEG * st.accel).to_radians() + ap * (TAU * fp * tf + pp).sin();
        (roll, pitch)
    }

    /// The true odometry at time `t`: body-frame velocity and yaw rate over
    /// ±50 ms, attitude, and the sensor's world pose at `mount` metres up.
    pub fn true_odometry(&self, t: f64) -> Odometry {
        let t0 = (t - 0.05).max(0.0);
        let (a, b) = (self.state(t0).pose, self.state(t + 0.05).pose);
        let span = (t + 0.05 - t0) as f32;
        let now = self.state(t).pose;
        let (sin, cos) = now.yaw.sin_cos();
        let (dx, dy) = (b.x - a.x, b.y - a.y);
        let yaw_rate = pvtrack_geometry::wrap_angle(b.yaw - a.yaw) / span;
        Odometry {
            time: t,
            vx: (cos * dx + sin * dy) / span,
            vy: (-sin * dx + cos * dy) / span,
            yaw_rate,
            roll: 0.0,
            pitch: 0.0,
            pose: [now.x, now.y, 0.0, now.yaw],
        }
    }

    /// [`EgoTrack::true_odometry`] with the attitude filled in and the pose's
    /// height `mount` metres above the road.
    pub fn odometry(&self, t: f64, mount: f32) -> Odometry {
        let (roll, pitch) = self.attitude(t);
        let mut o = self.true_odometry(t);
        o.roll = roll;
        o.pitch = pitch;
        o.pose[2] = mount;
        o
    }

    /// The seed the track was made under.
    pub fn seed(&self) -> u64 {
        self.seed
    }
}

/// The platform's road coordinate d at time `t`, `s` metres along: its lane,
/// a lane change (smoothstep over 3.5 s; drawn only for a cruising car), or a
/// robot's gentle weave on the sidewalk (by distance: none while it stands).
fn lateral_at(drive: &Drive, t: f32, s: f32, weave: (f32, f32)) -> f32 {
    let mut d = drive.lateral;
    if let Some((t0, to)) = drive.lane_change {
        let u = ((t - t0) / 3.5).clamp(0.0, 1.0);
        d += (to - drive.lateral) * u * u * (3.0 - 2.0 * u);
    }
    if drive.platform == Platform::Robot {
        d += weave.0 * (0.25 * s + weave.1).sin();
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::street::road::{CrossSection, RoadShape};

    fn road() -> Road {
        let section = CrossSection {
            lane: 3.5,
            lanes: 1,
            parking: 2.0,
            sidewalk: 3.0,
        };
        Road::new(RoadShape::Straight, section, -50.0, 400.0)
    }

    fn car(profile: SpeedProfile) -> Drive {
        Drive {
            platform: Platform::Car,
            profile,
            speed: 12.0,
            lateral: -1.75,
            lane_change: None,
            shake_deg: 0.0,
            shake_hz: 2.0,
        }
    }

    #[test]
    fn a_braking_car_slows_to_a_stop_and_dips_its_nose() {
        let profile = SpeedProfile::Brake {
            to: 0.0,
            at: 2.0,
            rate: 4.0,
        };
        let ego = EgoTrack::new(car(profile), &road(), 10.0, 3);
        assert!((ego.speed(1.0) - 12.0).abs() < 0.05);
        assert!(ego.speed(9.0) < 0.01, "{}", ego.speed(9.0));
        // 12 m/s for 2 s, then about 12²/(2·4) = 18 m of braking.
        let stop = ego.pose(9.5).x;
        assert!((stop - 24.0 - 18.0).abs() < 6.0, "{stop}");
        let (_, pitch) = ego.attitude(4.0);
        assert!(pitch.to_degrees() > 0.5, "{}", pitch.to_degrees());
        let o = ego.odometry(1.0, 1.7);
        assert!((o.vx - 12.0).abs() < 0.05 && o.vy.abs() < 1e-3 && o.pose[2] == 1.7);
    }

    #[test]
    fn a_lane_change_moves_the_car_sideways_and_turns_it_a_little() {
        let mut drive = car(SpeedProfile::Cruise);
        drive.lane_change = Some((1.0, -5.25));
        let ego = EgoTrack::new(drive, &road(), 8.0, 3);
        assert!((ego.pose(0.5).y + 1.75).abs() < 1e-3);
        assert!((ego.pose(6.0).y + 5.25).abs() < 1e-3);
        let mid = ego.pose(2.75);
        assert!(mid.yaw < -0.05 && mid.yaw > -0.3, "{}", mid.yaw);
    }
}
