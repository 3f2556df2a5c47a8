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
//!
//! # The tracker's front end, end to end
//!
//! ```
//! use pvtrack_geometry::crop::{crop_search_region, resample};
//! use pvtrack_geometry::neighbors::{idw3, knn};
//! use pvtrack_geometry::sampling::farthest_point_sample;
//! use pvtrack_geometry::{iou_3d, Box3, Point};
//!
//! // A scan: a column of points around a person 8 m ahead, plus clutter.
//! let scan: [Point; 400] = core::array::from_fn(|i| {
//!     let t = i as f32;
//!     Point::new(8.0 + 0.01 * (t % 20.0), -1.0 + 0.5 * (t * 0.37).sin(), -1.5 + 0.0045 * t, 0.2)
//! });
//! let previous = Box3::new([8.1, -1.0, -0.6], 0.5, 0.8, 1.8, 0.0);
//!
//! // Search region in the previous box's frame, then exactly 256 points.
//! let mut region = [Point::default(); 512];
//! let cropped = crop_search_region(&scan, &previous, &mut region);
//! assert_eq!(cropped.did_not_fit, 0);
//! let mut search = [Point::default(); 256];
//! resample(&region[..cropped.written], &mut search)?;
//!
//! // 32 centres by farthest point sampling, a 16-point group around each.
//! let mut scratch = [0.0f32; 256];
//! let mut centre_index = [0usize; 32];
//! farthest_point_sample(&search, &mut scratch, &mut centre_index)?;
//! let centres = centre_index.map(|i| search[i]);
//! let (mut group, mut d2) = ([0usize; 16], [0.0f32; 16]);
//! knn(&search, &centres[0], &mut group, &mut d2)?;
//! assert_eq!(group[0], centre_index[0]); // a centre is its own nearest point
//!
//! // Each point's weights over its 3 nearest centres sum to 1 (eq. 1).
//! let w = idw3(&centres, &search[7])?;
//! assert!((w.weights.iter().sum::<f32>() - 1.0).abs() < 1e-6);
//!
//! assert_eq!(iou_3d(&previous, &previous), 1.0);
//! # Ok::<(), pvtrack_geometry::GeometryError>(())
//! ```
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
pub mod scan_match;

pub use bbox::{wrap_angle, Box3};
pub use camera::{Calib, Projection, Rect};
pub use error::GeometryError;
pub use iou::{center_distance, iou_3d, iou_bev};
pub use point::Point;

/// Rigid transform used throughout (rotation + translation, f32).
pub type Isometry = nalgebra::Isometry3<f32>;
/// 3-vector used throughout.
pub type Vec3 = nalgebra::Vector3<f32>;
