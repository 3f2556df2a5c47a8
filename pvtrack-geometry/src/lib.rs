//! Allocation-free 3D geometry for the PVTrack tracker.
//!
//! Everything here works over caller-owned buffers: no heap, no `std`, so the
//! same code runs in bare-metal firmware and on Linux. Floating point goes
//! through `libm` (and nalgebra with `libm-force`) so both targets compute the
//! same bits.
//!
//! Conventions (Open3DSOT's, so metrics compare with the literature):
//! boxes live in the LiDAR frame, `center` is the middle of the box, `l` runs
//! along the box's heading (+x of the box frame), `w` across it (+y), `h` up
//! (+z), and `yaw` turns the box about +z.
#![cfg_attr(not(test), no_std)]
#![deny(missing_docs)]

mod bbox;
mod camera;
pub mod config;
pub mod crop;
mod error;
pub mod iou;
pub mod neighbors;
mod point;
pub mod sampling;

pub use bbox::{wrap_angle, Box3};
pub use camera::{Calib, Projection, Rect};
pub use error::GeometryError;
pub use iou::{center_distance, iou_3d, iou_bev};
pub use point::Point;

/// Rigid transform used throughout (rotation + translation, f32).
pub type Isometry = nalgebra::Isometry3<f32>;
/// 3-vector used throughout.
pub type Vec3 = nalgebra::Vector3<f32>;
