//! Anti-shake proposal compensation (the paper's Table I).
//!
//! Keeps the last [`HISTORY`] confident centres and the last [`HISTORY`]
//! responses of every scan. When the best response of a scan falls below
//! `omega × mean(recent responses)`, the target is taken as missing: each
//! further scan the search region around the target's guessed centre grows by
//! `n·S + 2·size`, where `n` counts the missing scans and `S` is the distance
//! the target covered over the history, until the response recovers — or,
//! after `max_missing` scans, the target is Lost (the region then stops
//! growing and goes back to the last sighting, and the search goes on there,
//! so a person who reappears is found again).
//!
//! Three departures from the letter of Table I (why, and what each was measured to do:
//! `docs/loop-rules.md`, "Anti-shake compensation"):
//! - the responses of missed scans enter the mean too. A shake is a sudden drop and is
//!   compensated; a response that stays low (a person half hidden in a crowd) pulls the mean
//!   down and is accepted again after a few scans, instead of freezing the box until the
//!   target is Lost;
//! - a missing person is carried at their recent pace, damped ([`AntiShake::step`]);
//! - the region grows to at most 6 m ([`AntiShakeConfig::max_extent`]), not 12.

use heapless::HistoryBuf;
use pvtrack_geometry::{Box3, Isometry, Vec3};

/// Scans of history kept (the paper's 10).
pub const HISTORY: usize = 10;

/// Factor on the carried step per scan already missed: the total carry is at most
/// `1 / (1 - CARRY_DAMPING)` = 10 steps.
pub const CARRY_DAMPING: f32 = 0.9;

/// Tunables of the compensation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AntiShakeConfig {
    /// Response threshold Ω, as a fraction of the mean recent response.
    pub omega: f32,
    /// Floor of the speed term S, metres. The paper writes `max{5, …}`
    /// without a unit; read as decimetres this is 0.5 m, the only reading
    /// that keeps the region human-scaled at 10 Hz.
    pub min_speed: f32,
    /// Missing scans after which the state is Lost.
    pub max_missing: u32,
    /// Largest region edge, metres: bounds the work and the false matches. The network is
    /// trained on regions of about 5 m; a 12 m region is four times sparser than anything it
    /// has seen.
    pub max_extent: f32,
}

impl AntiShakeConfig {
    /// The defaults, usable in a `static`.
    pub const DEFAULT: Self = Self {
        omega: 0.5,
        min_speed: 0.5,
        max_missing: 20,
        max_extent: 6.0,
    };
}

impl Default for AntiShakeConfig {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// The compensation state.
#[derive(Clone, Debug)]
pub struct AntiShake {
    config: AntiShakeConfig,
    /// Confident centres (current scan frame), each with the seconds since the confident
    /// scan before it: scans dropped or missed in between make a gap the pace must span.
    centers: HistoryBuf<(Vec3, f32), HISTORY>,
    /// Seconds since the last confident centre.
    since_found: f32,
    /// Every scan's best response (0 for none), found or missed.
    responses: HistoryBuf<f32, HISTORY>,
    missing: u32,
}

impl AntiShake {
    /// An empty history.
    pub const fn new(config: AntiShakeConfig) -> Self {
        Self {
            config,
            centers: HistoryBuf::new(),
            responses: HistoryBuf::new(),
            since_found: 0.0,
            missing: 0,
        }
    }

    /// Forgets everything (a new target).
    pub fn reset(&mut self) {
        *self = Self::new(self.config);
    }

    /// Scans missed in a row so far (the paper's `n`).
    pub fn missing(&self) -> u32 {
        self.missing
    }

    /// Whether `missing` has passed the limit.
    pub fn is_lost(&self) -> bool {
        self.missing > self.config.max_missing
    }

    /// Whether `response` is strong enough to count as the target found.
    /// With no history yet, any positive finite response is.
    pub fn accepts(&self, response: f32) -> bool {
        if !response.is_finite() || response <= 0.0 {
            return false;
        }
        if self.responses.is_empty() {
            return true;
        }
        let mean = self.responses.iter().sum::<f32>() / self.responses.len() as f32;
        response >= self.config.omega * mean
    }

    /// Records a confident scan: the target's centre and response; `dt` is the time since the
    /// previous scan, seconds.
    pub fn record_found(&mut self, center: Vec3, response: f32, dt: f32) {
        let interval = self.since_found + finite_non_negative(dt);
        self.centers.write((center, interval));
        self.since_found = 0.0;
        self.record_response(response);
        self.missing = 0;
    }

    /// Records a scan where the target was not found, with the best (rejected)
    /// response of the scan, 0 when there was none; `dt` as for [`Self::record_found`].
    pub fn record_missing(&mut self, response: f32, dt: f32) {
        self.since_found += finite_non_negative(dt);
        self.record_response(response);
        self.missing = self.missing.saturating_add(1);
    }

    fn record_response(&mut self, response: f32) {
        let finite = if response.is_finite() {
            response.max(0.0)
        } else {
            0.0
        };
        self.responses.write(finite);
    }

    /// Moves the stored centres into the current scan's frame (ego-motion).
    pub fn transform(&mut self, t: &Isometry) {
        // The ring has no mutable view: write the moved centres back in age order.
        let before = self.centers.clone();
        self.centers.clear();
        for &(c, interval) in before.oldest_ordered() {
            self.centers
                .write((t.transform_point(&c.into()).coords, interval));
        }
    }

    /// The speed term S: the path length over the history, floored.
    pub fn speed(&self) -> f32 {
        let mut path = 0.0;
        let ordered = self.centers.oldest_ordered();
        for ((a, _), (b, _)) in ordered.clone().zip(ordered.skip(1)) {
            path += (b - a).norm();
        }
        path.max(self.config.min_speed)
    }

    /// The last confident centre (current frame), if any.
    pub fn last_seen(&self) -> Option<Vec3> {
        self.centers.recent().map(|&(c, _)| c)
    }

    /// The person's ground velocity over the history, metres per second (z kept still): zero
    /// with fewer than two confident centres or no time between them.
    pub fn velocity(&self) -> Vec3 {
        let (Some(&(newest, _)), Some(&(oldest, _))) =
            (self.centers.recent(), self.centers.oldest())
        else {
            return Vec3::zeros();
        };
        // The oldest centre's own interval reaches before the history.
        let span: f32 = self
            .centers
            .oldest_ordered()
            .skip(1)
            .map(|&(_, dt)| dt)
            .sum();
        let mut velocity = (newest - oldest) / span;
        velocity.z = 0.0;
        if span > 0.0 && velocity.iter().all(|v| v.is_finite()) {
            velocity
        } else {
            Vec3::zeros()
        }
    }

    /// Where the person walks in the `dt` seconds of this scan: the [`Self::velocity`] over
    /// the history, at most `max_speed` metres per second, damped by [`CARRY_DAMPING`] for
    /// every scan missed before this one (so the whole carry of a missing person stays within
    /// a few steps of the last sighting: nobody is seen walking straight forever).
    pub fn step(&self, dt: f32, max_speed: f32) -> Vec3 {
        let mut velocity = self.velocity();
        let speed = velocity.norm();
        if speed > max_speed {
            velocity *= max_speed / speed;
        }
        let earlier = self.missing.saturating_sub(1);
        velocity * finite_non_negative(dt) * libm::powf(CARRY_DAMPING, earlier as f32)
    }

    /// The search box for the next scan while compensating: `last` (already
    /// in the current frame) grown to `n·S + 2·size` on each axis, capped at
    /// `max_extent`, and never smaller than `normal` (the ordinary region).
    pub fn region(&self, last: &Box3, normal: &Box3) -> Box3 {
        let grow = self.missing.min(self.config.max_missing) as f32 * self.speed();
        let cap = self.config.max_extent;
        let edge = |size: f32, normal: f32| (grow + 2.0 * size).max(normal).min(cap.max(normal));
        Box3 {
            w: edge(last.w, normal.w),
            l: edge(last.l, normal.l),
            h: edge(last.h, normal.h),
            ..*last
        }
    }
}

/// `x`, or 0 where it is negative or not a number.
fn finite_non_negative(x: f32) -> f32 {
    if x.is_finite() && x > 0.0 {
        x
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn person() -> Box3 {
        Box3::new([5.0, 0.0, 0.0], 0.5, 0.8, 1.8, 0.0)
    }

    #[test]
    fn first_response_is_accepted_then_threshold_applies() {
        let mut a = AntiShake::new(AntiShakeConfig::default());
        assert!(a.accepts(0.2));
        a.record_found(Vec3::zeros(), 0.8, 0.1);
        a.record_found(Vec3::zeros(), 0.6, 0.1);
        // mean 0.7, Ω 0.5 → threshold 0.35
        assert!(a.accepts(0.36));
        assert!(!a.accepts(0.34));
        assert!(!a.accepts(f32::NAN));
        assert!(!a.accepts(0.0));
    }

    #[test]
    fn speed_is_path_length_with_floor() {
        let mut a = AntiShake::new(AntiShakeConfig::default());
        assert_eq!(a.speed(), 0.5);
        for i in 0..12 {
            a.record_found(Vec3::new(0.2 * i as f32, 0.0, 0.0), 1.0, 0.1);
        }
        // Ring holds the last 10 centres: 9 steps of 0.2 m.
        assert!((a.speed() - 1.8).abs() < 1e-5, "{}", a.speed());
    }

    #[test]
    fn region_grows_with_missing_scans_and_is_capped() {
        let mut a = AntiShake::new(AntiShakeConfig::default());
        for i in 0..10 {
            a.record_found(Vec3::new(0.1 * i as f32, 0.0, 0.0), 1.0, 0.1);
        }
        let normal = person().enlarged(1.25, 2.0);
        let r0 = a.region(&person(), &normal);
        assert_eq!(r0.w, normal.w); // n = 0: 2·w is smaller than the normal region
                                    // S = 9 steps × 0.1 m = 0.9 m; the edge is n·S + 2·l = n·0.9 + 1.6,
                                    // but never below the normal region's edge.
        let expected = |n: u32| (n as f32 * 0.9 + 1.6).max(normal.l);
        for n in 1..=4 {
            a.record_missing(0.0, 0.1);
            let l = a.region(&person(), &normal).l;
            assert!((l - expected(n)).abs() < 1e-5, "n = {n}: {l}");
        }
        assert!(
            a.region(&person(), &normal).l > normal.l,
            "region must outgrow the normal one"
        );
        for _ in 0..100 {
            a.record_missing(0.0, 0.1);
        }
        assert!(a.is_lost());
        assert_eq!(a.region(&person(), &normal).l, 6.0);
    }

    #[test]
    fn found_resets_missing() {
        let mut a = AntiShake::new(AntiShakeConfig::default());
        a.record_missing(0.0, 0.1);
        a.record_missing(0.0, 0.1);
        assert_eq!(a.missing(), 2);
        a.record_found(Vec3::zeros(), 1.0, 0.1);
        assert_eq!(a.missing(), 0);
    }

    #[test]
    fn sudden_drop_is_rejected_but_a_lasting_low_response_is_accepted_again() {
        let mut a = AntiShake::new(AntiShakeConfig::default());
        for _ in 0..HISTORY {
            a.record_found(Vec3::zeros(), 0.9, 0.1);
        }
        // 0.3 after 0.9s is a shake: rejected.
        assert!(!a.accepts(0.3));
        let mut rejected = 0;
        while !a.accepts(0.3) {
            a.record_missing(0.3, 0.1);
            rejected += 1;
            assert!(
                rejected < HISTORY,
                "a steady response must be accepted again"
            );
        }
        // Mean after k lows: ((10 - k)·0.9 + k·0.3)/10 ≤ 0.6 first at k = 5.
        assert_eq!(rejected, 5);
        assert_eq!(a.missing(), 5);
        // A NaN response counts as none and does not poison the mean.
        a.record_missing(f32::NAN, 0.1);
        assert!(a.accepts(0.3));
    }

    #[test]
    fn missing_person_is_carried_at_their_pace_damped_and_capped() {
        let mut a = AntiShake::new(AntiShakeConfig::default());
        assert_eq!(a.step(0.1, 3.0), Vec3::zeros(), "no history, no motion");
        assert_eq!(a.last_seen(), None);
        // 1 m/s along x, rising (which the ground pace ignores).
        for i in 0..4 {
            a.record_found(Vec3::new(0.1 * i as f32, 0.0, 0.05 * i as f32), 1.0, 0.1);
        }
        assert_eq!(a.last_seen(), Some(Vec3::new(0.3, 0.0, 0.15)));
        a.record_missing(0.0, 0.1);
        let first = a.step(0.1, 3.0);
        assert!(
            (first - Vec3::new(0.1, 0.0, 0.0)).norm() < 1e-6,
            "{first:?}: z stays"
        );
        assert!((a.step(0.1, 0.5).norm() - 0.05).abs() < 1e-6, "capped");
        a.record_missing(0.0, 0.1);
        assert!((a.step(0.1, 3.0).x - 0.1 * CARRY_DAMPING).abs() < 1e-6);
        let mut carried = 0.0;
        for _ in 0..200 {
            a.record_missing(0.0, 0.1);
            carried += a.step(0.1, 3.0).x;
        }
        assert!(carried < 0.1 / (1.0 - CARRY_DAMPING), "bounded: {carried}");
    }

    #[test]
    fn the_pace_spans_dropped_and_missed_scans_by_their_time() {
        // 1 m/s along x at 10 Hz; scan 3 never arrives (0.2 s to scan 4) and scan 6 is missed.
        let mut a = AntiShake::new(AntiShakeConfig::default());
        for (i, dt) in [(0, 0.1), (1, 0.1), (2, 0.1), (4, 0.2), (5, 0.1)] {
            a.record_found(Vec3::new(0.1 * i as f32, 0.0, 0.0), 1.0, dt);
        }
        a.record_missing(0.0, 0.1);
        a.record_found(Vec3::new(0.7, 0.0, 0.0), 1.0, 0.1);
        let v = a.velocity();
        assert!((v - Vec3::new(1.0, 0.0, 0.0)).norm() < 1e-5, "{v:?}");
        // A scan after a 0.2 s gap is two steps on.
        assert!((a.step(0.2, 3.0).x - 0.2).abs() < 1e-6);
        // Bad intervals add no time: the pace stays finite.
        a.record_found(Vec3::new(0.8, 0.0, 0.0), 1.0, f32::NAN);
        a.record_missing(0.0, -1.0);
        assert!(a.velocity().iter().all(|c| c.is_finite()));
        assert_eq!(
            a.step(f32::INFINITY, 3.0),
            Vec3::zeros(),
            "no time, no step"
        );
    }
}
