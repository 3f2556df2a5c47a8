//! Bad KITTI input gives a typed error that names the file (and line).

use std::path::{Path, PathBuf};

use pvtrack_std::kitti::{
    parse_calib, parse_label_02, parse_label_2, read_calib, read_image, read_label_02,
    read_label_2, read_velodyne, KittiDir, KittiError,
};

const CALIB: &str = "\
P0: 1 0 0 0 0 1 0 0 0 0 1 0
P2: 707.0 0 604.0 45.7 0 707.0 180.5 -0.34 0 0 1 0.005
R0_rect: 1 0 0 0 1 0 0 0 1
Tr_velo_to_cam: 0 -1 0 0 0 0 -1 0 1 0 0 0
Tr_imu_to_velo: 1 0 0 0 0 1 0 0 0 0 1 0
";

const LABEL_2: &str = "\
Pedestrian 0.00 0 -0.20 712.40 143.00 810.73 307.92 1.89 0.48 1.20 1.84 1.47 8.41 0.01
Car 0.00 0 1.85 387.63 181.54 423.81 203.12 1.67 1.87 3.69 -16.53 2.39 58.49 1.57
";

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

/// The message starts with the file (and line), so a person can find it.
fn assert_names(e: &KittiError, path: &Path, line: Option<usize>) {
    assert_eq!(e.path(), path);
    assert_eq!(e.line(), line);
    let prefix = match line {
        Some(l) => format!("{}:{l}: ", path.display()),
        None => format!("{}: ", path.display()),
    };
    assert!(e.to_string().starts_with(&prefix), "{e}");
}

#[test]
fn short_velodyne_file_is_a_length_error() {
    let tmp = tempfile::tempdir().unwrap();
    let path = write(tmp.path(), "000000.bin", &[0u8; 16 * 3 + 5]);
    let e = read_velodyne(&path).unwrap_err();
    assert!(
        matches!(e, KittiError::VelodyneLength { len: 53, .. }),
        "{e:?}"
    );
    assert_names(&e, &path, None);
    let whole = write(tmp.path(), "000001.bin", &[0u8; 32]);
    assert_eq!(read_velodyne(&whole).unwrap().len(), 2);
}

#[test]
fn label_line_with_12_fields_is_a_field_count_error() {
    let tmp = tempfile::tempdir().unwrap();
    let text =
        format!("{LABEL_2}Car 0.00 0 1.85 387.63 181.54 423.81 203.12 1.67 1.87 3.69 -16.53\n");
    let path = write(tmp.path(), "000000.txt", text.as_bytes());
    let e = read_label_2(&path).unwrap_err();
    assert!(
        matches!(e, KittiError::FieldCount { found: 12, .. }),
        "{e:?}"
    );
    assert_names(&e, &path, Some(3));
    // The same 12 fields are short for the tracking format too.
    let e = parse_label_02("0 1 Car 0 0 1 2 3 4 5 6 7\n", Path::new("0000.txt")).unwrap_err();
    assert!(
        matches!(e, KittiError::FieldCount { found: 12, .. }),
        "{e:?}"
    );
}

#[test]
fn label_formats_take_their_own_field_counts() {
    let p = Path::new("x.txt");
    assert_eq!(parse_label_2(LABEL_2, p).unwrap().len(), 2);
    let scored = LABEL_2.replace('\n', " 0.9\n");
    let labels = parse_label_2(&scored, p).unwrap();
    assert_eq!(labels[1].score, Some(0.9));
    // An object line is not a tracking line, and the other way round.
    assert!(parse_label_02(LABEL_2, p).is_err());
    let tracking = LABEL_2
        .replace("Pedestrian", "0 1 Pedestrian")
        .replace("Car", "0 2 Car");
    assert_eq!(parse_label_02(&tracking, p).unwrap().len(), 2);
    assert!(parse_label_2(&tracking, p).is_err());
}

#[test]
fn calib_without_p2_is_a_missing_key_error() {
    let tmp = tempfile::tempdir().unwrap();
    let text: String = CALIB
        .lines()
        .filter(|l| !l.starts_with("P2"))
        .map(|l| format!("{l}\n"))
        .collect();
    let path = write(tmp.path(), "000000.txt", text.as_bytes());
    let e = read_calib(&path).unwrap_err();
    assert!(
        matches!(e, KittiError::MissingKey { key: "P2", .. }),
        "{e:?}"
    );
    assert_names(&e, &path, None);
    assert!(parse_calib(CALIB, &path).is_ok());
}

#[test]
fn calib_matrix_with_too_few_numbers_is_a_field_count_error() {
    let text = CALIB.replace("R0_rect: 1 0 0 0 1 0 0 0 1", "R0_rect: 1 0 0 0 1 0");
    let e = parse_calib(&text, Path::new("c.txt")).unwrap_err();
    assert!(
        matches!(
            e,
            KittiError::FieldCount {
                line: 3,
                found: 7,
                ..
            }
        ),
        "{e:?}"
    );
}

#[test]
fn text_in_a_number_field_is_a_bad_number_error() {
    let tmp = tempfile::tempdir().unwrap();
    let label = LABEL_2.replace("8.41", "eight");
    let path = write(tmp.path(), "label.txt", label.as_bytes());
    let e = read_label_2(&path).unwrap_err();
    assert!(
        matches!(&e, KittiError::BadNumber { field: "z", text, .. } if text == "eight"),
        "{e:?}"
    );
    assert_names(&e, &path, Some(1));

    let calib = CALIB.replace("604.0", "x604");
    let path = write(tmp.path(), "calib.txt", calib.as_bytes());
    let e = read_calib(&path).unwrap_err();
    assert!(
        matches!(e, KittiError::BadNumber { field: "P2", .. }),
        "{e:?}"
    );
    assert_names(&e, &path, Some(2));

    let tracking = "0 1 Pedestrian 0 0 -0.2 700 140 800 300 1.8 0.5 1.2 1.8 1.5 8.4 0.0\n\
                    one 1 Pedestrian 0 0 -0.2 700 140 800 300 1.8 0.5 1.2 1.8 1.5 8.4 0.0\n";
    let e = parse_label_02(tracking, Path::new("0000.txt")).unwrap_err();
    assert!(
        matches!(
            e,
            KittiError::BadNumber {
                line: 2,
                field: "frame",
                ..
            }
        ),
        "{e:?}"
    );
}

#[test]
fn non_finite_numbers_are_rejected() {
    for bad in ["nan", "inf", "-inf", "NaN"] {
        let label = LABEL_2.replace("1.89", bad);
        let e = parse_label_2(&label, Path::new("l.txt")).unwrap_err();
        assert!(
            matches!(
                e,
                KittiError::BadNumber {
                    field: "height",
                    ..
                }
            ),
            "{e:?}"
        );
        let calib = CALIB.replace("707.0 0 604.0", &format!("{bad} 0 604.0"));
        assert!(parse_calib(&calib, Path::new("c.txt")).is_err());
    }
}

#[test]
fn missing_files_are_io_errors_naming_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("nope/000000.txt");
    let errors = [
        read_calib(&path).unwrap_err(),
        read_label_2(&path).unwrap_err(),
        read_label_02(&path).unwrap_err(),
        read_velodyne(&path).unwrap_err(),
        read_image(&path).unwrap_err(),
    ];
    for e in &errors {
        assert!(matches!(e, KittiError::Io { .. }), "{e:?}");
        assert_names(e, &path, None);
    }
    let e = KittiDir::open(tmp.path()).unwrap_err();
    assert!(matches!(e, KittiError::NotKitti { .. }), "{e:?}");
}

#[test]
fn undecodable_image_is_an_image_error() {
    let tmp = tempfile::tempdir().unwrap();
    let path = write(tmp.path(), "000000.png", b"\x89PNG\r\n\x1a\nnot really");
    let e = read_image(&path).unwrap_err();
    assert!(matches!(e, KittiError::Image { .. }), "{e:?}");
    assert_names(&e, &path, None);
}
