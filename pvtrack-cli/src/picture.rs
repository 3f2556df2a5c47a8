//! Pictures for people: LiDAR points and 3D boxes drawn over camera images,
//! and bird's-eye views. Everything draws into an [`RgbImage`] and clips to
//! it, so callers can overlay as many layers as they like.

use image::{Rgb, RgbImage};
use pvtrack_geometry::{Box3, Calib, Point, Projection, Rect, Vec3};

/// The 12 edges of a box, as pairs of indices into [`Box3::corners`]
/// (bottom ring, top ring, then the four uprights).
pub const BOX_EDGES: [(usize, usize); 12] = [
    (0, 1),
    (1, 2),
    (2, 3),
    (3, 0),
    (4, 5),
    (5, 6),
    (6, 7),
    (7, 4),
    (0, 4),
    (1, 5),
    (2, 6),
    (3, 7),
];

/// A "jet" colour for `value` between `near` (red) and `far` (blue), clamped.
pub fn depth_colour(value: f32, near: f32, far: f32) -> Rgb<u8> {
    let span = far - near;
    let t = if span > 0.0 && value.is_finite() {
        ((value - near) / span).clamp(0.0, 1.0)
    } else {
        0.0
    };
    // Jet, reversed and trimmed of its dark ends: t = 0 is red, t = 1 blue.
    let s = 0.5 + 3.0 * (1.0 - t);
    let channel = |centre: f32| ((1.5 - (s - centre).abs()).clamp(0.0, 1.0) * 255.0) as u8;
    Rgb([channel(3.0), channel(2.0), channel(1.0)])
}

/// A filled square of side `2·radius + 1` centred on pixel (x, y), clipped.
pub fn draw_dot(image: &mut RgbImage, x: f32, y: f32, radius: u32, colour: Rgb<u8>) {
    if !(x.is_finite() && y.is_finite()) {
        return;
    }
    let (w, h) = (image.width() as i64, image.height() as i64);
    let r = radius as i64;
    let reach = r as f32 + 1.0;
    if x < -reach || y < -reach || x > w as f32 + reach || y > h as f32 + reach {
        return;
    }
    let (cx, cy) = (x.round() as i64, y.round() as i64);
    for py in (cy - r).max(0)..=(cy + r).min(h - 1) {
        for px in (cx - r).max(0)..=(cx + r).min(w - 1) {
            image.put_pixel(px as u32, py as u32, colour);
        }
    }
}

/// Clips the segment a–b to the rectangle [0, w] × [0, h] (Liang–Barsky).
fn clip_segment(a: (f32, f32), b: (f32, f32), w: f32, h: f32) -> Option<((f32, f32), (f32, f32))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f32, 1.0f32);
    for (p, q) in [(-dx, a.0), (dx, w - a.0), (-dy, a.1), (dy, h - a.1)] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    (t0 <= t1).then_some((
        (a.0 + t0 * dx, a.1 + t0 * dy),
        (a.0 + t1 * dx, a.1 + t1 * dy),
    ))
}

/// A straight line from pixel `a` to pixel `b`, `radius` pixels thick on
/// each side, clipped to the image (endpoints may lie far outside it).
pub fn draw_line(image: &mut RgbImage, a: (f32, f32), b: (f32, f32), radius: u32, colour: Rgb<u8>) {
    if ![a.0, a.1, b.0, b.1].iter().all(|v| v.is_finite()) {
        return;
    }
    let (w, h) = (image.width() as f32, image.height() as f32);
    let Some((a, b)) = clip_segment(a, b, w - 1.0, h - 1.0) else {
        return;
    };
    let steps = (b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil().max(1.0) as u32;
    for i in 0..=steps {
        let t = i as f32 / steps as f32;
        let x = a.0 + t * (b.0 - a.0);
        let y = a.1 + t * (b.1 - a.1);
        draw_dot(image, x, y, radius, colour);
    }
}

/// The outline of a pixel rectangle (e.g. a KITTI 2D label box).
pub fn draw_rect(image: &mut RgbImage, r: &Rect, radius: u32, colour: Rgb<u8>) {
    let corners = [
        (r.left, r.top),
        (r.right, r.top),
        (r.right, r.bottom),
        (r.left, r.bottom),
    ];
    for i in 0..4 {
        draw_line(image, corners[i], corners[(i + 1) % 4], radius, colour);
    }
}

/// Draws each LiDAR point that lands in front of the camera as a dot of
/// the colour `colour(point, depth)` gives; answers how many landed inside
/// the image.
pub fn draw_projected_points(
    image: &mut RgbImage,
    points: &[Point],
    calib: &Calib,
    radius: u32,
    mut colour: impl FnMut(&Point, f32) -> Rgb<u8>,
) -> usize {
    let (w, h) = (image.width() as f32, image.height() as f32);
    let mut inside = 0;
    for p in points.iter().filter(|p| p.is_finite()) {
        if let Projection::InFront { u, v, depth } = calib.project(p.position()) {
            if (0.0..w).contains(&u) && (0.0..h).contains(&v) {
                inside += 1;
                draw_dot(image, u, v, radius, colour(p, depth));
            }
        }
    }
    inside
}

/// Draws a LiDAR-frame box as its 8 projected corners joined by its 12
/// edges. Edges with a corner behind the camera are left out; answers how
/// many edges were drawn.
pub fn draw_projected_box(
    image: &mut RgbImage,
    b: &Box3,
    calib: &Calib,
    radius: u32,
    colour: Rgb<u8>,
) -> usize {
    let pixels = b
        .corners()
        .map(|c| match calib.project(Vec3::new(c[0], c[1], c[2])) {
            Projection::InFront { u, v, .. } => Some((u, v)),
            Projection::BehindCamera => None,
        });
    let mut drawn = 0;
    for (i, j) in BOX_EDGES {
        if let (Some(a), Some(b)) = (pixels[i], pixels[j]) {
            draw_line(image, a, b, radius, colour);
            drawn += 1;
        }
    }
    for (u, v) in pixels.iter().flatten() {
        draw_dot(image, *u, *v, radius + 2, colour);
    }
    drawn
}

/// A bird's-eye view of the LiDAR frame: +x (forward) points up the image,
/// +y (left) points left, the ego vehicle at the origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bev {
    /// Forward extent shown, metres: (behind, ahead), e.g. (−10, 40).
    pub x_range: (f32, f32),
    /// Lateral extent shown, metres: (right, left), e.g. (−20, 20).
    pub y_range: (f32, f32),
    /// Scale, pixels per metre.
    pub pixels_per_metre: f32,
}

impl Bev {
    /// The image size, pixels (width, height).
    pub fn size(&self) -> (u32, u32) {
        let px = |span: f32| (span * self.pixels_per_metre).ceil().max(1.0) as u32;
        (
            px(self.y_range.1 - self.y_range.0),
            px(self.x_range.1 - self.x_range.0),
        )
    }

    /// The pixel (column, row) of ground point (x, y).
    pub fn to_pixel(&self, x: f32, y: f32) -> (f32, f32) {
        (
            (self.y_range.1 - y) * self.pixels_per_metre,
            (self.x_range.1 - x) * self.pixels_per_metre,
        )
    }

    /// A dark canvas of the right size with a grid every `grid` metres.
    pub fn canvas(&self, grid: f32) -> RgbImage {
        let (w, h) = self.size();
        let mut image = RgbImage::from_pixel(w, h, Rgb([16, 16, 24]));
        if grid > 0.0 {
            let line = Rgb([48, 48, 64]);
            let mut x = (self.x_range.0 / grid).ceil() * grid;
            while x <= self.x_range.1 {
                let (a, b) = (
                    self.to_pixel(x, self.y_range.0),
                    self.to_pixel(x, self.y_range.1),
                );
                draw_line(&mut image, a, b, 0, line);
                x += grid;
            }
            let mut y = (self.y_range.0 / grid).ceil() * grid;
            while y <= self.y_range.1 {
                let (a, b) = (
                    self.to_pixel(self.x_range.0, y),
                    self.to_pixel(self.x_range.1, y),
                );
                draw_line(&mut image, a, b, 0, line);
                y += grid;
            }
        }
        image
    }

    /// Draws each point, seen from above, in the colour `colour(point)` gives.
    pub fn draw_points(
        &self,
        image: &mut RgbImage,
        points: &[Point],
        radius: u32,
        mut colour: impl FnMut(&Point) -> Rgb<u8>,
    ) {
        for p in points.iter().filter(|p| p.is_finite()) {
            let (u, v) = self.to_pixel(p.x, p.y);
            draw_dot(image, u, v, radius, colour(p));
        }
    }

    /// Draws a box's footprint and a line from its centre to its front edge.
    pub fn draw_box(&self, image: &mut RgbImage, b: &Box3, radius: u32, colour: Rgb<u8>) {
        let f = b.footprint().map(|c| self.to_pixel(c[0], c[1]));
        for i in 0..4 {
            draw_line(image, f[i], f[(i + 1) % 4], radius, colour);
        }
        // Corners 0 and 3 are the front (+l/2) ones.
        let front = ((f[0].0 + f[3].0) * 0.5, (f[0].1 + f[3].1) * 0.5);
        let centre = self.to_pixel(b.center[0], b.center[1]);
        draw_line(image, centre, front, radius, colour);
    }

    /// Draws the ego vehicle at the origin: a triangle `size` metres long pointing along +x.
    pub fn draw_ego(&self, image: &mut RgbImage, size: f32, colour: Rgb<u8>) {
        let tip = self.to_pixel(size, 0.0);
        let left = self.to_pixel(-size * 0.5, size * 0.5);
        let right = self.to_pixel(-size * 0.5, -size * 0.5);
        for (a, b) in [(tip, left), (left, right), (right, tip)] {
            draw_line(image, a, b, 1, colour);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_colours_run_red_to_blue() {
        assert_eq!(depth_colour(0.0, 0.0, 10.0), Rgb([255, 0, 0]));
        assert_eq!(depth_colour(10.0, 0.0, 10.0), Rgb([0, 0, 255]));
        assert_eq!(depth_colour(99.0, 0.0, 10.0), Rgb([0, 0, 255]));
        assert_eq!(depth_colour(f32::NAN, 0.0, 10.0), Rgb([255, 0, 0]));
    }

    #[test]
    fn lines_clip_to_the_image() {
        let mut image = RgbImage::new(10, 10);
        let white = Rgb([255, 255, 255]);
        draw_line(&mut image, (-100.0, 5.0), (100.0, 5.0), 0, white);
        assert!((0..10).all(|x| image.get_pixel(x, 5) == &white));
        assert_eq!(image.pixels().filter(|p| **p == white).count(), 10);
        // Wholly outside, or not finite: nothing drawn.
        let mut empty = RgbImage::new(10, 10);
        draw_line(&mut empty, (-5.0, -5.0), (-1.0, 20.0), 0, white);
        draw_line(&mut empty, (f32::NAN, 0.0), (5.0, 5.0), 0, white);
        draw_dot(&mut empty, 1e30, -1e30, 3, white);
        assert!(empty.pixels().all(|p| p.0 == [0, 0, 0]));
    }

    #[test]
    fn bev_puts_forward_up_and_left_left() {
        let bev = Bev {
            x_range: (-10.0, 30.0),
            y_range: (-20.0, 20.0),
            pixels_per_metre: 10.0,
        };
        assert_eq!(bev.size(), (400, 400));
        assert_eq!(bev.to_pixel(0.0, 0.0), (200.0, 300.0));
        let (u_ahead, v_ahead) = bev.to_pixel(10.0, 0.0);
        assert_eq!(u_ahead, 200.0);
        assert!(v_ahead < 300.0);
        assert!(bev.to_pixel(0.0, 5.0).0 < 200.0);
    }
}
