//! Vehicles as solids sized by their label boxes: a body, a cabin of glass
//! for cars, a cab and cargo box for vans and trucks, and wheels.

use pvtrack_geometry::{Box3, Vec3};

use crate::actors::{cuboid, ellipsoid, pick, place, ObjectClass};
use crate::rng::Rng;
use crate::shapes::{Material, Primitive};

const PAINTS: [(u8, u8, u8); 8] = [
    (200, 200, 205),
    (25, 25, 30),
    (150, 20, 25),
    (30, 55, 120),
    (120, 125, 130),
    (235, 235, 235),
    (60, 90, 60),
    (170, 140, 90),
];

/// A vehicle filling box `b`, painted `paint`.
pub fn vehicle(b: &Box3, class: ObjectClass, paint: Material) -> Vec<Primitive> {
    let (l, w, h) = (b.l, b.w, b.h);
    let glass = Material::rgb(40, 50, 60, 0.08);
    let tyre = Material::rgb(18, 18, 18, 0.06);
    let mut local = Vec::with_capacity(8);
    let wheel_r = (0.22 * h).clamp(0.28, 0.55);
    let clearance = 0.45 * wheel_r;
    match class {
        ObjectClass::Car => {
            let belt = 0.55 * h;
            local.push(cuboid(
                Vec3::new(0.0, 0.0, 0.5 * (clearance + belt)),
                Vec3::new(0.5 * l, 0.5 * w, 0.5 * (belt - clearance)),
                paint,
            ));
            local.push(cuboid(
                Vec3::new(-0.06 * l, 0.0, 0.5 * (belt + h)),
                Vec3::new(0.26 * l, 0.46 * w, 0.5 * (h - belt)),
                glass,
            ));
            local.push(cuboid(
                Vec3::new(-0.06 * l, 0.0, h - 0.03),
                Vec3::new(0.24 * l, 0.44 * w, 0.03),
                paint,
            ));
        }
        ObjectClass::Van | ObjectClass::Truck => {
            let cab_l = if class == ObjectClass::Van {
                0.22 * l
            } else {
                0.25 * l
            };
            let nose_h = if class == ObjectClass::Van {
                0.5 * h
            } else {
                0.8 * h
            };
            let back_l = l - cab_l;
            local.push(cuboid(
                Vec3::new(-0.5 * l + 0.5 * back_l, 0.0, 0.5 * (clearance + h)),
                Vec3::new(0.5 * back_l, 0.5 * w, 0.5 * (h - clearance)),
                paint,
            ));
            local.push(cuboid(
                Vec3::new(0.5 * l - 0.5 * cab_l, 0.0, 0.5 * (clearance + nose_h)),
                Vec3::new(0.5 * cab_l, 0.48 * w, 0.5 * (nose_h - clearance)),
                paint,
            ));
            local.push(cuboid(
                Vec3::new(0.5 * l - cab_l - 0.01, 0.0, 0.5 * (nose_h + 0.92 * h)),
                Vec3::new(0.02, 0.44 * w, 0.5 * (0.92 * h - nose_h)),
                glass,
            ));
        }
        _ => {
            // Trams and miscellaneous objects: one solid with a window band for trams.
            local.push(cuboid(
                Vec3::new(0.0, 0.0, 0.5 * (clearance + h)),
                Vec3::new(0.5 * l, 0.5 * w, 0.5 * (h - clearance)),
                paint,
            ));
            if class == ObjectClass::Tram {
                local.push(cuboid(
                    Vec3::new(0.0, 0.0, 0.7 * h),
                    Vec3::new(0.49 * l, 0.51 * w, 0.12 * h),
                    glass,
                ));
            }
            if class == ObjectClass::Misc {
                return place(&mut local, b);
            }
        }
    }
    let axle_x = 0.5 * l - 1.1 * wheel_r - 0.05 * l;
    for x in [axle_x, -axle_x] {
        for y in [0.5 * w - 0.12, -0.5 * w + 0.12] {
            local.push(ellipsoid(
                Vec3::new(x, y, wheel_r),
                Vec3::new(wheel_r, 0.12, wheel_r),
                tyre,
            ));
        }
    }
    place(&mut local, b)
}

/// The paint of vehicle track `track_id` under `seed`.
pub fn paint_for_track(seed: u64, track_id: i32) -> Material {
    let mut rng = Rng::new(&[seed, 0xCA5, track_id as u64]);
    pick(&mut rng, &PAINTS, 0.55)
}
