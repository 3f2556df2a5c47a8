//! Every capacity and numeric constant of the engine, in one place.

/// Highest tensor rank a [`Shape`](crate::Shape) can hold (enough for `[h, w, c]` and groups).
pub const MAX_RANK: usize = 4;

/// The design's activation budget for the whole tracker, in bytes.
pub const ARENA_BUDGET_BYTES: usize = 384 * 1024;

/// The activation budget in `f32`s: use as `Arena<{ ARENA_BUDGET_FLOATS }>`.
pub const ARENA_BUDGET_FLOATS: usize = ARENA_BUDGET_BYTES / core::mem::size_of::<f32>();

/// Most tensors one weights container may list.
pub const MAX_TENSORS: usize = 256;

/// Longest tensor name (bytes) kept in an error message.
pub const MAX_NAME_LEN: usize = 64;

/// Epsilon inside LayerNorm's square root (torch and candle default).
pub const LAYER_NORM_EPS: f32 = 1e-5;

/// Floor of the norm in L2 normalisation (torch's `F.normalize` default), so a zero row stays zero.
pub const L2_NORM_EPS: f32 = 1e-12;

/// Accumulator lanes of the inner loops: 8 independent sums the compiler maps to SIMD registers.
pub(crate) const LANES: usize = 16;
