//! The PVTrack tracker: tracking loop, OPE metrics and the robot link.
#![cfg_attr(not(test), no_std)]
#![deny(missing_docs)]

pub mod anti_shake;
pub mod baseline;
pub mod config;
mod error;
mod frame;
pub mod kalman;
pub mod latch;
pub mod link;
pub mod metrics;
pub mod network;
pub mod pvtrack;
pub mod recording;
pub mod reporter;

pub use error::TrackError;
pub use frame::{Frame, ImageView, Odometry, SingleTracker, TrackOutput, TrackState};
