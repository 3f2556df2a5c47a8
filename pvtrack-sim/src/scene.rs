//! One frame's scene in the sensor frame: solid groups (an actor, a
//! building, a tree) over a rough ground, and closest-hit ray casting.

use core::ops::Range;

use pvtrack_geometry::Vec3;

use crate::rng::value_noise;
use crate::shapes::{Material, Pose2, Primitive, Ray};

/// What a ray hit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Owner {
    /// The ground.
    Ground,
    /// A static world piece (building, wall, pole, tree, clutter).
    World,
    /// A labelled object, by its track id.
    Track(i32),
}

/// Primitives that share one bounding sphere and one owner.
#[derive(Clone, Debug)]
pub struct Group {
    /// Bounding sphere centre.
    pub center: Vec3,
    /// Bounding sphere radius.
    pub radius: f32,
    /// Indices into [`FrameScene::primitives`].
    pub primitives: Range<usize>,
    /// Who the group is.
    pub owner: Owner,
}

/// The ground: a plane through the sensor frame (`z = z0 + gx·x + gy·y`) with
/// roughness and texture fixed in the world.
#[derive(Clone, Copy, Debug)]
pub struct Ground {
    /// Height at the sensor's (x, y) = (0, 0), metres.
    pub z0: f32,
    /// Slope along x.
    pub gx: f32,
    /// Slope along y.
    pub gy: f32,
    /// Maps sensor-frame coordinates into the world, so roughness stays put.
    pub sensor_to_world: Pose2,
    /// Peak height of the roughness, metres.
    pub roughness: f32,
    /// Seed of the roughness and texture noise.
    pub seed: u64,
    /// The surface.
    pub material: Material,
}

impl Ground {
    /// Roughness height at a sensor-frame (x, y).
    fn bump(&self, p: Vec3) -> f32 {
        let w = self.sensor_to_world.apply(p);
        self.roughness
            * (0.7 * value_noise(self.seed, w.x * 0.8, w.y * 0.8)
                + 0.3 * value_noise(self.seed ^ 1, w.x * 4.0, w.y * 4.0))
    }

    /// Brightness factor of the ground texture at a sensor-frame point, ~[0.8, 1.2].
    pub fn texture(&self, p: Vec3) -> f32 {
        let w = self.sensor_to_world.apply(p);
        1.0 + 0.12 * value_noise(self.seed ^ 2, w.x * 1.5, w.y * 1.5)
            + 0.05 * value_noise(self.seed ^ 3, w.x * 7.0, w.y * 7.0)
    }

    /// Ground height at a sensor-frame (x, y), including roughness.
    pub fn height(&self, x: f32, y: f32) -> f32 {
        self.z0 + self.gx * x + self.gy * y + self.bump(Vec3::new(x, y, 0.0))
    }

    /// Unit normal of the plane (roughness ignored).
    pub fn normal(&self) -> Vec3 {
        Vec3::new(-self.gx, -self.gy, 1.0).normalize()
    }

    /// Distance along the ray to the ground, if it goes down onto it before `t_max`.
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<f32> {
        let o = ray.origin;
        let d = ray.dir;
        // Rate at which the ray's height above the plane changes.
        let descent = d.z - self.gx * d.x - self.gy * d.y;
        if descent > -1e-6 {
            return None;
        }
        let above = o.z - (self.z0 + self.gx * o.x + self.gy * o.y);
        let mut t = -above / descent;
        if !(0.0..t_max * 1.2).contains(&t) {
            return None;
        }
        if self.roughness == 0.0 {
            return (t < t_max).then_some(t);
        }
        // Fixed-point steps onto the rough surface: height above it is
        // `above + t·descent - bump(t)`, zero where t = (bump - above) / descent.
        for _ in 0..2 {
            t = (self.bump(o + d * t) - above) / descent;
        }
        (t > 0.0 && t < t_max).then_some(t)
    }
}

/// A closest hit.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    /// Distance along the ray.
    pub t: f32,
    /// Outward unit normal.
    pub normal: Vec3,
    /// The surface.
    pub material: Material,
    /// Whose surface.
    pub owner: Owner,
}

/// Everything one sensor sees in one frame, in the sensor frame.
#[derive(Clone, Debug)]
pub struct FrameScene {
    /// All primitives, grouped by [`FrameScene::groups`].
    pub primitives: Vec<Primitive>,
    /// Bounding sphere (centre, radius) of each primitive, for a cheap first test.
    spheres: Vec<(Vec3, f32)>,
    /// Groups, each with a bounding sphere.
    pub groups: Vec<Group>,
    /// The ground.
    pub ground: Ground,
    /// Sun direction (unit, pointing at the sun) in the sensor frame.
    pub sun: Vec3,
}

impl FrameScene {
    /// An empty scene over `ground`.
    pub fn new(ground: Ground, sun: Vec3) -> Self {
        Self {
            primitives: Vec::new(),
            spheres: Vec::new(),
            groups: Vec::new(),
            ground,
            sun,
        }
    }

    /// Adds a group made of `primitives`.
    pub fn push_group(&mut self, owner: Owner, primitives: &[Primitive]) {
        if primitives.is_empty() {
            return;
        }
        let start = self.primitives.len();
        self.primitives.extend_from_slice(primitives);
        self.spheres
            .extend(primitives.iter().map(|p| p.bounding_sphere()));
        let range = start..self.primitives.len();
        // A sphere around the primitives' spheres: centre at their mean.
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
        self.groups.push(Group {
            center,
            radius,
            primitives: range,
            owner,
        });
    }

    /// The closest hit among the ground and the groups listed in `candidates`.
    pub fn cast(&self, ray: &Ray, candidates: &[u32], t_max: f32) -> Option<Hit> {
        let mut best: Option<Hit> = self.ground.intersect(ray, t_max).map(|t| Hit {
            t,
            normal: self.ground.normal(),
            material: self.ground.material,
            owner: Owner::Ground,
        });
        for &g in candidates {
            let group = &self.groups[g as usize];
            let limit = best.map_or(t_max, |h| h.t);
            if !sphere_reached(ray, group.center, group.radius, limit) {
                continue;
            }
            for i in group.primitives.clone() {
                let limit = best.map_or(t_max, |h| h.t);
                let (center, radius) = self.spheres[i];
                if !sphere_reached(ray, center, radius, limit) {
                    continue;
                }
                let prim = &self.primitives[i];
                if let Some(h) = prim.intersect(ray, limit) {
                    best = Some(Hit {
                        t: h.t,
                        normal: h.normal,
                        material: prim.material,
                        owner: group.owner,
                    });
                }
            }
        }
        best
    }
}

impl FrameScene {
    /// The share of `owner`'s solids that a ray from `origin` reaches first:
    /// one ray at each primitive's centre (a person has about twenty), a hit
    /// on any of `owner`'s surfaces counting as seen. 0 when `owner` has no
    /// solids or every ray is blocked (another object, the world, the ground).
    pub fn visible_share(&self, origin: Vec3, owner: Owner) -> f32 {
        let all: Vec<u32> = (0..self.groups.len() as u32).collect();
        let (mut seen, mut total) = (0usize, 0usize);
        for group in self.groups.iter().filter(|g| g.owner == owner) {
            for i in group.primitives.clone() {
                let target = self.spheres[i].0 - origin;
                let distance = target.norm();
                if distance.is_nan() || distance <= 1e-3 {
                    continue;
                }
                total += 1;
                let ray = Ray {
                    origin,
                    dir: target / distance,
                };
                let hit = self.cast(&ray, &all, distance + 0.5);
                seen += usize::from(hit.is_some_and(|h| h.owner == owner));
            }
        }
        if total == 0 {
            0.0
        } else {
            seen as f32 / total as f32
        }
    }
}

/// True when the ray passes within `radius` of `center` before `t_max`.
fn sphere_reached(ray: &Ray, center: Vec3, radius: f32, t_max: f32) -> bool {
    let oc = center - ray.origin;
    let along = oc.dot(&ray.dir);
    if along < -radius || along - radius > t_max {
        return false;
    }
    oc.norm_squared() - along * along <= radius * radius
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes::Shape;

    fn flat() -> Ground {
        Ground {
            z0: -1.7,
            gx: 0.0,
            gy: 0.0,
            sensor_to_world: Pose2::default(),
            roughness: 0.03,
            seed: 1,
            material: Material::rgb(90, 90, 90, 0.2),
        }
    }

    #[test]
    fn ground_hit_lies_on_the_rough_surface() {
        let g = flat();
        let ray = Ray {
            origin: Vec3::zeros(),
            dir: Vec3::new(1.0, 0.2, -0.15).normalize(),
        };
        let t = g.intersect(&ray, 100.0).unwrap();
        let p = ray.dir * t;
        assert!((p.z - g.height(p.x, p.y)).abs() < 5e-3, "{p:?}");
        let up = Ray {
            origin: Vec3::zeros(),
            dir: Vec3::new(1.0, 0.0, 0.1).normalize(),
        };
        assert!(g.intersect(&up, 100.0).is_none());
    }

    #[test]
    fn the_nearer_group_occludes_the_farther() {
        let mut scene = FrameScene::new(flat(), Vec3::z());
        let ball = |x: f32| Primitive {
            shape: Shape::Ellipsoid {
                center: Vec3::new(x, 0.0, 0.0),
                radii: Vec3::new(0.5, 0.5, 0.5),
                yaw: 0.0,
            },
            material: Material::rgb(200, 0, 0, 0.4),
        };
        scene.push_group(Owner::Track(2), &[ball(10.0)]);
        scene.push_group(Owner::Track(1), &[ball(5.0)]);
        let ray = Ray {
            origin: Vec3::zeros(),
            dir: Vec3::x(),
        };
        let hit = scene.cast(&ray, &[0, 1], 100.0).unwrap();
        assert_eq!(hit.owner, Owner::Track(1));
        assert!((hit.t - 4.5).abs() < 1e-4);
        let hit = scene.cast(&ray, &[0], 100.0).unwrap();
        assert_eq!(hit.owner, Owner::Track(2));
    }
}
