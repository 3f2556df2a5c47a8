//! Capacities and defaults of the geometry crate, in one place.
//!
//! The crop parameters are Open3DSOT's (`search_bb_scale`, `search_bb_offset`,
//! `model_bb_scale`, `model_bb_offset`), so regions match the literature.

/// Search region: the reference box is scaled by this on every dimension…
pub const SEARCH_SCALE: f32 = 1.25;
/// …then pushed out by this many metres on every face (see [`crate::Box3::enlarged`]).
pub const SEARCH_OFFSET: f32 = 2.0;
/// Template crop: scale applied to the template box.
pub const TEMPLATE_SCALE: f32 = 1.25;
/// Template crop: metres added on every face of the scaled template box.
pub const TEMPLATE_OFFSET: f32 = 0.0;

/// Points the search region is resampled to (N_s).
pub const SEARCH_POINTS: usize = 1024;
/// Points the template is resampled to (N_t).
pub const TEMPLATE_POINTS: usize = 512;

/// Centres each point's feature is interpolated from (paper eq. 1).
pub const IDW_NEIGHBOURS: usize = 3;
/// Added to each distance before inverting it (paper eq. 1's ε).
pub const IDW_EPSILON: f32 = 1e-8;

/// Vertices the footprint intersection polygon may hold while clipping.
///
/// Two convex quadrilaterals meet in at most 8 vertices; the rest is headroom
/// for near-degenerate float cases where a vertex flickers across a clip line.
pub const CLIP_VERTICES: usize = 16;

/// Side of a scan-matching cell ([`crate::scan_match`]), metres.
pub const MATCH_CELL: f32 = 0.2;
/// Cells along each side of a scan-matching grid: 16 m at [`MATCH_CELL`].
pub const MATCH_CELLS: usize = 80;
/// Farthest shift tried by scan matching, cells each way (±2 m: 20 m/s at 10 Hz).
pub const MATCH_REACH: i32 = 10;
/// Fewest cells that must agree for a scan match to count.
pub const MATCH_MIN_CELLS: u32 = 20;
