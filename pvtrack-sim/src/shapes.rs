//! Solid primitives the scenes are built from, and ray intersection with them.
//!
//! Everything turns about +z only (boxes, ellipsoids) or is given by its end
//! points (capsules): that is all a person, a vehicle or a building needs, and
//! it keeps intersection cheap.

use pvtrack_geometry::Vec3;

/// Rays closer than this (metres) to their origin do not hit anything: a
/// surface point must not shadow itself.
const MIN_T: f32 = 1e-3;

/// A ray: `origin + t · dir`, `dir` of unit length.
#[derive(Clone, Copy, Debug)]
pub struct Ray {
    /// Start point.
    pub origin: Vec3,
    /// Unit direction.
    pub dir: Vec3,
}

/// How a surface looks to the camera and to the LiDAR.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Diffuse colour, linear RGB in [0, 1].
    pub albedo: [f32; 3],
    /// LiDAR reflectance in [0, 1] at normal incidence.
    pub reflectance: f32,
}

impl Material {
    /// A material from an sRGB-ish colour (0–255) and a reflectance.
    pub fn rgb(r: u8, g: u8, b: u8, reflectance: f32) -> Self {
        Self {
            albedo: [r as f32 / 255.0, g as f32 / 255.0, b as f32 / 255.0],
            reflectance,
        }
    }
}

/// A solid's geometry.
#[derive(Clone, Copy, Debug)]
pub enum Shape {
    /// An ellipsoid with semi-axes `radii` along its own x, y, z, turned by `yaw`.
    Ellipsoid {
        /// Centre.
        center: Vec3,
        /// Semi-axes along the ellipsoid's x, y, z.
        radii: Vec3,
        /// Heading about +z, radians.
        yaw: f32,
    },
    /// All points within `radius` of the segment `a`–`b`.
    Capsule {
        /// One end of the axis.
        a: Vec3,
        /// The other end of the axis.
        b: Vec3,
        /// Radius, metres.
        radius: f32,
    },
    /// A box with half-extents `half` along its own x, y, z, turned by `yaw`.
    Cuboid {
        /// Centre.
        center: Vec3,
        /// Half-extents.
        half: Vec3,
        /// Heading about +z, radians.
        yaw: f32,
    },
}

/// A shape with a material.
#[derive(Clone, Copy, Debug)]
pub struct Primitive {
    /// Geometry.
    pub shape: Shape,
    /// Surface.
    pub material: Material,
}

/// Where a ray met a surface.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceHit {
    /// Distance along the ray.
    pub t: f32,
    /// Outward unit normal.
    pub normal: Vec3,
}

/// A planar rigid motion: turn by `yaw` about +z, then move by (x, y).
/// Heights are unchanged: the simulated worlds are gravity-aligned.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose2 {
    /// Translation x, metres.
    pub x: f32,
    /// Translation y, metres.
    pub y: f32,
    /// Rotation about +z, radians.
    pub yaw: f32,
}

impl Pose2 {
    /// Maps a point by this pose.
    pub fn apply(&self, p: Vec3) -> Vec3 {
        let (s, c) = self.yaw.sin_cos();
        Vec3::new(c * p.x - s * p.y + self.x, s * p.x + c * p.y + self.y, p.z)
    }

    /// Turns a direction by this pose's rotation.
    pub fn rotate(&self, d: Vec3) -> Vec3 {
        let (s, c) = self.yaw.sin_cos();
        Vec3::new(c * d.x - s * d.y, s * d.x + c * d.y, d.z)
    }

    /// The inverse motion.
    pub fn inverse(&self) -> Self {
        let (s, c) = self.yaw.sin_cos();
        Self {
            x: -(c * self.x + s * self.y),
            y: -(-s * self.x + c * self.y),
            yaw: -self.yaw,
        }
    }

    /// `self ∘ other`: first `other`, then `self`.
    pub fn compose(&self, other: &Pose2) -> Self {
        let t = self.apply(Vec3::new(other.x, other.y, 0.0));
        Self {
            x: t.x,
            y: t.y,
            yaw: pvtrack_geometry::wrap_angle(self.yaw + other.yaw),
        }
    }
}

impl Primitive {
    /// Centre and radius of a sphere enclosing the primitive.
    pub fn bounding_sphere(&self) -> (Vec3, f32) {
        match self.shape {
            Shape::Ellipsoid { center, radii, .. } => (center, radii.max()),
            Shape::Capsule { a, b, radius } => ((a + b) * 0.5, (b - a).norm() * 0.5 + radius),
            Shape::Cuboid { center, half, .. } => (center, half.norm()),
        }
    }

    /// The primitive moved by a planar pose.
    pub fn transformed(&self, pose: &Pose2) -> Self {
        let shape = match self.shape {
            Shape::Ellipsoid { center, radii, yaw } => Shape::Ellipsoid {
                center: pose.apply(center),
                radii,
                yaw: yaw + pose.yaw,
            },
            Shape::Capsule { a, b, radius } => Shape::Capsule {
                a: pose.apply(a),
                b: pose.apply(b),
                radius,
            },
            Shape::Cuboid { center, half, yaw } => Shape::Cuboid {
                center: pose.apply(center),
                half,
                yaw: yaw + pose.yaw,
            },
        };
        Self {
            shape,
            material: self.material,
        }
    }

    /// The nearest hit in `(MIN_T, t_max)`, if any.
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<SurfaceHit> {
        let hit = match self.shape {
            Shape::Ellipsoid { center, radii, yaw } => ellipsoid(ray, center, radii, yaw),
            Shape::Capsule { a, b, radius } => capsule(ray, a, b, radius),
            Shape::Cuboid { center, half, yaw } => cuboid(ray, center, half, yaw),
        }?;
        (hit.t > MIN_T && hit.t < t_max).then_some(hit)
    }
}

/// Rotates (x, y) by -yaw: world → local.
fn unturn(v: Vec3, s: f32, c: f32) -> Vec3 {
    Vec3::new(c * v.x + s * v.y, -s * v.x + c * v.y, v.z)
}

fn turn(v: Vec3, s: f32, c: f32) -> Vec3 {
    Vec3::new(c * v.x - s * v.y, s * v.x + c * v.y, v.z)
}

/// Nearest root of |o + t·d|² = r² with t > MIN_T.
fn sphere_t(o: Vec3, d: Vec3, r2: f32) -> Option<f32> {
    let a = d.dot(&d);
    let b = o.dot(&d);
    let c = o.dot(&o) - r2;
    let h = b * b - a * c;
    if h < 0.0 {
        return None;
    }
    let sq = h.sqrt();
    let t0 = (-b - sq) / a;
    if t0 > MIN_T {
        return Some(t0);
    }
    let t1 = (-b + sq) / a;
    (t1 > MIN_T).then_some(t1)
}

fn ellipsoid(ray: &Ray, center: Vec3, radii: Vec3, yaw: f32) -> Option<SurfaceHit> {
    let (s, c) = yaw.sin_cos();
    let o = unturn(ray.origin - center, s, c).component_div(&radii);
    let d = unturn(ray.dir, s, c).component_div(&radii);
    let t = sphere_t(o, d, 1.0)?;
    let on_unit = o + d * t;
    let n_local = on_unit.component_div(&radii);
    Some(SurfaceHit {
        t,
        normal: turn(n_local, s, c).normalize(),
    })
}

fn capsule(ray: &Ray, a: Vec3, b: Vec3, radius: f32) -> Option<SurfaceHit> {
    let r2 = radius * radius;
    let ba = b - a;
    let oa = ray.origin - a;
    let baba = ba.dot(&ba);
    let bard = ba.dot(&ray.dir);
    let baoa = ba.dot(&oa);
    let mut best = f32::INFINITY;
    // The side of the infinite cylinder, kept where it lies between the ends.
    let qa = baba - bard * bard;
    if qa > 1e-9 && baba > 1e-12 {
        let qb = baba * ray.dir.dot(&oa) - baoa * bard;
        let qc = baba * oa.dot(&oa) - baoa * baoa - r2 * baba;
        let h = qb * qb - qa * qc;
        if h >= 0.0 {
            let t = (-qb - h.sqrt()) / qa;
            let y = baoa + t * bard;
            if t > MIN_T && y > 0.0 && y < baba {
                best = t;
            }
        }
    }
    // The two end spheres.
    for end in [a, b] {
        if let Some(t) = sphere_t(ray.origin - end, ray.dir, r2) {
            best = best.min(t);
        }
    }
    if !best.is_finite() {
        return None;
    }
    let p = ray.origin + ray.dir * best;
    let along = if baba > 1e-12 {
        ((p - a).dot(&ba) / baba).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let normal = (p - (a + ba * along)).normalize();
    Some(SurfaceHit { t: best, normal })
}

fn cuboid(ray: &Ray, center: Vec3, half: Vec3, yaw: f32) -> Option<SurfaceHit> {
    let (s, c) = yaw.sin_cos();
    let o = unturn(ray.origin - center, s, c);
    let d = unturn(ray.dir, s, c);
    let (mut t_near, mut t_far) = (f32::NEG_INFINITY, f32::INFINITY);
    let mut axis = 0;
    for i in 0..3 {
        if d[i].abs() < 1e-12 {
            if o[i].abs() > half[i] {
                return None;
            }
            continue;
        }
        let inv = 1.0 / d[i];
        let (mut t0, mut t1) = ((-half[i] - o[i]) * inv, (half[i] - o[i]) * inv);
        if t0 > t1 {
            core::mem::swap(&mut t0, &mut t1);
        }
        if t0 > t_near {
            t_near = t0;
            axis = i;
        }
        t_far = t_far.min(t1);
        if t_near > t_far {
            return None;
        }
    }
    if t_near <= MIN_T {
        return None; // origin inside or box behind: seen from inside, boxes are open
    }
    let mut n = Vec3::zeros();
    n[axis] = -d[axis].signum();
    Some(SurfaceHit {
        t: t_near,
        normal: turn(n, s, c),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ray_x() -> Ray {
        Ray {
            origin: Vec3::new(-5.0, 0.0, 0.0),
            dir: Vec3::x(),
        }
    }

    fn grey() -> Material {
        Material::rgb(128, 128, 128, 0.5)
    }

    #[test]
    fn each_shape_is_hit_at_its_near_surface() {
        let shapes = [
            Shape::Ellipsoid {
                center: Vec3::zeros(),
                radii: Vec3::new(1.0, 2.0, 3.0),
                yaw: 0.0,
            },
            Shape::Capsule {
                a: Vec3::new(0.0, 0.0, -1.0),
                b: Vec3::new(0.0, 0.0, 1.0),
                radius: 1.0,
            },
            Shape::Cuboid {
                center: Vec3::zeros(),
                half: Vec3::new(1.0, 1.0, 1.0),
                yaw: 0.0,
            },
        ];
        for shape in shapes {
            let p = Primitive {
                shape,
                material: grey(),
            };
            let hit = p.intersect(&ray_x(), 100.0).expect("hit");
            assert!((hit.t - 4.0).abs() < 1e-4, "{shape:?}: t {}", hit.t);
            assert!((hit.normal - Vec3::new(-1.0, 0.0, 0.0)).norm() < 1e-4);
            assert!(p.intersect(&ray_x(), 3.9).is_none());
        }
    }

    #[test]
    fn turned_cuboid_and_capsule_cap() {
        let cube = Primitive {
            shape: Shape::Cuboid {
                center: Vec3::zeros(),
                half: Vec3::new(1.0, 1.0, 1.0),
                yaw: core::f32::consts::FRAC_PI_4,
            },
            material: grey(),
        };
        let hit = cube.intersect(&ray_x(), 100.0).unwrap();
        assert!((hit.t - (5.0 - 2f32.sqrt())).abs() < 1e-4);
        // A ray along a capsule's axis meets its end sphere.
        let cap = Primitive {
            shape: Shape::Capsule {
                a: Vec3::new(0.0, 0.0, 0.0),
                b: Vec3::new(2.0, 0.0, 0.0),
                radius: 0.5,
            },
            material: grey(),
        };
        let hit = cap.intersect(&ray_x(), 100.0).unwrap();
        assert!((hit.t - 4.5).abs() < 1e-4);
        let miss = Ray {
            origin: Vec3::new(-5.0, 0.0, 0.6),
            dir: Vec3::x(),
        };
        assert!(cap.intersect(&miss, 100.0).is_none());
    }

    #[test]
    fn poses_compose_and_invert() {
        let a = Pose2 {
            x: 1.0,
            y: 2.0,
            yaw: 0.3,
        };
        let b = Pose2 {
            x: -0.5,
            y: 0.7,
            yaw: -1.1,
        };
        let p = Vec3::new(0.3, -0.2, 1.0);
        let q = a.compose(&b).apply(p);
        assert!((q - a.apply(b.apply(p))).norm() < 1e-5);
        assert!((a.inverse().apply(a.apply(p)) - p).norm() < 1e-5);
    }
}
