//! Left-right mirror augmentation: a frame as seen in a mirror standing in the LiDAR's x–z plane
//! (y → −y). People are left-right symmetric and so is walking; the data are not (KITTI's
//! pedestrians are mostly on one side of the car), and the shipped model learned a lean: its
//! centres land 2–10 cm right of the person's heading, also in mirrored scenes.
//!
//! Everything in the frame is mirrored so the tracker's own input preparation sees a
//! consistent world: the points, the box, the odometry, and the camera image flipped left-right
//! with its calibration changed to match (a mirrored point projects to the flipped pixel).

use nalgebra::{Matrix3, Matrix4};
use pvtrack_geometry::{wrap_angle, Box3, Calib, Point};
use pvtrack_tracker::Odometry;

use super::data::{RgbImage, TrackFrame};
use std::sync::Arc;

/// `f` mirrored (y → −y in its sensor frame).
pub fn mirrored_frame(f: &TrackFrame) -> TrackFrame {
    let image = f.image.as_deref().map(mirrored_image);
    let calib = match (&f.calib, &image) {
        (Some(c), Some(im)) => Some(mirrored_calib(c, im.width)),
        // Without an image the camera only matters for its pose (a virtual view is used):
        // the width is then immaterial.
        (Some(c), None) => Some(mirrored_calib(c, 0)),
        (None, _) => None,
    };
    TrackFrame {
        points: f
            .points
            .iter()
            .map(|p| Point::new(p.x, -p.y, p.z, p.intensity))
            .collect(),
        image: image.map(Arc::new),
        calib,
        odometry: f.odometry.map(|o| mirrored_odometry(&o)),
        truth: mirrored_box(&f.truth),
        timestamp_us: f.timestamp_us,
    }
}

/// `b` mirrored: its centre's y and its heading change sign.
pub fn mirrored_box(b: &Box3) -> Box3 {
    Box3 {
        center: [b.center[0], -b.center[1], b.center[2]],
        yaw: wrap_angle(-b.yaw),
        ..*b
    }
}

/// Odometry of the mirrored robot: sideways velocity, turn rate and roll change sign.
pub fn mirrored_odometry(o: &Odometry) -> Odometry {
    Odometry {
        vy: -o.vy,
        yaw_rate: -o.yaw_rate,
        roll: -o.roll,
        ..*o
    }
}

/// `image` flipped left-right.
pub fn mirrored_image(image: &RgbImage) -> RgbImage {
    let row = 3 * image.width as usize;
    let mut pixels = Vec::with_capacity(image.pixels.len());
    for line in image.pixels.chunks_exact(row.max(1)) {
        for px in line.chunks_exact(3).rev() {
            pixels.extend_from_slice(px);
        }
    }
    RgbImage {
        width: image.width,
        height: image.height,
        pixels,
    }
}

/// The calibration of the mirrored world for an image `width` pixels wide, flipped left-right:
/// with M = diag(1, −1, 1) on the LiDAR side and S = diag(−1, 1, 1) on the camera's,
/// Tr' = S·Tr·M, R0' = S·R0·S and P2' = F·P2·diag(S, 1), where F maps u to `width − u`:
/// the camera crops (`crop_image`) take pixel k to span [k, k + 1), so that is the flip that
/// makes the mirrored frame's crop the original crop flipped, sample for sample. Both
/// rotations stay proper (two sign flips).
pub fn mirrored_calib(c: &Calib, width: u16) -> Calib {
    let s = Matrix3::from_diagonal(&nalgebra::Vector3::new(-1.0, 1.0, 1.0));
    let m4 = Matrix4::from_diagonal(&nalgebra::Vector4::new(1.0, -1.0, 1.0, 1.0));
    let s4 = Matrix4::from_diagonal(&nalgebra::Vector4::new(-1.0, 1.0, 1.0, 1.0));
    let f = Matrix3::new(-1.0, 0.0, width as f32, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0);
    Calib {
        p2: f * c.p2 * s4,
        r0_rect: s * c.r0_rect * s,
        tr_velo_to_cam: s * c.tr_velo_to_cam * m4,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3x4;
    use pvtrack_geometry::Projection;
    use pvtrack_geometry::Vec3;

    /// A KITTI-like calibration: camera 6 cm left of the LiDAR and 8 cm below, a slight
    /// rectifying rotation, an off-centre principal point and a baseline term.
    fn calib() -> Calib {
        let r0 = nalgebra::Rotation3::from_euler_angles(0.01, -0.02, 0.015);
        Calib {
            p2: Matrix3x4::new(
                721.5, 0.0, 609.6, 44.9, 0.0, 721.5, 172.9, 0.2, 0.0, 0.0, 1.0, 0.003,
            ),
            r0_rect: *r0.matrix(),
            tr_velo_to_cam: Matrix3x4::new(
                0.0, -1.0, 0.0, 0.06, 0.0, 0.0, -1.0, -0.08, 1.0, 0.0, 0.0, -0.27,
            ),
        }
    }

    #[test]
    fn a_mirrored_point_projects_to_the_flipped_position() {
        let (c, width) = (calib(), 1242);
        let m = mirrored_calib(&c, width);
        for p in [
            Vec3::new(8.0, 1.5, -0.7),
            Vec3::new(20.0, -4.0, 0.3),
            Vec3::new(5.0, 0.0, -1.6),
        ] {
            let (
                Projection::InFront { u, v, depth },
                Projection::InFront {
                    u: u2,
                    v: v2,
                    depth: d2,
                },
            ) = (c.project(p), m.project(Vec3::new(p.x, -p.y, p.z)))
            else {
                panic!("{p:?} is in front of both cameras");
            };
            assert!((u2 - (width as f32 - u)).abs() < 1e-2, "{u} {u2}");
            assert!(
                (v2 - v).abs() < 1e-2 && (d2 - depth).abs() < 1e-3,
                "{v} {v2}"
            );
        }
        // Still a rigid LiDAR → camera transform, whose inverse the views use.
        let r = m.tr_velo_to_cam.fixed_view::<3, 3>(0, 0).into_owned();
        assert!((r.determinant() - 1.0).abs() < 1e-5);
        assert!((m.r0_rect.determinant() - 1.0).abs() < 1e-5);
    }

    #[test]
    fn mirroring_twice_gives_the_frame_back() {
        let image = RgbImage {
            width: 3,
            height: 2,
            pixels: (0..18).collect(),
        };
        let flipped = mirrored_image(&image);
        assert_eq!(&flipped.pixels[..9], &[6, 7, 8, 3, 4, 5, 0, 1, 2]);
        let frame = TrackFrame {
            points: vec![
                Point::new(1.0, 2.0, 3.0, 0.5),
                Point::new(4.0, -5.0, 6.0, 0.1),
            ],
            image: Some(Arc::new(image)),
            calib: Some(calib()),
            odometry: Some(Odometry {
                vx: 1.0,
                vy: 0.2,
                yaw_rate: 0.3,
                roll: 0.04,
                pitch: 0.05,
            }),
            truth: Box3::new([6.0, 1.0, -0.8], 0.6, 0.8, 1.7, 0.4),
            timestamp_us: 7,
        };
        let once = mirrored_frame(&frame);
        assert_eq!(once.points[0], Point::new(1.0, -2.0, 3.0, 0.5));
        assert_eq!(once.truth.center, [6.0, -1.0, -0.8]);
        assert!((once.truth.yaw + 0.4).abs() < 1e-6);
        assert_eq!(once.odometry.unwrap().yaw_rate, -0.3);
        let twice = mirrored_frame(&once);
        assert_eq!(twice.points, frame.points);
        assert_eq!(
            twice.image.as_deref().unwrap().pixels,
            frame.image.as_deref().unwrap().pixels
        );
        assert_eq!(twice.odometry, frame.odometry);
        assert!((twice.truth.yaw - 0.4).abs() < 1e-6);
        let (a, b) = (twice.calib.unwrap(), frame.calib.unwrap());
        assert!((a.p2 - b.p2).abs().max() < 1e-3);
        assert!((a.tr_velo_to_cam - b.tr_velo_to_cam).abs().max() < 1e-6);
    }

    /// The tracker's own input preparation sees the mirror image of a mirrored frame: the
    /// search points mirrored, the token cells' columns reversed and the camera crop flipped.
    #[test]
    fn the_tracker_prepares_the_mirror_image_of_a_mirrored_frame() {
        use crate::weights_file::AlignedBytes;
        use pvtrack_nn::Weights;
        use pvtrack_tracker::config::{SEARCH_GRID, SEARCH_IMAGE_SIDE};
        use pvtrack_tracker::network::{container_len, random_init, write_container, Network};
        use pvtrack_tracker::pvtrack::{PvStorage, PvTracker, PvTrackerConfig};
        use pvtrack_tracker::{Frame, ImageView, SingleTracker};

        let mut bytes = vec![0u8; container_len()];
        let len = write_container(&mut bytes, random_init(0)).unwrap();
        let aligned = AlignedBytes::new(&bytes[..len]);
        let weights = Weights::open(aligned.as_bytes()).unwrap();
        let mut storage = Box::new(PvStorage::new());
        let network = Network::load(&weights).unwrap();
        let mut tracker = PvTracker::new(network, &mut storage, PvTrackerConfig::DEFAULT);

        // A person 8 m ahead and 0.7 m left, ground, a pole; a textured 320 × 240 camera
        // with an off-centre principal point, 5 cm left of the LiDAR.
        let mut points = Vec::new();
        for i in 0..300 {
            let a = i as f32 * 0.7;
            let z = -1.7 + 1.7 * (i % 50) as f32 / 49.0;
            points.push(Point::new(
                8.0 + 0.2 * a.cos(),
                0.7 + 0.25 * a.sin(),
                z,
                0.3,
            ));
        }
        for i in 0..30 {
            for j in 0..30 {
                let (x, y) = (6.0 + 0.15 * i as f32, -1.5 + 0.15 * j as f32);
                points.push(Point::new(x, y, -1.75 + 0.01 * (i % 3) as f32, 0.1));
            }
        }
        points.extend((0..20).map(|k| Point::new(9.0, -0.8, -1.7 + 0.1 * k as f32, 0.6)));
        let (width, height) = (320u16, 240u16);
        let pixels = (0..width as usize * height as usize)
            .flat_map(|i| {
                let (x, y) = (i % width as usize, i / width as usize);
                [
                    (x * 3 % 256) as u8,
                    (y * 5 % 256) as u8,
                    ((x * y) % 251) as u8,
                ]
            })
            .collect();
        let calib = Calib {
            p2: Matrix3x4::new(
                200.0, 0.0, 150.0, 10.0, 0.0, 200.0, 125.0, 0.0, 0.0, 0.0, 1.0, 0.0,
            ),
            r0_rect: Matrix3::identity(),
            tr_velo_to_cam: Matrix3x4::new(
                0.0, -1.0, 0.0, 0.05, 0.0, 0.0, -1.0, -0.1, 1.0, 0.0, 0.0, 0.0,
            ),
        };
        let frame = TrackFrame {
            points,
            image: Some(Arc::new(RgbImage {
                width,
                height,
                pixels,
            })),
            calib: Some(calib),
            odometry: Some(Odometry {
                roll: 0.03,
                pitch: 0.02,
                ..Odometry::default()
            }),
            truth: Box3::new([8.0, 0.7, -0.85], 0.6, 0.8, 1.7, 0.3),
            timestamp_us: 0,
        };
        let reference = Box3::new([8.1, 0.6, -0.85], 0.6, 0.8, 1.7, 0.25);
        let mut prepare = |f: &TrackFrame, reference: Box3| {
            let im = f.image.as_deref().unwrap();
            let view = Frame {
                points: &f.points,
                image: ImageView::new(im.width, im.height, &im.pixels).ok(),
                calib: f.calib.as_ref(),
                timestamp_us: 0,
            };
            tracker.init(&view, f.truth).unwrap();
            tracker.prepare_at(&view, reference, f.odometry.as_ref());
            let (search, _) = tracker.inputs();
            let image = search.image.expect("the camera sees the person").to_vec();
            (search.points.to_vec(), search.cells.to_vec(), image)
        };
        let (points, cells, image) = prepare(&frame, reference);
        let (m_points, m_cells, m_image) =
            prepare(&mirrored_frame(&frame), mirrored_box(&reference));

        for (p, q) in points.iter().zip(&m_points) {
            let d = (p.x - q.x).abs() + (p.y + q.y).abs() + (p.z - q.z).abs();
            assert!(d < 1e-4, "{p:?} vs {q:?}");
        }
        let grid = SEARCH_GRID as u16;
        let flipped = |c: u16| (c / grid) * grid + (grid - 1 - c % grid);
        let differing = cells
            .iter()
            .zip(&m_cells)
            .filter(|(&c, &m)| c < grid * grid && flipped(c) != m)
            .count();
        assert!(differing <= cells.len() / 100, "{differing} cells differ");
        let side = SEARCH_IMAGE_SIDE;
        let mut worst = 0.0f32;
        for row in 0..side {
            for col in 0..side {
                for k in 0..3 {
                    let a = image[(row * side + col) * 3 + k];
                    let b = m_image[(row * side + side - 1 - col) * 3 + k];
                    worst = worst.max((a - b).abs());
                }
            }
        }
        assert!(worst < 0.02, "crops differ by {worst} (normalised units)");
    }
}
