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
