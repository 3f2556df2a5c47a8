//! Camera sources over real files in a temporary folder.

use super::*;
use std::fs;
use std::path::Path;

fn write_png(path: &Path, shade: u8) {
    image::RgbImage::from_pixel(8, 6, image::Rgb([shade, 0, 255 - shade]))
        .save(path)
        .unwrap();
}

#[test]
fn folder_lists_frames_with_their_times_png_and_jpeg() {
    let dir = tempfile::tempdir().unwrap();
    write_png(&dir.path().join("a.png"), 10);
    image::RgbImage::from_pixel(8, 6, image::Rgb([200, 200, 200]))
        .save(dir.path().join("b.jpg"))
        .unwrap();
    fs::write(
        dir.path().join(TIMESTAMPS_FILE),
        "# name time\na.png 12.5\n\nb.jpg   12.5333\n",
    )
    .unwrap();
    let mut cam = ImageFolder::open(dir.path()).unwrap();
    assert_eq!(cam.len(), 2);
    assert_eq!(cam.times(), [12.5, 12.5333]);
    let f0 = cam.next_frame().unwrap().unwrap();
    assert_eq!((f0.index, f0.time_s), (0, 12.5));
    assert_eq!(f0.image.get_pixel(3, 3).0, [10, 0, 245]);
    let f1 = cam.next_frame().unwrap().unwrap();
    assert_eq!(f1.image.dimensions(), (8, 6));
    assert!(cam.next_frame().is_none());
}

#[test]
fn kitti_scene_reads_kitti_raw_datetimes() {
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("image_02/0003");
    fs::create_dir_all(&dir).unwrap();
    for k in 0..3 {
        write_png(&dir.join(format!("{k:06}.png")), k as u8);
    }
    fs::write(
        dir.join(TIMESTAMPS_FILE),
        "2011-09-26 13:02:25.964389445\n2011-09-26 13:02:25.997700000\n2011-09-26 13:02:26.031000000\n",
    )
    .unwrap();
    let cam = ImageFolder::kitti(root.path(), 3).unwrap();
    let t = cam.times();
    // 2011-09-26 13:02:25 UTC is 1317042145 s after the epoch.
    assert!((t[0] - 1_317_042_145.964_389).abs() < 1e-5, "{}", t[0]);
    assert!((t[1] - t[0] - 0.033_310_555).abs() < 1e-5);
    assert_eq!(
        cam.frame(2).unwrap().unwrap().image.get_pixel(0, 0).0,
        [2, 0, 253]
    );
    assert!(cam.frame(3).is_none());
    let nominal = ImageFolder::kitti_at_rate(root.path(), 3, 10.0).unwrap();
    assert_eq!(nominal.times(), [0.0, 0.1, 0.2]);
}

#[test]
fn bad_folders_name_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let err = ImageFolder::open(dir.path()).unwrap_err();
    assert!(matches!(err, CameraError::Io { .. }), "{err}");
    write_png(&dir.path().join("a.png"), 1);
    let list = dir.path().join(TIMESTAMPS_FILE);
    let cases = [
        ("a.png\n", 1, "expected"),
        ("a.png 1.0\na.png yesterday\n", 2, "neither"),
        ("a.png 2.0\na.png 1.0\n", 2, "earlier"),
        ("a.png 2011-13-01 00:00:00\n", 1, "neither"),
    ];
    for (text, line, words) in cases {
        fs::write(&list, text).unwrap();
        match ImageFolder::open(dir.path()).unwrap_err() {
            CameraError::Timestamps {
                line: l, reason, ..
            } => {
                assert_eq!(l, line, "{text:?}");
                assert!(reason.contains(words), "{text:?}: {reason}");
            }
            other => panic!("{text:?}: {other}"),
        }
    }
    fs::write(&list, "missing.png 1.0\n").unwrap();
    let err = ImageFolder::open(dir.path()).unwrap_err();
    assert!(err.to_string().contains("missing.png"), "{err}");
    // A file that is not an image fails when loaded, naming the file.
    fs::write(dir.path().join("junk.png"), b"not a png").unwrap();
    fs::write(&list, "junk.png 1.0\n").unwrap();
    let mut cam = ImageFolder::open(dir.path()).unwrap();
    let err = cam.next_frame().unwrap().unwrap_err();
    assert!(err.to_string().contains("junk.png"), "{err}");
}

#[test]
fn time_parser_accepts_seconds_and_datetimes() {
    assert_eq!(parse_time("0.25").unwrap(), 0.25);
    assert_eq!(parse_time("1970-01-01 00:00:01.5").unwrap(), 1.5);
    assert_eq!(parse_time("2000-03-01 00:00:00").unwrap(), 951_868_800.0);
    assert!(parse_time("inf").is_err());
    assert!(parse_time("2000-01-01").is_err());
    assert!(parse_time("").is_err());
    // Found by fuzz/fuzz_targets/camera_time.rs: a year this long overflowed the seconds.
    assert!(parse_time("2888888888011-09-2 13:02:25.1124615").is_err());
    assert!(parse_time("-2000-01-01 00:00:00").is_err());
    assert_eq!(
        parse_time("9999-12-31 23:59:59").unwrap(),
        253_402_300_799.0
    );
}
