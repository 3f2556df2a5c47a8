//! Who to follow: the person standing nearest a bearing, within a range, in one scan.
//!
//! A robot starts following "the person in front of me": nobody types that person's box.
//! [`Latch::find`] looks along an [`Aim`] (a bearing and the farthest range to look at), in a
//! corridor [`LATCH_HALF_WIDTH`] either side of the bearing's ray, and answers the box of the
//! person-sized thing whose centre lies nearest that ray, or a [`LatchError`] that says what
//! stands there instead.
//!
//! How it finds people, all in fixed buffers:
//! 1. the scan's finite returns in the corridor (gathered [`LATCH_MARGIN`] wider) drop their
//!    ground: the lowest return of each cell of a [`LATCH_GROUND_CELL`] grid, no higher than
//!    [`LATCH_GROUND_STEP`] over its neighbours' ground, plus [`PRIOR_GROUND_CLEARANCE`];
//! 2. the rest are grouped into things: returns within [`LATCH_LINK`] of each other
//!    horizontally and [`LATCH_LINK_HEIGHT`] vertically are one thing, so two people side by
//!    side stay two things and a head under a ceiling stays apart from it;
//! 3. each thing is a person when it passes the tracker's human priors ([`person_sized`] over
//!    its own returns, seen through the scan's [`Sight`]), has enough returns for those priors
//!    to bite ([`PRIOR_FULL_SCAN_POINTS`]), rises no higher over the ground than a person, and
//!    spans at least a person's least length ([`PRIOR_LENGTH`]) horizontally (a pole does not);
//! 4. of the persons within the range whose centres lie as near the ray as the nearest one
//!    (within [`LATCH_TIE`]), the one nearest the LiDAR is the answer (it stands in front),
//!    unless another of them stands less than [`LATCH_DEPTH_GAP`] behind it (beside it): then
//!    the aim is ambiguous.
//!
//! [`Seek`] repeats this scan after scan, for at most a bounded number of scans.
//!
//! Frames and units: points and boxes in the LiDAR frame (x forward, y left, z up), metres;
//! bearings in radians about +z from +x (counter-clockwise, so left is positive).

use core::fmt;

use pvtrack_geometry::{wrap_angle, Box3, Point};

use crate::config::*;
use crate::pvtrack::{ground_under, person_sized, Sight};

/// Where to look: a bearing, and the farthest horizontal range a person may stand at.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Aim {
    range_m: f32,
    bearing_rad: f32,
}

impl Aim {
    /// Straight ahead (bearing 0), within 5 m.
    pub const AHEAD: Self = Self {
        range_m: 5.0,
        bearing_rad: 0.0,
    };

    /// An aim at `bearing_rad` (any finite angle; wrapped) within `range_m` metres, which
    /// must be finite, above [`LATCH_MIN_RANGE`] and at most [`LATCH_MAX_RANGE`].
    pub fn new(range_m: f32, bearing_rad: f32) -> Result<Self, LatchError> {
        let in_reach = range_m > LATCH_MIN_RANGE && range_m <= LATCH_MAX_RANGE;
        if !in_reach || !bearing_rad.is_finite() {
            return Err(LatchError::InvalidAim);
        }
        Ok(Self {
            range_m,
            bearing_rad: wrap_angle(bearing_rad),
        })
    }

    /// The farthest range looked at for the person, metres.
    pub fn range_m(&self) -> f32 {
        self.range_m
    }

    /// The bearing, radians in (-π, π].
    pub fn bearing_rad(&self) -> f32 {
        self.bearing_rad
    }
}

/// What a thing in the corridor is, as far as one scan tells.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum Shape {
    /// Person-sized.
    Person,
    /// Too few returns to tell ([`PRIOR_FULL_SCAN_POINTS`]).
    Sparse,
    /// Wider than a person's footprint: a wall, a car, a hedge, people pressed together.
    Wide,
    /// Rises higher over the ground than a person: a pole, a tree, a building.
    Tall,
    /// Narrower than a person: a post, a thin pole.
    Thin,
    /// Not person-sized otherwise: lower than a person can show at its range.
    Short,
    /// So near the LiDAR that its band of elevations there is lower than a person's least
    /// height ([`PRIOR_HEIGHT`]): whatever it is, one scan cannot tell it from a person (the
    /// robot's own frame, a table the sensor stands on).
    TooNear,
}

/// A thing found in the corridor.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Found {
    /// Horizontal range of its centre (the mean of its returns), metres.
    pub range_m: f32,
    /// Bearing of its centre, radians in (-π, π].
    pub bearing_rad: f32,
    /// Its centre's distance from the aimed ray, metres.
    pub offset_m: f32,
    /// Its longer horizontal extent, metres.
    pub extent_m: f32,
    /// How high its top stands over the ground, metres.
    pub height_m: f32,
    /// What it is.
    pub shape: Shape,
}

/// Why no person was latched on.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum LatchError {
    /// The aim's range is not finite, not above [`LATCH_MIN_RANGE`] or above
    /// [`LATCH_MAX_RANGE`], or its bearing is not finite.
    InvalidAim,
    /// Nothing stands in the corridor within the range: bare ground, or noise.
    Nothing,
    /// Things stand in the corridor within the range but none is person-sized: the one
    /// nearest the bearing.
    NotAPerson(Found),
    /// No person stands within the range, but one stands farther (up to
    /// [`LATCH_LOOK_BEYOND`] past it): the one nearest the bearing.
    TooFar(Found),
    /// Persons stand equally near the bearing (see [`LATCH_TIE`]): how many (at least 2), and
    /// the nearest to the ray.
    Ambiguous {
        /// Persons equally near.
        count: u8,
        /// The one nearest the ray.
        nearest: Found,
    },
}

impl fmt::Display for Found {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let what = match self.shape {
            Shape::Person => "a person",
            Shape::Sparse => "something too sparse to tell",
            Shape::Wide => "something wider than a person",
            Shape::Tall => "something taller than a person",
            Shape::Thin => "something thinner than a person",
            Shape::Short => "something lower than a person",
            Shape::TooNear => "something too near to tell",
        };
        write!(
            f,
            "{what} at {:.1} m, bearing {:.0}° ({:.2} m across, {:.2} m high)",
            self.range_m,
            self.bearing_rad.to_degrees(),
            self.extent_m,
            self.height_m
        )
    }
}

impl fmt::Display for LatchError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidAim => f.write_str("the aim's range or bearing is out of reach"),
            Self::Nothing => f.write_str("nothing stands there"),
            Self::NotAPerson(found) => write!(f, "no person there; nearest: {found}"),
            Self::TooFar(found) => write!(f, "no person within range; beyond it: {found}"),
            Self::Ambiguous { count, nearest } => {
                write!(
                    f,
                    "{count} persons equally near the bearing; nearest: {nearest}"
                )
            }
        }
    }
}

impl core::error::Error for LatchError {}

/// A person kept while a scan is searched.
#[derive(Clone, Copy, Debug)]
struct Candidate {
    found: Found,
    /// Centre in the corridor frame (along the ray, across it), metres.
    at: [f32; 2],
    /// Top of its returns, LiDAR z, metres.
    top: f32,
    /// Whether its top lies under the top of the LiDAR's band (not cut by it).
    head_seen: bool,
    /// The extent of its returns across its line of sight, metres.
    across: f32,
}

/// One thing's summary, from its returns (corridor frame).
#[derive(Clone, Copy, Debug)]
struct Thing {
    count: usize,
    mean: [f32; 2],
    lo: [f32; 3],
    hi: [f32; 3],
}

impl Thing {
    fn of(points: &[Point]) -> Self {
        let (mut sum, mut lo, mut hi) = ([0.0f32; 2], [f32::MAX; 3], [f32::MIN; 3]);
        for p in points {
            let q = [p.x, p.y, p.z];
            sum[0] += p.x;
            sum[1] += p.y;
            for k in 0..3 {
                lo[k] = lo[k].min(q[k]);
                hi[k] = hi[k].max(q[k]);
            }
        }
        let n = points.len().max(1) as f32;
        Self {
            count: points.len(),
            mean: [sum[0] / n, sum[1] / n],
            lo,
            hi,
        }
    }

    fn extent(&self) -> f32 {
        (self.hi[0] - self.lo[0]).max(self.hi[1] - self.lo[1])
    }
}

/// The corridor's frame: `u` along the aimed ray, `v` across it (left positive), z kept.
#[derive(Clone, Copy, Debug)]
struct Corridor {
    cos: f32,
    sin: f32,
    /// Farthest `u` gathered.
    far: f32,
    /// Farthest `|v|` gathered.
    half: f32,
    /// Ground cell edge.
    cell: f32,
}

impl Corridor {
    fn new(aim: &Aim) -> Self {
        let far = aim.range_m + LATCH_RANGE_SLACK + LATCH_LOOK_BEYOND;
        let half = LATCH_HALF_WIDTH + LATCH_MARGIN;
        let cell = LATCH_GROUND_CELL
            .max(far / LATCH_GROUND_ALONG as f32)
            .max(2.0 * half / LATCH_GROUND_ACROSS as f32);
        Self {
            cos: libm::cosf(aim.bearing_rad),
            sin: libm::sinf(aim.bearing_rad),
            far,
            half,
            cell,
        }
    }

    /// `p` in the corridor frame, when it is finite and inside the corridor.
    fn local(&self, p: &Point) -> Option<Point> {
        let u = self.cos * p.x + self.sin * p.y;
        let v = -self.sin * p.x + self.cos * p.y;
        // (A return farther than the corridor reaches is not in it, whatever its height.)
        let inside = (LATCH_MIN_RANGE..=self.far).contains(&u)
            && v.abs() <= self.half
            && p.z.abs() <= self.far;
        inside.then_some(Point::new(u, v, p.z, 0.0))
    }

    /// A corridor-frame (u, v) back in the LiDAR frame.
    fn to_lidar(self, u: f32, v: f32) -> [f32; 2] {
        [self.cos * u - self.sin * v, self.sin * u + self.cos * v]
    }

    /// The ground cell of a corridor-frame point (inside the corridor).
    fn ground_cell(&self, q: &Point) -> usize {
        let i = ((q.x / self.cell) as usize).min(LATCH_GROUND_ALONG - 1);
        let j = (((q.y + self.half) / self.cell) as usize).min(LATCH_GROUND_ACROSS - 1);
        i * LATCH_GROUND_ACROSS + j
    }

    /// The link cell key of a corridor-frame point: cells of [`LATCH_LINK`], row by row along
    /// the ray, with a spare column either side so a neighbour's key never underflows.
    fn key(&self, q: &Point) -> u32 {
        let (i, j) = self.link_cell(q);
        i * LINK_COLUMNS + j
    }

    fn link_cell(&self, q: &Point) -> (u32, u32) {
        let i = (q.x / LATCH_LINK) as u32;
        let j = ((q.y + self.half) / LATCH_LINK) as u32 + 1;
        (i, j.min(LINK_COLUMNS - 2))
    }
}

/// Link cells across the corridor, the spare columns included.
const LINK_COLUMNS: u32 = (2.0 * (LATCH_HALF_WIDTH + LATCH_MARGIN) / LATCH_LINK) as u32 + 3;
const UNLABELLED: f32 = -1.0;

/// The "who to follow" step: finds the person an [`Aim`] points at in one scan. All buffers
/// are inline (about 40 KiB): keep it in a `static` or a long-lived struct on firmware.
pub struct Latch {
    /// The corridor's above-ground returns, in the corridor frame; `intensity` holds each
    /// return's thing label while a scan is searched.
    points: [Point; LATCH_POINTS],
    queue: [u16; LATCH_POINTS],
    ground: [f32; LATCH_GROUND_ALONG * LATCH_GROUND_ACROSS],
    scratch: [f32; LATCH_GROUND_ALONG * LATCH_GROUND_ACROSS],
}

impl Default for Latch {
    fn default() -> Self {
        Self::new()
    }
}

impl Latch {
    /// A latch; `const`, so firmware can place it in a `static`.
    pub const fn new() -> Self {
        Self {
            points: [Point::new(0.0, 0.0, 0.0, 0.0); LATCH_POINTS],
            queue: [0; LATCH_POINTS],
            ground: [f32::INFINITY; LATCH_GROUND_ALONG * LATCH_GROUND_ACROSS],
            scratch: [f32::INFINITY; LATCH_GROUND_ALONG * LATCH_GROUND_ACROSS],
        }
    }

    /// The box of the person `aim` points at in `scan` (LiDAR frame; NaN and infinite returns
    /// are ignored), or what stands there instead.
    ///
    /// The box's centre is the mean of the person's returns moved [`LATCH_DEPTH_OFFSET`]
    /// away from the LiDAR, its bottom the ground under them ([`ground_under`] over the
    /// whole scan, else the ground grid's), its height their top over that ground (within
    /// [`PRIOR_HEIGHT`]), its heading the line of sight, its width
    /// their returns' spread across it plus [`LATCH_WIDTH_MARGIN`] (within [`LATCH_WIDTH`]), its
    /// length [`LATCH_BOX_SIZE`]'s.
    /// Ties in the order of things (same offset) go to the thing met first in the corridor
    /// (nearest the LiDAR along the ray, then rightmost). The work is bounded by the scan's
    /// length (three passes over it) and [`LATCH_POINTS`].
    pub fn find(&mut self, scan: &[Point], aim: &Aim) -> Result<Box3, LatchError> {
        let corridor = Corridor::new(aim);
        let (n, stride) = self.gather(scan, &corridor);
        self.group(n, &corridor);
        let sight = Sight::of(scan);

        // Sort by thing: each thing's returns are one run of the buffer. The slot before a run
        // (the spare first slot, or the last return of a thing already judged) takes the
        // ground under the thing, so the priors see where it stands.
        self.points[1..=n].sort_unstable_by(|a, b| a.intensity.total_cmp(&b.intensity));
        let mut persons = [None::<Candidate>; LATCH_CANDIDATES];
        let mut nearest_other: Option<Found> = None;
        let mut start = 1;
        while start <= n {
            let label = self.points[start].intensity;
            let mut end = start + 1;
            while end <= n && self.points[end].intensity == label {
                end += 1;
            }
            let thing = Thing::of(&self.points[start..end]);
            let ground = self.ground_under(&thing, &corridor);
            self.points[start - 1] = Point::new(thing.mean[0], thing.mean[1], ground, 0.0);
            let crop = &self.points[start - 1..end];
            let judged = judge(&thing, stride, ground, crop, &sight, aim);
            start = end;
            let Some(c) = judged else {
                continue;
            };
            if c.found.shape == Shape::Person {
                keep_nearest(&mut persons, c);
            } else if c.found.range_m <= aim.range_m + LATCH_RANGE_SLACK
                && nearest_other.is_none_or(|o| c.found.offset_m < o.offset_m)
            {
                nearest_other = Some(c.found);
            }
        }
        let in_range = |c: &&Candidate| c.found.range_m <= aim.range_m + LATCH_RANGE_SLACK;
        let best = persons
            .iter()
            .flatten()
            .filter(in_range)
            .fold(None, |b, c| nearer(b, c));
        let Some(best) = best else {
            let beyond = persons
                .iter()
                .flatten()
                .fold(None, |b: Option<&Candidate>, c| nearer(b, c));
            return Err(match (beyond, nearest_other) {
                (Some(b), _) => LatchError::TooFar(b.found),
                (None, Some(o)) => LatchError::NotAPerson(o),
                (None, None) => LatchError::Nothing,
            });
        };
        // Of the persons as near the ray as the nearest, the one nearest the LiDAR stands in
        // front; anyone else less than a depth gap behind them stands beside them.
        let near_ray = |c: &&Candidate| c.found.offset_m <= best.found.offset_m + LATCH_TIE;
        let front = persons
            .iter()
            .flatten()
            .filter(in_range)
            .filter(near_ray)
            .fold(best, |f, c| {
                if c.found.range_m < f.found.range_m {
                    c
                } else {
                    f
                }
            });
        let beside = persons
            .iter()
            .flatten()
            .filter(in_range)
            .filter(near_ray)
            .filter(|c| c.found.range_m < front.found.range_m + LATCH_DEPTH_GAP)
            .count();
        if beside > 1 {
            return Err(LatchError::Ambiguous {
                count: beside.min(u8::MAX as usize) as u8,
                nearest: best.found,
            });
        }
        let chosen = front;
        Ok(self.boxed(chosen, scan, &corridor))
    }

    /// Gathers the corridor's above-ground returns into the buffer from its second slot on
    /// (every k-th when more than fit); answers how many it holds, and k.
    fn gather(&mut self, scan: &[Point], corridor: &Corridor) -> (usize, usize) {
        // Each cell's two lowest returns: the second is its ground, so that one stray return
        // below the ground (a multipath echo) does not lift everything over it.
        let second = &mut self.scratch;
        second.fill(f32::INFINITY);
        self.ground.fill(f32::INFINITY);
        for q in scan.iter().filter_map(|p| corridor.local(p)) {
            let k = corridor.ground_cell(&q);
            let (lowest, next) = (&mut self.ground[k], &mut second[k]);
            if q.z < *lowest {
                *next = *lowest;
                *lowest = q.z;
            } else if q.z < *next {
                *next = q.z;
            }
        }
        for (g, s) in self.ground.iter_mut().zip(second.iter_mut()) {
            if s.is_finite() {
                *g = *s;
            }
            *s = *g;
        }
        // A cell may hold no ground (a body, a trunk, the foot of a wall): it is at most a
        // step above its neighbours' ground.
        let lowest = &self.scratch;
        for i in 0..LATCH_GROUND_ALONG {
            for j in 0..LATCH_GROUND_ACROSS {
                let mut around = f32::INFINITY;
                for di in i.saturating_sub(1)..=(i + 1).min(LATCH_GROUND_ALONG - 1) {
                    for dj in j.saturating_sub(1)..=(j + 1).min(LATCH_GROUND_ACROSS - 1) {
                        if (di, dj) != (i, j) {
                            around = around.min(lowest[di * LATCH_GROUND_ACROSS + dj]);
                        }
                    }
                }
                let g = &mut self.ground[i * LATCH_GROUND_ACROSS + j];
                *g = g.min(around + LATCH_GROUND_STEP);
            }
        }
        let above = |q: &Point, ground: &[f32]| {
            q.z > ground[corridor.ground_cell(q)] + PRIOR_GROUND_CLEARANCE
        };
        let total = scan
            .iter()
            .filter_map(|p| corridor.local(p))
            .filter(|q| above(q, &self.ground))
            .count();
        let stride = total.div_ceil(LATCH_POINTS - 1).max(1);
        let mut n = 0;
        let kept = scan
            .iter()
            .filter_map(|p| corridor.local(p))
            .filter(|q| above(q, &self.ground))
            .step_by(stride);
        for q in kept {
            if n == LATCH_POINTS - 1 {
                break;
            }
            n += 1;
            self.points[n] = Point::new(q.x, q.y, q.z, UNLABELLED);
        }
        (n, stride)
    }

    /// Labels the `n` gathered returns by thing (in `intensity`: 0, 1, …).
    fn group(&mut self, n: usize, corridor: &Corridor) {
        let points = &mut self.points[1..=n];
        points.sort_unstable_by_key(|p| corridor.key(p));
        let (r2, mut label) = (LATCH_LINK * LATCH_LINK, 0.0f32);
        for seed in 0..n {
            if points[seed].intensity != UNLABELLED {
                continue;
            }
            points[seed].intensity = label;
            self.queue[0] = seed as u16;
            let (mut head, mut tail) = (0usize, 1usize);
            while head < tail {
                let p = points[self.queue[head] as usize];
                head += 1;
                let (i, j) = corridor.link_cell(&p);
                for ci in i.saturating_sub(1)..=i + 1 {
                    let from =
                        points.partition_point(|q| corridor.key(q) < ci * LINK_COLUMNS + j - 1);
                    let to =
                        points.partition_point(|q| corridor.key(q) <= ci * LINK_COLUMNS + j + 1);
                    for (k, q) in (from..to).zip(points[from..to].iter_mut()) {
                        let (dx, dy) = (q.x - p.x, q.y - p.y);
                        if q.intensity == UNLABELLED
                            && dx * dx + dy * dy <= r2
                            && (q.z - p.z).abs() <= LATCH_LINK_HEIGHT
                            && tail < LATCH_POINTS
                        {
                            q.intensity = label;
                            self.queue[tail] = k as u16;
                            tail += 1;
                        }
                    }
                }
            }
            label += 1.0;
        }
    }

    /// The ground under `thing`: the grid's at its centre, but no higher than a clearance
    /// under its lowest return (where the ground it stands on was hidden, the grid's cell
    /// holds only its body or what hides it).
    fn ground_under(&self, thing: &Thing, corridor: &Corridor) -> f32 {
        let probe = Point::new(thing.mean[0], thing.mean[1], 0.0, 0.0);
        let grid = self.ground[corridor.ground_cell(&probe)];
        grid.min(thing.lo[2] - PRIOR_GROUND_CLEARANCE)
    }

    /// The box of a latched person.
    fn boxed(&self, c: &Candidate, scan: &[Point], corridor: &Corridor) -> Box3 {
        let [u, v] = c.at;
        let range = libm::sqrtf(u * u + v * v).max(f32::MIN_POSITIVE);
        let push = 1.0 + LATCH_DEPTH_OFFSET / range;
        let [x, y] = corridor.to_lidar(u * push, v * push);
        let grid_ground = c.top - c.found.height_m;
        let ground = ground_under(scan, &[x, y, 0.0])
            .filter(|g| g.is_finite())
            .unwrap_or(grid_ground);
        let seen = c.top - ground;
        let h = if c.head_seen {
            seen
        } else {
            seen.max(LATCH_BOX_SIZE.2)
        };
        let h = h.clamp(PRIOR_HEIGHT.0, PRIOR_HEIGHT.1);
        // Facing the LiDAR or turned away (the line of sight is the box's heading), the
        // person's width is what their returns span across it; their depth is not seen.
        let w = (c.across + LATCH_WIDTH_MARGIN).clamp(LATCH_WIDTH.0, LATCH_WIDTH.1);
        Box3::new(
            [x, y, ground + 0.5 * h],
            w,
            LATCH_BOX_SIZE.1,
            h,
            libm::atan2f(y, x),
        )
    }
}

/// What `thing` standing on `ground` is (`None`: noise, or its centre outside the corridor of
/// `aim`); `crop` holds its returns (every `stride`-th of the scan's) and one at the ground
/// under its centre (corridor frame).
fn judge(
    thing: &Thing,
    stride: usize,
    ground: f32,
    crop: &[Point],
    sight: &Sight,
    aim: &Aim,
) -> Option<Candidate> {
    let [u, v] = thing.mean;
    if thing.count < LATCH_MIN_THING_POINTS || v.abs() > LATCH_HALF_WIDTH || u < LATCH_MIN_RANGE {
        return None;
    }
    let height = thing.hi[2] - ground;
    let extent = thing.extent();
    let line_of_sight = libm::atan2f(v, u);
    let center = [u, v, 0.5 * (ground + thing.hi[2])];
    let shape = if sight.visible_height(&center) < PRIOR_HEIGHT.0 {
        Shape::TooNear
    } else if thing.count.saturating_mul(stride) < PRIOR_FULL_SCAN_POINTS {
        Shape::Sparse
    } else if extent > PRIOR_LENGTH.1 + PRIOR_FOOTPRINT_SLACK {
        Shape::Wide
    } else if height > PRIOR_HEIGHT.1 + PRIOR_SLACK {
        Shape::Tall
    } else if extent < PRIOR_LENGTH.0 {
        Shape::Thin
    } else if !person_sized(crop, &center, line_of_sight, sight)
        || height < sight.least_height(&center)
    {
        Shape::Short
    } else {
        Shape::Person
    };
    let range_m = libm::sqrtf(u * u + v * v);
    let found = Found {
        range_m,
        bearing_rad: wrap_angle(line_of_sight + aim.bearing_rad),
        offset_m: v.abs(),
        extent_m: extent,
        height_m: height,
        shape,
    };
    Some(Candidate {
        found,
        at: [u, v],
        top: thing.hi[2],
        head_seen: thing.hi[2] < sight.top_at(&center) - LATCH_BAND_TOP_MARGIN,
        across: across_line_of_sight(&crop[1..], line_of_sight),
    })
}

/// How wide `points` (corridor frame) spread across the line of sight at `line_of_sight`
/// (radians from the aimed ray), metres.
fn across_line_of_sight(points: &[Point], line_of_sight: f32) -> f32 {
    let (sin, cos) = (libm::sinf(line_of_sight), libm::cosf(line_of_sight));
    let (lo, hi) = points
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), p| {
            let side = -sin * p.x + cos * p.y;
            (lo.min(side), hi.max(side))
        });
    (hi - lo).max(0.0)
}

/// The nearer of `best` and `c` to the aimed ray (ties: the one already held).
fn nearer<'a>(best: Option<&'a Candidate>, c: &'a Candidate) -> Option<&'a Candidate> {
    match best {
        Some(b) if b.found.offset_m <= c.found.offset_m => Some(b),
        _ => Some(c),
    }
}

/// Keeps `c` among the [`LATCH_CANDIDATES`] persons nearest the ray.
fn keep_nearest(persons: &mut [Option<Candidate>; LATCH_CANDIDATES], c: Candidate) {
    let slot = persons
        .iter_mut()
        .fold(None::<&mut Option<Candidate>>, |worst, s| {
            let offset = |s: &Option<Candidate>| s.map_or(f32::INFINITY, |k| k.found.offset_m);
            match worst {
                Some(w) if offset(w) >= offset(s) => Some(w),
                _ => Some(s),
            }
        });
    if let Some(s) = slot {
        if s.is_none_or(|k| k.found.offset_m > c.found.offset_m) {
            *s = Some(c);
        }
    }
}

/// Why [`Seek::look`] has no person yet.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum Seeking {
    /// Still looking: this scan's miss, and how many scans were looked at (this one counted).
    Looking {
        /// Scans looked at so far.
        scans: u16,
        /// Why this scan gave no person.
        miss: LatchError,
    },
    /// Gave up after this many scans without a person; the last scan's miss.
    GaveUp {
        /// Scans looked at.
        scans: u16,
        /// Why the last scan gave no person.
        last: LatchError,
    },
}

impl fmt::Display for Seeking {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Looking { scans, miss } => {
                write!(f, "looking for the person (scan {scans}): {miss}")
            }
            Self::GaveUp { scans, last } => {
                write!(f, "no person found in {scans} scans; last scan: {last}")
            }
        }
    }
}

impl core::error::Error for Seeking {}

/// Looks for the person an [`Aim`] points at, scan after scan, for at most a bounded number
/// of scans.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Seek {
    aim: Aim,
    limit: u16,
    scans: u16,
    last: LatchError,
}

impl Seek {
    /// Looks along `aim` for at most `limit` scans (at least one;
    /// [`LATCH_SEEK_SCANS`] is the default).
    pub const fn new(aim: Aim, limit: u16) -> Self {
        Self {
            aim,
            limit: if limit == 0 { 1 } else { limit },
            scans: 0,
            last: LatchError::Nothing,
        }
    }

    /// The aim.
    pub fn aim(&self) -> Aim {
        self.aim
    }

    /// Looks at one more scan: the person's box, or why not yet, or (from the `limit`-th scan
    /// without a person on, every call) that it gave up.
    pub fn look(&mut self, latch: &mut Latch, scan: &[Point]) -> Result<Box3, Seeking> {
        if self.scans >= self.limit {
            return Err(Seeking::GaveUp {
                scans: self.scans,
                last: self.last,
            });
        }
        self.scans += 1;
        let found = latch.find(scan, &self.aim);
        if let Err(miss) = found {
            self.last = miss;
        }
        match found {
            Ok(b) => Ok(b),
            Err(miss) if self.scans >= self.limit => Err(Seeking::GaveUp {
                scans: self.scans,
                last: miss,
            }),
            Err(miss) => Err(Seeking::Looking {
                scans: self.scans,
                miss,
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A LiDAR 0.65 m over flat ground (a VLP-16 on a robot's mast): 16 rings from −15° to
    /// +15°, a return every 0.2° over the front half, the nearest surface each ray meets.
    const MAST: f32 = 0.65;

    #[derive(Clone, Copy)]
    enum Solid {
        /// Vertical cylinder: centre, radius, bottom and top over the ground.
        Column([f32; 2], f32, f32, f32),
        /// Axis-aligned box: low and high corners (z over the ground).
        Block([f32; 3], [f32; 3]),
    }

    fn person(x: f32, y: f32) -> Solid {
        Solid::Column([x, y], 0.22, 0.0, 1.75)
    }

    fn hit(s: &Solid, d: [f32; 3]) -> Option<f32> {
        match *s {
            Solid::Column([cx, cy], r, z0, z1) => {
                // |t·d_xy − c|² = r², nearest root.
                let (a, b) = (d[0] * d[0] + d[1] * d[1], -2.0 * (d[0] * cx + d[1] * cy));
                let c = cx * cx + cy * cy - r * r;
                let disc = b * b - 4.0 * a * c;
                if disc < 0.0 || a == 0.0 {
                    return None;
                }
                let t = (-b - disc.sqrt()) / (2.0 * a);
                let z = t * d[2] + MAST;
                (t > 0.0 && (z0..=z1).contains(&z)).then_some(t)
            }
            Solid::Block(lo, hi) => {
                let o = [0.0, 0.0, MAST];
                let (mut near, mut far) = (0.0f32, f32::INFINITY);
                for k in 0..3 {
                    if d[k].abs() < 1e-9 {
                        if o[k] < lo[k] || o[k] > hi[k] {
                            return None;
                        }
                        continue;
                    }
                    let (t0, t1) = ((lo[k] - o[k]) / d[k], (hi[k] - o[k]) / d[k]);
                    near = near.max(t0.min(t1));
                    far = far.min(t0.max(t1));
                }
                (near <= far && near > 0.0).then_some(near)
            }
        }
    }

    fn scan(solids: &[Solid]) -> Vec<Point> {
        let mut out = Vec::new();
        for ring in 0..16 {
            let e = (-15.0f32 + 2.0 * ring as f32).to_radians();
            for step in 0..900 {
                let a = (-90.0f32 + 0.2 * step as f32).to_radians();
                let d = [e.cos() * a.cos(), e.cos() * a.sin(), e.sin()];
                let ground = (d[2] < 0.0).then(|| -MAST / d[2]);
                let t = solids
                    .iter()
                    .filter_map(|s| hit(s, d))
                    .chain(ground)
                    .filter(|&t| t < 100.0)
                    .fold(f32::INFINITY, f32::min);
                if t.is_finite() {
                    out.push(Point::new(t * d[0], t * d[1], t * d[2], 0.5));
                }
            }
        }
        out
    }

    /// What a robotics engineer writes first: cluster the returns over the ground (0.3 m
    /// Euclidean, as the baseline tracker does), take the cluster whose centroid lies nearest
    /// the aimed ray within the range, answer its centroid.
    fn naive(scan: &[Point], aim: &Aim) -> Option<[f32; 2]> {
        let above: Vec<Point> = scan.iter().copied().filter(|p| p.z > -MAST + 0.2).collect();
        let mut label = vec![usize::MAX; above.len()];
        let mut best: Option<(f32, [f32; 2])> = None;
        let (c, s) = (aim.bearing_rad.cos(), aim.bearing_rad.sin());
        for seed in 0..above.len() {
            if label[seed] != usize::MAX {
                continue;
            }
            label[seed] = seed;
            let (mut members, mut i) = (vec![seed], 0);
            while i < members.len() {
                let p = above[members[i]];
                i += 1;
                for j in 0..above.len() {
                    if label[j] == usize::MAX && p.distance_squared(&above[j]) <= 0.09 {
                        label[j] = seed;
                        members.push(j);
                    }
                }
            }
            let n = members.len() as f32;
            let x = members.iter().map(|&k| above[k].x).sum::<f32>() / n;
            let y = members.iter().map(|&k| above[k].y).sum::<f32>() / n;
            let (u, v) = (c * x + s * y, -s * x + c * y);
            if u > 0.0 && x.hypot(y) <= aim.range_m && best.is_none_or(|(o, _)| v.abs() < o) {
                best = Some((v.abs(), [x, y]));
            }
        }
        best.map(|(_, at)| at)
    }

    fn near(at: [f32; 2], x: f32, y: f32, within: f32) -> bool {
        (at[0] - x).hypot(at[1] - y) <= within
    }

    fn latch(points: &[Point], aim: &Aim) -> Result<Box3, LatchError> {
        let mut latch = Box::new(Latch::new());
        latch.find(points, aim)
    }

    #[test]
    fn a_person_ahead_is_latched_with_their_height_on_the_ground() {
        let points = scan(&[person(3.5, 0.1)]);
        let b = latch(&points, &Aim::AHEAD).unwrap();
        assert!(near([b.center[0], b.center[1]], 3.5, 0.1, 0.15), "{b:?}");
        let bottom = b.center[2] - 0.5 * b.h;
        assert!((bottom + MAST).abs() < 0.1, "{b:?}");
        assert!((b.h - 1.75).abs() < 0.3, "{b:?}");
        // 0.44 m across (the column's diameter), its depth unseen.
        assert!((b.w - 0.44 - LATCH_WIDTH_MARGIN).abs() < 0.05, "{b:?}");
        assert_eq!(b.l, LATCH_BOX_SIZE.1);
    }

    #[test]
    fn nobody_in_front_is_nothing_even_with_someone_aside() {
        assert_eq!(latch(&scan(&[]), &Aim::AHEAD), Err(LatchError::Nothing));
        // Someone 3 m to the left is not in front.
        let aside = scan(&[person(3.0, 3.0)]);
        assert_eq!(latch(&aside, &Aim::AHEAD), Err(LatchError::Nothing));
        // Unless the aim points there.
        let left = Aim::new(5.0, 45f32.to_radians()).unwrap();
        assert!(latch(&aside, &left).is_ok());
    }

    #[test]
    fn a_wall_in_front_is_no_person() {
        let wall = Solid::Block([4.0, -3.0, 0.0], [4.2, 3.0, 2.5]);
        let points = scan(&[wall]);
        match latch(&points, &Aim::AHEAD) {
            Err(LatchError::NotAPerson(f)) => {
                assert_eq!(f.shape, Shape::Wide);
                assert!((f.range_m - 4.0).abs() < 0.3, "{f:?}");
            }
            other => panic!("{other:?}"),
        }
        // The naive rule takes the wall for the person.
        assert!(naive(&points, &Aim::AHEAD).is_some());
        // A person standing in front of the wall is found; 0.5 m from it, they stay apart.
        let points = scan(&[wall, person(3.3, 0.0)]);
        let b = latch(&points, &Aim::AHEAD).unwrap();
        assert!(near([b.center[0], b.center[1]], 3.3, 0.0, 0.15), "{b:?}");
    }

    #[test]
    fn a_pole_is_no_person_and_the_person_beside_it_is() {
        // A lamp post 0.12 m thick: near, the LiDAR sees no higher than a person, so it is
        // told by its width; farther, by its height.
        for x in [3.0, 9.0] {
            let pole = Solid::Column([x, 0.0], 0.06, 0.0, 4.0);
            let aim = Aim::new(10.0, 0.0).unwrap();
            match latch(&scan(&[pole]), &aim) {
                Err(LatchError::NotAPerson(f)) => {
                    let expected = if x < 5.0 { Shape::Thin } else { Shape::Tall };
                    assert_eq!(f.shape, expected, "{f:?}");
                }
                other => panic!("pole at {x} m: {other:?}"),
            }
        }
        // A person 0.7 m beside a pole straight ahead: the naive rule picks the pole.
        let points = scan(&[Solid::Column([3.0, 0.0], 0.06, 0.0, 4.0), person(3.2, 0.7)]);
        let b = latch(&points, &Aim::AHEAD).unwrap();
        assert!(near([b.center[0], b.center[1]], 3.2, 0.7, 0.15), "{b:?}");
        let naive_at = naive(&points, &Aim::AHEAD).unwrap();
        assert!(near(naive_at, 3.0, 0.0, 0.1), "{naive_at:?}");
    }

    #[test]
    fn a_parked_car_is_no_person_and_the_person_beside_it_is() {
        let car = Solid::Block([4.0, -0.85, 0.2], [8.2, 0.85, 1.5]);
        match latch(&scan(&[car]), &Aim::AHEAD) {
            Err(LatchError::NotAPerson(f)) => assert_eq!(f.shape, Shape::Wide, "{f:?}"),
            other => panic!("{other:?}"),
        }
        // Someone at the car's corner, 0.9 m off the ray: the naive rule takes the car.
        let points = scan(&[car, person(3.5, 0.9)]);
        let b = latch(&points, &Aim::AHEAD).unwrap();
        assert!(near([b.center[0], b.center[1]], 3.5, 0.9, 0.15), "{b:?}");
        let naive_at = naive(&points, &Aim::AHEAD).unwrap();
        assert!(!near(naive_at, 3.5, 0.9, 0.3), "{naive_at:?}");
    }

    #[test]
    fn two_people_side_by_side_stay_two_and_the_aimed_one_is_latched() {
        // Centres 0.66 m apart: 0.22 m between their bodies.
        let points = scan(&[person(4.0, 0.33), person(4.0, -0.33)]);
        let left = Aim::new(5.0, 0.33f32.atan2(4.0)).unwrap();
        let b = latch(&points, &left).unwrap();
        assert!(near([b.center[0], b.center[1]], 4.0, 0.33, 0.15), "{b:?}");
        let right = Aim::new(5.0, (-0.33f32).atan2(4.0)).unwrap();
        let b = latch(&points, &right).unwrap();
        assert!(near([b.center[0], b.center[1]], 4.0, -0.33, 0.15), "{b:?}");
        // The naive rule merges them into one cluster and answers the gap between them.
        let naive_at = naive(&points, &left).unwrap();
        assert!(naive_at[1].abs() < 0.1, "{naive_at:?}");
        // Aimed between them, neither is nearer: ambiguous.
        match latch(&points, &Aim::AHEAD) {
            Err(LatchError::Ambiguous { count: 2, nearest }) => {
                assert_eq!(nearest.shape, Shape::Person)
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn the_person_in_front_is_latched_not_the_one_behind_them() {
        let points = scan(&[person(2.5, 0.0), person(4.5, 0.1)]);
        let b = latch(&points, &Aim::AHEAD).unwrap();
        assert!(near([b.center[0], b.center[1]], 2.5, 0.0, 0.15), "{b:?}");
    }

    #[test]
    fn something_nearer_than_the_band_shows_a_person_is_too_near_to_tell() {
        // At 1.2 m the ±15° band is 0.64 m high: a person there shows no more than a box does.
        match latch(&scan(&[person(1.2, 0.0)]), &Aim::AHEAD) {
            Err(LatchError::NotAPerson(f)) => assert_eq!(f.shape, Shape::TooNear, "{f:?}"),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_person_past_the_range_is_too_far() {
        let points = scan(&[person(8.0, 0.0)]);
        match latch(&points, &Aim::AHEAD) {
            Err(LatchError::TooFar(f)) => {
                assert_eq!(f.shape, Shape::Person);
                assert!((f.range_m - 8.0).abs() < 0.3, "{f:?}");
            }
            other => panic!("{other:?}"),
        }
        assert!(latch(&points, &Aim::new(8.0, 0.0).unwrap()).is_ok());
    }

    #[test]
    fn an_aim_out_of_reach_is_refused() {
        for (r, b) in [
            (0.2, 0.0),
            (f32::NAN, 0.0),
            (100.0, 0.0),
            (5.0, f32::INFINITY),
        ] {
            assert_eq!(Aim::new(r, b), Err(LatchError::InvalidAim), "{r} {b}");
        }
        assert_eq!(Aim::new(5.0, 7.0).unwrap().bearing_rad(), wrap_angle(7.0));
    }

    #[test]
    fn garbage_returns_are_ignored_and_never_panic() {
        let mut points = scan(&[person(3.5, 0.0)]);
        let junk = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 1e30, -1e30, 0.0];
        for (i, &a) in junk.iter().enumerate() {
            for &b in &junk {
                points.insert(i * 7, Point::new(a, b, a, b));
                points.push(Point::new(3.5, a, b, 0.0));
            }
        }
        let b = latch(&points, &Aim::AHEAD).unwrap();
        assert!(near([b.center[0], b.center[1]], 3.5, 0.0, 0.15), "{b:?}");
        assert!(b.validate().is_ok());
        let only_junk: Vec<Point> = junk.iter().map(|&a| Point::new(a, a, a, a)).collect();
        assert_eq!(latch(&only_junk, &Aim::AHEAD), Err(LatchError::Nothing));
        // A cloud of pseudo-random returns: some answer, never a panic or a NaN box.
        let mut state = 0x2545_f491_u32;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            state as f32 / u32::MAX as f32
        };
        let cloud: Vec<Point> = (0..20_000)
            .map(|_| Point::new(12.0 * next(), 4.0 * next() - 2.0, 3.0 * next() - 1.0, 0.0))
            .collect();
        if let Ok(b) = latch(&cloud, &Aim::new(12.0, 0.0).unwrap()) {
            assert!(b.validate().is_ok(), "{b:?}");
        }
    }

    #[test]
    fn a_corridor_with_more_returns_than_fit_is_thinned_not_cut() {
        // A dense sensor: the same person seen by 25 times the returns.
        let dense: Vec<Point> = scan(&[person(3.5, 0.0), person(2.5, -1.6)])
            .iter()
            .flat_map(|p| (0..25).map(move |k| Point::new(p.x, p.y + 1e-4 * k as f32, p.z, 0.0)))
            .collect();
        let b = latch(&dense, &Aim::AHEAD).unwrap();
        assert!(near([b.center[0], b.center[1]], 3.5, 0.0, 0.15), "{b:?}");
    }

    #[test]
    fn seeking_finds_the_person_when_they_step_in_and_gives_up_after_its_limit() {
        let (mut latch, empty, someone) =
            (Box::new(Latch::new()), scan(&[]), scan(&[person(3.0, 0.0)]));
        let mut seek = Seek::new(Aim::AHEAD, 3);
        assert_eq!(
            seek.look(&mut latch, &empty),
            Err(Seeking::Looking {
                scans: 1,
                miss: LatchError::Nothing
            })
        );
        assert!(seek.look(&mut latch, &someone).is_ok());
        let mut seek = Seek::new(Aim::AHEAD, 2);
        assert!(matches!(
            seek.look(&mut latch, &empty),
            Err(Seeking::Looking { scans: 1, .. })
        ));
        let gave_up = Err(Seeking::GaveUp {
            scans: 2,
            last: LatchError::Nothing,
        });
        assert_eq!(seek.look(&mut latch, &empty), gave_up);
        // Once given up, it stays given up.
        assert_eq!(seek.look(&mut latch, &someone), gave_up);
    }
}
