//! Calibration files: `P2`, `R0_rect` / `R_rect`, `Tr_velo_to_cam` / `Tr_velo_cam`.
//!
//! Object files write `KEY: values`, tracking files `KEY values`; both are
//! read, with either family of names. Other keys (`P0`, `Tr_imu_to_velo`,
//! `calib_time`, …) are ignored without parsing their values.

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::{Matrix3, Matrix3x4};
use pvtrack_geometry::Calib;

use super::error::{parse_finite, KittiError};
use super::io::{read_text, write_text};

/// The matrices the camera model needs, each with the names it goes by.
#[derive(Clone, Copy)]
enum Key {
    P2,
    R0Rect,
    TrVeloToCam,
}

impl Key {
    fn from_name(name: &str) -> Option<Self> {
        match name {
            "P2" => Some(Self::P2),
            "R0_rect" | "R_rect" => Some(Self::R0Rect),
            "Tr_velo_to_cam" | "Tr_velo_cam" => Some(Self::TrVeloToCam),
            _ => None,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Self::P2 => "P2",
            Self::R0Rect => "R0_rect",
            Self::TrVeloToCam => "Tr_velo_to_cam",
        }
    }

    fn len(self) -> usize {
        match self {
            Self::R0Rect => 9,
            Self::P2 | Self::TrVeloToCam => 12,
        }
    }

    fn expected(self) -> &'static str {
        match self {
            Self::R0Rect => "10 (the key and 9 numbers)",
            Self::P2 | Self::TrVeloToCam => "13 (the key and 12 numbers)",
        }
    }
}

/// Splits `KEY: v v v`, `KEY v v v` and `KEY:v v v` into the key and its values.
fn split_key(line: &str) -> (&str, &str) {
    let first = line.split_whitespace().next().unwrap_or("");
    match first.find(':') {
        Some(colon) => {
            let start = line.len() - line.trim_start().len();
            (&first[..colon], &line[start + colon + 1..])
        }
        None => {
            let rest = line.trim_start()[first.len()..].trim_start();
            (first, rest)
        }
    }
}

/// Parses a calibration file's text; `path` only names the file in errors.
pub fn parse_calib(text: &str, path: &Path) -> Result<Calib, KittiError> {
    let mut p2 = None;
    let mut r0 = None;
    let mut tr = None;
    for (index, line) in text.lines().enumerate() {
        let line_no = index + 1;
        let (name, rest) = split_key(line);
        let Some(key) = Key::from_name(name) else {
            continue;
        };
        let fields: Vec<&str> = rest.split_whitespace().collect();
        if fields.len() != key.len() {
            return Err(KittiError::FieldCount {
                path: path.to_path_buf(),
                line: line_no,
                expected: key.expected(),
                found: fields.len() + 1,
            });
        }
        let mut values = [0.0f32; 12];
        for (v, text) in values.iter_mut().zip(&fields) {
            *v = parse_finite(text, path, line_no, key.name())?;
        }
        match key {
            Key::P2 => p2 = Some(Matrix3x4::from_row_slice(&values)),
            Key::R0Rect => r0 = Some(Matrix3::from_row_slice(&values[..9])),
            Key::TrVeloToCam => tr = Some(Matrix3x4::from_row_slice(&values)),
        }
    }
    let missing = |key: Key| KittiError::MissingKey {
        path: path.to_path_buf(),
        key: key.name(),
    };
    Ok(Calib {
        p2: p2.ok_or_else(|| missing(Key::P2))?,
        r0_rect: r0.ok_or_else(|| missing(Key::R0Rect))?,
        tr_velo_to_cam: tr.ok_or_else(|| missing(Key::TrVeloToCam))?,
    })
}

/// Reads a calibration file of either key style.
pub fn read_calib(path: &Path) -> Result<Calib, KittiError> {
    parse_calib(&read_text(path)?, path)
}

/// The text of a tracking-style calibration file (`P2:`, `R_rect`,
/// `Tr_velo_cam`, as KITTI tracking and Open3DSOT's reader spell them).
/// Numbers are written so they read back bit for bit.
pub fn format_calib(calib: &Calib) -> String {
    let mut out = String::new();
    let mut row = |key: &str, values: &mut dyn Iterator<Item = f32>| {
        out.push_str(key);
        for v in values {
            let _ = write!(out, " {v:e}");
        }
        out.push('\n');
    };
    // nalgebra stores column-major; KITTI writes row-major.
    row("P2:", &mut calib.p2.transpose().iter().copied());
    row("R_rect", &mut calib.r0_rect.transpose().iter().copied());
    row(
        "Tr_velo_cam",
        &mut calib.tr_velo_to_cam.transpose().iter().copied(),
    );
    out
}

/// Writes a tracking-style calibration file, creating its folder.
pub fn write_calib(path: &Path, calib: &Calib) -> Result<(), KittiError> {
    write_text(path, &format_calib(calib))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_split_with_or_without_colon() {
        assert_eq!(split_key("P2: 1 2"), ("P2", " 1 2"));
        assert_eq!(split_key("P2:1 2"), ("P2", "1 2"));
        assert_eq!(split_key("R_rect 1 2"), ("R_rect", "1 2"));
        assert_eq!(split_key("  Tr_velo_cam   1"), ("Tr_velo_cam", "1"));
        assert_eq!(split_key(""), ("", ""));
    }

    #[test]
    fn tracking_style_round_trips() {
        let text = "calib_time: 15-Mar-2012 11:37:16\n\
                    P0: 1 0 0 0 0 1 0 0 0 0 1 0\n\
                    P2: 721.5 0 609.5 44.8 0 721.5 172.8 0.2 0 0 1 0.0027\n\
                    R_rect 0.9999 0.0098 -0.0074 -0.0098 0.9999 -0.0042 0.0074 0.0043 0.9999\n\
                    Tr_velo_cam 0.0075 -0.9999 -0.0006 -0.004 0.0148 0.0007 -0.9998 -0.076 0.9998 0.0075 0.0148 -0.27\n\
                    Tr_imu_velo 1 0 0 0 0 1 0 0 0 0 1 0\n";
        let calib = parse_calib(text, Path::new("t.txt")).unwrap();
        assert_eq!(calib.p2[(0, 2)], 609.5);
        assert_eq!(calib.p2[(1, 3)], 0.2);
        assert_eq!(calib.r0_rect[(1, 0)], -0.0098);
        assert_eq!(calib.tr_velo_to_cam[(2, 3)], -0.27);
        let again = parse_calib(&format_calib(&calib), Path::new("t2.txt")).unwrap();
        assert_eq!(again, calib);
    }
}
