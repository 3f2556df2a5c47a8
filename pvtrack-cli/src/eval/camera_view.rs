//! Which frames the camera sees the person in: where fusing the camera can act on the search.
//! A robot's camera looks ahead (about 80° across on the robot scenes and on KITTI's), its LiDAR
//! all round; beside or behind the robot the search region has no camera crop, and only the
//! first frame's image template is left of the camera.

use std::path::Path;

use pvtrack_geometry::{Box3, Calib};

/// The share of a person's image box that must fall inside the image for the camera to see
/// them.
pub const MIN_SHARE_IN_IMAGE: f32 = 0.5;

/// Whether the camera of `calib` (images `width` × `height`) sees the person `b` (LiDAR frame):
/// the box wholly in front of it, and at least [`MIN_SHARE_IN_IMAGE`] of its image box inside
/// the image.
pub fn sees(calib: &Calib, b: &Box3, (width, height): (u32, u32)) -> bool {
    let Ok(rect) = calib.project_box(b) else {
        return false;
    };
    let area = (rect.right - rect.left) * (rect.bottom - rect.top);
    let overlap = |lo: f32, hi: f32, size: u32| (hi.min(size as f32) - lo.max(0.0)).max(0.0);
    let inside = overlap(rect.left, rect.right, width) * overlap(rect.top, rect.bottom, height);
    // A degenerate or NaN rectangle fails this compare.
    area > 0.0 && inside >= MIN_SHARE_IN_IMAGE * area
}

/// The size of the first of `images` that exists and reads as an image (only its header is
/// read), `None` when there is none.
pub fn image_size<'a>(images: impl IntoIterator<Item = &'a Path>) -> Option<(u32, u32)> {
    images
        .into_iter()
        .find_map(|path| image::image_dimensions(path).ok())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The robot scenes' camera as `pvtrack sim robot` writes it: 640 × 480, f 385 px, looking
    /// along the LiDAR's x axis.
    fn robot_camera() -> Calib {
        let text = "P2: 3.85e2 0e0 3.2e2 0e0 0e0 3.85e2 2.4e2 0e0 0e0 0e0 1e0 0e0\n\
                    R_rect 1e0 0e0 0e0 0e0 1e0 0e0 0e0 0e0 1e0\n\
                    Tr_velo_cam 0e0 -1e0 0e0 0e0 0e0 0e0 -1e0 -1e-1 1e0 0e0 0e0 -8e-2\n";
        pvtrack_std::kitti::parse_calib(text, Path::new("0000.txt")).unwrap()
    }

    fn person(x: f32, y: f32) -> Box3 {
        Box3::new([x, y, -0.2], 0.55, 0.8, 1.75, 0.0)
    }

    #[test]
    fn a_person_ahead_is_seen_one_beside_or_behind_is_not() {
        let calib = robot_camera();
        let size = (640, 480);
        assert!(sees(&calib, &person(3.5, 0.0), size));
        // 40° to the left, at the edge of the 80° view: the box's centre column is the image's
        // edge, so about half of it is inside.
        let edge = 3.5 * 40f32.to_radians().tan();
        assert!(sees(&calib, &person(3.5, edge - 0.2), size));
        assert!(!sees(&calib, &person(3.5, edge + 0.3), size));
        // Beside the robot (part of the box behind the image plane) and behind it.
        assert!(!sees(&calib, &person(0.0, 2.0), size));
        assert!(!sees(&calib, &person(-3.0, 0.0), size));
    }

    #[test]
    fn a_box_that_does_not_project_is_not_seen() {
        let calib = robot_camera();
        let mut nan = person(3.5, 0.0);
        nan.center[0] = f32::NAN;
        assert!(!sees(&calib, &nan, (640, 480)));
        assert!(!sees(&calib, &person(3.5, 0.0), (0, 0)));
    }

    #[test]
    fn the_image_size_comes_from_the_first_image_that_reads() {
        let dir = std::env::temp_dir().join(format!("pvtrack-camera-view-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let missing = dir.join("missing.png");
        let garbage = dir.join("garbage.png");
        std::fs::write(&garbage, b"not a png").unwrap();
        let good = dir.join("good.png");
        image::RgbImage::new(64, 48).save(&good).unwrap();
        let paths = [missing.as_path(), garbage.as_path(), good.as_path()];
        assert_eq!(image_size(paths), Some((64, 48)));
        assert_eq!(image_size([missing.as_path()]), None);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
