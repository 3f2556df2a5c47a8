//! Ego-motion from labels: the car's motion between two frames is the rigid
//! motion under which labelled objects stand still in the world (parked cars,
//! standing people), chosen jointly over the whole sequence so the car's own
//! physics holds.
//!
//! Per frame step the motion is a forward advance `s` (along the chord of the
//! turn) and a turn `ω`. A dynamic programme over a grid of (`s`, `ω`)
//! picks, for every frame, the motion that maximises the evidence of standing objects
//! (MSAC score of the matched label pairs) summed over the sequence, while
//! the advance may grow by at most [`MAX_ACCEL`] and shrink by at most
//! [`MAX_DECEL`] per frame, the turn change by at most [`MAX_TURN_CHANGE`], and
//! stays within [`MIN_SPEED`]…[`MAX_SPEED`]. So a lone oncoming car (or a
//! convoy of them) cannot make the car jump to its speed, a frame with no
//! standing object keeps the speed (constant velocity), and a sequence whose
//! first frames are ambiguous is decided by the frames after them. Vehicles
//! do not drive backwards: a motion under which a labelled vehicle would
//! reverse fast is penalised. The first pass ignores people (a crowd walking
//! together looks like a standing car); a second pass gives every object a
//! say by how still it stands in the world under the first pass (walkers and
//! traffic get none, standing people count), and each frame's motion is
//! finally refined by a least-squares fit over its standing objects.

use std::collections::HashMap;

use pvtrack_geometry::Vec3;

use crate::actors::ObjectClass;
use crate::shapes::Pose2;

/// One labelled object in one frame, as the ego-motion estimate needs it.
#[derive(Clone, Copy, Debug)]
pub struct Sighting {
    /// Track id.
    pub track_id: i32,
    /// Class.
    pub class: ObjectClass,
    /// Box centre in the sensor frame.
    pub center: Vec3,
    /// Box yaw in the sensor frame.
    pub yaw: f32,
}

/// Most the car advances in one 0.1 s frame, metres (108 km/h).
pub const MAX_SPEED: f32 = 3.0;
/// Most the car backs up in one frame, metres.
pub const MIN_SPEED: f32 = -0.3;
/// Most the advance grows from one frame to the next, metres (4 m/s²:
/// a car pulls away more gently than it brakes).
pub const MAX_ACCEL: f32 = 0.04;
/// Most the advance shrinks from one frame to the next, metres (8 m/s²).
pub const MAX_DECEL: f32 = 0.08;
/// Most the car turns in one frame, radians (2 rad/s).
pub const MAX_TURN: f32 = 0.2;
/// Grid step of the advance, metres.
const SPEED_STEP: f32 = 0.02;
/// Grid step of the turn, radians.
const TURN_STEP: f32 = 0.005;
/// Most the turn changes from one frame to the next, radians (full lock in ≈ 1.3 s).
pub const MAX_TURN_CHANGE: f32 = 0.015;
/// Cost of a change `d` of turn: `TURN_SMOOTH · d²`.
const TURN_SMOOTH: f32 = 500.0;
/// Cost per radian of turn, so a sequence without evidence drives straight.
const STRAIGHT: f32 = 1e-3;
/// Cost of a change `d` of advance: `SMOOTH · d²` (a full vote is 1).
const SMOOTH: f32 = 20.0;
/// Cost per metre of advance, so a sequence without evidence stands still.
const STILL: f32 = 1e-4;
/// Backward world speed along its heading a vehicle or cyclist may show
/// (label noise), metres per frame; reversing twice that fast costs
/// [`IMPLAUSIBLE_PENALTY`] times its class weight, as does moving at twice its
/// [`top_speed`].
const REVERSE_TOL: f32 = 0.25;
const IMPLAUSIBLE_PENALTY: f32 = 0.5;
/// Range, metres, at which an object's vote has halved (far labels are coarse).
const HALF_VOTE_RANGE: f32 = 30.0;
/// World speed (metres per frame) below which an object counts fully as standing,
/// and above which it has no say.
const STANDING_SPEED: f32 = 0.06;
const MOVING_SPEED: f32 = 0.12;
/// Frames either side over which the second pass measures an object's world speed.
const SPEED_WINDOW: usize = 5;

/// How much an object's vote counts: vehicles are more often parked than people stand.
fn class_weight(class: ObjectClass) -> f32 {
    match class {
        ObjectClass::Car | ObjectClass::Van | ObjectClass::Truck | ObjectClass::Misc => 1.0,
        ObjectClass::Tram => 0.3,
        ObjectClass::PersonSitting => 0.5,
        ObjectClass::Pedestrian | ObjectClass::Cyclist => 0.2,
    }
}

/// The fastest an object of `class` plausibly moves in the world, metres per frame.
fn top_speed(class: ObjectClass) -> f32 {
    match class {
        ObjectClass::Pedestrian | ObjectClass::PersonSitting => 0.4,
        ObjectClass::Cyclist => 1.2,
        _ => 4.0,
    }
}

/// An object's vote by class and range.
fn vote(s: &Sighting) -> f32 {
    let r = s.center.xy().norm() / HALF_VOTE_RANGE;
    class_weight(s.class) / (1.0 + r * r)
}

/// The same object in two consecutive frames.
#[derive(Clone, Copy, Debug)]
struct Pair {
    /// In the earlier frame.
    p: Sighting,
    /// In the later frame.
    q: Sighting,
    /// Its vote: class weight times how still it stands.
    weight: f32,
}

impl Pair {
    /// How far a standing object's label may wander between frames: jitter grows with range.
    fn tolerance(&self) -> f32 {
        0.1 + 0.005 * self.p.center.xy().norm()
    }

    fn inlier(&self, m: &Pose2) -> bool {
        (m.apply(self.q.center) - self.p.center).xy().norm() < self.tolerance()
    }
}

/// The motion of advancing `s` along the chord of a turn `w`.
fn motion(s: f32, w: f32) -> Pose2 {
    let (sin, cos) = (0.5 * w).sin_cos();
    Pose2 {
        x: s * cos,
        y: s * sin,
        yaw: w,
    }
}

/// Estimates, for every frame, the pose of that frame's sensor in the world
/// (the world is frame 0's sensor frame).
pub fn estimate(frames: &[Vec<Sighting>]) -> Vec<Pose2> {
    let mut pairs = matched_pairs(frames);
    let first = integrate(&solve(&pairs));
    reweight(&mut pairs, frames, &first);
    integrate(&solve(&pairs))
}

/// `pairs[k]`: the objects seen in both frame k−1 and frame k (none for k = 0;
/// a track id seen twice in one frame is ambiguous and skipped).
fn matched_pairs(frames: &[Vec<Sighting>]) -> Vec<Vec<Pair>> {
    let unique = |f: &[Sighting], id: i32| {
        let mut it = f.iter().filter(|s| s.track_id == id);
        match (it.next(), it.next()) {
            (Some(s), None) => Some(*s),
            _ => None,
        }
    };
    (0..frames.len())
        .map(|k| {
            if k == 0 {
                return Vec::new();
            }
            frames[k]
                .iter()
                .filter_map(|q| {
                    let p = unique(&frames[k - 1], q.track_id)?;
                    unique(&frames[k], q.track_id)?;
                    // The first pass trusts no person: a crowd walking together
                    // looks like a car standing still.
                    let weight = if q.class.is_person() { 0.0 } else { vote(q) };
                    Some(Pair { p, q: *q, weight })
                })
                .collect()
        })
        .collect()
}

/// The grids of the dynamic programme: advances and turns (both with an exact 0).
fn grid(min: f32, max: f32, step: f32) -> Vec<f32> {
    let (lo, hi) = ((min / step).round() as i32, (max / step).round() as i32);
    (lo..=hi).map(|i| i as f32 * step).collect()
}

/// Adds every pair's MSAC vote (minus reverse penalties) to `score[w][s]`
/// for all grid motions: with `a = R(w)·q − p` and `u` the chord direction,
/// the residual is `|a + s·u|² = |a|² + 2s·(a·u) + s²`.
fn add_votes(pairs: &[Pair], speeds: &[f32], turns: &[f32], score: &mut [f32]) {
    let ns = speeds.len();
    for pr in pairs {
        let tol2 = pr.tolerance().powi(2);
        let heading = pr.p.class.is_vehicle() || pr.p.class == ObjectClass::Cyclist;
        let top = top_speed(pr.p.class);
        let penalty = IMPLAUSIBLE_PENALTY * class_weight(pr.p.class);
        let (hs, hc) = pr.p.yaw.sin_cos();
        for (iw, &w) in turns.iter().enumerate() {
            let turned = Pose2 {
                x: 0.0,
                y: 0.0,
                yaw: w,
            }
            .apply(pr.q.center);
            let a = (turned - pr.p.center).xy();
            let (us, uc) = (0.5 * w).sin_cos();
            let c0 = a.norm_squared();
            let c1 = 2.0 * (a.x * uc + a.y * us);
            let (f0, fu) = (a.x * hc + a.y * hs, uc * hc + us * hs);
            let row = &mut score[iw * ns..(iw + 1) * ns];
            for (cell, &s) in row.iter_mut().zip(speeds) {
                let r2 = c0 + s * (c1 + s);
                if r2 < tol2 {
                    *cell += pr.weight * (1.0 - r2 / tol2);
                }
                if heading {
                    let forward = f0 + s * fu;
                    if forward < -REVERSE_TOL {
                        *cell -= penalty * ((-forward - REVERSE_TOL) / REVERSE_TOL).min(1.0);
                    }
                }
                if r2 > top * top {
                    *cell -= penalty * ((r2.sqrt() - top) / top).min(1.0);
                }
            }
        }
    }
}

/// The per-frame motions (`[0]` is the identity): the dynamic programme over
/// (advance, turn), then a least-squares refinement per frame.
fn solve(pairs: &[Vec<Pair>]) -> Vec<Pose2> {
    let n = pairs.len();
    if n == 0 {
        return Vec::new();
    }
    let speeds = grid(MIN_SPEED, MAX_SPEED, SPEED_STEP);
    let turns = grid(-MAX_TURN, MAX_TURN, TURN_STEP);
    let (ns, nw) = (speeds.len(), turns.len());
    // The previous advance is at most MAX_ACCEL lower or MAX_DECEL higher.
    let (ds_lo, ds_hi) = (
        -(MAX_ACCEL / SPEED_STEP).round() as i32,
        (MAX_DECEL / SPEED_STEP).round() as i32,
    );
    let dw_max = (MAX_TURN_CHANGE / TURN_STEP).round() as i32;
    // Cost of being in a state, standing still and driving straight preferred.
    let still: Vec<f32> = (0..nw * ns)
        .map(|i| STILL * speeds[i % ns].abs() + STRAIGHT * turns[i / ns].abs())
        .collect();
    let mut cost = still.clone();
    let mut tmp = vec![0.0f32; nw * ns];
    let mut score = vec![0.0f32; nw * ns];
    // Per frame and state: the turn step and the advance step taken to reach it.
    let mut back: Vec<Vec<(i8, i8)>> = vec![Vec::new(); n];
    for k in 1..n {
        let mut from = vec![(0i8, 0i8); nw * ns];
        // Best over turn changes, then over advance changes (the costs add).
        for iw in 0..nw {
            for is in 0..ns {
                let mut best = (f32::INFINITY, 0i8);
                for dw in -dw_max..=dw_max {
                    let jw = iw as i32 + dw;
                    if jw < 0 || jw >= nw as i32 {
                        continue;
                    }
                    let d = dw as f32 * TURN_STEP;
                    let c = cost[jw as usize * ns + is] + TURN_SMOOTH * d * d;
                    if c < best.0 {
                        best = (c, dw as i8);
                    }
                }
                tmp[iw * ns + is] = best.0;
                from[iw * ns + is].0 = best.1;
            }
        }
        score.iter_mut().for_each(|s| *s = 0.0);
        add_votes(&pairs[k], &speeds, &turns, &mut score);
        for iw in 0..nw {
            for is in 0..ns {
                let mut best = (f32::INFINITY, 0i8);
                for ds in ds_lo..=ds_hi {
                    let js = is as i32 + ds;
                    if js < 0 || js >= ns as i32 {
                        continue;
                    }
                    let d = ds as f32 * SPEED_STEP;
                    let c = tmp[iw * ns + js as usize] + SMOOTH * d * d;
                    if c < best.0 {
                        best = (c, ds as i8);
                    }
                }
                let i = iw * ns + is;
                cost[i] = best.0 + still[i] - score[i];
                from[i].1 = best.1;
            }
        }
        back[k] = from;
    }
    // Backtrack the cheapest sequence of states.
    let mut i = cost
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .map_or(0, |(i, _)| i);
    let mut motions = vec![Pose2::default(); n];
    for k in (1..n).rev() {
        let (iw, is) = (i / ns, i % ns);
        let coarse = motion(speeds[is], turns[iw]);
        motions[k] = refine(&pairs[k], &coarse);
        // The advance step was taken last, at this turn; the turn step before it.
        let js = (is as i32 + back[k][i].1 as i32) as usize;
        let jw = (iw as i32 + back[k][iw * ns + js].0 as i32) as usize;
        i = jw * ns + js;
    }
    motions
}

/// The least-squares motion over the standing objects of `coarse` (2D Kabsch),
/// kept only if it stays within one grid cell of `coarse`.
fn refine(pairs: &[Pair], coarse: &Pose2) -> Pose2 {
    let inliers: Vec<&Pair> = pairs
        .iter()
        .filter(|p| p.weight > 0.0 && p.inlier(coarse))
        .collect();
    let n: f32 = inliers.iter().map(|p| p.weight).sum();
    if inliers.is_empty() || n <= 0.0 {
        return *coarse;
    }
    let (mut cp, mut cq) = (Vec3::zeros(), Vec3::zeros());
    for pr in &inliers {
        cp += pr.p.center * pr.weight;
        cq += pr.q.center * pr.weight;
    }
    cp /= n;
    cq /= n;
    // With one object (or a tight cluster) only the translation is measured.
    let mut yaw = coarse.yaw;
    let (mut sxx, mut sxy, mut spread) = (0.0f32, 0.0f32, 0.0f32);
    for pr in &inliers {
        let p = pr.p.center - cp;
        let q = pr.q.center - cq;
        sxx += pr.weight * (q.x * p.x + q.y * p.y);
        sxy += pr.weight * (q.x * p.y - q.y * p.x);
        spread += pr.weight * q.xy().norm_squared();
    }
    if spread / n > 4.0 {
        yaw = sxy.atan2(sxx);
    }
    let turned = Pose2 {
        x: 0.0,
        y: 0.0,
        yaw,
    }
    .apply(cq);
    let fine = Pose2 {
        x: cp.x - turned.x,
        y: cp.y - turned.y,
        yaw,
    };
    let close = (fine.x - coarse.x).hypot(fine.y - coarse.y) <= SPEED_STEP
        && (fine.yaw - coarse.yaw).abs() <= TURN_STEP;
    if close {
        fine
    } else {
        *coarse
    }
}

/// World poses from per-frame motions.
fn integrate(motions: &[Pose2]) -> Vec<Pose2> {
    let mut world = Pose2::default();
    motions
        .iter()
        .enumerate()
        .map(|(k, m)| {
            if k > 0 {
                world = world.compose(m);
            }
            world
        })
        .collect()
}

/// Sets each pair's vote to its class and range weight scaled by how still its object stands in the world under
/// `poses`: its world speed over ±[`SPEED_WINDOW`] frames.
fn reweight(pairs: &mut [Vec<Pair>], frames: &[Vec<Sighting>], poses: &[Pose2]) {
    let mut tracks: HashMap<i32, Vec<(usize, Vec3)>> = HashMap::new();
    for (k, (f, pose)) in frames.iter().zip(poses).enumerate() {
        for s in f {
            tracks
                .entry(s.track_id)
                .or_default()
                .push((k, pose.apply(s.center)));
        }
    }
    for (k, ps) in pairs.iter_mut().enumerate() {
        for pr in ps.iter_mut() {
            let Some(seen) = tracks.get(&pr.q.track_id) else {
                continue;
            };
            let near: Vec<&(usize, Vec3)> = seen
                .iter()
                .filter(|(j, _)| j.abs_diff(k) <= SPEED_WINDOW)
                .collect();
            let (Some(a), Some(b)) = (near.first(), near.last()) else {
                continue;
            };
            if b.0 <= a.0 {
                continue;
            }
            let speed = (b.1 - a.1).xy().norm() / (b.0 - a.0) as f32;
            let t = ((speed - STANDING_SPEED) / (MOVING_SPEED - STANDING_SPEED)).clamp(0.0, 1.0);
            pr.weight = vote(&pr.q) * (1.0 - t);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pvtrack_geometry::wrap_angle;

    /// A car driving a curve past parked cars, with one pedestrian walking.
    #[test]
    fn recovers_a_curved_drive_from_parked_cars() {
        let parked = [
            (10.0f32, 4.0f32, 0.2f32),
            (25.0, -5.0, 1.4),
            (18.0, 7.0, -0.3),
        ];
        let truth: Vec<Pose2> = (0..30)
            .map(|k| {
                let t = k as f32 * 0.1;
                Pose2 {
                    x: 8.0 * t,
                    y: 0.5 * t * t,
                    yaw: 0.12 * t,
                }
            })
            .collect();
        let frames: Vec<Vec<Sighting>> = truth
            .iter()
            .enumerate()
            .map(|(k, pose)| {
                let inv = pose.inverse();
                let mut v: Vec<Sighting> = parked
                    .iter()
                    .enumerate()
                    .map(|(i, &(x, y, yaw))| Sighting {
                        track_id: i as i32,
                        class: ObjectClass::Car,
                        center: inv.apply(Vec3::new(x, y, -0.9)),
                        yaw: wrap_angle(yaw - pose.yaw),
                    })
                    .collect();
                // A walker whose labels move on their own.
                v.push(Sighting {
                    track_id: 9,
                    class: ObjectClass::Pedestrian,
                    center: Vec3::new(6.0, 2.0 - 0.14 * k as f32, -0.8),
                    yaw: 0.0,
                });
                v
            })
            .collect();
        let est = estimate(&frames);
        for (e, t) in est.iter().zip(&truth) {
            assert!(
                (e.x - t.x).abs() < 0.05 && (e.y - t.y).abs() < 0.05,
                "{e:?} vs {t:?}"
            );
            assert!((e.yaw - t.yaw).abs() < 0.01);
        }
    }

    #[test]
    fn a_group_of_walkers_does_not_drag_a_standing_car() {
        let frames: Vec<Vec<Sighting>> = (0..20)
            .map(|k| {
                (0..3)
                    .map(|i| Sighting {
                        track_id: i,
                        class: ObjectClass::Pedestrian,
                        center: Vec3::new(8.0 + i as f32 * 0.6, 3.0 - 0.14 * k as f32, -0.8),
                        yaw: -1.57,
                    })
                    .collect()
            })
            .collect();
        let last = estimate(&frames)[19];
        assert!(last.x.hypot(last.y) < 0.05, "{last:?}");
    }

    #[test]
    fn no_objects_means_standing_still() {
        let est = estimate(&[vec![], vec![], vec![]]);
        assert!(est.iter().all(|p| *p == Pose2::default()));
    }
}
