//! Who is in a street scene and where they go, frame by frame: parked and
//! moving cars, cyclists, groups, walkers, joggers, people standing, people
//! crossing the road and people passing between the sensor and someone
//! else. Each is drawn, then kept only if it never runs into anyone placed
//! before it (the ego platform first): up to [`TRIES`] draws, then a person
//! standing on a free stretch of sidewalk, so a scene always holds the people
//! it was asked for.

use core::f32::consts::{FRAC_PI_2, PI, TAU};

use crate::actors::ObjectClass;
use crate::rng::Rng;
use crate::shapes::Pose2;
use crate::street::people::{across_from, beside, follow, straight_line, Goal, Leg, Start};
use crate::street::platform::EgoTrack;
use crate::street::road::Road;
use crate::street::FRAME_PERIOD;

/// Draws per actor before it is given up (vehicles) or made to stand (people).
pub const TRIES: usize = 10;
/// Radius of a person's footprint, metres: two people keep 0.7 m between centres.
const PERSON_RADIUS: f32 = 0.35;

/// What an actor does in the scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Role {
    /// Walks along a sidewalk (and may stop, drift, turn back or cross).
    Walker,
    /// Runs along a sidewalk at 2.2–3 m/s.
    Jogger,
    /// Stands (and may turn, or set off walking).
    Stander,
    /// Waits at the curb, crosses the road, walks on.
    Crosser,
    /// Walks straight through the line of sight to someone else.
    Passer,
    /// One of a group (by group number) walking or standing side by side.
    Group(u32),
    /// A parked car or van.
    Parked,
    /// A car or van driving in its lane.
    Moving,
    /// A cyclist riding along the road's edge.
    Cyclist,
}

/// One actor's world track.
#[derive(Clone, Debug)]
pub struct Track {
    /// Track id.
    pub id: i32,
    /// Class.
    pub class: ObjectClass,
    /// Box size (w, l, h), metres.
    pub size: [f32; 3],
    /// What it does.
    pub role: Role,
    /// World pose (centre of its footprint; yaw where it faces) per frame.
    pub poses: Vec<Pose2>,
}

/// How many of each actor a scene holds.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Cast {
    /// Sizes of the groups (2–4 each).
    pub groups: Vec<usize>,
    /// Of the groups, how many stand together (the others walk).
    pub standing_groups: usize,
    /// Walkers.
    pub walkers: usize,
    /// Joggers.
    pub joggers: usize,
    /// People standing.
    pub standers: usize,
    /// People crossing the road.
    pub crossers: usize,
    /// People passing between the sensor and someone else.
    pub passers: usize,
    /// Parked vehicles.
    pub parked: usize,
    /// Moving vehicles.
    pub moving: usize,
    /// Cyclists.
    pub cyclists: usize,
}

impl Cast {
    /// The people in all.
    pub fn people(&self) -> usize {
        self.groups.iter().sum::<usize>()
            + self.walkers
            + self.joggers
            + self.standers
            + self.crossers
            + self.passers
    }
}

/// What was placed of the cast (people that could not be placed as drawn stand instead).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Placed {
    /// People drawn with another role that ended up standing.
    pub made_to_stand: usize,
    /// Vehicles that found no free place and were left out.
    pub vehicles_left_out: usize,
}

/// A footprint: discs (ahead, left, radius) in the actor's body frame.
struct Occupant<'a> {
    poses: &'a [Pose2],
    discs: Vec<(f32, f32, f32)>,
    bound: f32,
    group: Option<u32>,
    vehicle: bool,
}

impl<'a> Occupant<'a> {
    fn person(poses: &'a [Pose2], group: Option<u32>) -> Self {
        Self {
            poses,
            discs: vec![(0.0, 0.0, PERSON_RADIUS)],
            bound: PERSON_RADIUS,
            group,
            vehicle: false,
        }
    }

    /// A body `length` × `width`, grown by `grow` all round.
    fn body(poses: &'a [Pose2], length: f32, width: f32, grow: f32) -> Self {
        let n = (length / width).ceil().max(1.0) as usize;
        let r = 0.5 * width * 1.15 + grow;
        let span = (length - width).max(0.0);
        let discs = (0..n)
            .map(|i| {
                let f = if n == 1 {
                    0.5
                } else {
                    i as f32 / (n - 1) as f32
                };
                (-0.5 * span + f * span, 0.0, r)
            })
            .collect();
        Self {
            poses,
            discs,
            bound: 0.5 * length.hypot(width) + grow,
            group: None,
            vehicle: true,
        }
    }

    fn of(track: &'a Track) -> Self {
        match track.role {
            Role::Parked | Role::Moving | Role::Cyclist => {
                Self::body(&track.poses, track.size[1], track.size[0], 0.0)
            }
            Role::Group(g) => Self::person(&track.poses, Some(g)),
            _ => Self::person(&track.poses, None),
        }
    }

    /// True when the two come within their footprints plus a margin (0.3 m
    /// between a person and a vehicle, 0.5 m between vehicles) in any frame;
    /// members of one group never clash (they walk 0.5–1.2 m apart by design).
    fn clashes(&self, other: &Occupant) -> bool {
        if self.group.is_some() && self.group == other.group {
            return false;
        }
        let margin = match (self.vehicle, other.vehicle) {
            (false, false) => 0.0,
            (true, true) => 0.5,
            _ => 0.3,
        };
        let reach = self.bound + other.bound + margin;
        self.poses.iter().zip(other.poses).any(|(a, b)| {
            if (a.x - b.x).hypot(a.y - b.y) > reach {
                return false;
            }
            self.discs.iter().any(|&(fa, la, ra)| {
                let pa = a.apply(pvtrack_geometry::Vec3::new(fa, la, 0.0));
                other.discs.iter().any(|&(fb, lb, rb)| {
                    let pb = b.apply(pvtrack_geometry::Vec3::new(fb, lb, 0.0));
                    (pa.x - pb.x).hypot(pa.y - pb.y) < ra + rb + margin
                })
            })
        })
    }
}

/// The scene's actors, placed.
pub struct Layout<'a> {
    road: &'a Road,
    ego: &'a EgoTrack,
    ego_poses: Vec<Pose2>,
    frames: usize,
    seed: u64,
    /// Along-road window people are placed in, metres.
    people_window: (f32, f32),
    /// Along-road window vehicles are placed in, metres.
    vehicle_window: (f32, f32),
    tracks: Vec<Track>,
    placed: Placed,
}

impl<'a> Layout<'a> {
    /// An empty street around the ego platform's drive over `frames` frames.
    pub fn new(road: &'a Road, ego: &'a EgoTrack, frames: usize, seed: u64) -> Self {
        let ego_poses: Vec<Pose2> = (0..frames)
            .map(|k| ego.pose(k as f64 * f64::from(FRAME_PERIOD)))
            .collect();
        let end = (frames as f64 - 1.0).max(0.0) * f64::from(FRAME_PERIOD);
        let (s0, s1) = (ego.s(0.0), ego.s(end));
        Self {
            road,
            ego,
            ego_poses,
            frames,
            seed,
            people_window: (s0 - 10.0, s1 + 40.0),
            vehicle_window: (s0 - 40.0, s1 + 90.0),
            tracks: Vec::new(),
            placed: Placed::default(),
        }
    }

    /// Places `cast`: vehicles first, then groups, the people on their own,
    /// and the passers last (they need someone to pass in front of). Ids:
    /// people from 0 in the order placed, then vehicles and cyclists.
    pub fn place(mut self, cast: &Cast) -> (Vec<Track>, Placed) {
        let mut slot = 0u64;
        let mut next = |n: usize| {
            let first = slot;
            slot += n as u64;
            first..slot
        };
        for i in next(cast.parked) {
            self.vehicle(i, Role::Parked);
        }
        for i in next(cast.moving) {
            self.vehicle(i, Role::Moving);
        }
        for i in next(cast.cyclists) {
            self.vehicle(i, Role::Cyclist);
        }
        for (g, &size) in cast.groups.iter().enumerate() {
            let standing = g < cast.standing_groups;
            self.group(next(1).start, g as u32, size, standing);
        }
        let singles = [
            (Role::Crosser, cast.crossers),
            (Role::Jogger, cast.joggers),
            (Role::Walker, cast.walkers),
            (Role::Stander, cast.standers),
            (Role::Passer, cast.passers),
        ];
        for (role, n) in singles {
            for i in next(n) {
                self.person(i, role);
            }
        }
        let mut tracks = self.tracks;
        // People first, in the order placed; then vehicles.
        tracks.sort_by_key(|t| t.class != ObjectClass::Pedestrian);
        for (id, t) in tracks.iter_mut().enumerate() {
            t.id = id as i32;
        }
        (tracks, self.placed)
    }

    fn rng(&self, slot: u64, attempt: usize) -> Rng {
        Rng::new(&[self.seed, 0x1A_7007, slot, attempt as u64])
    }

    /// True when `candidate` keeps clear of the ego platform and everyone placed.
    fn free(&self, candidate: &Occupant) -> bool {
        let (length, width, clearance) = self.ego.drive().platform.footprint();
        let ego = Occupant::body(&self.ego_poses, length, width, clearance);
        !candidate.clashes(&ego)
            && self
                .tracks
                .iter()
                .all(|t| !candidate.clashes(&Occupant::of(t)))
    }

    fn sidewalk_d(&self, rng: &mut Rng, side: f32) -> f32 {
        let half = self.road.section.half_width();
        let width = self.road.section.sidewalk;
        side * (half + rng.range(0.5, (width - 0.4).max(0.6)))
    }

    fn vehicle(&mut self, slot: u64, role: Role) {
        let section = self.road.section;
        let duration = self.frames as f32 * FRAME_PERIOD;
        for attempt in 0..TRIES {
            let mut rng = self.rng(slot, attempt);
            let side = if rng.chance(0.5) { 1.0 } else { -1.0 };
            let (class, size) = match role {
                Role::Cyclist => (
                    ObjectClass::Cyclist,
                    [
                        rng.range(0.55, 0.7),
                        rng.range(1.6, 1.9),
                        rng.range(1.6, 1.85),
                    ],
                ),
                _ if rng.chance(0.2) => (
                    ObjectClass::Van,
                    [
                        rng.range(1.9, 2.1),
                        rng.range(4.9, 5.6),
                        rng.range(1.9, 2.3),
                    ],
                ),
                _ => (
                    ObjectClass::Car,
                    [
                        rng.range(1.7, 1.9),
                        rng.range(3.9, 4.8),
                        rng.range(1.45, 1.65),
                    ],
                ),
            };
            let s_mid = rng.range(self.vehicle_window.0, self.vehicle_window.1);
            // Right-hand traffic: the right side (−d) drives along +s.
            let forward = side < 0.0;
            let (d, speed) = match role {
                Role::Parked => {
                    if section.parking <= 0.0 {
                        return;
                    }
                    let d = side * (section.half_width() - 0.5 * section.parking);
                    (d, 0.0)
                }
                Role::Moving => {
                    let lane = (rng.next_u64() % u64::from(section.lanes.max(1))) as u32;
                    (section.lane_center(side, lane), rng.range(4.0, 14.0))
                }
                _ => (
                    side * (section.lanes as f32 * section.lane - 0.6),
                    rng.range(3.0, 6.5),
                ),
            };
            // Parked cars mostly face the traffic on their side.
            let facing = if role == Role::Parked && rng.chance(0.1) {
                !forward
            } else {
                forward
            };
            let dir = if forward { 1.0 } else { -1.0 };
            let poses: Vec<Pose2> = (0..self.frames)
                .map(|k| {
                    let t = k as f32 * FRAME_PERIOD - 0.5 * duration;
                    self.road.pose(s_mid + dir * speed * t, d, facing)
                })
                .collect();
            let track = Track {
                id: 0,
                class,
                size,
                role,
                poses,
            };
            if self.free(&Occupant::of(&track)) {
                self.tracks.push(track);
                return;
            }
        }
        self.placed.vehicles_left_out += 1;
    }

    /// A person's box size (w, l, h): the length grows with the stride.
    fn body(rng: &mut Rng, role: Role) -> [f32; 3] {
        let h = if rng.chance(0.06) {
            rng.range(1.1, 1.45)
        } else {
            (1.72 + 0.08 * rng.normal()).clamp(1.5, 1.95)
        };
        let scale = h / 1.75;
        let w = rng.range(0.5, 0.75) * scale.max(0.8);
        let l = match role {
            Role::Stander => rng.range(0.45, 0.8),
            Role::Jogger => rng.range(1.0, 1.3),
            _ => rng.range(0.6, 1.0),
        } * scale.max(0.8);
        [w, l, h]
    }

    /// A plan along the sidewalk on `side`: walk, maybe stop, drift, turn back or cross.
    fn walk_plan(
        &self,
        rng: &mut Rng,
        side: f32,
        d: f32,
        speed: f32,
        events: bool,
    ) -> (Start, Vec<Leg>) {
        let duration = self.frames as f32 * FRAME_PERIOD;
        let forward = rng.chance(0.5);
        let s = rng.range(self.people_window.0, self.people_window.1);
        let start = Start {
            s,
            d,
            psi: if forward { 0.0 } else { PI },
            speed,
        };
        let along = |forward: bool, d: f32| Goal::Along { forward, d, speed };
        let mut legs = vec![];
        let mut now_forward = forward;
        if events {
            // Up to two events, in time order.
            let mut times = [rng.range(0.5, duration), rng.range(0.5, duration)];
            times.sort_by(f32::total_cmp);
            for at in times {
                let roll = rng.unit();
                if roll < 0.3 {
                    legs.push(Leg {
                        goal: along(now_forward, d),
                        until: at,
                    });
                    let wait = rng.range(1.0, 4.0);
                    legs.push(Leg {
                        goal: Goal::Stand { psi: None },
                        until: at + wait,
                    });
                } else if roll < 0.45 {
                    legs.push(Leg {
                        goal: along(now_forward, d),
                        until: at,
                    });
                    now_forward = !now_forward;
                } else if roll < 0.6 {
                    legs.push(Leg {
                        goal: along(now_forward, d),
                        until: at,
                    });
                    let other = -side;
                    let until_d = self.sidewalk_d(rng, other);
                    let psi = across_from(side) + rng.range(-0.3, 0.3);
                    legs.push(Leg {
                        goal: Goal::Cross {
                            psi,
                            speed,
                            until_d,
                        },
                        until: f32::MAX,
                    });
                    legs.push(Leg {
                        goal: along(rng.chance(0.5), until_d),
                        until: f32::MAX,
                    });
                    return (start, legs);
                } else if roll < 0.8 {
                    legs.push(Leg {
                        goal: along(now_forward, d),
                        until: at,
                    });
                    let drift = self.sidewalk_d(rng, side);
                    legs.push(Leg {
                        goal: along(now_forward, drift),
                        until: f32::MAX,
                    });
                    return (start, legs);
                }
            }
        }
        legs.push(Leg {
            goal: along(now_forward, d),
            until: f32::MAX,
        });
        (start, legs)
    }

    fn person(&mut self, slot: u64, role: Role) {
        for attempt in 0..TRIES {
            let mut rng = self.rng(slot, attempt);
            let size = Self::body(&mut rng, role);
            let poses = match role {
                Role::Passer => match self.passer(&mut rng) {
                    Some(p) => p,
                    None => continue,
                },
                _ => self.single(&mut rng, role),
            };
            if self.free(&Occupant::person(&poses, None)) {
                self.tracks.push(Track {
                    id: 0,
                    class: ObjectClass::Pedestrian,
                    size,
                    role,
                    poses,
                });
                return;
            }
        }
        self.stand_somewhere(slot, role);
    }

    fn single(&self, rng: &mut Rng, role: Role) -> Vec<Pose2> {
        let side = if rng.chance(0.5) { 1.0 } else { -1.0 };
        let d = self.sidewalk_d(rng, side);
        let duration = self.frames as f32 * FRAME_PERIOD;
        let (start, legs) = match role {
            Role::Jogger => {
                let speed = rng.range(2.2, 3.0);
                self.walk_plan(rng, side, d, speed, false)
            }
            Role::Stander => {
                let s = rng.range(self.people_window.0, self.people_window.1);
                let facing = rng.range(-PI, PI);
                let start = Start {
                    s,
                    d,
                    psi: facing,
                    speed: 0.0,
                };
                let at = rng.range(0.5, duration);
                let mut legs = vec![Leg {
                    goal: Goal::Stand { psi: Some(facing) },
                    until: at,
                }];
                if rng.chance(0.25) {
                    // Sets off walking.
                    let forward = rng.chance(0.5);
                    let speed = rng.range(0.6, 1.5);
                    legs.push(Leg {
                        goal: Goal::Along { forward, d, speed },
                        until: f32::MAX,
                    });
                } else {
                    let turned = facing + rng.range(-FRAC_PI_2, FRAC_PI_2);
                    legs.push(Leg {
                        goal: Goal::Stand { psi: Some(turned) },
                        until: f32::MAX,
                    });
                }
                (start, legs)
            }
            Role::Crosser => {
                // Waits at the curb, crosses in front of the platform, walks on.
                let go = rng.range(0.0, (duration - 3.0).max(0.1));
                let ahead = self.ego.s(f64::from(go)) + rng.range(5.0, 30.0);
                let half = self.road.section.half_width();
                let d = side * (half + rng.range(0.3, 1.0));
                let psi = across_from(side);
                let speed = rng.range(0.9, 1.8);
                let start = Start {
                    s: ahead,
                    d,
                    psi,
                    speed: 0.0,
                };
                let until_d = self.sidewalk_d(rng, -side);
                let legs = vec![
                    Leg {
                        goal: Goal::Stand { psi: Some(psi) },
                        until: go,
                    },
                    Leg {
                        goal: Goal::Cross {
                            psi: psi + rng.range(-0.25, 0.25),
                            speed,
                            until_d,
                        },
                        until: f32::MAX,
                    },
                    Leg {
                        goal: Goal::Along {
                            forward: rng.chance(0.5),
                            d: until_d,
                            speed,
                        },
                        until: f32::MAX,
                    },
                ];
                (start, legs)
            }
            _ => {
                let speed = (1.3 + 0.3 * rng.normal()).clamp(0.5, 1.8);
                self.walk_plan(rng, side, d, speed, true)
            }
        };
        follow(self.road, start, &legs, self.frames)
    }

    /// A straight walk through the line of sight from the sensor to someone
    /// 5–25 m away, 30–70 % of the way along it; `None` if nobody is.
    fn passer(&self, rng: &mut Rng) -> Option<Vec<Pose2>> {
        let people: Vec<&Track> = self
            .tracks
            .iter()
            .filter(|t| t.class == ObjectClass::Pedestrian && t.role != Role::Passer)
            .collect();
        if people.is_empty() {
            return None;
        }
        let target = people[(rng.next_u64() % people.len() as u64) as usize];
        let seen: Vec<usize> = (0..self.frames)
            .filter(|&k| {
                let (e, p) = (self.ego_poses[k], target.poses[k]);
                (5.0..25.0).contains(&(p.x - e.x).hypot(p.y - e.y))
            })
            .collect();
        if seen.is_empty() {
            return None;
        }
        let k0 = seen[(rng.next_u64() % seen.len() as u64) as usize];
        let (e, p) = (self.ego_poses[k0], target.poses[k0]);
        let f = rng.range(0.3, 0.7);
        let through = (e.x + f * (p.x - e.x), e.y + f * (p.y - e.y));
        let sight = (p.y - e.y).atan2(p.x - e.x);
        let side = if rng.chance(0.5) { 1.0 } else { -1.0 };
        let heading = sight + side * FRAC_PI_2 + rng.range(-0.3, 0.3);
        let speed = rng.range(1.0, 1.6);
        Some(straight_line(
            through,
            heading,
            speed,
            k0 as f32 * FRAME_PERIOD,
            self.frames,
        ))
    }

    /// Someone standing all along at road coordinates (`s`, `d`), facing `psi` off the road's heading.
    fn standing(&self, s: f32, d: f32, psi: f32) -> Vec<Pose2> {
        let start = Start {
            s,
            d,
            psi,
            speed: 0.0,
        };
        let legs = [Leg {
            goal: Goal::Stand { psi: Some(psi) },
            until: f32::MAX,
        }];
        follow(self.road, start, &legs, self.frames)
    }

    fn group(&mut self, slot: u64, group: u32, size: usize, standing: bool) {
        for attempt in 0..TRIES {
            let mut rng = self.rng(slot, attempt);
            let side = if rng.chance(0.5) { 1.0 } else { -1.0 };
            let d = self.sidewalk_d(&mut rng, side);
            let centre = if standing {
                let s = rng.range(self.people_window.0, self.people_window.1);
                let psi = rng.range(-PI, PI);
                self.standing(s, d, psi)
            } else {
                let speed = (1.2 + 0.25 * rng.normal()).clamp(0.6, 1.7);
                // Groups stop together but do not turn back or cross.
                let (start, mut legs) = self.walk_plan(&mut rng, side, d, speed, false);
                if rng.chance(0.3) {
                    let duration = self.frames as f32 * FRAME_PERIOD;
                    let at = rng.range(0.5, duration);
                    let goal = legs[0].goal;
                    legs = vec![
                        Leg { goal, until: at },
                        Leg {
                            goal: Goal::Stand { psi: None },
                            until: at + rng.range(1.0, 4.0),
                        },
                        Leg {
                            goal,
                            until: f32::MAX,
                        },
                    ];
                }
                follow(self.road, start, &legs, self.frames)
            };
            // Side by side, 0.55–1.05 m between neighbours, a little staggered.
            let mut left = 0.0;
            let mut offsets = Vec::with_capacity(size);
            for i in 0..size {
                if i > 0 {
                    left += rng.range(0.55, 1.05);
                }
                offsets.push((rng.range(-0.2, 0.2), left));
            }
            let mean = left / 2.0;
            for o in &mut offsets {
                o.1 -= mean;
            }
            let mut members = beside(&centre, &offsets);
            if standing {
                face_each_other(&mut members, &mut rng);
            }
            let occupants: Vec<Occupant> = members
                .iter()
                .map(|m| Occupant::person(m, Some(group)))
                .collect();
            if occupants.iter().all(|o| self.free(o)) {
                for poses in members {
                    let size = Self::body(&mut rng, Role::Walker);
                    self.tracks.push(Track {
                        id: 0,
                        class: ObjectClass::Pedestrian,
                        size,
                        role: Role::Group(group),
                        poses,
                    });
                }
                return;
            }
        }
        for _ in 0..size {
            self.stand_somewhere(slot, Role::Group(group));
        }
    }

    /// A person who could not be placed as drawn: standing on a free stretch
    /// of sidewalk in the window, or past it when the window is full.
    fn stand_somewhere(&mut self, slot: u64, _drawn: Role) {
        self.placed.made_to_stand += 1;
        let n = self.tracks.len() as u64;
        let mut last = None;
        for attempt in 0..10_000u64 {
            let mut rng = Rng::new(&[self.seed, 0x57A4D, slot, n, attempt]);
            let side = if rng.chance(0.5) { 1.0 } else { -1.0 };
            let d = self.sidewalk_d(&mut rng, side);
            let (lo, hi) = self.people_window;
            // After 100 tries in the window, further and further past its end.
            let s = if attempt < 100 {
                rng.range(lo, hi)
            } else {
                hi + 1.5 * (attempt - 100) as f32
            };
            let psi = rng.range(0.0, TAU);
            let poses = self.standing(s, d, psi);
            let size = Self::body(&mut rng, Role::Stander);
            let track = Track {
                id: 0,
                class: ObjectClass::Pedestrian,
                size,
                role: Role::Stander,
                poses,
            };
            if self.free(&Occupant::of(&track)) {
                self.tracks.push(track);
                return;
            }
            last = Some(track);
        }
        // Ten thousand places taken: the person stands in the last one regardless.
        self.tracks.extend(last);
    }
}

/// Turns the members of a standing group towards its middle (give or take 0.3 rad).
fn face_each_other(members: &mut [Vec<Pose2>], rng: &mut Rng) {
    let n = members.len() as f32;
    let jitter: Vec<f32> = members.iter().map(|_| rng.range(-0.3, 0.3)).collect();
    let frames = members.first().map_or(0, |m| m.len());
    for k in 0..frames {
        let (cx, cy) = members
            .iter()
            .fold((0.0, 0.0), |(x, y), m| (x + m[k].x / n, y + m[k].y / n));
        for (m, j) in members.iter_mut().zip(&jitter) {
            let p = &mut m[k];
            p.yaw = pvtrack_geometry::wrap_angle((cy - p.y).atan2(cx - p.x) + j);
        }
    }
}
