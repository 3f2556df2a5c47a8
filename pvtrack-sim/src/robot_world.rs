//! The static pieces of robot scenes (trees, corridor walls and ceiling,
//! stairs, street lamps) and the ground height they stand on.

use pvtrack_geometry::Vec3;

use crate::rng::Rng;
use crate::scenario::Scenario;
use crate::shapes::{Material, Primitive, Shape};
use crate::world::{piece, Piece};

/// Start of the stairs along the walk, metres; 12 steps of 0.30 × 0.15 m.
const STAIRS_AT: f32 = 10.0;
const TREAD: f32 = 0.30;
const RISER: f32 = 0.15;
const STEPS: i32 = 12;

/// World ground height (incline and stairs; roughness is the ground's own).
pub(crate) fn ground_height(s: &Scenario, x: f32, _y: f32) -> f32 {
    let incline = s.slope_deg.to_radians().tan() * x;
    let steps = if s.stairs {
        ((x - STAIRS_AT) / TREAD)
            .floor()
            .clamp(-1.0, (STEPS - 1) as f32)
            + 1.0
    } else {
        0.0
    };
    incline + steps * RISER
}

/// The static world of a scenario (world frame, bases at z = 0 before lifting).
pub(crate) fn build_world(
    s: &Scenario,
    target_path: &[(f32, f32)],
    robot_path: &[(f32, f32)],
    seed: u64,
) -> Vec<Piece> {
    let mut rng = Rng::new(&[seed, 0x3071D]);
    let mut pieces = Vec::new();
    let near_path = |x: f32, y: f32, r: f32| {
        target_path
            .iter()
            .chain(robot_path)
            .any(|&(px, py)| (px - x).hypot(py - y) < r + 1.0)
    };
    let bounds = (f32::MAX, f32::MIN, f32::MAX, f32::MIN);
    let (x_min, x_max, y_min, y_max) = target_path.iter().fold(bounds, |a, &(x, y)| {
        (a.0.min(x), a.1.max(x), a.2.min(y), a.3.max(y))
    });
    let bark = Material::rgb(90, 68, 48, 0.35);
    let mut tries = 0;
    while pieces.len() < s.trees && tries < s.trees * 20 {
        tries += 1;
        let (x, y) = (
            rng.range(x_min - 15.0, x_max + 15.0),
            rng.range(y_min - 15.0, y_max + 15.0),
        );
        let trunk_r = rng.range(0.12, 0.3);
        if near_path(x, y, trunk_r + 0.3) {
            continue;
        }
        let z = ground_height(s, x, y);
        let crown_z = rng.range(2.2, 4.0);
        let crown = Vec3::new(
            rng.range(1.0, 2.2),
            rng.range(1.0, 2.2),
            rng.range(1.2, 2.2),
        );
        let leaves = Material::rgb(
            rng.range(35.0, 70.0) as u8,
            rng.range(90.0, 130.0) as u8,
            40,
            0.3,
        );
        let mut prims = vec![Primitive {
            shape: Shape::Capsule {
                a: Vec3::new(x, y, z - 0.5),
                b: Vec3::new(x, y, z + crown_z),
                radius: trunk_r,
            },
            material: bark,
        }];
        // Crowns above head height only where they cannot swallow a walker.
        if !near_path(x, y, crown.x.max(crown.y)) || crown_z - crown.z > 2.2 {
            prims.push(Primitive {
                shape: Shape::Ellipsoid {
                    center: Vec3::new(x, y, z + crown_z + 0.5 * crown.z),
                    radii: crown,
                    yaw: 0.0,
                },
                material: leaves,
            });
        }
        pieces.push(piece(prims));
    }
    if let Some(half) = s.corridor_half_width {
        let wall = Material::rgb(215, 210, 200, 0.45);
        let (len, mid) = (x_max - x_min + 30.0, 0.5 * (x_min + x_max));
        for side in [1.0f32, -1.0] {
            pieces.push(piece(vec![Primitive {
                shape: Shape::Cuboid {
                    center: Vec3::new(mid, side * (half + 0.1), 1.3),
                    half: Vec3::new(0.5 * len, 0.1, 1.5),
                    yaw: 0.0,
                },
                material: wall,
            }]));
        }
        pieces.push(piece(vec![Primitive {
            shape: Shape::Cuboid {
                center: Vec3::new(mid, 0.0, 2.7),
                half: Vec3::new(0.5 * len, half + 0.3, 0.05),
                yaw: 0.0,
            },
            material: Material::rgb(235, 235, 230, 0.5),
        }]));
    }
    if s.stairs {
        let stone = Material::rgb(160, 155, 150, 0.4);
        for i in 0..STEPS {
            let x0 = STAIRS_AT + i as f32 * TREAD;
            let top = (i + 1) as f32 * RISER;
            // The last step is the landing, running on past the walk's end.
            let run = if i == STEPS - 1 {
                (x_max - x0 + 20.0).max(TREAD)
            } else {
                TREAD
            };
            pieces.push(piece(vec![Primitive {
                shape: Shape::Cuboid {
                    center: Vec3::new(x0 + 0.5 * run, 0.0, 0.5 * top - 0.25),
                    half: Vec3::new(0.5 * run, 3.0, 0.5 * top + 0.25),
                    yaw: 0.0,
                },
                material: stone,
            }]));
        }
    }
    if s.night {
        // Street lamps beside the walk: their heads glow (albedo > 1 saturates the camera).
        let metal = Material::rgb(90, 90, 95, 0.5);
        let glow = Material {
            albedo: [6.0, 5.5, 4.0],
            reflectance: 0.6,
        };
        let mut x = x_min;
        while x < x_max + 10.0 {
            let y = y_min - 3.0 + rng.range(-0.5, 0.5);
            let z = ground_height(s, x, y);
            pieces.push(piece(vec![
                Primitive {
                    shape: Shape::Capsule {
                        a: Vec3::new(x, y, z - 0.3),
                        b: Vec3::new(x, y, z + 4.5),
                        radius: 0.08,
                    },
                    material: metal,
                },
                Primitive {
                    shape: Shape::Ellipsoid {
                        center: Vec3::new(x, y, z + 4.6),
                        radii: Vec3::new(0.25, 0.25, 0.15),
                        yaw: 0.0,
                    },
                    material: glow,
                },
            ]));
            x += 15.0;
        }
    }
    pieces
}
