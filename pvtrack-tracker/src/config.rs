//! Capacities and defaults, in one place (smoltcp's `config` style).
//!
//! Every buffer in the tracker is sized from these at compile time, so its
//! memory is fixed and its loops have fixed bounds.

/// Most points the baseline keeps from one search region; more are thinned
/// by an even stride so the work per scan stays bounded.
pub const BASELINE_REGION_POINTS: usize = 2048;

/// Search region around the reference box: size × scale + offset (Open3DSOT's pedestrian setting).
pub const SEARCH_SCALE: f32 = 1.25;
/// See [`SEARCH_SCALE`]; metres.
pub const SEARCH_OFFSET: f32 = 2.0;

/// Scan period assumed when timestamps do not say (10 Hz LiDAR), seconds.
pub const DEFAULT_SCAN_PERIOD: f32 = 0.1;
/// Largest gap between scans the motion model will bridge in one step, seconds.
pub const MAX_SCAN_GAP: f32 = 1.0;
