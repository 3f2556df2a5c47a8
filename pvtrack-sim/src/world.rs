//! The static world: ground height and roadside pieces (buildings, walls,
//! poles, trees, clutter), fixed in the world frame.

use std::collections::HashMap;

use pvtrack_geometry::Vec3;

use crate::rng::Rng;
use crate::shapes::{Material, Pose2, Primitive, Shape};

/// Height of KITTI's LiDAR above the road, metres: the ground where no label says otherwise.
pub const KITTI_MOUNT_HEIGHT: f32 = 1.73;

/// A spatial hash: grid cell → what lies in it.
type Cells<T> = HashMap<(i32, i32), Vec<T>>;

/// Ground height as a smooth function of world (x, y): a Gaussian-weighted
/// mean of known ground heights (bottoms of labelled objects), falling back to
/// `default_z` where none is near.
#[derive(Clone, Debug)]
pub struct GroundField {
    cells: Cells<(f32, f32, f32)>,
    default_z: f32,
}

const GROUND_CELL: f32 = 15.0;
const GROUND_SIGMA: f32 = 12.0;

impl GroundField {
    /// A field through `samples` (world x, y, ground z).
    pub fn new(samples: &[(f32, f32, f32)], default_z: f32) -> Self {
        let mut cells: Cells<(f32, f32, f32)> = HashMap::new();
        for &s in samples {
            cells
                .entry(cell(s.0, s.1, GROUND_CELL))
                .or_default()
                .push(s);
        }
        Self { cells, default_z }
    }

    /// Ground height at world (x, y).
    pub fn height(&self, x: f32, y: f32) -> f32 {
        let (cx, cy) = cell(x, y, GROUND_CELL);
        let (mut sum, mut weight) = (self.default_z * 0.3, 0.3);
        for dx in -3..=3 {
            for dy in -3..=3 {
                let Some(list) = self.cells.get(&(cx + dx, cy + dy)) else {
                    continue;
                };
                for &(sx, sy, sz) in list {
                    let d2 = (sx - x).powi(2) + (sy - y).powi(2);
                    let w = (-d2 / (2.0 * GROUND_SIGMA * GROUND_SIGMA)).exp();
                    sum += w * sz;
                    weight += w;
                }
            }
        }
        sum / weight
    }

    /// The plane `z = z0 + gx·x + gy·y` in a sensor frame (`sensor_to_world`)
    /// that best fits the field around the sensor, slopes capped at 8 %.
    pub fn local_plane(&self, sensor_to_world: &Pose2) -> (f32, f32, f32) {
        const R: f32 = 15.0;
        let at = |x: f32, y: f32| {
            let w = sensor_to_world.apply(Vec3::new(x, y, 0.0));
            self.height(w.x, w.y)
        };
        let z0 = at(0.0, 0.0);
        let gx = ((at(R, 0.0) - at(-R, 0.0)) / (2.0 * R)).clamp(-0.08, 0.08);
        let gy = ((at(0.0, R) - at(0.0, -R)) / (2.0 * R)).clamp(-0.08, 0.08);
        (z0, gx, gy)
    }
}

fn cell(x: f32, y: f32, size: f32) -> (i32, i32) {
    ((x / size).floor() as i32, (y / size).floor() as i32)
}

/// Places a static piece must leave free: footprints of labelled objects and
/// the sight lines from the sensor to them.
#[derive(Clone, Debug, Default)]
pub struct KeepClear {
    discs: Cells<(f32, f32, f32)>,
    segments: Cells<[f32; 4]>,
}

const CLEAR_CELL: f32 = 4.0;

impl KeepClear {
    /// Keeps a disc of `radius` around world (x, y) free.
    pub fn add_disc(&mut self, x: f32, y: f32, radius: f32) {
        let r = (radius / CLEAR_CELL).ceil() as i32;
        let (cx, cy) = cell(x, y, CLEAR_CELL);
        for dx in -r..=r {
            for dy in -r..=r {
                self.discs
                    .entry((cx + dx, cy + dy))
                    .or_default()
                    .push((x, y, radius));
            }
        }
    }

    /// Keeps the segment (x0, y0)–(x1, y1) free (a line of sight).
    pub fn add_segment(&mut self, x0: f32, y0: f32, x1: f32, y1: f32) {
        let len = ((x1 - x0).powi(2) + (y1 - y0).powi(2)).sqrt();
        let steps = (len / (0.5 * CLEAR_CELL)).ceil().max(1.0) as i32;
        let mut last = None;
        for i in 0..=steps {
            let f = i as f32 / steps as f32;
            let c = cell(x0 + f * (x1 - x0), y0 + f * (y1 - y0), CLEAR_CELL);
            if last != Some(c) {
                self.segments.entry(c).or_default().push([x0, y0, x1, y1]);
                last = Some(c);
            }
        }
    }

    /// True when a disc of `radius` at (x, y) touches nothing kept free.
    pub fn is_free(&self, x: f32, y: f32, radius: f32) -> bool {
        let r = (radius / CLEAR_CELL).ceil() as i32 + 1;
        let (cx, cy) = cell(x, y, CLEAR_CELL);
        for dx in -r..=r {
            for dy in -r..=r {
                let key = (cx + dx, cy + dy);
                if let Some(discs) = self.discs.get(&key) {
                    if discs.iter().any(|&(px, py, pr)| {
                        (px - x).powi(2) + (py - y).powi(2) < (pr + radius).powi(2)
                    }) {
                        return false;
                    }
                }
                if let Some(segs) = self.segments.get(&key) {
                    if segs.iter().any(|s| segment_distance(s, x, y) < radius) {
                        return false;
                    }
                }
            }
        }
        true
    }
}

fn segment_distance(s: &[f32; 4], x: f32, y: f32) -> f32 {
    let (dx, dy) = (s[2] - s[0], s[3] - s[1]);
    let len2 = dx * dx + dy * dy;
    let f = if len2 > 0.0 {
        (((x - s[0]) * dx + (y - s[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((s[0] + f * dx - x).powi(2) + (s[1] + f * dy - y).powi(2)).sqrt()
}

/// The kind of roadside the world generator lays out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldStyle {
    /// Chance a slot gets a building.
    pub buildings: f32,
    /// Chance a slot gets a tree.
    pub trees: f32,
    /// Chance a slot gets a pole.
    pub poles: f32,
    /// Chance a slot gets a wall.
    pub walls: f32,
    /// Chance a slot gets a small clutter object.
    pub clutter: f32,
    /// Nearest lateral distance of pieces from the path, metres.
    pub min_offset: f32,
}

impl WorldStyle {
    /// A KITTI-like street: buildings set back, trees, poles and walls nearer the road.
    pub const STREET: WorldStyle = WorldStyle {
        buildings: 0.35,
        trees: 0.25,
        poles: 0.2,
        walls: 0.1,
        clutter: 0.1,
        min_offset: 4.5,
    };
}

/// One static piece: primitives in the world frame and their bounding sphere.
#[derive(Clone, Debug)]
pub struct Piece {
    /// The solids.
    pub primitives: Vec<Primitive>,
    /// Bounding sphere centre (world).
    pub center: Vec3,
    /// Bounding sphere radius.
    pub radius: f32,
}

/// All static pieces of a scene.
#[derive(Clone, Debug, Default)]
pub struct World {
    /// The pieces.
    pub pieces: Vec<Piece>,
}

const FACADES: [(u8, u8, u8); 6] = [
    (205, 190, 165),
    (170, 160, 150),
    (150, 85, 70),
    (220, 215, 200),
    (120, 120, 125),
    (190, 150, 110),
];

pub(crate) fn piece(primitives: Vec<Primitive>) -> Piece {
    let n = primitives.len() as f32;
    let center = primitives
        .iter()
        .map(|p| p.bounding_sphere().0)
        .fold(Vec3::zeros(), |a, c| a + c)
        / n;
    let radius = primitives
        .iter()
        .map(|p| {
            let (c, r) = p.bounding_sphere();
            (c - center).norm() + r
        })
        .fold(0.0, f32::max);
    Piece {
        primitives,
        center,
        radius,
    }
}

fn cuboid(center: Vec3, half: Vec3, yaw: f32, material: Material) -> Primitive {
    Primitive {
        shape: Shape::Cuboid { center, half, yaw },
        material,
    }
}

/// Lays out roadside pieces along `path` (world poses of the sensor), leaving `clear` free.
pub fn build(
    seed: u64,
    path: &[Pose2],
    ground: &GroundField,
    clear: &KeepClear,
    style: &WorldStyle,
) -> World {
    let mut world = World::default();
    let Some(first) = path.first() else {
        return world;
    };
    // Slots every few metres along the path, extended 40 m behind the start and 80 m past the end.
    let last = path[path.len() - 1];
    let mut slots: Vec<Pose2> = Vec::new();
    let back = Pose2 {
        x: -40.0,
        y: 0.0,
        yaw: 0.0,
    };
    let mut travelled = f32::INFINITY;
    let mut prev = first.compose(&back);
    let extended = std::iter::once(prev)
        .chain((1..8).map(|i| {
            first.compose(&Pose2 {
                x: -40.0 + 5.0 * i as f32,
                y: 0.0,
                yaw: 0.0,
            })
        }))
        .chain(path.iter().copied())
        .chain((1..=16).map(|i| {
            last.compose(&Pose2 {
                x: 5.0 * i as f32,
                y: 0.0,
                yaw: 0.0,
            })
        }));
    for pose in extended {
        travelled += ((pose.x - prev.x).powi(2) + (pose.y - prev.y).powi(2)).sqrt();
        prev = pose;
        if travelled >= 5.0 {
            slots.push(pose);
            travelled = 0.0;
        }
    }
    // Around the start too, so a car waiting at a light still sees a world.
    for i in 0..24 {
        let yaw = i as f32 * core::f32::consts::TAU / 24.0;
        slots.push(first.compose(&Pose2 {
            x: 0.0,
            y: 0.0,
            yaw,
        }));
    }
    for (i, slot) in slots.iter().enumerate() {
        for side in [1.0f32, -1.0] {
            let mut rng = Rng::new(&[seed, 0x3021D, i as u64, side as i64 as u64]);
            let roll = rng.unit();
            let kinds = [
                style.buildings,
                style.trees,
                style.poles,
                style.walls,
                style.clutter,
            ];
            let mut acc = 0.0;
            let kind = kinds.iter().position(|p| {
                acc += p;
                roll < acc
            });
            let Some(kind) = kind else { continue };
            let along = rng.range(-2.5, 2.5);
            let candidate = match kind {
                0 => building(&mut rng, style, side),
                1 => tree(&mut rng, style, side),
                2 => pole(&mut rng, style, side),
                3 => wall(&mut rng, style, side),
                _ => clutter(&mut rng, style, side),
            };
            // `candidate` is in slot-local coordinates with its base at z = 0.
            let local = Pose2 {
                x: along,
                y: 0.0,
                yaw: 0.0,
            };
            let pose = slot.compose(&local);
            let moved: Vec<Primitive> = candidate.iter().map(|p| p.transformed(&pose)).collect();
            let probe = piece(moved);
            let footprint = footprint_radius(&probe);
            if !clear.is_free(probe.center.x, probe.center.y, footprint) {
                continue;
            }
            if world.pieces.iter().any(|w| {
                (w.center.xy() - probe.center.xy()).norm() < 0.8 * (footprint + footprint_radius(w))
            }) {
                continue;
            }
            let base = ground.height(probe.center.x, probe.center.y);
            let lift = Vec3::new(0.0, 0.0, base);
            let placed: Vec<Primitive> = probe.primitives.iter().map(|p| lifted(p, lift)).collect();
            world.pieces.push(piece(placed));
        }
    }
    world
}

/// Radius of the piece's ground footprint (the bounding circle of its primitives in x, y).
fn footprint_radius(p: &Piece) -> f32 {
    p.primitives
        .iter()
        .map(|q| {
            let r = match q.shape {
                Shape::Cuboid { half, .. } => half.xy().norm(),
                Shape::Ellipsoid { radii, .. } => radii.x.max(radii.y),
                Shape::Capsule { radius, .. } => radius,
            };
            (q.bounding_sphere().0.xy() - p.center.xy()).norm() + r
        })
        .fold(0.0, f32::max)
}

pub(crate) fn lifted(p: &Primitive, lift: Vec3) -> Primitive {
    let shape = match p.shape {
        Shape::Ellipsoid { center, radii, yaw } => Shape::Ellipsoid {
            center: center + lift,
            radii,
            yaw,
        },
        Shape::Capsule { a, b, radius } => Shape::Capsule {
            a: a + lift,
            b: b + lift,
            radius,
        },
        Shape::Cuboid { center, half, yaw } => Shape::Cuboid {
            center: center + lift,
            half,
            yaw,
        },
    };
    Primitive {
        shape,
        material: p.material,
    }
}

fn building(rng: &mut Rng, style: &WorldStyle, side: f32) -> Vec<Primitive> {
    let (len, depth, height) = (
        rng.range(8.0, 22.0),
        rng.range(7.0, 14.0),
        rng.range(5.0, 16.0),
    );
    let offset = style.min_offset + rng.range(5.0, 11.0) + 0.5 * depth;
    let (r, g, b) = FACADES[(rng.next_u64() % FACADES.len() as u64) as usize];
    let facade = Material::rgb(r, g, b, rng.range(0.25, 0.5));
    let glass = Material::rgb(55, 65, 80, 0.1);
    // Sunk 1 m into the ground so slopes never show a gap under it.
    let mut v = vec![cuboid(
        Vec3::new(0.0, side * offset, 0.5 * height - 1.0),
        Vec3::new(0.5 * len, 0.5 * depth, 0.5 * height + 1.0),
        0.0,
        facade,
    )];
    // A band of windows on each storey facing the road.
    let face = side * (offset - 0.5 * depth - 0.02);
    let mut z = 1.4;
    while z + 1.2 < height {
        v.push(cuboid(
            Vec3::new(0.0, face, z + 0.6),
            Vec3::new(0.45 * len, 0.05, 0.6),
            0.0,
            glass,
        ));
        z += 3.0;
    }
    v
}

fn tree(rng: &mut Rng, style: &WorldStyle, side: f32) -> Vec<Primitive> {
    let offset = style.min_offset + rng.range(0.5, 4.5);
    let trunk_h = rng.range(1.8, 3.2);
    let crown = Vec3::new(
        rng.range(1.3, 2.6),
        rng.range(1.3, 2.6),
        rng.range(1.5, 3.0),
    );
    let bark = Material::rgb(95, 70, 50, 0.35);
    let leaves = Material::rgb(
        (rng.range(40.0, 80.0)) as u8,
        (rng.range(95.0, 140.0)) as u8,
        45,
        0.3,
    );
    vec![
        Primitive {
            shape: Shape::Capsule {
                a: Vec3::new(0.0, side * offset, -0.5),
                b: Vec3::new(0.0, side * offset, trunk_h + 0.5 * crown.z),
                radius: rng.range(0.12, 0.28),
            },
            material: bark,
        },
        Primitive {
            shape: Shape::Ellipsoid {
                center: Vec3::new(0.0, side * offset, trunk_h + crown.z),
                radii: crown,
                yaw: rng.range(0.0, 3.0),
            },
            material: leaves,
        },
    ]
}

fn pole(rng: &mut Rng, style: &WorldStyle, side: f32) -> Vec<Primitive> {
    let offset = style.min_offset + rng.range(0.0, 2.0);
    let height = rng.range(4.0, 8.0);
    let metal = Material::rgb(140, 140, 145, 0.55);
    let top = Vec3::new(0.0, side * offset, height);
    vec![
        Primitive {
            shape: Shape::Capsule {
                a: Vec3::new(0.0, side * offset, -0.5),
                b: top,
                radius: rng.range(0.06, 0.14),
            },
            material: metal,
        },
        // A lamp arm reaching over the road.
        Primitive {
            shape: Shape::Capsule {
                a: top,
                b: top - Vec3::new(0.0, side * 1.5, 0.0),
                radius: 0.06,
            },
            material: metal,
        },
    ]
}

fn wall(rng: &mut Rng, style: &WorldStyle, side: f32) -> Vec<Primitive> {
    let offset = style.min_offset + rng.range(1.5, 4.0);
    let (len, height) = (rng.range(4.0, 12.0), rng.range(0.8, 2.2));
    let concrete = Material::rgb(175, 172, 165, 0.4);
    vec![cuboid(
        Vec3::new(0.0, side * offset, 0.5 * height - 0.5),
        Vec3::new(0.5 * len, 0.15, 0.5 * height + 0.5),
        0.0,
        concrete,
    )]
}

fn clutter(rng: &mut Rng, style: &WorldStyle, side: f32) -> Vec<Primitive> {
    let offset = style.min_offset + rng.range(0.0, 2.5);
    let half = Vec3::new(
        rng.range(0.2, 0.7),
        rng.range(0.2, 0.5),
        rng.range(0.3, 0.6),
    );
    let colour =
        [(40, 90, 50), (60, 60, 65), (30, 70, 140), (170, 120, 60)][(rng.next_u64() % 4) as usize];
    let m = Material::rgb(colour.0, colour.1, colour.2, 0.3);
    vec![cuboid(
        Vec3::new(0.0, side * offset, half.z - 0.2),
        half + Vec3::new(0.0, 0.0, 0.2),
        rng.range(-0.3, 0.3),
        m,
    )]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ground_field_follows_samples_and_falls_back() {
        let g = GroundField::new(&[(0.0, 0.0, -1.5), (2.0, 0.0, -1.5)], -1.73);
        assert!((g.height(1.0, 0.0) + 1.5).abs() < 0.1);
        assert!((g.height(500.0, 0.0) + 1.73).abs() < 1e-4);
    }

    #[test]
    fn pieces_keep_clear_of_objects_and_the_road() {
        let path: Vec<Pose2> = (0..100)
            .map(|k| Pose2 {
                x: k as f32,
                y: 0.0,
                yaw: 0.0,
            })
            .collect();
        let mut clear = KeepClear::default();
        for k in 0..100 {
            clear.add_disc(k as f32, 0.0, 3.0); // the road
        }
        clear.add_disc(30.0, 8.0, 1.0);
        clear.add_segment(30.0, 0.0, 30.0, 8.0);
        let ground = GroundField::new(&[], -1.73);
        let world = build(5, &path, &ground, &clear, &WorldStyle::STREET);
        assert!(world.pieces.len() > 20, "{}", world.pieces.len());
        for p in &world.pieces {
            assert!(
                clear.is_free(p.center.x, p.center.y, footprint_radius(p) - 1e-3),
                "{:?}",
                p.center
            );
        }
        // Same seed, same world.
        let again = build(5, &path, &ground, &clear, &WorldStyle::STREET);
        assert_eq!(format!("{:?}", world.pieces), format!("{:?}", again.pieces));
    }
}
