//! One update in three stages, public so that a benchmark can time them apart (the paper's
//! input preparation / network / post-processing split) and so that training builds the
//! network's inputs exactly as tracking does:
//!
//! 1. [`PvTracker::prepare`]: predict, level, crop and resample the region, crop the camera;
//! 2. [`PvTracker::infer`]: the network on the prepared inputs;
//! 3. [`PvTracker::conclude`]: priors, best proposal, anti-shake, template update.

use pvtrack_geometry::{wrap_angle, Box3, Isometry, Point};

use super::occlusion::{
    covered, occluders, support, thinned, usual_support, MAX_HELD_SCANS, MIN_FOUND_IN_ROW,
};
use super::{
    blend_nearby, crop_region, ground_under, person_sized, person_tall, PvTracker, Sight, Tracked,
};
use crate::baseline::scan_interval;
use crate::config::*;
use crate::frame::reachable;
use crate::network::view::{crop_image, shows_something, View};
use crate::network::{BranchInput, Proposal, Stages};
use crate::{Frame, Odometry, TrackOutput, TrackState};

/// What input preparation hands to the rest of an update.
#[derive(Clone, Copy, Debug)]
pub struct Prepared {
    tracked: Tracked,
    /// Seconds since the previous scan.
    dt: f32,
    region: Box3,
    local_to_sensor: Isometry,
    cropped: usize,
}

impl Prepared {
    /// The search region, in the levelled scan frame; the network's coordinates are this box's
    /// canonical frame (centre at the origin, x along its heading).
    pub fn region(&self) -> &Box3 {
        &self.region
    }

    /// The region's canonical frame → the scan's frame.
    pub fn local_to_sensor(&self) -> &Isometry {
        &self.local_to_sensor
    }
}

impl PvTracker<'_, '_> {
    /// Stage 1 of an update: `None` before [`crate::SingleTracker::init`].
    pub fn prepare(&mut self, frame: &Frame<'_>, odometry: Option<&Odometry>) -> Option<Prepared> {
        let mut t = self.state?;
        let dt = scan_interval(t.last_time_us, frame.timestamp_us);
        t.last_time_us = frame.timestamp_us;
        let mut level = Isometry::identity();
        let attitude = t.attitude.take();
        if let Some(odom) = odometry {
            let now = odom.gravity_alignment();
            // The robot moves in the level frame, and the previous box is in the previous
            // scan's tilted frame: level it by the attitude it was seen at (unknown: as now),
            // move it, and tilt it as the sensor is now. Moving the tilted box instead puts it
            // off by the change of tilt, 0.9 m in height at 2.6 m for a 19° change of pitch.
            let before = attitude.unwrap_or(now);
            let motion = now.inverse() * odom.previous_to_current(dt) * before;
            let moved = t.bbox.transformed(&motion);
            // Absurd (finite but huge) velocities must not push the box out of reach.
            if reachable(&moved) {
                t.bbox = moved;
                self.anti_shake.transform(&motion);
                level = now;
                t.attitude = Some(now);
            }
        } else {
            // No odometry: move the box as the world around it moved.
            let world = super::world_around(frame.points, &t.bbox);
            let limit = self.config.match_ambiguity;
            let measured = (limit > 0.0)
                .then(|| super::world_step(&self.buf.world, &world, limit))
                .flatten();
            self.buf.world = world;
            t.ego_step = super::ego_step(measured, t.ego_step, t.measured_step);
            t.measured_step = measured;
            if let Some([dx, dy]) = t.ego_step.filter(|s| s != &[0.0; 2]) {
                let motion = Isometry::translation(dx, dy, 0.0);
                let moved = t.bbox.transformed(&motion);
                if reachable(&moved) {
                    t.bbox = moved;
                    self.anti_shake.transform(&motion);
                }
            }
        }
        let compensating = self.config.ablation.anti_shake && self.anti_shake.missing() > 0;
        if compensating {
            // A missing person keeps walking: carry the box at their recent pace. Once Lost
            // the guess is worth nothing; search where they were last seen.
            let [x, y, z] = t.bbox.center;
            let center = match self.anti_shake.last_seen() {
                Some(seen) if self.anti_shake.is_lost() => [seen.x, seen.y, z],
                _ => {
                    let step = self.anti_shake.step(dt, MAX_PERSON_SPEED);
                    [x + step.x, y + step.y, z]
                }
            };
            t.bbox = Box3 { center, ..t.bbox };
        }
        Some(self.prepare_search(frame, t, dt, &level, compensating))
    }

    /// Stage 1 around an explicit previous box `reference` (scan frame, already where the
    /// ego-motion puts it), levelled by `attitude`'s roll and pitch when given, leaving the
    /// tracker's state as it was: how training makes its samples, the search region around a
    /// perturbed box as Open3DSOT does.
    pub fn prepare_at(
        &mut self,
        frame: &Frame<'_>,
        reference: Box3,
        attitude: Option<&Odometry>,
    ) -> Prepared {
        let tracked = Tracked {
            bbox: reference,
            last_time_us: frame.timestamp_us,
            attitude: None,
            ego_step: None,
            measured_step: None,
        };
        let level = attitude.map_or_else(Isometry::identity, Odometry::gravity_alignment);
        self.prepare_search(frame, tracked, DEFAULT_SCAN_PERIOD, &level, false)
    }

    /// The search region around `t.bbox` (after levelling by `level`), its crop, cells and
    /// camera crop; `dt` is the time since the previous scan.
    fn prepare_search(
        &mut self,
        frame: &Frame<'_>,
        t: Tracked,
        dt: f32,
        level: &Isometry,
        compensating: bool,
    ) -> Prepared {
        // The region, in the levelled frame; its canonical frame is what the network sees.
        let centre = level.transform_point(&t.bbox.center_vec().into()).coords;
        let reference = Box3 {
            center: [centre.x, centre.y, centre.z],
            ..t.bbox
        };
        let normal = reference.enlarged(SEARCH_SCALE, SEARCH_OFFSET);
        let region = if compensating {
            self.anti_shake.region(&reference, &normal)
        } else {
            normal
        };
        let local_to_sensor = level.inverse() * region.pose();
        let sensor_to_local = local_to_sensor.inverse();
        let cropped = crop_region(frame.points, &sensor_to_local, &region, &mut self.buf.crop);

        // The token grid's view box: the region less (SEARCH_OFFSET − VIEW_OFFSET) per face,
        // or all of it once compensation has grown the region (the grown region is where the
        // person may be). Until it has, the network sees the view it was trained on: a view
        // box of the whole ordinary region has tokens twice as coarse, and a person standing
        // where the box was carried scored 0 there (crowd-crossing seed 6, track 7).
        let grown =
            compensating && (region.l > normal.l || region.w > normal.w || region.h > normal.h);
        let shrink = if grown {
            0.0
        } else {
            2.0 * (SEARCH_OFFSET - VIEW_OFFSET)
        };
        let floor = reference.enlarged(SEARCH_SCALE, 0.0);
        let view_box = Box3 {
            center: [0.0; 3],
            yaw: 0.0,
            w: (region.w - shrink).max(floor.w),
            l: (region.l - shrink).max(floor.l),
            h: (region.h - shrink).max(floor.h),
        };
        let camera = match (self.config.ablation.image, frame.image, frame.calib) {
            (true, Some(image), Some(calib)) => {
                View::camera(calib, &view_box, &local_to_sensor).map(|v| (v, image))
            }
            _ => None,
        };
        // A crop too flat to show anything (a dark night) is no camera: the virtual view.
        let min_contrast = self.config.min_image_contrast;
        let search_image = &mut self.buf.search.image;
        let camera = camera.filter(|(view, image)| match view.rect() {
            Some(rect) => {
                crop_image(image, &rect, SEARCH_IMAGE_SIDE, search_image);
                shows_something(search_image, min_contrast)
            }
            None => false,
        });
        self.buf.search.has_image = camera.is_some();
        let view = match camera {
            Some((view, _)) => view,
            None => {
                let sensor = Point::new(0.0, 0.0, 0.0, 0.0).transformed(&sensor_to_local);
                View::virtual_view(&view_box, &sensor)
            }
        };
        let crop = &self.buf.crop[..cropped];
        self.buf.search.fill(crop, &view, &view_box, SEARCH_GRID);
        Prepared {
            tracked: t,
            dt,
            region,
            local_to_sensor,
            cropped,
        }
    }

    /// The network's inputs as the last [`Self::prepare`] left them: (search, template).
    pub fn inputs(&self) -> (BranchInput<'_>, BranchInput<'_>) {
        (self.buf.search.input(), self.buf.template.input())
    }

    /// Makes `b` (scan frame of `points`) the template's latest box, as a found target does.
    pub fn set_latest_template(&mut self, points: &[Point], b: &Box3) {
        self.latest_valid = self.template_crop(points, b, true);
        self.refresh_template();
    }

    /// The search region's stages switched on.
    fn stages(&self) -> Stages {
        Stages {
            points: self.config.ablation.points,
            spvt: self.config.ablation.spvt,
        }
    }

    /// Stage 2: the network on the prepared inputs (no proposal when it refuses them).
    pub fn infer(&mut self) -> [Proposal; PROPOSALS] {
        let stages = self.stages();
        self.network
            .forward(
                &self.buf.search.input(),
                &self.buf.template.input(),
                stages,
                self.arena,
            )
            .unwrap_or([Proposal::EMPTY; PROPOSALS])
    }

    /// Stage 3: the best proposal inside the region that passes the priors, anti-shake, the
    /// template update and the state.
    pub fn conclude(
        &mut self,
        frame: &Frame<'_>,
        prepared: &Prepared,
        proposals: &[Proposal; PROPOSALS],
    ) -> TrackOutput {
        let Prepared {
            tracked: mut t,
            dt,
            region,
            local_to_sensor,
            cropped,
        } = *prepared;
        let ablation = self.config.ablation;
        let half = [0.5 * region.l, 0.5 * region.w, 0.5 * region.h];
        // Candidates inside the region, best score first (ties: the earlier proposal), so the
        // priors, the costly test, run only until one passes.
        let mut order = [0usize; PROPOSALS];
        let mut candidates = 0;
        for (i, p) in proposals.iter().enumerate() {
            let finite = p.center.iter().all(|v| v.is_finite()) && p.yaw.is_finite();
            let inside = finite && (0..3).all(|k| p.center[k].abs() <= half[k]);
            if inside && p.score.is_finite() && p.score > 0.0 {
                order[candidates] = i;
                candidates += 1;
            }
        }
        let order = &mut order[..candidates];
        // Ties go to the lower index: the same winner as a scan for the first maximum.
        order.sort_unstable_by(|&a, &b| {
            proposals[b]
                .score
                .total_cmp(&proposals[a].score)
                .then(a.cmp(&b))
        });
        // Where the pace puts the person: near that, a neighbour beside them may widen the
        // support (see `PvTrackerConfig::footprint_exempt_radius`).
        let exempt = self.config.footprint_exempt_radius;
        let crop = &self.buf.crop[..cropped];
        let to_local = local_to_sensor.inverse();
        let paced = self.paced(&t, dt);
        let paced_local = in_region(&paced, &to_local);
        let [px, py, _] = paced_local.center;
        let sensor = Point::new(0.0, 0.0, 0.0, 0.0).transformed(&to_local);
        // Only the priors look at it: the pass over the scan only when they are on.
        let sight = if ablation.priors {
            Sight::of(frame.points).seen_from(&sensor)
        } else {
            Sight::UNBOUNDED
        };
        let best = order.iter().map(|&i| proposals[i]).find(|p| {
            let (dx, dy) = (p.center[0] - px, p.center[1] - py);
            let distance2 = dx * dx + dy * dy;
            // NaN or a non-positive radius exempts nothing.
            let near = exempt > 0.0 && distance2 <= exempt * exempt;
            match (ablation.priors, near) {
                (false, _) => true,
                (true, true) => person_tall(crop, &p.center, p.yaw, &sight),
                (true, false) => person_sized(crop, &p.center, p.yaw, &sight),
            }
        });
        // Averaged with its near-duplicates among the candidates inside the region.
        let candidates = order.iter().map(|&i| &proposals[i]);
        let best = best.map(|b| blend_nearby(&b, candidates, self.config.blend_radius));
        let response = best.map_or(0.0, |p| p.score);
        let accepted = match best {
            Some(_) if ablation.anti_shake => self.anti_shake.accepts(response),
            Some(_) => true,
            None => false,
        };
        // How many of the person's returns are where the pace puts them, if something in
        // front hides them.
        let hidden = match best {
            Some(_) if accepted && ablation.anti_shake => {
                self.hidden_at(frame, crop, &paced, &paced_local)
            }
            _ => None,
        };
        // Hidden, and the winner is elsewhere (on the one they hide behind or beside): carry
        // the box at the pace instead.
        let held = match (best, hidden) {
            (Some(b), Some(_)) if self.held < MAX_HELD_SCANS => {
                let (dx, dy) = (
                    b.center[0] - paced_local.center[0],
                    b.center[1] - paced_local.center[1],
                );
                let radius = self.config.occlusion_radius;
                (dx * dx + dy * dy > radius * radius).then_some(paced)
            }
            _ => None,
        };
        if held.is_none() {
            self.held = 0;
        }

        // A held scan ignores the winner: no ground lookup for it.
        let found = best.filter(|_| accepted && held.is_none()).and_then(|p| {
            let z = match ground_under(crop, &p.center) {
                Some(ground) if ablation.priors => ground + 0.5 * t.bbox.h,
                _ => p.center[2],
            };
            let [x, y] = away_from(&sensor, p.center, self.config.range_offset);
            let local = Point::new(x, y, z, 0.0);
            let c = local.transformed(&local_to_sensor);
            let moved = Box3 {
                center: [c.x, c.y, c.z],
                yaw: wrap_angle(t.bbox.yaw + self.config.yaw_gain * p.yaw),
                ..t.bbox
            };
            reachable(&moved).then_some(moved)
        });
        let output = match (held, found) {
            (Some(carried), _) => {
                // Seen where the pace puts them, so the pace carries on undamped; the template
                // keeps the person as last seen.
                self.held += 1;
                self.anti_shake
                    .record_found(carried.center_vec(), response, dt);
                t.bbox = carried;
                TrackOutput {
                    bbox: t.bbox,
                    confidence: response.clamp(0.0, 1.0),
                    state: TrackState::Compensating,
                }
            }
            (None, Some(mut moved)) => {
                // Part of the way from where the recent pace puts the person to the network's
                // centre, while the track is unbroken (after a miss the pace is a guess).
                let gain = self.config.centre_gain;
                let unbroken =
                    self.anti_shake.missing() == 0 && self.anti_shake.last_seen().is_some();
                // Outside [0, 1) (or NaN) the network's centre stands as it is.
                if unbroken && (0.0..1.0).contains(&gain) {
                    // A person partly hidden gives the network less to go on: the pace counts
                    // for more, by the share of their returns that is missing.
                    let shown = hidden.map_or(1.0, |returns| returns as f32 / self.usual_support);
                    let gain = gain * shown;
                    for k in 0..2 {
                        let predicted = paced.center[k];
                        moved.center[k] = predicted + gain * (moved.center[k] - predicted);
                    }
                }
                self.anti_shake
                    .record_found(moved.center_vec(), response, dt);
                self.found_in_row = self.found_in_row.saturating_add(1);
                let returns = support(crop, &in_region(&moved, &to_local));
                self.usual_support = usual_support(self.usual_support, returns);
                // A walking person faces where they walk: turn the heading part of the way.
                let velocity = self.anti_shake.velocity();
                if self.config.walk_gain > 0.0 && velocity.norm() > MIN_WALKING_SPEED {
                    let walking = libm::atan2f(velocity.y, velocity.x);
                    let turn = self.config.walk_gain * wrap_angle(walking - moved.yaw);
                    moved.yaw = wrap_angle(moved.yaw + turn);
                }
                t.bbox = moved;
                self.set_latest_template(frame.points, &t.bbox);
                TrackOutput {
                    bbox: t.bbox,
                    confidence: response.clamp(0.0, 1.0),
                    state: TrackState::Tracking,
                }
            }
            (None, None) => {
                self.anti_shake.record_missing(response, dt);
                // One miss in a long run (a dip in the response) leaves the pace as good as it
                // was; a second one does not.
                if self.anti_shake.missing() > 1 {
                    self.found_in_row = 0;
                }
                let state = if self.anti_shake.is_lost() {
                    TrackState::Lost
                } else {
                    TrackState::Compensating
                };
                TrackOutput {
                    bbox: t.bbox,
                    confidence: response.clamp(0.0, 1.0),
                    state,
                }
            }
        };
        self.state = Some(t);
        output
    }
}

impl PvTracker<'_, '_> {
    /// Where the recent pace puts the person this scan (scan frame): the last box moved by the
    /// pace, at most a person's top speed.
    fn paced(&self, t: &Tracked, dt: f32) -> Box3 {
        let step = self.anti_shake.step(dt, MAX_PERSON_SPEED);
        let [x, y, z] = t.bbox.center;
        Box3 {
            center: [x + step.x, y + step.y, z],
            ..t.bbox
        }
    }

    /// The person's returns at `paced` (scan frame; `paced_local` is it in the region's frame)
    /// when they are hidden there: fewer than usual ([`thinned`]) with something in front
    /// ([`covered`]); `None` when they are not, while the occlusion handling is off (see
    /// `PvTrackerConfig::occlusion_radius`), or before the pace is trusted.
    fn hidden_at(
        &self,
        frame: &Frame<'_>,
        crop: &[Point],
        paced: &Box3,
        paced_local: &Box3,
    ) -> Option<usize> {
        let radius = self.config.occlusion_radius;
        // NaN or a non-positive radius switches it off.
        let off = radius.is_nan() || radius <= 0.0;
        if off || self.found_in_row < MIN_FOUND_IN_ROW {
            return None;
        }
        let returns = support(crop, paced_local);
        // The pass over the whole scan only when the person's returns are missing.
        let hidden = thinned(returns, self.usual_support)
            && covered(occluders(frame.points, paced), self.usual_support);
        hidden.then_some(returns)
    }
}

/// The scan-frame box `b` in the region's frame (`to_local`), with the region's heading: where
/// [`support`] counts the person's returns.
fn in_region(b: &Box3, to_local: &Isometry) -> Box3 {
    let c = Point::new(b.center[0], b.center[1], b.center[2], 0.0).transformed(to_local);
    Box3 {
        center: [c.x, c.y, c.z],
        yaw: 0.0,
        ..*b
    }
}

/// `centre`'s horizontal position moved `offset` metres away from `sensor` (same frame); as it
/// is for a zero, negative-zero or NaN offset, or a centre on top of the sensor.
fn away_from(sensor: &Point, centre: [f32; 3], offset: f32) -> [f32; 2] {
    let (dx, dy) = (centre[0] - sensor.x, centre[1] - sensor.y);
    let range = libm::sqrtf(dx * dx + dy * dy);
    if offset == 0.0 || !offset.is_finite() || range.is_nan() || range <= 1e-3 {
        return [centre[0], centre[1]];
    }
    [
        centre[0] + offset * dx / range,
        centre[1] + offset * dy / range,
    ]
}
