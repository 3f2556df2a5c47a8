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
/// Farthest a target's centre may lie from the sensor on any axis, metres: past every LiDAR's
/// range. A start box beyond it is refused and ego-motion that would carry the box there is
/// ignored, so every sum over the points around the box stays finite.
pub const MAX_TARGET_RANGE: f32 = 1000.0;
/// Longest edge a target box may have, metres.
pub const MAX_TARGET_SIZE: f32 = 20.0;

// ---- The PVTrack network and its tracking loop (DESIGN.md "The network") ----
// Every dimension of the model lives here; `network::layers::LAYERS` derives every tensor shape
// from these, and `network::layers::macs_per_frame` every multiply-accumulate.

/// Points in the search region fed to the network (N_s).
pub const NET_SEARCH_POINTS: usize = pvtrack_geometry::config::SEARCH_POINTS;
/// Points in the template fed to the network (N_t).
pub const NET_TEMPLATE_POINTS: usize = pvtrack_geometry::config::TEMPLATE_POINTS;
/// Group centres picked by FPS in the search region (K_s).
pub const SEARCH_CENTRES: usize = 64;
/// Group centres picked by FPS in the template (K_t).
pub const TEMPLATE_CENTRES: usize = 32;
/// Points per kNN group.
pub const GROUP_POINTS: usize = 16;
/// Groups (kNN groups or proposal groups) that go through a point MLP's layers as one matrix
/// product; their activations are taken from the arena.
pub const POINT_MLP_BATCH: usize = 8;
/// Hidden width of the shared point MLP (3 → this → C1).
pub const POINT_HIDDEN: usize = 32;
/// Point-branch feature width C1.
pub const POINT_CHANNELS: usize = 64;
/// Heads of the point branch's self-attention.
pub const POINT_HEADS: usize = 4;
/// FFN hidden width of the point branch's self-attention.
pub const POINT_FFN_HIDDEN: usize = 64;

/// Side of the search camera crop, pixels (64 × 64 × RGB).
pub const SEARCH_IMAGE_SIDE: usize = 64;
/// Side of the template camera crop, pixels.
pub const TEMPLATE_IMAGE_SIDE: usize = 32;
/// Channels of the video stem (conv 3×3, stride 2).
pub const STEM_CHANNELS: usize = 16;
/// Channels after the first depthwise-separable block.
pub const BLOCK_CHANNELS: usize = 32;
/// Video feature width C2 (after the second block).
pub const VIDEO_CHANNELS: usize = 24;
/// Mobile-Former global tokens.
pub const GLOBAL_TOKENS: usize = 4;
/// Heads of the two Mobile-Former bridges.
pub const GLOBAL_HEADS: usize = 2;
/// The video branch downsamples by this (three stride-2 stages).
pub const VIDEO_STRIDE: usize = 8;
/// Side of the search token grid H' = W'.
pub const SEARCH_GRID: usize = SEARCH_IMAGE_SIDE / VIDEO_STRIDE;
/// Side of the template token grid.
pub const TEMPLATE_GRID: usize = TEMPLATE_IMAGE_SIDE / VIDEO_STRIDE;
/// Search tokens M_s = H'·W'.
pub const SEARCH_TOKENS: usize = SEARCH_GRID * SEARCH_GRID;
/// Template tokens M_t.
pub const TEMPLATE_TOKENS: usize = TEMPLATE_GRID * TEMPLATE_GRID;
/// Projected point feature width C3 (output of χ^p).
pub const FUSED_POINT_CHANNELS: usize = 24;
/// Token width C = C3 + C2.
pub const TOKEN_CHANNELS: usize = FUSED_POINT_CHANNELS + VIDEO_CHANNELS;

/// SPVT layers L.
pub const SPVT_LAYERS: usize = 3;
/// Heads of every SPVT attention.
pub const SPVT_HEADS: usize = 4;
/// FFN hidden width in the SPVT.
pub const SPVT_FFN_HIDDEN: usize = 96;
/// Softmax temperature of every L2-normalised attention (scores are cosines / this).
pub const ATTENTION_TEMPERATURE: f32 = 0.1;

/// Hidden width of the HPN seed MLP.
pub const SEED_HIDDEN: usize = 64;
/// Proposals clustered from the votes.
pub const PROPOSALS: usize = 16;
/// Votes gathered per proposal (ball query).
pub const PROPOSAL_GROUP: usize = 8;
/// Ball radius of the vote clustering, metres.
pub const VOTE_RADIUS: f32 = 0.3;
/// Hidden and output width of the per-proposal point MLP.
pub const PROPOSAL_HIDDEN: usize = 64;

/// Floats of the network's activation arena (must stay within the design's 384 KiB).
pub const NETWORK_ARENA_FLOATS: usize = 64 * 1024;
/// The design's budget of multiply-accumulates per frame.
pub const MAX_MACS_PER_FRAME: u64 = 20_000_000;
/// The design's budget of parameters.
pub const MAX_PARAMETERS: usize = 300_000;

/// Most points [`crate::pvtrack::PvTracker`] crops from one region before resampling.
pub const PV_CROP_POINTS: usize = 4096;
/// Human size priors (the paper's HPN): width, length, height ranges in metres.
pub const PRIOR_WIDTH: (f32, f32) = (0.1, 0.4);
/// Length range of a person, metres.
pub const PRIOR_LENGTH: (f32, f32) = (0.2, 0.6);
/// Height range of a person, metres.
pub const PRIOR_HEIGHT: (f32, f32) = (1.0, 2.0);
/// The height limit is widened by this for sensor noise, metres.
pub const PRIOR_SLACK: f32 = 0.3;
/// The footprint limits are widened by this for a walking stride and swinging arms: the real
/// KITTI pedestrian cut-out in `data/` spans 0.45 × 1.13 m, metres.
pub const PRIOR_FOOTPRINT_SLACK: f32 = 0.6;
/// Below this many distinct supporting points a scan is partial: only upper limits apply.
pub const PRIOR_FULL_SCAN_POINTS: usize = 24;
/// Footprint edge of the window that gathers a proposal's supporting points, metres.
pub const PRIOR_WINDOW: f32 = 1.8;
/// Candidates scoring below this fraction of the winner's are left out of its blend
/// ([`crate::pvtrack::blend_nearby`]).
pub const BLEND_FLOOR: f32 = 0.5;
/// The token grid covers the reference box scaled by [`SEARCH_SCALE`] plus this on every face
/// (not the whole 2 m search region, so the camera crop stays in front of the camera down to
/// about a metre of range), metres.
pub const VIEW_OFFSET: f32 = 0.6;
/// Share of the band of elevations a LiDAR covers at a proposal's range
/// ([`crate::pvtrack::Sight`]) that a full scan of a person there must span, where that is less
/// than a person's least height ([`PRIOR_HEIGHT`]): the band's edges are rings, and a ring may
/// pass over a head or below a knee.
pub const PRIOR_VISIBLE_SHARE: f32 = 0.8;
/// Returns horizontally nearer the LiDAR than this say nothing of its band of elevations
/// (the mast, the robot's own body), metres.
pub const SIGHT_MIN_RANGE: f32 = 0.5;
/// Points lower than this above the lowest point of a person-tall support column are ground,
/// not support, metres.
pub const PRIOR_GROUND_CLEARANCE: f32 = 0.2;
/// Horizontal radius around a proposal in which the tracker looks for the ground it stands on (m).
pub const GROUND_RADIUS: f32 = 0.6;
/// Fastest a person is carried while the tracker compensates a missing target (a brisk run),
/// metres per second.
pub const MAX_PERSON_SPEED: f32 = 3.0;
/// Most the world's motion around the target may change from one scan to the next without
/// odometry, metres: 0.3 m in 0.1 s is 30 m/s² for a car, past any braking, so a larger change
/// is the scan matcher following a crowd, not the car.
pub const MAX_EGO_STEP_CHANGE: f32 = 0.3;
/// Below this speed a person's heading is not taken from their motion (standing, shuffling),
/// metres per second.
pub const MIN_WALKING_SPEED: f32 = 0.4;

// ---- Latching on the person to follow (crate::latch) ----

/// Most above-ground points [`crate::latch::Latch`] keeps from the corridor it searches; with
/// more, it keeps every k-th (the least k that fits), in scan order.
pub const LATCH_POINTS: usize = 2048;
/// Nearest a person's centre may stand to the LiDAR to be latched on, metres (nearer, the mast
/// and the robot's own body).
pub const LATCH_MIN_RANGE: f32 = 0.5;
/// Farthest range an aim may name, metres.
pub const LATCH_MAX_RANGE: f32 = 60.0;
/// A person's centre may stand this far past the aimed range and still be in range, metres.
pub const LATCH_RANGE_SLACK: f32 = 0.5;
/// Persons up to this far past the aimed range (and its slack) are seen and answered as too
/// far; past it, nothing is looked at, metres.
pub const LATCH_LOOK_BEYOND: f32 = 5.0;
/// Farthest a person's centre may stand from the aimed bearing's ray (across it), metres.
pub const LATCH_HALF_WIDTH: f32 = 1.0;
/// The corridor's points are gathered this much wider than [`LATCH_HALF_WIDTH`] on each side,
/// so that something straddling its edge is measured whole, metres.
pub const LATCH_MARGIN: f32 = 1.0;
/// Least edge of the ground grid's cells, metres: the lowest return of a cell is its ground.
pub const LATCH_GROUND_CELL: f32 = 0.5;
/// Ground grid cells along the aimed ray; for a corridor longer than this many
/// [`LATCH_GROUND_CELL`]s the cells grow.
pub const LATCH_GROUND_ALONG: usize = 128;
/// Ground grid cells across the aimed ray (covering `2 · (LATCH_HALF_WIDTH + LATCH_MARGIN)`).
pub const LATCH_GROUND_ACROSS: usize = 8;
/// A cell's ground is at most this much above the lowest ground of its eight neighbours
/// (a cell that only holds a body, a trunk or a wall's foot), metres.
pub const LATCH_GROUND_STEP: f32 = 0.3;
/// Two above-ground returns closer than this horizontally (and [`LATCH_LINK_HEIGHT`]
/// vertically) belong to one thing, metres: less than the gap between two people side by
/// side.
pub const LATCH_LINK: f32 = 0.15;
/// See [`LATCH_LINK`]: the vertical reach of a link, more than a LiDAR's ring spacing on a
/// person at the ranges it latches on, less than the clearance over a head to a ceiling, metres.
pub const LATCH_LINK_HEIGHT: f32 = 0.5;
/// Things of fewer returns are noise: neither a person nor an answer of what was found.
pub const LATCH_MIN_THING_POINTS: usize = 5;
/// Two persons whose offsets from the aimed ray differ by less than this are equally near the
/// bearing, metres.
pub const LATCH_TIE: f32 = 0.25;
/// Of two persons equally near the bearing, the nearer is latched on when the other stands at
/// least this much farther (behind them), metres; otherwise the aim is ambiguous.
pub const LATCH_DEPTH_GAP: f32 = 1.0;
/// Persons in the corridor remembered while a scan is searched (nearest the bearing kept).
pub const LATCH_CANDIDATES: usize = 8;
/// Width, length and height of a typical person's box, metres: the box answered for a latched
/// person has this length (one side's returns do not show the person's depth), and this height
/// when the LiDAR's band of elevations passes under their head. The mean of the 5,382
/// pedestrian labels of KITTI tracking scenes 0–18 (`data/kitti/tracking`).
pub const LATCH_BOX_SIZE: (f32, f32, f32) = (0.66, 0.87, 1.78);
/// A latched person's box is this much wider than their returns spread across the line of
/// sight: the margin of the KITTI pedestrian label over its cut-out's returns in
/// `data/kitti/gt_database` (0.48 m over 0.45 m wide, 1.20 m over 1.13 m long; the mean of
/// the two), metres.
pub const LATCH_WIDTH_MARGIN: f32 = 0.05;
/// Least and most width of a latched person's box, metres: a person seen edge-on, and
/// [`LATCH_BOX_SIZE`]'s length (arms out).
pub const LATCH_WIDTH: (f32, f32) = (0.3, LATCH_BOX_SIZE.1);
/// A person's top this close under the top of the LiDAR's band at their range was cut by the
/// band: their height is not seen, metres.
pub const LATCH_BAND_TOP_MARGIN: f32 = 0.1;
/// The answered centre lies this much farther from the LiDAR than the mean of the returns,
/// which lie on the person's near side, metres.
pub const LATCH_DEPTH_OFFSET: f32 = 0.1;
/// Scans [`crate::latch::Seek`] looks for the person before it gives up (3 s at 10 Hz).
pub const LATCH_SEEK_SCANS: u16 = 30;
