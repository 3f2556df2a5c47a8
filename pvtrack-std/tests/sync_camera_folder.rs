//! Pairing real image files with scan times: a 30 Hz folder with one
//! dropped stretch, scans at 10 Hz, and each pair's image loaded.

use std::fmt::Write as _;
use std::fs;

use pvtrack_std::camera::{CameraSource, ImageFolder, TIMESTAMPS_FILE};
use pvtrack_std::sync::{pair_nearest, DEFAULT_TOLERANCE_S};

#[test]
fn scans_pair_with_frames_from_a_folder() {
    let dir = tempfile::tempdir().unwrap();
    let mut list = String::from("# file time(s)\n");
    // 3 s of 30 Hz frames, frames 40..=49 (1.33–1.63 s) lost.
    for k in (0..90).filter(|k| !(40..50).contains(k)) {
        let name = format!("f{k:03}.png");
        image::RgbImage::from_pixel(4, 4, image::Rgb([k as u8, 0, 0]))
            .save(dir.path().join(&name))
            .unwrap();
        writeln!(list, "{name} {:.6}", 0.005 + k as f64 / 30.0).unwrap();
    }
    fs::write(dir.path().join(TIMESTAMPS_FILE), list).unwrap();
    let cam = ImageFolder::open(dir.path()).unwrap();
    let scans: Vec<f64> = (0..30).map(|i| 0.1 * i as f64).collect();
    let (pairs, stats) = pair_nearest(&scans, &cam.times(), DEFAULT_TOLERANCE_S).unwrap();
    // Scans at 1.4, 1.5 and 1.6 s fall in the gap.
    assert_eq!((stats.paired, stats.dropped), (27, 3));
    for (i, p) in pairs.iter().enumerate() {
        let Some(index) = p else {
            assert!((14..=16).contains(&i), "scan {i} dropped");
            continue;
        };
        let frame = cam.frame(*index).unwrap().unwrap();
        // The frame nearest 0.1·i s is number 3i (its red channel says so).
        assert_eq!(frame.image.get_pixel(0, 0).0[0] as usize, 3 * i);
        assert!((frame.time_s - scans[i]).abs() <= DEFAULT_TOLERANCE_S);
    }
    let mut cam = cam;
    assert_eq!(std::iter::from_fn(|| cam.next_frame()).count(), 80);
}
