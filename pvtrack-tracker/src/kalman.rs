//! A constant-velocity Kalman filter on the ground plane.

use nalgebra::{Matrix2, Matrix2x4, Matrix4, Vector2, Vector4};
use pvtrack_geometry::Isometry;

/// Noise settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KalmanConfig {
    /// Acceleration noise, m/s² (white-noise acceleration model).
    pub accel_noise: f32,
    /// Measurement noise of a position fix, metres (1 σ).
    pub measurement_noise: f32,
}

impl KalmanConfig {
    /// The defaults, usable in a `static`. A walking person changes speed by
    /// ~1 m/s within a second; a cluster centroid wanders ~10 cm as limbs swing.
    pub const DEFAULT: Self = Self {
        accel_noise: 1.5,
        measurement_noise: 0.12,
    };
}

impl Default for KalmanConfig {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// State (x, y, vx, vy) and its covariance.
#[derive(Clone, Copy, Debug)]
pub struct ConstantVelocity {
    config: KalmanConfig,
    x: Vector4<f32>,
    p: Matrix4<f32>,
}

impl ConstantVelocity {
    /// Starts at `(x, y)` at rest, with a loose velocity prior.
    pub fn new(config: KalmanConfig, x: f32, y: f32) -> Self {
        let s = config.measurement_noise * config.measurement_noise;
        Self {
            config,
            x: Vector4::new(x, y, 0.0, 0.0),
            p: Matrix4::from_diagonal(&Vector4::new(s, s, 1.0, 1.0)),
        }
    }

    /// Position estimate.
    pub fn position(&self) -> (f32, f32) {
        (self.x[0], self.x[1])
    }

    /// Velocity estimate, m/s.
    pub fn velocity(&self) -> (f32, f32) {
        (self.x[2], self.x[3])
    }

    /// 1-σ position uncertainty, metres (the larger axis).
    pub fn position_sigma(&self) -> f32 {
        libm::sqrtf(self.p[(0, 0)].max(self.p[(1, 1)]).max(0.0))
    }

    /// Advances the state by `dt` seconds.
    pub fn predict(&mut self, dt: f32) {
        if !(dt.is_finite() && dt > 0.0) {
            return;
        }
        let f = Matrix4::new(
            1.0, 0.0, dt, 0.0, //
            0.0, 1.0, 0.0, dt, //
            0.0, 0.0, 1.0, 0.0, //
            0.0, 0.0, 0.0, 1.0,
        );
        let q = self.config.accel_noise * self.config.accel_noise;
        let (dt2, dt3, dt4) = (dt * dt, dt * dt * dt, dt * dt * dt * dt);
        let qm = Matrix4::new(
            dt4 / 4.0,
            0.0,
            dt3 / 2.0,
            0.0, //
            0.0,
            dt4 / 4.0,
            0.0,
            dt3 / 2.0, //
            dt3 / 2.0,
            0.0,
            dt2,
            0.0, //
            0.0,
            dt3 / 2.0,
            0.0,
            dt2,
        ) * q;
        self.x = f * self.x;
        self.p = f * self.p * f.transpose() + qm;
    }

    /// Re-expresses the state in a new sensor frame (the robot moved).
    pub fn transform(&mut self, t: &Isometry) {
        let pos = t.transform_point(&nalgebra::Point3::new(self.x[0], self.x[1], 0.0));
        let vel = t.rotation * nalgebra::Vector3::new(self.x[2], self.x[3], 0.0);
        self.x = Vector4::new(pos.x, pos.y, vel.x, vel.y);
        let r = t.rotation.to_rotation_matrix();
        let r2 = Matrix2::new(r[(0, 0)], r[(0, 1)], r[(1, 0)], r[(1, 1)]);
        let mut rot = Matrix4::zeros();
        rot.fixed_view_mut::<2, 2>(0, 0).copy_from(&r2);
        rot.fixed_view_mut::<2, 2>(2, 2).copy_from(&r2);
        self.p = rot * self.p * rot.transpose();
    }

    /// Folds in a position fix. A non-finite fix is ignored.
    pub fn update(&mut self, x: f32, y: f32) {
        if !(x.is_finite() && y.is_finite()) {
            return;
        }
        let h = Matrix2x4::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0);
        let r =
            Matrix2::identity() * (self.config.measurement_noise * self.config.measurement_noise);
        let innovation = Vector2::new(x, y) - h * self.x;
        let s = h * self.p * h.transpose() + r;
        let Some(s_inv) = s.try_inverse() else { return };
        let k = self.p * h.transpose() * s_inv;
        self.x += k * innovation;
        self.p = (Matrix4::identity() - k * h) * self.p;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn learns_constant_velocity() {
        let mut kf = ConstantVelocity::new(KalmanConfig::default(), 0.0, 0.0);
        for i in 1..=30 {
            kf.predict(0.1);
            kf.update(0.15 * i as f32, 0.05 * i as f32);
        }
        let (vx, vy) = kf.velocity();
        assert!((vx - 1.5).abs() < 0.05, "{vx}");
        assert!((vy - 0.5).abs() < 0.05, "{vy}");
        kf.predict(1.0);
        let (x, _) = kf.position();
        assert!((x - 6.0).abs() < 0.1, "{x}");
    }

    #[test]
    fn nan_inputs_are_ignored() {
        let mut kf = ConstantVelocity::new(KalmanConfig::default(), 1.0, 2.0);
        kf.update(f32::NAN, 0.0);
        kf.predict(f32::NAN);
        assert_eq!(kf.position(), (1.0, 2.0));
    }

    #[test]
    fn transform_moves_state_into_new_frame() {
        let mut kf = ConstantVelocity::new(KalmanConfig::default(), 5.0, 0.0);
        // Robot turned left by 90°: a point ahead is now on the right.
        let t = Isometry::rotation(nalgebra::Vector3::z() * core::f32::consts::FRAC_PI_2).inverse();
        kf.transform(&t);
        let (x, y) = kf.position();
        assert!(x.abs() < 1e-5 && (y + 5.0).abs() < 1e-5, "{x} {y}");
    }
}
