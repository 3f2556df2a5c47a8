//! Ego-motion from labels: the car's motion between two frames is the rigid
//! motion that most labelled objects agree on (parked cars, standing people),
//! found RANSAC-style with one hypothesis per object; with no agreement the
//! previous motion is kept (constant velocity).

use pvtrack_geometry::{wrap_angle, Vec3};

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

/// How much an object's vote counts: vehicles are more often parked than people stand.
fn weight(class: ObjectClass) -> f32 {
    if class.is_vehicle() || class == ObjectClass::Misc {
        1.0
    } else {
        0.2
    }
}

/// Extra score for the constant-velocity hypothesis, so a lone moving object
/// (or a group of walkers) does not outvote the car's own inertia. On the
/// first step the prior (standing still) is only a guess and counts less.
const PRIOR_BONUS: f32 = 0.9;
const FIRST_PRIOR_BONUS: f32 = 0.7;
/// Most a car moves and turns in one 0.1 s frame (35 m/s, 2 rad/s).
const MAX_STEP: f32 = 3.5;
const MAX_TURN: f32 = 0.2;

/// Estimates, for every frame, the pose of that frame's sensor in the world
/// (the world is frame 0's sensor frame).
pub fn estimate(frames: &[Vec<Sighting>]) -> Vec<Pose2> {
    let mut poses = Vec::with_capacity(frames.len());
    let mut world = Pose2::default();
    let mut motion = Pose2::default();
    for (k, cur) in frames.iter().enumerate() {
        if k > 0 {
            let bonus = if k == 1 {
                FIRST_PRIOR_BONUS
            } else {
                PRIOR_BONUS
            };
            motion = step(&frames[k - 1], cur, motion, bonus);
            world = world.compose(&motion);
        }
        poses.push(world);
    }
    poses
}

/// Motion mapping frame-k coordinates into frame k−1, given `prior` (the last step).
fn step(prev: &[Sighting], cur: &[Sighting], prior: Pose2, bonus: f32) -> Pose2 {
    let plausible = |m: &Pose2| m.x.hypot(m.y) <= MAX_STEP && m.yaw.abs() <= MAX_TURN;
    let pairs: Vec<(Sighting, Sighting)> = cur
        .iter()
        .filter_map(|q| {
            prev.iter()
                .find(|p| p.track_id == q.track_id)
                .map(|p| (*p, *q))
        })
        .collect();
    let inliers = |m: &Pose2| -> (f32, Vec<usize>) {
        let mut score = 0.0;
        let mut idx = Vec::new();
        for (i, (p, q)) in pairs.iter().enumerate() {
            let moved = m.apply(q.center);
            // Label jitter of a parked car is a few centimetres; a walker moves ~0.14 m per frame.
            let tol = 0.08 + 0.004 * p.center.norm();
            let r = (moved - p.center).xy().norm() / tol;
            if r < 1.0 {
                // MSAC: a near-perfect fit counts more than a borderline one.
                score += weight(p.class) * (1.0 - r * r);
                idx.push(i);
            }
        }
        (score, idx)
    };
    let (prior_score, prior_in) = inliers(&prior);
    let mut best = (prior_score + bonus, prior, prior_in);
    for (p, q) in &pairs {
        // Vehicles carry a trustworthy heading; people's boxes turn noisily.
        let yaw = if p.class.is_vehicle() {
            wrap_angle(p.yaw - q.yaw)
        } else {
            prior.yaw
        };
        let turned = Pose2 {
            x: 0.0,
            y: 0.0,
            yaw,
        }
        .apply(q.center);
        let m = Pose2 {
            x: p.center.x - turned.x,
            y: p.center.y - turned.y,
            yaw,
        };
        if !plausible(&m) {
            continue;
        }
        let (score, idx) = inliers(&m);
        if score > best.0 {
            best = (score, m, idx);
        }
    }
    let refined = if best.2.len() >= 2 {
        refine(&pairs, &best.2).unwrap_or(best.1)
    } else {
        best.1
    };
    if plausible(&refined) {
        refined
    } else {
        best.1
    }
}

/// Weighted least-squares 2D rigid fit (Kabsch in the plane) over the inlier pairs.
fn refine(pairs: &[(Sighting, Sighting)], idx: &[usize]) -> Option<Pose2> {
    let n: f32 = idx.iter().map(|&i| weight(pairs[i].0.class)).sum();
    let (mut cp, mut cq) = (Vec3::zeros(), Vec3::zeros());
    for &i in idx {
        let w = weight(pairs[i].0.class);
        cp += pairs[i].0.center * w;
        cq += pairs[i].1.center * w;
    }
    cp /= n;
    cq /= n;
    let (mut sxx, mut sxy) = (0.0f32, 0.0f32);
    for &i in idx {
        let w = weight(pairs[i].0.class);
        let p = pairs[i].0.center - cp;
        let q = pairs[i].1.center - cq;
        sxx += w * (q.x * p.x + q.y * p.y);
        sxy += w * (q.x * p.y - q.y * p.x);
    }
    if sxx.abs() + sxy.abs() < 1e-6 {
        return None;
    }
    let yaw = sxy.atan2(sxx);
    let turned = Pose2 {
        x: 0.0,
        y: 0.0,
        yaw,
    }
    .apply(cq);
    Some(Pose2 {
        x: cp.x - turned.x,
        y: cp.y - turned.y,
        yaw,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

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
