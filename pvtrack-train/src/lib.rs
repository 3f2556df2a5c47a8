//! PVTrack on the std side with candle: the reference mirror of the `pvtrack-nn` kernels, the
//! weights container writer and loader, and (in `tests/`, `benches/`) parity tests and benches.

pub mod mirror;
/// The whole network in candle (sources in `src/mirror/network/`, beside the kernel mirror).
#[path = "mirror/network/mod.rs"]
pub mod network;
pub mod rng;
pub mod train;
pub mod weights_file;
