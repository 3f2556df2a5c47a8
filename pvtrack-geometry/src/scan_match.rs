//! How the world near a point moved between two scans, from bird's-eye occupancy.
//!
//! A car-mounted LiDAR with no odometry sees a pedestrian jump by the car's own motion, up to
//! 1.5 m a scan at 15 m/s. The static world around the pedestrian (walls, poles, parked cars,
//! trees) jumps by the same amount. [`Occupancy`] marks which cells of a square bird's-eye grid
//! around a point hold returns above the ground; [`match_shift`] finds the translation that
//! lays one scan's grid onto the next one's. Translation only: over a grid a few metres across
//! the ego's turn shows as a shift, and the shift *at the target* is what the tracker needs.
//!
//! Cells are on a lattice fixed in the sensor frame (cell `(i, j)` of a grid spans
//! `[(origin + i)·c, (origin + i + 1)·c)` along x, likewise along y), so two grids built around
//! different points compare cell for cell. Fixed sizes ([`crate::config::MATCH_CELLS`]), fixed
//! loop counts: the work does not depend on the scene.

use crate::config::{MATCH_CELL, MATCH_CELLS, MATCH_MIN_CELLS, MATCH_REACH};
use crate::Point;

/// One grid row: bit `j` is cell `(i, j)`.
type Row = u128;

const _: () = assert!(MATCH_CELLS <= Row::BITS as usize, "a row must fit one word");

/// Which cells of a square bird's-eye grid hold a return in a height band.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Occupancy {
    rows: [Row; MATCH_CELLS],
    /// Lattice index of cell (0, 0), along x and y.
    origin: [i32; 2],
    /// Cells marked.
    occupied: u32,
}

impl Occupancy {
    /// An empty grid at the lattice's origin.
    pub const EMPTY: Self = Self {
        rows: [0; MATCH_CELLS],
        origin: [0, 0],
        occupied: 0,
    };

    /// The grid of [`MATCH_CELLS`]² cells of [`MATCH_CELL`] metres centred on `centre` (x, y,
    /// sensor frame), marking the cells that hold a finite point with `floor ≤ z ≤ ceiling`
    /// farther than `exclude` metres (horizontally) from `centre`: the target and whoever walks
    /// beside it move on their own and say nothing of the world. A non-finite `centre` gives an
    /// empty grid.
    pub fn around(
        points: &[Point],
        centre: [f32; 2],
        floor: f32,
        ceiling: f32,
        exclude: f32,
    ) -> Self {
        let mut grid = Self::EMPTY;
        if !(centre[0].is_finite() && centre[1].is_finite())
            || centre[0].abs() > 1e6
            || centre[1].abs() > 1e6
        {
            return grid;
        }
        let half = (MATCH_CELLS / 2) as i32;
        grid.origin = centre.map(|c| libm::floorf(c / MATCH_CELL) as i32 - half);
        let exclude2 = if exclude.is_finite() {
            exclude * exclude
        } else {
            0.0
        };
        for p in points {
            // NaN fails these compares too.
            if !(p.is_finite() && p.z >= floor && p.z <= ceiling) {
                continue;
            }
            let (dx, dy) = (p.x - centre[0], p.y - centre[1]);
            if dx * dx + dy * dy <= exclude2 {
                continue;
            }
            let i = libm::floorf(p.x / MATCH_CELL) as i64 - grid.origin[0] as i64;
            let j = libm::floorf(p.y / MATCH_CELL) as i64 - grid.origin[1] as i64;
            if (0..MATCH_CELLS as i64).contains(&i) && (0..MATCH_CELLS as i64).contains(&j) {
                let bit: Row = 1 << j;
                let row = &mut grid.rows[i as usize];
                if *row & bit == 0 {
                    *row |= bit;
                    grid.occupied += 1;
                }
            }
        }
        grid
    }

    /// Cells marked.
    pub fn occupied(&self) -> u32 {
        self.occupied
    }

    /// Cells marked in both `self` and `later` when what sits at lattice cell `g` here sits at
    /// `g + shift` in `later`.
    fn overlap(&self, later: &Self, shift: [i32; 2]) -> u32 {
        // Index offset into `later`'s cells: (self.origin + i + shift) - later.origin.
        let di = self.origin[0] + shift[0] - later.origin[0];
        let dj = self.origin[1] + shift[1] - later.origin[1];
        let n = MATCH_CELLS as i32;
        if di.abs() >= n || dj.abs() >= n {
            return 0;
        }
        let mut count = 0;
        for (i, &row) in self.rows.iter().enumerate() {
            let k = i as i32 + di;
            if !(0..n).contains(&k) {
                continue;
            }
            let other = later.rows[k as usize];
            // Bit j of `aligned` is `later`'s cell j + dj.
            let aligned = if dj >= 0 { other >> dj } else { other << -dj };
            count += (row & aligned).count_ones();
        }
        count
    }
}

/// The translation found by [`match_shift`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shift {
    /// Metres along x and y (sensor frame) that the world moved from the earlier scan to the
    /// later one.
    pub metres: [f32; 2],
    /// Cells that agree at the best lattice shift.
    pub agreeing: u32,
    /// The best score away from the peak (more than a cell off), as a share of the peak's:
    /// near 1 where the grid repeats (a long bare wall) and the shift is a guess.
    pub ambiguity: f32,
    /// The score of no motion at all as a share of the peak's: near 1 where the world stayed
    /// put (or moved less than a cell) and the peak is a sub-cell wobble.
    pub at_rest: f32,
}

/// The translation (at most [`MATCH_REACH`] cells each way) that best lays `earlier` onto
/// `later`, refined below a cell by a parabola through the peak and its neighbours; `None`
/// when fewer than [`MATCH_MIN_CELLS`] cells agree at best, or when a second peak more than a
/// cell away scores at least `max_ambiguity` of the best.
pub fn match_shift(earlier: &Occupancy, later: &Occupancy, max_ambiguity: f32) -> Option<Shift> {
    const SIDE: usize = 2 * MATCH_REACH as usize + 1;
    let mut scores = [[0u32; SIDE]; SIDE];
    let mut best = (0u32, [0usize; 2]);
    for (a, row) in scores.iter_mut().enumerate() {
        for (b, score) in row.iter_mut().enumerate() {
            let shift = [a as i32 - MATCH_REACH, b as i32 - MATCH_REACH];
            *score = earlier.overlap(later, shift);
            // Ties: the smaller shift (scanned from the corner, so prefer strictly greater
            // scores, then the one nearer the centre).
            let nearer = |p: [usize; 2], q: [usize; 2]| {
                let d = |p: [usize; 2]| {
                    let (x, y) = (p[0] as i32 - MATCH_REACH, p[1] as i32 - MATCH_REACH);
                    x * x + y * y
                };
                d(p) < d(q)
            };
            if *score > best.0 || (*score == best.0 && nearer([a, b], best.1)) {
                best = (*score, [a, b]);
            }
        }
    }
    let (peak, [a, b]) = best;
    if peak < MATCH_MIN_CELLS {
        return None;
    }
    let mut rival = 0;
    for (x, row) in scores.iter().enumerate() {
        for (y, &score) in row.iter().enumerate() {
            if x.abs_diff(a) > 1 || y.abs_diff(b) > 1 {
                rival = rival.max(score);
            }
        }
    }
    let ambiguity = rival as f32 / peak as f32;
    if !(ambiguity < max_ambiguity) {
        return None;
    }
    // Below a cell: the vertex of the parabola through the peak and its two neighbours.
    let refine = |minus: Option<u32>, plus: Option<u32>| -> f32 {
        let (Some(m), Some(p)) = (minus, plus) else {
            return 0.0;
        };
        let (m, c, p) = (m as f32, peak as f32, p as f32);
        let curvature = m - 2.0 * c + p;
        if curvature < 0.0 {
            (0.5 * (m - p) / curvature).clamp(-0.5, 0.5)
        } else {
            0.0
        }
    };
    let at = |x: usize, y: usize| scores.get(x).and_then(|r| r.get(y)).copied();
    let fx = refine(a.checked_sub(1).and_then(|x| at(x, b)), at(a + 1, b));
    let fy = refine(b.checked_sub(1).and_then(|y| at(a, y)), at(a, b + 1));
    let cells = [
        a as f32 - MATCH_REACH as f32 + fx,
        b as f32 - MATCH_REACH as f32 + fy,
    ];
    let centre = MATCH_REACH as usize;
    Some(Shift {
        metres: cells.map(|c| c * MATCH_CELL),
        agreeing: peak,
        ambiguity,
        at_rest: scores[centre][centre] as f32 / peak as f32,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A street: two rows of poles and a few parked boxes, as points on their surfaces.
    fn street(shift: [f32; 2], out: &mut [Point]) -> usize {
        let mut n = 0;
        let mut put = |x: f32, y: f32, z: f32| {
            if n < out.len() {
                out[n] = Point::new(x + shift[0], y + shift[1], z, 0.5);
                n += 1;
            }
        };
        for k in 0..14 {
            let x = -7.0 + 1.1 * k as f32 + 0.3 * ((k * 7 % 5) as f32);
            for z in 0..10 {
                put(x, 4.5, -1.0 + 0.2 * z as f32);
                put(x + 0.4, -5.0 - 0.1 * (k % 3) as f32, -1.0 + 0.2 * z as f32);
            }
        }
        // A parked car's side and a wall corner.
        for s in 0..30 {
            put(2.0 + 0.15 * s as f32, -3.0, -0.5);
            put(-4.0, 1.0 + 0.1 * s as f32, 0.0);
        }
        // Ground, to be ignored by the band.
        for s in 0..200 {
            put(-8.0 + 0.08 * s as f32, 0.3 * (s % 17) as f32 - 2.5, -1.7);
        }
        n
    }

    #[test]
    fn the_shift_of_a_street_is_found_to_a_few_centimetres() {
        let mut a = [Point::default(); 2000];
        let mut b = [Point::default(); 2000];
        for moved in [
            [0.0, 0.0],
            [-1.37, 0.12],
            [0.61, -0.48],
            [1.9, 0.0],
            [-0.07, 1.33],
        ] {
            let na = street([0.0, 0.0], &mut a);
            let nb = street(moved, &mut b);
            // The later grid is built around where the target was, not where it is.
            let earlier = Occupancy::around(&a[..na], [0.3, 0.1], -1.4, 1.5, 0.5);
            let later = Occupancy::around(&b[..nb], [0.3, 0.1], -1.4, 1.5, 0.5);
            let shift = match_shift(&earlier, &later, 0.95).expect("a street has structure");
            for k in 0..2 {
                assert!(
                    (shift.metres[k] - moved[k]).abs() < 0.12,
                    "{moved:?}: found {:?}",
                    shift.metres
                );
            }
        }
    }

    #[test]
    fn grids_around_different_points_still_compare_cell_for_cell() {
        let mut a = [Point::default(); 2000];
        let mut b = [Point::default(); 2000];
        let na = street([0.0, 0.0], &mut a);
        let nb = street([0.8, -0.4], &mut b);
        let earlier = Occupancy::around(&a[..na], [0.0, 0.0], -1.4, 1.5, 0.0);
        let later = Occupancy::around(&b[..nb], [0.9, -0.3], -1.4, 1.5, 0.0);
        let shift = match_shift(&earlier, &later, 0.95).unwrap();
        assert!((shift.metres[0] - 0.8).abs() < 0.12 && (shift.metres[1] + 0.4).abs() < 0.12);
    }

    #[test]
    fn an_empty_field_or_garbage_gives_no_shift() {
        let ground: [Point; 300] = core::array::from_fn(|i| {
            Point::new(
                0.05 * i as f32 - 7.0,
                0.3 * (i % 11) as f32 - 1.5,
                -1.7,
                0.1,
            )
        });
        let grid = Occupancy::around(&ground, [0.0, 0.0], -1.4, 1.5, 0.0);
        assert_eq!(grid.occupied(), 0);
        assert_eq!(match_shift(&grid, &grid, 0.95), None);
        let garbage = [
            Point::new(f32::NAN, 0.0, 0.0, 0.0),
            Point::new(f32::INFINITY, 1.0, 0.0, 0.0),
        ];
        assert_eq!(
            Occupancy::around(&garbage, [0.0, 0.0], -1.0, 1.0, 0.0).occupied(),
            0
        );
        assert_eq!(
            Occupancy::around(&garbage, [f32::NAN, 0.0], -1.0, 1.0, 0.0).occupied(),
            0
        );
        assert_eq!(
            Occupancy::around(&garbage, [3e30, 0.0], -1.0, 1.0, 0.0).occupied(),
            0
        );
    }

    #[test]
    fn a_repeating_fence_is_ambiguous_and_refused() {
        // Posts every 0.4 m along x, nothing else: any shift by a post spacing fits as well.
        let fence: [Point; 400] = core::array::from_fn(|i| {
            Point::new(
                -8.0 + 0.4 * (i / 10) as f32,
                3.0,
                -1.0 + 0.2 * (i % 10) as f32,
                0.3,
            )
        });
        let moved: [Point; 400] = core::array::from_fn(|i| Point {
            x: fence[i].x + 0.8,
            ..fence[i]
        });
        let earlier = Occupancy::around(&fence, [0.0, 0.0], -1.4, 1.5, 0.0);
        let later = Occupancy::around(&moved, [0.0, 0.0], -1.4, 1.5, 0.0);
        assert!(earlier.occupied() >= MATCH_MIN_CELLS);
        assert_eq!(match_shift(&earlier, &later, 0.9), None);
    }
}
