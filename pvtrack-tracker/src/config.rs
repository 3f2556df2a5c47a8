//! Capacities and defaults, in one place (smoltcp's `config` style).
//!
//! Every buffer in the tracker is sized from these at compile time, so its
//! memory is fixed and its loops have fixed bounds.

/// Most points the baseline crops from one search region (first ones kept).
pub const BASELINE_CROP_POINTS: usize = 4096;
/// Points the baseline resamples its region to before clustering: a fixed
/// count, so the clustering costs the same every scan.
pub const BASELINE_REGION_POINTS: usize = 512;

pub use pvtrack_geometry::config::{SEARCH_OFFSET, SEARCH_SCALE};

/// Scan period assumed when timestamps do not say (10 Hz LiDAR), seconds.
pub const DEFAULT_SCAN_PERIOD: f32 = 0.1;
/// Largest gap between scans the motion model will bridge in one step, seconds.
pub const MAX_SCAN_GAP: f32 = 1.0;
