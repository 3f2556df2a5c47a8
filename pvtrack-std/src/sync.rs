//! LiDAR–camera time sync and scan deskew.
//!
//! A 10 Hz scan is paired with the camera frame nearest in time, if that
//! frame is within a tolerance (default 20 ms, well under half the 33 ms
//! spacing of a 30 Hz camera); scans with no frame that close are counted
//! as dropped and go on points-only. [`pair_nearest`] does this for whole
//! recordings, [`Synchronizer`] for live streams.
//!
//! [`deskew`] undoes the smear of a moving sensor: each point, measured at
//! its own time in the sweep, is moved into the sensor frame at one
//! reference time, using constant velocity and yaw rate from the odometry.

use std::collections::VecDeque;
use std::fmt;

use pvtrack_geometry::Point;

/// Default pairing tolerance, seconds.
pub const DEFAULT_TOLERANCE_S: f64 = 0.020;

/// Why timestamps or a scan could not be used.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum SyncError {
    /// A time is NaN or infinite.
    NotFinite {
        /// Which series ("scan", "frame", "point").
        series: &'static str,
        /// Its index.
        index: usize,
    },
    /// A time is earlier than the one before it.
    Unsorted {
        /// Which series.
        series: &'static str,
        /// Index of the first out-of-order time.
        index: usize,
    },
    /// Points and per-point times differ in number.
    LengthMismatch {
        /// Number of points.
        points: usize,
        /// Number of times.
        times: usize,
    },
    /// The tolerance is negative or not finite.
    BadTolerance(f64),
}

impl fmt::Display for SyncError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NotFinite { series, index } => write!(f, "{series} time {index} is not finite"),
            Self::Unsorted { series, index } => {
                write!(f, "{series} time {index} is earlier than the one before")
            }
            Self::LengthMismatch { points, times } => {
                write!(f, "{points} points but {times} per-point times")
            }
            Self::BadTolerance(t) => write!(f, "bad sync tolerance {t} s"),
        }
    }
}

impl std::error::Error for SyncError {}

/// What pairing did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SyncStats {
    /// Scans seen.
    pub scans: usize,
    /// Scans paired with a frame.
    pub paired: usize,
    /// Scans with no frame within the tolerance.
    pub dropped: usize,
}

fn check_series(series: &'static str, times: &[f64]) -> Result<(), SyncError> {
    for (index, t) in times.iter().enumerate() {
        if !t.is_finite() {
            return Err(SyncError::NotFinite { series, index });
        }
        if index > 0 && *t < times[index - 1] {
            return Err(SyncError::Unsorted { series, index });
        }
    }
    Ok(())
}

fn check_tolerance(tolerance_s: f64) -> Result<(), SyncError> {
    if tolerance_s.is_finite() && tolerance_s >= 0.0 {
        Ok(())
    } else {
        Err(SyncError::BadTolerance(tolerance_s))
    }
}

/// For each scan time, the index of the nearest frame time if it is within
/// `tolerance_s` (ties go to the earlier frame). Both series are seconds on
/// one clock and must be sorted.
pub fn pair_nearest(
    scan_times: &[f64],
    frame_times: &[f64],
    tolerance_s: f64,
) -> Result<(Vec<Option<usize>>, SyncStats), SyncError> {
    check_tolerance(tolerance_s)?;
    check_series("scan", scan_times)?;
    check_series("frame", frame_times)?;
    let mut stats = SyncStats::default();
    let pairs = scan_times
        .iter()
        .map(|&t| {
            let after = frame_times.partition_point(|&f| f < t);
            let nearest = [after.checked_sub(1), Some(after)]
                .into_iter()
                .flatten()
                .filter(|&i| i < frame_times.len())
                .min_by(|&a, &b| {
                    (frame_times[a] - t)
                        .abs()
                        .total_cmp(&(frame_times[b] - t).abs())
                })
                .filter(|&i| (frame_times[i] - t).abs() <= tolerance_s);
            stats.scans += 1;
            match nearest {
                Some(_) => stats.paired += 1,
                None => stats.dropped += 1,
            }
            nearest
        })
        .collect();
    Ok((pairs, stats))
}

/// What [`Synchronizer::pair`] decided for one scan.
#[derive(Debug, PartialEq)]
pub enum Pairing<F> {
    /// The nearest frame within the tolerance.
    Paired(F),
    /// No frame within the tolerance: go on without an image.
    Dropped,
    /// A frame closer than any so far may still arrive (the newest frame is
    /// earlier than scan time + tolerance): ask again after the next frame.
    Pending,
}

/// Live pairing: frames arrive as they are captured, scans ask for the
/// nearest one. Keeps the frames that may still be someone's nearest.
#[derive(Debug)]
pub struct Synchronizer<F> {
    frames: VecDeque<(f64, F)>,
    tolerance_s: f64,
    stats: SyncStats,
}

impl<F> Synchronizer<F> {
    /// A synchronizer pairing within `tolerance_s` seconds.
    pub fn new(tolerance_s: f64) -> Result<Self, SyncError> {
        check_tolerance(tolerance_s)?;
        Ok(Self {
            frames: VecDeque::new(),
            tolerance_s,
            stats: SyncStats::default(),
        })
    }

    /// Adds a frame captured at `time_s`. Frames must come in time order.
    pub fn push_frame(&mut self, time_s: f64, frame: F) -> Result<(), SyncError> {
        if !time_s.is_finite() {
            return Err(SyncError::NotFinite {
                series: "frame",
                index: self.frames.len(),
            });
        }
        if self.frames.back().is_some_and(|(t, _)| time_s < *t) {
            return Err(SyncError::Unsorted {
                series: "frame",
                index: self.frames.len(),
            });
        }
        self.frames.push_back((time_s, frame));
        Ok(())
    }

    /// Pairs the scan at `scan_time_s`. Frames older than this scan's
    /// window are forgotten, so scans must be asked about in time order.
    /// With `final_answer`, never answers Pending (end of stream, or the
    /// caller cannot wait).
    pub fn pair(&mut self, scan_time_s: f64, final_answer: bool) -> Result<Pairing<F>, SyncError> {
        if !scan_time_s.is_finite() {
            return Err(SyncError::NotFinite {
                series: "scan",
                index: self.stats.scans,
            });
        }
        let newest = self.frames.back().map(|(t, _)| *t);
        if !final_answer && newest.is_none_or(|t| t < scan_time_s + self.tolerance_s) {
            return Ok(Pairing::Pending);
        }
        // Frames before the window can never pair with this or a later scan.
        while self
            .frames
            .front()
            .is_some_and(|(t, _)| *t < scan_time_s - self.tolerance_s)
        {
            self.frames.pop_front();
        }
        let best = self
            .frames
            .iter()
            .enumerate()
            .filter(|(_, (t, _))| (t - scan_time_s).abs() <= self.tolerance_s)
            .min_by(|a, b| {
                (a.1 .0 - scan_time_s)
                    .abs()
                    .total_cmp(&(b.1 .0 - scan_time_s).abs())
            })
            .map(|(i, _)| i);
        self.stats.scans += 1;
        Ok(match best {
            Some(i) => {
                self.stats.paired += 1;
                // Frames before the chosen one are older than any later scan's best.
                self.frames.drain(..i);
                let (_, frame) = self.frames.pop_front().expect("index from this deque");
                Pairing::Paired(frame)
            }
            None => {
                self.stats.dropped += 1;
                Pairing::Dropped
            }
        })
    }

    /// Scans seen, paired and dropped so far.
    pub fn stats(&self) -> SyncStats {
        self.stats
    }
}

/// The sensor's motion during one sweep, from the robot's odometry, in the
/// sensor frame (x forward, y left): constant over the sweep.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SweepMotion {
    /// Forward velocity, m/s.
    pub vx: f32,
    /// Leftward velocity, m/s.
    pub vy: f32,
    /// Turn rate about +z, rad/s.
    pub yaw_rate: f32,
}

impl SweepMotion {
    /// The sensor's pose at `dt` seconds after the reference time, in the
    /// reference sensor frame: (x, y, yaw). Exact for constant velocity and
    /// yaw rate (the SE(2) exponential), not a small-angle approximation.
    pub fn pose_at(&self, dt: f32) -> (f32, f32, f32) {
        let yaw = self.yaw_rate * dt;
        // ∫₀^dt R(ω s) v ds; sin(θ)/ω and (1 − cos θ)/ω tend to dt and 0.
        let (a, b) = if yaw.abs() < 1e-6 {
            (dt, 0.5 * yaw * dt)
        } else {
            (yaw.sin() / self.yaw_rate, (1.0 - yaw.cos()) / self.yaw_rate)
        };
        (a * self.vx - b * self.vy, b * self.vx + a * self.vy, yaw)
    }
}

/// Moves each point, measured `times[i]` seconds after the reference time
/// (negative: before), into the sensor frame at the reference time. z is
/// untouched (planar odometry).
pub fn deskew(points: &mut [Point], times: &[f32], motion: &SweepMotion) -> Result<(), SyncError> {
    if points.len() != times.len() {
        return Err(SyncError::LengthMismatch {
            points: points.len(),
            times: times.len(),
        });
    }
    if let Some(index) = times.iter().position(|t| !t.is_finite()) {
        return Err(SyncError::NotFinite {
            series: "point",
            index,
        });
    }
    for (p, &dt) in points.iter_mut().zip(times) {
        let (tx, ty, yaw) = motion.pose_at(dt);
        let (s, c) = yaw.sin_cos();
        let (x, y) = (p.x, p.y);
        p.x = c * x - s * y + tx;
        p.y = s * x + c * y + ty;
    }
    Ok(())
}
