//! Labelled objects as solids: articulated persons (walking or riding),
//! and vehicles, all sized by their label boxes.

use core::f32::consts::PI;

use pvtrack_geometry::{Box3, Vec3};

use crate::rng::Rng;
use crate::shapes::{Material, Pose2, Primitive, Shape};
pub use crate::vehicles::{paint_for_track, vehicle};

/// The kinds of labelled objects (KITTI's classes).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ObjectClass {
    /// A car.
    Car,
    /// A van.
    Van,
    /// A truck.
    Truck,
    /// A walking or standing person.
    Pedestrian,
    /// A seated person.
    PersonSitting,
    /// A person on a bicycle.
    Cyclist,
    /// A tram.
    Tram,
    /// Anything else with a box.
    Misc,
}

impl ObjectClass {
    /// True for classes drawn as an articulated person.
    pub fn is_person(self) -> bool {
        matches!(self, Self::Pedestrian | Self::PersonSitting | Self::Cyclist)
    }

    /// True for classes drawn as a vehicle body.
    pub fn is_vehicle(self) -> bool {
        matches!(self, Self::Car | Self::Van | Self::Truck | Self::Tram)
    }
}

/// A person's colours, fixed per track so they are stable over a sequence.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Appearance {
    /// Skin.
    pub skin: Material,
    /// Hair.
    pub hair: Material,
    /// Shirt / jacket.
    pub top: Material,
    /// Trousers / skirt.
    pub bottom: Material,
    /// Shoes.
    pub shoes: Material,
    /// Long sleeves cover the forearms.
    pub long_sleeves: bool,
    /// Long hair covers the nape.
    pub long_hair: bool,
}

const SKINS: [(u8, u8, u8); 5] = [
    (241, 194, 160),
    (224, 172, 125),
    (198, 134, 90),
    (141, 85, 54),
    (92, 58, 40),
];
const HAIRS: [(u8, u8, u8); 5] = [
    (25, 20, 18),
    (70, 45, 28),
    (120, 85, 50),
    (200, 170, 110),
    (150, 150, 150),
];
const CLOTHES: [(u8, u8, u8); 12] = [
    (200, 30, 35),
    (30, 60, 150),
    (30, 30, 35),
    (235, 235, 230),
    (40, 120, 60),
    (230, 180, 40),
    (110, 110, 115),
    (90, 50, 120),
    (220, 110, 40),
    (60, 140, 190),
    (130, 90, 60),
    (170, 40, 110),
];

pub(crate) fn pick(rng: &mut Rng, table: &[(u8, u8, u8)], reflectance: f32) -> Material {
    let (r, g, b) = table[(rng.next_u64() % table.len() as u64) as usize];
    // A little per-person variation around the palette colour.
    let jitter = |c: u8, rng: &mut Rng| (c as f32 * rng.range(0.85, 1.1)).clamp(0.0, 255.0) as u8;
    let (r, g, b) = (jitter(r, rng), jitter(g, rng), jitter(b, rng));
    Material::rgb(r, g, b, reflectance + rng.range(-0.06, 0.06))
}

impl Appearance {
    /// The look of track `track_id` under `seed`.
    pub fn for_track(seed: u64, track_id: i32) -> Self {
        let mut rng = Rng::new(&[seed, 0xA77E, track_id as u64]);
        Self {
            skin: pick(&mut rng, &SKINS, 0.38),
            hair: pick(&mut rng, &HAIRS, 0.22),
            top: pick(&mut rng, &CLOTHES, 0.34),
            bottom: pick(&mut rng, &CLOTHES[..8], 0.30),
            shoes: pick(&mut rng, &CLOTHES[2..4], 0.25),
            long_sleeves: rng.chance(0.6),
            long_hair: rng.chance(0.35),
        }
    }

    /// The look of a person whose clothes copy `other`'s (crowds of look-alikes).
    pub fn similar_to(other: &Appearance, seed: u64, track_id: i32) -> Self {
        let own = Self::for_track(seed, track_id);
        Self {
            top: other.top,
            bottom: other.bottom,
            ..own
        }
    }
}

/// Where a person is in the walking cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gait {
    /// Phase of the stride cycle, radians.
    pub phase: f32,
    /// Leg swing amplitude at the hip, radians (0 = standing still).
    pub swing: f32,
}

impl Gait {
    /// Standing still.
    pub const STILL: Gait = Gait {
        phase: 0.0,
        swing: 0.0,
    };

    /// The largest swing whose feet stay inside a box of this length.
    pub fn max_swing_for(b: &Box3) -> f32 {
        let leg = 0.46 * b.h;
        ((0.5 * b.l - 0.12) / leg).clamp(0.0, 0.6).asin()
    }

    /// Swing for walking at `speed` m/s (a brisk walk swings ≈ 0.45 rad).
    pub fn swing_for_speed(speed: f32) -> f32 {
        0.45 * (speed / 1.4).clamp(0.0, 1.2)
    }

    /// Metres walked per full stride cycle for a person `height` tall.
    pub fn cycle_length(height: f32) -> f32 {
        0.8 * height
    }
}

/// Body measures in box-local coordinates (x forward, y left, z up from the box bottom).
struct Body {
    scale: f32,
    height: f32,
    shoulder_y: f32,
    hip_y: f32,
}

impl Body {
    fn new(b: &Box3) -> Self {
        let height = b.h;
        let scale = height / 1.75;
        let shoulder_y = (0.19 * scale)
            .min(0.5 * b.w - 0.045 * scale)
            .max(0.12 * scale);
        Self {
            scale,
            height,
            shoulder_y,
            hip_y: 0.085 * scale,
        }
    }
}

fn capsule(a: Vec3, b: Vec3, radius: f32, material: Material) -> Primitive {
    Primitive {
        shape: Shape::Capsule { a, b, radius },
        material,
    }
}

pub(crate) fn ellipsoid(center: Vec3, radii: Vec3, material: Material) -> Primitive {
    Primitive {
        shape: Shape::Ellipsoid {
            center,
            radii,
            yaw: 0.0,
        },
        material,
    }
}

pub(crate) fn cuboid(center: Vec3, half: Vec3, material: Material) -> Primitive {
    Primitive {
        shape: Shape::Cuboid {
            center,
            half,
            yaw: 0.0,
        },
        material,
    }
}

/// A limb direction in the sagittal plane: `angle` forward from straight down.
fn down_at(angle: f32) -> Vec3 {
    Vec3::new(angle.sin(), 0.0, -angle.cos())
}

/// Head, hair and neck on top of shoulders at height `neck_z` (box-local).
fn push_head(out: &mut Vec<Primitive>, body: &Body, look: &Appearance, neck: Vec3, lean: f32) {
    let s = body.scale;
    let head_r = Vec3::new(0.1 * s, 0.085 * s, 0.12 * s);
    let up = Vec3::new(lean.sin(), 0.0, lean.cos());
    let head = neck + up * (0.13 * s);
    out.push(capsule(neck, neck + up * 0.05 * s, 0.05 * s, look.skin));
    out.push(ellipsoid(head, head_r, look.skin));
    // Hair: a slightly larger shell shifted up and back, so it shows on top and behind.
    let (drop, grow) = if look.long_hair {
        (0.05, 1.35)
    } else {
        (0.0, 1.0)
    };
    out.push(ellipsoid(
        head + Vec3::new(-0.018 * s, 0.0, (0.018 - drop) * s),
        Vec3::new(0.102 * s, 0.092 * s, 0.112 * s * grow),
        look.hair,
    ));
}

/// An arm from `shoulder`, swung forward by `swing` with elbow bend `bend`.
fn push_arm(
    out: &mut Vec<Primitive>,
    body: &Body,
    look: &Appearance,
    shoulder: Vec3,
    swing: f32,
    bend: f32,
) {
    let (s, h) = (body.scale, body.height);
    let elbow = shoulder + down_at(swing) * (0.17 * h);
    let wrist = elbow + down_at(swing + bend) * (0.15 * h);
    let hand = wrist + down_at(swing + bend) * (0.05 * h);
    let sleeve = if look.long_sleeves {
        look.top
    } else {
        look.skin
    };
    out.push(capsule(shoulder, elbow, 0.045 * s, look.top));
    out.push(capsule(elbow, wrist, 0.037 * s, sleeve));
    out.push(capsule(wrist, hand, 0.033 * s, look.skin));
}

/// A leg from `hip`: thigh swung by `thigh`, shin by `shin` (both forward from down).
fn push_leg(
    out: &mut Vec<Primitive>,
    body: &Body,
    look: &Appearance,
    hip: Vec3,
    thigh: f32,
    shin: f32,
) -> Vec3 {
    let (s, h) = (body.scale, body.height);
    let knee = hip + down_at(thigh) * (0.245 * h);
    let ankle = knee + down_at(shin) * (0.235 * h);
    out.push(capsule(hip, knee, 0.085 * s, look.bottom));
    out.push(capsule(knee, ankle, 0.062 * s, look.bottom));
    let heel = ankle + Vec3::new(-0.03 * s, 0.0, -0.02 * s);
    let toe = ankle + Vec3::new(0.14 * s, 0.0, -0.035 * s);
    out.push(capsule(heel, toe, 0.037 * s, look.shoes));
    ankle
}

/// Moves box-local primitives (origin at the box bottom centre) into the box's frame.
pub(crate) fn place(local: &mut [Primitive], b: &Box3) -> Vec<Primitive> {
    let pose = Pose2 {
        x: b.center[0],
        y: b.center[1],
        yaw: b.yaw,
    };
    let lift = Vec3::new(0.0, 0.0, b.center[2] - 0.5 * b.h);
    local
        .iter()
        .map(|p| {
            let moved = match p.shape {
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
                shape: moved,
                material: p.material,
            }
            .transformed(&pose)
        })
        .collect()
}

/// A walking (or standing) person filling box `b`.
pub fn walking_person(b: &Box3, gait: Gait, look: &Appearance) -> Vec<Primitive> {
    let body = Body::new(b);
    let (s, h) = (body.scale, body.height);
    let a = gait.swing.min(Gait::max_swing_for(b));
    let (sin_p, cos_p) = gait.phase.sin_cos();
    // Legs in antiphase; a knee bends most while its leg swings forward.
    let thigh = [a * sin_p, -a * sin_p];
    let knee = [
        0.05 + 1.5 * a * cos_p.max(0.0),
        0.05 + 1.5 * a * (-cos_p).max(0.0),
    ];
    // Lower the hips so the lower foot touches the ground.
    let leg_drop = |i: usize| 0.245 * h * thigh[i].cos() + 0.235 * h * (thigh[i] - knee[i]).cos();
    let hip_z = 0.04 * h + leg_drop(0).max(leg_drop(1));
    let mut local = Vec::with_capacity(20);
    for (i, side) in [1.0f32, -1.0].into_iter().enumerate() {
        let hip = Vec3::new(0.0, side * body.hip_y, hip_z);
        push_leg(&mut local, &body, look, hip, thigh[i], thigh[i] - knee[i]);
    }
    let torso_half_w = body.shoulder_y - 0.045 * s;
    local.push(ellipsoid(
        Vec3::new(0.0, 0.0, hip_z + 0.015 * h),
        Vec3::new(0.1 * s, torso_half_w * 0.92, 0.075 * h),
        look.bottom,
    ));
    let shoulder_z = hip_z + 0.31 * h;
    local.push(ellipsoid(
        Vec3::new(0.0, 0.0, hip_z + 0.17 * h),
        Vec3::new(0.115 * s, torso_half_w, 0.165 * h),
        look.top,
    ));
    for (i, side) in [1.0f32, -1.0].into_iter().enumerate() {
        // Each arm swings against the leg on its side.
        let swing = -0.8 * thigh[i];
        let shoulder = Vec3::new(0.0, side * body.shoulder_y, shoulder_z);
        push_arm(
            &mut local,
            &body,
            look,
            shoulder,
            swing,
            0.15 + 0.4 * swing.max(0.0),
        );
    }
    push_head(
        &mut local,
        &body,
        look,
        Vec3::new(0.0, 0.0, shoulder_z + 0.01 * h),
        0.0,
    );
    place(&mut local, b)
}

/// A seated person (KITTI's Person_sitting) filling box `b`.
pub fn sitting_person(b: &Box3, look: &Appearance) -> Vec<Primitive> {
    let body = Body::new(&Box3 {
        h: b.h * 1.45,
        ..*b
    });
    let (s, h) = (body.scale, body.height);
    let seat_z = 0.25 * h;
    let mut local = Vec::with_capacity(20);
    for side in [1.0f32, -1.0] {
        let hip = Vec3::new(0.0, side * body.hip_y, seat_z);
        push_leg(&mut local, &body, look, hip, PI / 2.0, 0.1);
    }
    let torso_half_w = body.shoulder_y - 0.045 * s;
    local.push(ellipsoid(
        Vec3::new(0.0, 0.0, seat_z + 0.16 * h),
        Vec3::new(0.115 * s, torso_half_w, 0.165 * h),
        look.top,
    ));
    let shoulder_z = seat_z + 0.3 * h;
    for side in [1.0f32, -1.0] {
        let shoulder = Vec3::new(0.0, side * body.shoulder_y, shoulder_z);
        push_arm(&mut local, &body, look, shoulder, 0.3, 0.9);
    }
    push_head(
        &mut local,
        &body,
        look,
        Vec3::new(0.0, 0.0, shoulder_z + 0.01 * h),
        0.0,
    );
    place(&mut local, b)
}

/// A person riding a bicycle, together filling box `b`; `gait.phase` turns the cranks.
pub fn cyclist(b: &Box3, gait: Gait, look: &Appearance, bike: Material) -> Vec<Primitive> {
    let (l, h) = (b.l, b.h);
    let wheel_r = (0.2 * l).clamp(0.25, 0.36);
    let wheel_x = 0.5 * l - wheel_r;
    let tyre = Material::rgb(20, 20, 20, 0.1);
    let mut local = Vec::with_capacity(24);
    for x in [wheel_x, -wheel_x] {
        local.push(ellipsoid(
            Vec3::new(x, 0.0, wheel_r),
            Vec3::new(wheel_r, 0.025, wheel_r),
            tyre,
        ));
    }
    let crank = Vec3::new(0.0, 0.0, wheel_r);
    let saddle = Vec3::new(-0.22 * l, 0.0, 0.52 * h);
    let bar = Vec3::new(wheel_x - 0.05, 0.0, 0.6 * h);
    for (a, z) in [
        (Vec3::new(wheel_x, 0.0, wheel_r), bar),
        (crank, saddle),
        (crank, bar),
        (Vec3::new(-wheel_x, 0.0, wheel_r), crank),
    ] {
        local.push(capsule(a, z, 0.02, bike));
    }
    // The rider: sized from the box height (a rider sits ~0.75 of standing height).
    let body = Body::new(&Box3 { h: h / 0.98, ..*b });
    let s = body.scale;
    let hip_z = saddle.z + 0.05;
    let lean: f32 = 0.55;
    let torso_len = 0.3 * body.height;
    let neck = Vec3::new(
        saddle.x + lean.sin() * torso_len,
        0.0,
        hip_z + lean.cos() * torso_len,
    );
    local.push(capsule(
        Vec3::new(saddle.x, 0.0, hip_z + 0.08 * s),
        neck - Vec3::new(0.0, 0.0, 0.06 * s),
        0.13 * s,
        look.top,
    ));
    for (i, side) in [1.0f32, -1.0].into_iter().enumerate() {
        // Pedals on opposite sides of the crank circle.
        let angle = gait.phase + i as f32 * PI;
        let pedal = crank + Vec3::new(0.17 * angle.cos(), side * 0.1, 0.17 * angle.sin());
        let hip = Vec3::new(saddle.x, side * body.hip_y, hip_z);
        let knee = two_bone_knee(hip, pedal, 0.245 * body.height, 0.235 * body.height);
        local.push(capsule(hip, knee, 0.07 * s, look.bottom));
        local.push(capsule(knee, pedal, 0.05 * s, look.bottom));
        let shoulder = neck + Vec3::new(0.0, side * body.shoulder_y, -0.04 * s);
        let hand = bar + Vec3::new(0.0, side * 0.22, 0.0);
        let elbow = (shoulder + hand) * 0.5 + Vec3::new(0.0, 0.0, -0.05);
        local.push(capsule(shoulder, elbow, 0.045 * s, look.top));
        let sleeve = if look.long_sleeves {
            look.top
        } else {
            look.skin
        };
        local.push(capsule(elbow, hand, 0.037 * s, sleeve));
    }
    push_head(&mut local, &body, look, neck, lean);
    place(&mut local, b)
}

/// The knee of a two-bone leg from `hip` to `foot`, bent forward (+x).
fn two_bone_knee(hip: Vec3, foot: Vec3, thigh: f32, shin: f32) -> Vec3 {
    let span = foot - hip;
    let d = span.norm().clamp(1e-3, thigh + shin - 1e-3);
    let dir = span / span.norm().max(1e-3);
    // Distance from the hip along the span to the knee's foot point, and height off it.
    let along = (d * d + thigh * thigh - shin * shin) / (2.0 * d);
    let off = (thigh * thigh - along * along).max(0.0).sqrt();
    let side = Vec3::new(-dir.z, 0.0, dir.x); // perpendicular in the sagittal plane, forward
    let side = if side.x < 0.0 { -side } else { side };
    hip + dir * along + side * off
}

/// Solids for any labelled object.
pub fn object_solids(
    class: ObjectClass,
    b: &Box3,
    gait: Gait,
    seed: u64,
    track_id: i32,
) -> Vec<Primitive> {
    match class {
        ObjectClass::Pedestrian => walking_person(b, gait, &Appearance::for_track(seed, track_id)),
        ObjectClass::PersonSitting => sitting_person(b, &Appearance::for_track(seed, track_id)),
        ObjectClass::Cyclist => cyclist(
            b,
            gait,
            &Appearance::for_track(seed, track_id),
            paint_for_track(seed, track_id),
        ),
        _ => crate::vehicles::vehicle(b, class, paint_for_track(seed, track_id)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn person_box() -> Box3 {
        Box3::new([8.754, -1.802, -0.601], 0.48, 1.20, 1.89, -1.58)
    }

    /// Every primitive's bounding sphere stays near the box (solids are sized by labels).
    fn assert_fits(prims: &[Primitive], b: &Box3, slack: f32) {
        for p in prims {
            let (c, r) = p.bounding_sphere();
            let inside = b.contains(
                &pvtrack_geometry::Point::new(c.x, c.y, c.z, 0.0),
                1.0,
                2.0 * slack,
            );
            assert!(inside, "{p:?} sticks out of {b:?}");
            assert!(r < b.h.max(b.l));
        }
    }

    #[test]
    fn people_and_vehicles_fit_their_boxes() {
        let b = person_box();
        for phase in [0.0, 1.0, 2.5, 4.0] {
            let g = Gait { phase, swing: 0.5 };
            assert_fits(
                &walking_person(&b, g, &Appearance::for_track(1, 3)),
                &b,
                0.05,
            );
        }
        let bike = Box3::new([5.0, 1.0, -0.9], 0.6, 1.8, 1.7, 0.4);
        assert_fits(
            &cyclist(
                &bike,
                Gait::STILL,
                &Appearance::for_track(1, 4),
                paint_for_track(1, 4),
            ),
            &bike,
            0.1,
        );
        let car = Box3::new([12.0, 3.0, -0.9], 1.7, 4.2, 1.5, 0.2);
        assert_fits(
            &vehicle(&car, ObjectClass::Car, paint_for_track(1, 5)),
            &car,
            0.05,
        );
    }

    #[test]
    fn looks_are_stable_per_track_and_differ_between_tracks() {
        assert_eq!(Appearance::for_track(9, 1), Appearance::for_track(9, 1));
        let distinct = (0..20)
            .map(|t| {
                Appearance::for_track(9, t)
                    .top
                    .albedo
                    .map(|c| (c * 255.0) as u8)
            })
            .collect::<std::collections::HashSet<_>>();
        assert!(distinct.len() > 10);
    }
}
