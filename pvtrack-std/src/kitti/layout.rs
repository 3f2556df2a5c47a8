//! Where each file lives in KITTI's two folder layouts, and the image files.
//!
//! Tracking: `velodyne/SSSS/FFFFFF.bin`, `image_02/SSSS/FFFFFF.png`,
//! `calib/SSSS.txt`, `label_02/SSSS.txt`. Object: `velodyne/FFFFFF.bin`,
//! `image_2/FFFFFF.png`, `calib/FFFFFF.txt`, `label_2/FFFFFF.txt`.

use std::path::{Path, PathBuf};

use image::RgbImage;
use pvtrack_geometry::{Calib, Point};

use super::calib::read_calib;
use super::error::KittiError;
use super::io::create_parent;
use super::label::{read_label_02, read_label_2, Label, TrackLabel};
use super::velodyne::read_velodyne;

/// Reads a PNG (or JPEG) image as 8-bit RGB.
pub fn read_image(path: &Path) -> Result<RgbImage, KittiError> {
    let reader = image::ImageReader::open(path).map_err(|e| KittiError::io(path, e))?;
    let reader = reader
        .with_guessed_format()
        .map_err(|e| KittiError::io(path, e))?;
    let image = reader.decode().map_err(|source| KittiError::Image {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(image.to_rgb8())
}

/// Writes an image as PNG, creating its folder.
pub fn write_image(path: &Path, image: &RgbImage) -> Result<(), KittiError> {
    create_parent(path)?;
    image
        .save_with_format(path, image::ImageFormat::Png)
        .map_err(|source| KittiError::Image {
            path: path.to_path_buf(),
            source,
        })
}

/// The numbers `NNNN` of the `NNNN.ext` files in `dir`, sorted.
fn numbered_files(dir: &Path, ext: &str) -> Result<Vec<u32>, KittiError> {
    let entries = std::fs::read_dir(dir).map_err(|e| KittiError::io(dir, e))?;
    let mut out = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| KittiError::io(dir, e))?;
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        let Some(stem) = name.strip_suffix(ext) else {
            continue;
        };
        if !stem.is_empty() && stem.bytes().all(|b| b.is_ascii_digit()) {
            if let Ok(n) = stem.parse() {
                out.push(n);
            }
        }
    }
    out.sort_unstable();
    Ok(out)
}

/// A KITTI tracking folder (e.g. `…/tracking/training`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TrackingDir {
    root: PathBuf,
}

impl TrackingDir {
    /// The tracking folder at `root` (nothing is read yet; writers may fill it).
    pub fn new(root: impl Into<PathBuf>) -> Self {
        Self { root: root.into() }
    }

    /// The folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// `velodyne/SSSS/FFFFFF.bin`.
    pub fn velodyne_path(&self, scene: u32, frame: u32) -> PathBuf {
        self.root
            .join(format!("velodyne/{scene:04}/{frame:06}.bin"))
    }

    /// `image_02/SSSS/FFFFFF.png`.
    pub fn image_path(&self, scene: u32, frame: u32) -> PathBuf {
        self.root
            .join(format!("image_02/{scene:04}/{frame:06}.png"))
    }

    /// `calib/SSSS.txt`.
    pub fn calib_path(&self, scene: u32) -> PathBuf {
        self.root.join(format!("calib/{scene:04}.txt"))
    }

    /// `label_02/SSSS.txt`.
    pub fn label_path(&self, scene: u32) -> PathBuf {
        self.root.join(format!("label_02/{scene:04}.txt"))
    }

    /// `odometry/SSSS.txt`: a robot's odometry and attitude per scan (`pvtrack sim robot`
    /// writes it; KITTI itself has none).
    pub fn odometry_path(&self, scene: u32) -> PathBuf {
        self.root.join(format!("odometry/{scene:04}.txt"))
    }

    /// The scenes that have a label file, sorted.
    pub fn scenes(&self) -> Result<Vec<u32>, KittiError> {
        numbered_files(&self.root.join("label_02"), ".txt")
    }

    /// One scan.
    pub fn points(&self, scene: u32, frame: u32) -> Result<Vec<Point>, KittiError> {
        read_velodyne(&self.velodyne_path(scene, frame))
    }

    /// One camera frame.
    pub fn image(&self, scene: u32, frame: u32) -> Result<RgbImage, KittiError> {
        read_image(&self.image_path(scene, frame))
    }

    /// A scene's calibration.
    pub fn calib(&self, scene: u32) -> Result<Calib, KittiError> {
        read_calib(&self.calib_path(scene))
    }

    /// A scene's labels, `DontCare` skipped.
    pub fn labels(&self, scene: u32) -> Result<Vec<TrackLabel>, KittiError> {
        read_label_02(&self.label_path(scene))
    }
}

/// A KITTI object-detection folder (e.g. `…/object/training`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ObjectDir {
    root: PathBuf,
}

impl ObjectDir {
    /// The object folder at `root` (nothing is read yet).
    pub fn new(root: impl Into<PathBuf>) -> Self {
        Self { root: root.into() }
    }

    /// The folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// `velodyne/FFFFFF.bin`.
    pub fn velodyne_path(&self, frame: u32) -> PathBuf {
        self.root.join(format!("velodyne/{frame:06}.bin"))
    }

    /// `image_2/FFFFFF.png`.
    pub fn image_path(&self, frame: u32) -> PathBuf {
        self.root.join(format!("image_2/{frame:06}.png"))
    }

    /// `calib/FFFFFF.txt`.
    pub fn calib_path(&self, frame: u32) -> PathBuf {
        self.root.join(format!("calib/{frame:06}.txt"))
    }

    /// `label_2/FFFFFF.txt`.
    pub fn label_path(&self, frame: u32) -> PathBuf {
        self.root.join(format!("label_2/{frame:06}.txt"))
    }

    /// The frames that have a scan, sorted.
    pub fn frames(&self) -> Result<Vec<u32>, KittiError> {
        numbered_files(&self.root.join("velodyne"), ".bin")
    }

    /// One scan.
    pub fn points(&self, frame: u32) -> Result<Vec<Point>, KittiError> {
        read_velodyne(&self.velodyne_path(frame))
    }

    /// One camera frame.
    pub fn image(&self, frame: u32) -> Result<RgbImage, KittiError> {
        read_image(&self.image_path(frame))
    }

    /// One frame's calibration.
    pub fn calib(&self, frame: u32) -> Result<Calib, KittiError> {
        read_calib(&self.calib_path(frame))
    }

    /// One frame's labels, `DontCare` skipped.
    pub fn labels(&self, frame: u32) -> Result<Vec<Label>, KittiError> {
        read_label_2(&self.label_path(frame))
    }
}

/// A KITTI folder of either layout.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum KittiDir {
    /// `label_02`, `image_02`, per-scene subfolders.
    Tracking(TrackingDir),
    /// `label_2`, `image_2`, one file per frame.
    Object(ObjectDir),
}

impl KittiDir {
    /// Tells the layout from the folder's contents: `label_02`/`image_02`
    /// mean tracking, `label_2`/`image_2` object; with only `velodyne`,
    /// per-scene subfolders mean tracking.
    pub fn open(root: impl Into<PathBuf>) -> Result<Self, KittiError> {
        let root = root.into();
        let has = |name: &str| root.join(name).is_dir();
        if has("label_02") || has("image_02") {
            return Ok(Self::Tracking(TrackingDir::new(root)));
        }
        if has("label_2") || has("image_2") {
            return Ok(Self::Object(ObjectDir::new(root)));
        }
        let velodyne = root.join("velodyne");
        if velodyne.is_dir() {
            let entries = std::fs::read_dir(&velodyne).map_err(|e| KittiError::io(&velodyne, e))?;
            let mut any_dir = false;
            for entry in entries {
                let entry = entry.map_err(|e| KittiError::io(&velodyne, e))?;
                any_dir |= entry.path().is_dir();
            }
            return Ok(if any_dir {
                Self::Tracking(TrackingDir::new(root))
            } else {
                Self::Object(ObjectDir::new(root))
            });
        }
        Err(KittiError::NotKitti { path: root })
    }
}
