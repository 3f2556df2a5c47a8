//! Odometry and IMU as a platform reports them: exact, or with the errors of
//! real wheel odometry and a MEMS IMU.
//!
//! # The noise model ([`OdometryNoise`])
//!
//! Drawn once per scene (the errors a platform carries through a drive):
//! - **speed scale**: the wheel speeds read ×(1 + s), s normal with σ = 1.5 %
//!   clamped to ±4 %: tyre radius, pressure and load change the rolling
//!   radius by a few percent, and wheel odometry calibrated once does not follow.
//! - **yaw-rate bias**: 0.2–0.7 °/s of either sign: what a consumer MEMS gyro
//!   keeps after its turn-on calibration (data sheets give ±0.5 °/s and more
//!   over temperature).
//! - **roll / pitch bias**: normal with σ = 0.3° each: the IMU's mounting
//!   misalignment to the LiDAR and the attitude filter's steady error.
//! - **latency**: 10–50 ms: the IMU's filter, the bus (CAN at 100 Hz gives
//!   10 ms alone) and time stamping; every reading is the truth that long
//!   before the scan it is filed under.
//!
//! Drawn per reading (white): speed σ = 2 % of the speed + 0.02 m/s (encoder
//! quantisation, wheel slip), sideways speed σ = 0.02 m/s, yaw rate σ =
//! 0.15 °/s, roll and pitch σ = 0.4° (an attitude filter mistakes
//! accelerations for tilt), so roll and pitch are off by about 0.5° in all,
//! as the issue that asked for this model put it.
//!
//! Every draw is a hash of (seed, what, frame), so a noisy log is as
//! reproducible as an exact one.

use core::f32::consts::PI;

use crate::rng::Rng;

/// Odometry and IMU at one LiDAR frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Odometry {
    /// Time, seconds.
    pub time: f64,
    /// Forward speed in the body frame, m/s.
    pub vx: f32,
    /// Leftward speed in the body frame, m/s.
    pub vy: f32,
    /// Yaw rate, rad/s.
    pub yaw_rate: f32,
    /// IMU roll (about +x), radians.
    pub roll: f32,
    /// IMU pitch (about +y, positive = nose down), radians.
    pub pitch: f32,
    /// World pose of the LiDAR: x, y, z (metres), yaw (radians). Always the
    /// truth at `time`, also in a noisy log (the tracker is not given it).
    pub pose: [f32; 4],
}

/// What odometry a simulated platform writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum OdometryMode {
    /// None at all (KITTI's car: no `odometry/` file).
    None,
    /// The true motion and attitude.
    Exact,
    /// With the errors of [`OdometryNoise`].
    Noisy,
}

named_kinds!(OdometryMode, "odometry", "odometry", [
    None => "none",
    Exact => "exact",
    Noisy => "noisy",
]);

/// White speed noise: this share of the speed…
const SPEED_NOISE_SHARE: f32 = 0.02;
/// …plus this floor, m/s.
const SPEED_NOISE_FLOOR: f32 = 0.02;
/// White sideways-speed noise, m/s.
const LATERAL_NOISE: f32 = 0.02;
/// White yaw-rate noise, degrees per second.
const YAW_RATE_NOISE_DEG: f32 = 0.15;
/// White roll and pitch noise, degrees.
const ATTITUDE_NOISE_DEG: f32 = 0.4;

/// One scene's odometry errors (see the module docs for the model and its figures).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OdometryNoise {
    seed: u64,
    /// Wheel-speed scale error: speeds read ×(1 + `speed_scale`).
    pub speed_scale: f32,
    /// Gyro bias, rad/s.
    pub yaw_rate_bias: f32,
    /// Roll bias, radians.
    pub roll_bias: f32,
    /// Pitch bias, radians.
    pub pitch_bias: f32,
    /// Latency, seconds: each reading is the truth this long before its scan.
    pub latency_s: f64,
}

impl OdometryNoise {
    /// The errors of a platform under `seed`.
    pub fn draw(seed: u64) -> Self {
        let mut rng = Rng::new(&[seed, 0x0D0_B1A5]);
        let speed_scale = (0.015 * rng.normal()).clamp(-0.04, 0.04);
        let sign = if rng.chance(0.5) { 1.0 } else { -1.0 };
        let yaw_rate_bias = sign * rng.range(0.2, 0.7) * PI / 180.0;
        let roll_bias = (0.3 * rng.normal()).to_radians();
        let pitch_bias = (0.3 * rng.normal()).to_radians();
        let latency_s = f64::from(rng.range(0.010, 0.050));
        Self {
            seed,
            speed_scale,
            yaw_rate_bias,
            roll_bias,
            pitch_bias,
            latency_s,
        }
    }

    /// What the platform reports for frame `k` at time `t`, given the true
    /// odometry at any time (`truth`): the truth `latency_s` earlier (not
    /// before 0), scaled, biased and noised; time and pose stay the truth at `t`.
    pub fn measure(&self, k: usize, t: f64, truth: impl Fn(f64) -> Odometry) -> Odometry {
        let now = truth(t);
        let late = truth((t - self.latency_s).max(0.0));
        let mut rng = Rng::new(&[self.seed, 0x0D0_5A3E, k as u64]);
        let vx = late.vx * (1.0 + self.speed_scale)
            + (SPEED_NOISE_SHARE * late.vx.abs() + SPEED_NOISE_FLOOR) * rng.normal();
        let vy = late.vy * (1.0 + self.speed_scale) + LATERAL_NOISE * rng.normal();
        let yaw_rate =
            late.yaw_rate + self.yaw_rate_bias + YAW_RATE_NOISE_DEG.to_radians() * rng.normal();
        let roll = late.roll + self.roll_bias + ATTITUDE_NOISE_DEG.to_radians() * rng.normal();
        let pitch = late.pitch + self.pitch_bias + ATTITUDE_NOISE_DEG.to_radians() * rng.normal();
        Odometry {
            vx,
            vy,
            yaw_rate,
            roll,
            pitch,
            ..now
        }
    }

    /// The drawn errors as `key = value` lines (units in the keys).
    pub fn describe(&self) -> String {
        format!(
            "odometry_speed_scale = {}\nodometry_yaw_rate_bias_dps = {}\n\
             odometry_roll_bias_deg = {}\nodometry_pitch_bias_deg = {}\nodometry_latency_s = {}\n",
            self.speed_scale,
            self.yaw_rate_bias.to_degrees(),
            self.roll_bias.to_degrees(),
            self.pitch_bias.to_degrees(),
            self.latency_s,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::SimError;

    /// A platform turning at 0.2 rad/s while its speed ramps 1 m/s per second.
    fn truth(t: f64) -> Odometry {
        Odometry {
            time: t,
            vx: 5.0 + t as f32,
            vy: 0.0,
            yaw_rate: 0.2,
            roll: 0.01,
            pitch: -0.02,
            pose: [t as f32, 0.0, 1.0, 0.0],
        }
    }

    #[test]
    fn noise_is_biased_late_and_of_the_stated_size_and_repeats() {
        let noise = OdometryNoise::draw(7);
        assert!((0.010..=0.050).contains(&noise.latency_s));
        let bias = noise.yaw_rate_bias.to_degrees().abs();
        assert!((0.2..=0.7).contains(&bias), "{bias}");
        assert!(noise.speed_scale.abs() <= 0.04);
        let n = 4000;
        let (mut dv, mut dw, mut dr) = (0.0f64, 0.0f64, Vec::new());
        for k in 0..n {
            let t = 1.0 + k as f64 * 0.1 / n as f64;
            let m = noise.measure(k, t, truth);
            assert_eq!((m.time, m.pose), (t, truth(t).pose));
            assert_eq!(m, noise.measure(k, t, truth));
            // Against the truth `latency` earlier, scaled.
            let late = truth(t - noise.latency_s);
            dv += f64::from(m.vx - late.vx * (1.0 + noise.speed_scale));
            dw += f64::from(m.yaw_rate - late.yaw_rate);
            dr.push(f64::from(m.roll - late.roll - noise.roll_bias));
        }
        assert!((dv / n as f64).abs() < 0.01, "speed noise is not zero-mean");
        let mean_w = (dw / n as f64).to_degrees();
        assert!((mean_w - f64::from(noise.yaw_rate_bias.to_degrees())).abs() < 0.02);
        let sd = (dr.iter().map(|d| d * d).sum::<f64>() / n as f64).sqrt();
        assert!((sd.to_degrees() - 0.4).abs() < 0.03, "{}", sd.to_degrees());
        // Another scene, other errors.
        assert_ne!(OdometryNoise::draw(8), noise);
    }

    #[test]
    fn modes_parse_by_name_and_refuse_others_by_name() {
        for (i, name) in OdometryMode::NAMES.iter().enumerate() {
            assert_eq!(name.parse::<OdometryMode>().unwrap(), OdometryMode::ALL[i]);
            assert_eq!(OdometryMode::ALL[i].to_string(), *name);
        }
        let err = "gps".parse::<OdometryMode>().unwrap_err();
        assert!(matches!(
            err,
            SimError::BadParameter {
                name: "odometry",
                ..
            }
        ));
        assert!(
            err.to_string().contains("known: none, exact, noisy"),
            "{err}"
        );
    }
}
