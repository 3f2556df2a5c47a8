//! Label files: object `label_2` (15 fields, 16 with a score) and tracking
//! `label_02` (frame and track id first: 17 fields, 18 with a score).
//!
//! `DontCare` regions carry no 3D box and are skipped while reading.

use std::fmt::{self, Write as _};
use std::path::Path;

use pvtrack_geometry::{wrap_angle, Box3, Calib, GeometryError, Rect, Vec3};

use super::error::{parse_field, parse_finite, KittiError};
use super::io::{read_text, write_text};

/// A KITTI object class, spelled in files as [`Category::name`] says.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Category {
    /// `Car`.
    Car,
    /// `Van`.
    Van,
    /// `Truck`.
    Truck,
    /// `Pedestrian`.
    Pedestrian,
    /// `Person_sitting` (object benchmark).
    PersonSitting,
    /// `Person` (the tracking benchmark's sitting person).
    Person,
    /// `Cyclist`.
    Cyclist,
    /// `Tram`.
    Tram,
    /// `Misc`.
    Misc,
    /// Any other name (datasets converted to KITTI's format bring their own).
    Other(String),
}

impl Category {
    /// The category named `name` in a label file.
    pub fn from_name(name: &str) -> Self {
        match name {
            "Car" => Self::Car,
            "Van" => Self::Van,
            "Truck" => Self::Truck,
            "Pedestrian" => Self::Pedestrian,
            "Person_sitting" => Self::PersonSitting,
            "Person" => Self::Person,
            "Cyclist" => Self::Cyclist,
            "Tram" => Self::Tram,
            "Misc" => Self::Misc,
            other => Self::Other(other.to_string()),
        }
    }

    /// The name as label files spell it.
    pub fn name(&self) -> &str {
        match self {
            Self::Car => "Car",
            Self::Van => "Van",
            Self::Truck => "Truck",
            Self::Pedestrian => "Pedestrian",
            Self::PersonSitting => "Person_sitting",
            Self::Person => "Person",
            Self::Cyclist => "Cyclist",
            Self::Tram => "Tram",
            Self::Misc => "Misc",
            Self::Other(name) => name,
        }
    }
}

impl fmt::Display for Category {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// How a label's camera-frame position reaches the LiDAR frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Rectification {
    /// Treat the label as unrectified camera coordinates and apply only
    /// inv(`Tr_velo_to_cam`): Open3DSOT's way, so metrics compare.
    #[default]
    Ignore,
    /// Undo `R0_rect` first, then inv(`Tr_velo_to_cam`): the exact geometry.
    Apply,
}

/// One labelled object, in KITTI's camera-frame terms.
#[derive(Clone, Debug, PartialEq)]
pub struct Label {
    /// Object class.
    pub category: Category,
    /// Truncation: 0–1 in object files, 0/1/2 in tracking files.
    pub truncated: f32,
    /// Occlusion level, 0 (visible) to 3 (unknown).
    pub occluded: i32,
    /// Observation angle, radians.
    pub alpha: f32,
    /// 2D box in the left colour image, pixels.
    pub bbox: Rect,
    /// Height, metres.
    pub h: f32,
    /// Width, metres.
    pub w: f32,
    /// Length, metres.
    pub l: f32,
    /// Bottom centre in (rectified) camera coordinates, metres.
    pub location: [f32; 3],
    /// Rotation about the camera's y axis, radians.
    pub rotation_y: f32,
    /// Detection score, for result files only.
    pub score: Option<f32>,
}

/// One line of a tracking `label_02` file.
#[derive(Clone, Debug, PartialEq)]
pub struct TrackLabel {
    /// Frame index within the scene.
    pub frame: u32,
    /// Track id, unique within the scene.
    pub track_id: i32,
    /// The object.
    pub label: Label,
}

/// KITTI's field names, for error messages, after the tracking prefix.
const FIELDS: [&str; 16] = [
    "type",
    "truncated",
    "occluded",
    "alpha",
    "bbox_left",
    "bbox_top",
    "bbox_right",
    "bbox_bottom",
    "height",
    "width",
    "length",
    "x",
    "y",
    "z",
    "rotation_y",
    "score",
];

/// LiDAR yaw of a box with the given `rotation_y`: KITTI's heading
/// (cos r, 0, −sin r) in camera axes is (sin r, −cos r) in LiDAR x/y.
fn lidar_yaw(rotation_y: f32) -> f32 {
    wrap_angle(-rotation_y - core::f32::consts::FRAC_PI_2)
}

impl Label {
    /// The object's box in the LiDAR frame: centre = camera (x, y − h/2, z)
    /// moved by inv(`Tr_velo_to_cam`) (and inv(`R0_rect`) first when `rect`
    /// says so), yaw = −rotation_y − π/2, wrapped. The yaw ignores the few
    /// milliradians by which the LiDAR and camera axes differ, as Open3DSOT does.
    pub fn to_lidar_box(&self, calib: &Calib, rect: Rectification) -> Box3 {
        let [x, y, z] = self.location;
        let mut cam = Vec3::new(x, y - self.h * 0.5, z);
        if rect == Rectification::Apply {
            // R0_rect is a rotation: its inverse is its transpose.
            cam = calib.r0_rect.transpose() * cam;
        }
        let c = calib.cam_to_velo().transform_point(&cam.into());
        Box3::new(
            [c.x, c.y, c.z],
            self.w,
            self.l,
            self.h,
            lidar_yaw(self.rotation_y),
        )
    }

    /// The label of a LiDAR-frame box: the inverse of [`Label::to_lidar_box`],
    /// with the 2D box from projecting the 3D one and alpha from the viewing
    /// ray. Truncation and occlusion are 0, no score. Answers
    /// [`GeometryError::BehindCamera`] for a box not wholly in front of the camera.
    pub fn from_lidar_box(
        category: Category,
        b: &Box3,
        calib: &Calib,
        rect: Rectification,
    ) -> Result<Self, GeometryError> {
        b.validate()?;
        let bbox = calib.project_box(b)?;
        let mut cam = calib
            .velo_to_cam()
            .transform_point(&b.center_vec().into())
            .coords;
        if rect == Rectification::Apply {
            cam = calib.r0_rect * cam;
        }
        let rotation_y = wrap_angle(-b.yaw - core::f32::consts::FRAC_PI_2);
        Ok(Self {
            category,
            truncated: 0.0,
            occluded: 0,
            alpha: wrap_angle(rotation_y - cam.x.atan2(cam.z)),
            bbox,
            h: b.h,
            w: b.w,
            l: b.l,
            location: [cam.x, cam.y + b.h * 0.5, cam.z],
            rotation_y,
            score: None,
        })
    }
}

/// Parses the 15 or 16 object fields; `None` for `DontCare`.
fn parse_object(f: &[&str], path: &Path, line: usize) -> Result<Option<Label>, KittiError> {
    if f[0] == "DontCare" {
        return Ok(None);
    }
    let num = |i: usize| parse_finite(f[i], path, line, FIELDS[i]);
    Ok(Some(Label {
        category: Category::from_name(f[0]),
        truncated: num(1)?,
        occluded: parse_field(f[2], path, line, FIELDS[2])?,
        alpha: num(3)?,
        bbox: Rect {
            left: num(4)?,
            top: num(5)?,
            right: num(6)?,
            bottom: num(7)?,
        },
        h: num(8)?,
        w: num(9)?,
        l: num(10)?,
        location: [num(11)?, num(12)?, num(13)?],
        rotation_y: num(14)?,
        score: if f.len() == 16 { Some(num(15)?) } else { None },
    }))
}

/// Splits non-blank lines into fields, checking the count is `base` or `base + 1`.
fn label_lines<'a>(
    text: &'a str,
    path: &'a Path,
    base: usize,
    expected: &'static str,
) -> impl Iterator<Item = Result<(usize, Vec<&'a str>), KittiError>> + 'a {
    text.lines().enumerate().filter_map(move |(index, line)| {
        let fields: Vec<&str> = line.split_whitespace().collect();
        if fields.is_empty() {
            return None;
        }
        if fields.len() != base && fields.len() != base + 1 {
            return Some(Err(KittiError::FieldCount {
                path: path.to_path_buf(),
                line: index + 1,
                expected,
                found: fields.len(),
            }));
        }
        Some(Ok((index + 1, fields)))
    })
}

/// Parses an object `label_2` file's text; `path` only names it in errors.
pub fn parse_label_2(text: &str, path: &Path) -> Result<Vec<Label>, KittiError> {
    let mut out = Vec::new();
    for item in label_lines(text, path, 15, "15 or 16") {
        let (line, fields) = item?;
        out.extend(parse_object(&fields, path, line)?);
    }
    Ok(out)
}

/// Parses a tracking `label_02` file's text; `path` only names it in errors.
pub fn parse_label_02(text: &str, path: &Path) -> Result<Vec<TrackLabel>, KittiError> {
    let mut out = Vec::new();
    for item in label_lines(text, path, 17, "17 or 18") {
        let (line, fields) = item?;
        let frame = parse_field(fields[0], path, line, "frame")?;
        let track_id = parse_field(fields[1], path, line, "track_id")?;
        if let Some(label) = parse_object(&fields[2..], path, line)? {
            out.push(TrackLabel {
                frame,
                track_id,
                label,
            });
        }
    }
    Ok(out)
}

/// Reads an object `label_2` file.
pub fn read_label_2(path: &Path) -> Result<Vec<Label>, KittiError> {
    parse_label_2(&read_text(path)?, path)
}

/// Reads a tracking `label_02` file.
pub fn read_label_02(path: &Path) -> Result<Vec<TrackLabel>, KittiError> {
    parse_label_02(&read_text(path)?, path)
}

/// Appends the 15 (16) object fields; numbers read back bit for bit.
fn push_object(out: &mut String, l: &Label) {
    let r = &l.bbox;
    let [x, y, z] = l.location;
    let _ = write!(
        out,
        "{} {} {} {} {} {} {} {} {} {} {} {} {} {} {}",
        l.category,
        l.truncated,
        l.occluded,
        l.alpha,
        r.left,
        r.top,
        r.right,
        r.bottom,
        l.h,
        l.w,
        l.l,
        x,
        y,
        z,
        l.rotation_y
    );
    if let Some(score) = l.score {
        let _ = write!(out, " {score}");
    }
    out.push('\n');
}

/// The text of an object `label_2` file.
pub fn format_label_2(labels: &[Label]) -> String {
    let mut out = String::new();
    for l in labels {
        push_object(&mut out, l);
    }
    out
}

/// The text of a tracking `label_02` file, lines in the order given
/// (KITTI sorts them by frame).
pub fn format_label_02(labels: &[TrackLabel]) -> String {
    let mut out = String::new();
    for t in labels {
        let _ = write!(out, "{} {} ", t.frame, t.track_id);
        push_object(&mut out, &t.label);
    }
    out
}

/// Writes an object `label_2` file, creating its folder.
pub fn write_label_2(path: &Path, labels: &[Label]) -> Result<(), KittiError> {
    write_text(path, &format_label_2(labels))
}

/// Writes a tracking `label_02` file, creating its folder.
pub fn write_label_02(path: &Path, labels: &[TrackLabel]) -> Result<(), KittiError> {
    write_text(path, &format_label_02(labels))
}
