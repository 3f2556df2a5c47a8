//! The Human-aware Proposal Network's size priors: whether a proposal's supporting points are
//! person-sized.

use pvtrack_geometry::Point;

use crate::config::*;

/// The band of elevations a scan covers, seen from its LiDAR: close to it, the band is
/// narrower than a person is tall (a VLP-16 on a 0.65 m mast sees 0.22–1.08 m of someone 1.6 m
/// away), so no one there can show a person's height.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sight {
    /// The LiDAR's horizontal place in the frame of the points the priors look at (z up).
    sensor: [f32; 2],
    /// Tangents of the lowest and the highest elevation of a return.
    tan_low: f32,
    tan_high: f32,
}

impl Sight {
    /// No limit on what the LiDAR sees: every full scan of a person shows their height.
    pub const UNBOUNDED: Self = Self {
        sensor: [0.0; 2],
        tan_low: f32::NEG_INFINITY,
        tan_high: f32::INFINITY,
    };

    /// The band a whole scan (LiDAR at the origin) covers: the lowest and the highest
    /// elevation of its returns. The whole scan, not a region of it, so that something tall
    /// somewhere shows the top of the band (with nothing above the rings anywhere, the band is
    /// narrower than the LiDAR's and the priors more lenient close to it). Returns within
    /// [`SIGHT_MIN_RANGE`] of the LiDAR horizontally, and returns not finite, say nothing of
    /// it; with none left, unbounded.
    pub fn of(scan: &[Point]) -> Self {
        // The signed square of each tangent, z·|z| / range², orders returns as the tangent
        // does without a square root per return (a software one in the firmware); the root
        // is taken of the two extremes only.
        let (mut low, mut high) = (f32::INFINITY, f32::NEG_INFINITY);
        let min_range2 = SIGHT_MIN_RANGE * SIGHT_MIN_RANGE;
        for p in scan {
            let range2 = p.x * p.x + p.y * p.y;
            let signed2 = p.z * libm::fabsf(p.z) / range2;
            if range2.is_finite() && range2 >= min_range2 && signed2.is_finite() {
                low = low.min(signed2);
                high = high.max(signed2);
            }
        }
        if low > high {
            return Self::UNBOUNDED;
        }
        let tangent = |signed2: f32| libm::copysignf(libm::sqrtf(libm::fabsf(signed2)), signed2);
        Self {
            sensor: [0.0; 2],
            tan_low: tangent(low),
            tan_high: tangent(high),
        }
    }

    /// The same band seen from `sensor` (the LiDAR in the frame the priors look at, z up).
    pub fn seen_from(self, sensor: &Point) -> Self {
        Self {
            sensor: [sensor.x, sensor.y],
            ..self
        }
    }

    /// The height of the band at `center`'s horizontal range, metres.
    pub(crate) fn visible_height(&self, center: &[f32; 3]) -> f32 {
        let (dx, dy) = (center[0] - self.sensor[0], center[1] - self.sensor[1]);
        libm::sqrtf(dx * dx + dy * dy) * (self.tan_high - self.tan_low)
    }

    /// The height of the band's top at `center`'s horizontal range, in the frame of the
    /// points (the LiDAR at z = 0), metres; infinite when unbounded.
    pub(crate) fn top_at(&self, center: &[f32; 3]) -> f32 {
        let (dx, dy) = (center[0] - self.sensor[0], center[1] - self.sensor[1]);
        libm::sqrtf(dx * dx + dy * dy) * self.tan_high
    }

    /// The least height a full scan of a person at `center` shows: a person's least height,
    /// or [`PRIOR_VISIBLE_SHARE`] of the band there where that is less.
    pub(crate) fn least_height(&self, center: &[f32; 3]) -> f32 {
        let visible = PRIOR_VISIBLE_SHARE * self.visible_height(center);
        // NaN (a band of infinite tangents at zero range) limits nothing.
        if visible < PRIOR_HEIGHT.0 {
            visible
        } else {
            PRIOR_HEIGHT.0
        }
    }
}

/// Whether the supporting points of a proposal are person-sized: the points of `crop` (region
/// frame) in a [`PRIOR_WINDOW`] footprint around `center`, above the local ground (the lowest
/// point of their third of the window plus [`PRIOR_GROUND_CLEARANCE`], when the column is
/// person-tall) and below a person's height over it, and as tall as a person there can show in
/// `sight`. Partial scans (few points) only have to respect the upper limits.
pub fn person_sized(crop: &[Point], center: &[f32; 3], yaw: f32, sight: &Sight) -> bool {
    Support::measure(crop, center, yaw)
        .is_some_and(|s| s.fits_footprint() && s.fits_height(sight.least_height(center)))
}

/// [`person_sized`] without the footprint's upper limits: something at least a person's height
/// stands at `center` (on a full scan), however wide the support around it. For a proposal
/// where the person was just seen, where someone walking beside them makes the window's
/// support too wide for one person. A wall passes it too (support above a person's height over
/// the ground is cut, not counted): only the footprint tells a wall from a person.
pub fn person_tall(crop: &[Point], center: &[f32; 3], yaw: f32, sight: &Sight) -> bool {
    Support::measure(crop, center, yaw).is_some_and(|s| s.fits_height(sight.least_height(center)))
}

/// The extents of a proposal's supporting points.
struct Support {
    /// Supporting points.
    count: usize,
    /// Narrower footprint extent, metres (whatever the proposal's heading).
    width: f32,
    /// Wider footprint extent, metres.
    length: f32,
    /// Height extent above the cut ground, metres.
    tall: f32,
    /// How much was cut above the ground ([`PRIOR_GROUND_CLEARANCE`] or 0), metres.
    clearance: f32,
}

impl Support {
    /// The support of a proposal at `center` heading `yaw` (see [`person_sized`]); `None`
    /// when no point supports it.
    fn measure(crop: &[Point], center: &[f32; 3], yaw: f32) -> Option<Self> {
        let (s, c) = (libm::sinf(yaw), libm::cosf(yaw));
        let half = 0.5 * PRIOR_WINDOW;
        // (along the heading, across it, height) of `p` if it is in the footprint.
        let footprint = |p: &Point| {
            let (dx, dy) = (p.x - center[0], p.y - center[1]);
            let along = c * dx + s * dy;
            let across = -s * dx + c * dy;
            (along.abs() <= half && across.abs() <= half).then_some([along, across, p.z])
        };
        // The ground, cell by cell (3 × 3 over the window), so a slope's uphill ground does
        // not count as support; a cell without points takes the window's lowest.
        let cell = |q: &[f32; 3]| -> usize {
            let index = |v: f32| (((v + half) / PRIOR_WINDOW * 3.0) as usize).min(2);
            index(q[0]) * 3 + index(q[1])
        };
        let mut ground = [f32::INFINITY; 9];
        let (mut lowest, mut highest) = (f32::INFINITY, f32::NEG_INFINITY);
        for q in crop.iter().filter_map(footprint) {
            let g = &mut ground[cell(&q)];
            *g = g.min(q[2]);
            lowest = lowest.min(q[2]);
            highest = highest.max(q[2]);
        }
        for g in &mut ground {
            if !g.is_finite() {
                *g = lowest;
            }
        }
        // Only a column as tall as a person can stand on visible ground; a thin band of
        // points (a partial scan, or someone too close for the ground beneath to show) keeps
        // all its points.
        let clearance = if highest - lowest >= PRIOR_HEIGHT.0 {
            PRIOR_GROUND_CLEARANCE
        } else {
            0.0
        };
        let mut count = 0usize;
        let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
        for q in crop.iter().filter_map(footprint) {
            let bottom = ground[cell(&q)] + clearance;
            if q[2] < bottom || q[2] > bottom + PRIOR_HEIGHT.1 + PRIOR_SLACK {
                continue;
            }
            count += 1;
            for k in 0..3 {
                lo[k] = lo[k].min(q[k]);
                hi[k] = hi[k].max(q[k]);
            }
        }
        let extent = |k: usize| hi[k] - lo[k];
        (count > 0).then(|| Self {
            count,
            width: extent(0).min(extent(1)),
            length: extent(0).max(extent(1)),
            tall: extent(2),
            clearance,
        })
    }

    /// Within a person's footprint, widened for a stride and swinging arms.
    fn fits_footprint(&self) -> bool {
        self.width <= PRIOR_WIDTH.1 + PRIOR_FOOTPRINT_SLACK
            && self.length <= PRIOR_LENGTH.1 + PRIOR_FOOTPRINT_SLACK
    }

    /// No taller than a person; on a full scan also no thinner, and no shorter than `least`
    /// metres.
    fn fits_height(&self, least: f32) -> bool {
        let full_scan = self.count >= PRIOR_FULL_SCAN_POINTS;
        // The lowest clearance is cut away with the ground: allow for it in the height.
        let lower = self.length >= PRIOR_WIDTH.0 && self.tall + self.clearance >= least;
        self.tall <= PRIOR_HEIGHT.1 + PRIOR_SLACK && (!full_scan || lower)
    }
}

/// The ground under a person standing at `center` (region frame): the lowest point of `crop`
/// within [`GROUND_RADIUS`] of it horizontally, when the column above that point is
/// person-tall (so the ground, not a partial scan's lowest body point, was seen). Persons stand
/// on the ground: the tracker puts the box's bottom there rather than trusting the network's
/// vertical offset, which is its least accurate output.
pub fn ground_under(crop: &[Point], center: &[f32; 3]) -> Option<f32> {
    let r2 = GROUND_RADIUS * GROUND_RADIUS;
    let (lowest, highest) = crop
        .iter()
        .filter(|p| {
            let (dx, dy) = (p.x - center[0], p.y - center[1]);
            dx * dx + dy * dy <= r2
        })
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), p| {
            (l.min(p.z), h.max(p.z))
        });
    (highest - lowest >= PRIOR_HEIGHT.0).then_some(lowest)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn column(bottom: f32, top: f32, at: [f32; 2]) -> impl Iterator<Item = Point> {
        (0..40).map(move |i| {
            let z = bottom + (top - bottom) * i as f32 / 39.0;
            Point::new(at[0] + 0.1 * (i % 3) as f32, at[1], z, 0.0)
        })
    }

    #[test]
    fn the_ground_is_the_lowest_point_under_a_standing_person() {
        let mut crop: Vec<Point> = column(-1.6, 0.1, [0.0, 0.0]).collect();
        crop.push(Point::new(0.4, 0.2, -1.72, 0.0)); // ground beside the feet
        crop.push(Point::new(2.0, 0.0, -3.0, 0.0)); // a ditch farther away
        assert_eq!(ground_under(&crop, &[0.0, 0.0, -0.8]), Some(-1.72));
    }

    #[test]
    fn a_person_on_a_steep_slope_is_person_sized() {
        // Ground rising 0.3 m per metre along x, the person standing at the origin on it.
        let mut crop: Vec<Point> = column(-1.7, 0.0, [0.0, 0.0]).collect();
        for i in -9..=9 {
            for j in -9..=9 {
                let (x, y) = (i as f32 * 0.1, j as f32 * 0.1);
                crop.push(Point::new(x, y, -1.75 + 0.3 * x, 0.0));
            }
        }
        assert!(person_sized(
            &crop,
            &[0.0, 0.0, -0.85],
            0.0,
            &Sight::UNBOUNDED
        ));
        // Flat ground only (no person): nothing stands there.
        let flat: Vec<Point> = crop[40..]
            .iter()
            .map(|p| Point::new(p.x, p.y, -1.75, 0.0))
            .collect();
        assert!(!person_sized(
            &flat,
            &[0.0, 0.0, -0.85],
            0.0,
            &Sight::UNBOUNDED
        ));
    }

    #[test]
    fn a_neighbour_alongside_is_too_wide_but_still_person_tall() {
        // A person 0.7 m wide across the heading (arms swinging) and a neighbour beside them
        // on flat ground: the window holds 1.25 m of support across, wider than one person.
        let person = [-0.35, 0.0, 0.35].map(|y| column(-1.7, 0.0, [0.0, y]));
        let neighbour = [0.85, 0.9].map(|y| column(-1.7, 0.0, [0.0, y]));
        let ground = (-9..=9).map(|i| Point::new(0.1 * i as f32, 0.5, -1.75, 0.0));
        let alone: Vec<Point> = person.into_iter().flatten().chain(ground).collect();
        let pair: Vec<Point> = alone
            .iter()
            .copied()
            .chain(neighbour.into_iter().flatten())
            .collect();
        let at = [0.0, 0.0, -0.85];
        assert!(person_sized(&alone, &at, 0.0, &Sight::UNBOUNDED));
        assert!(person_tall(&alone, &at, 0.0, &Sight::UNBOUNDED));
        assert!(!person_sized(&pair, &at, 0.0, &Sight::UNBOUNDED));
        assert!(person_tall(&pair, &at, 0.0, &Sight::UNBOUNDED));
        // A wall fails the footprint, not the height: support above a person's height over
        // the ground is cut, not counted. Bare ground and low clutter fail both.
        let wall: Vec<Point> = (0..10)
            .flat_map(|j| column(-1.7, 1.3, [0.0, -0.9 + 0.2 * j as f32]))
            .collect();
        assert!(!person_sized(&wall, &at, 0.0, &Sight::UNBOUNDED));
        assert!(person_tall(&wall, &at, 0.0, &Sight::UNBOUNDED));
        let flat: Vec<Point> = (-9..=9)
            .flat_map(|i| {
                (-9..=9).map(move |j| Point::new(0.1 * i as f32, 0.1 * j as f32, -1.75, 0.0))
            })
            .collect();
        assert!(!person_tall(&flat, &at, 0.0, &Sight::UNBOUNDED));
        let low: Vec<Point> = (0..10)
            .flat_map(|j| column(-1.7, -1.1, [0.1 * j as f32, 0.0]))
            .collect();
        assert!(!person_tall(&low, &at, 0.0, &Sight::UNBOUNDED));
        assert!(!person_tall(&[], &at, 0.0, &Sight::UNBOUNDED));
    }

    #[test]
    fn a_partial_scan_gives_no_ground() {
        let crop: Vec<Point> = column(-0.5, 0.1, [0.0, 0.0]).collect();
        assert_eq!(ground_under(&crop, &[0.0, 0.0, -0.8]), None);
        assert_eq!(ground_under(&[], &[0.0, 0.0, 0.0]), None);
    }

    #[test]
    fn a_sight_of_nothing_limits_nothing() {
        assert_eq!(Sight::of(&[]), Sight::UNBOUNDED);
        let useless = [
            Point::new(0.1, 0.0, 1.0, 0.0),
            Point::new(f32::NAN, 3.0, 0.0, 0.0),
            Point::new(f32::INFINITY, 0.0, 0.0, 0.0),
        ];
        assert_eq!(Sight::of(&useless), Sight::UNBOUNDED);
        assert_eq!(Sight::UNBOUNDED.least_height(&[0.0; 3]), PRIOR_HEIGHT.0);
        assert_eq!(
            Sight::UNBOUNDED.least_height(&[3.0, 0.0, 0.0]),
            PRIOR_HEIGHT.0
        );
    }
}
