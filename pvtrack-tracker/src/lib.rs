//! The PVTrack tracker: the network, the tracking loop, the classical
//! baseline, OPE metrics, the recording format, and the conversion of its
//! answers into the robot link's messages ([`reporter`]).
#![cfg_attr(not(test), no_std)]

pub mod anti_shake;
pub mod baseline;
pub mod config;
mod error;
mod frame;
pub mod kalman;
pub mod latch;
pub mod metrics;
pub mod network;
pub mod pvtrack;
pub mod recording;
pub mod reporter;

pub use error::TrackError;
pub use frame::{Frame, ImageView, Odometry, SingleTracker, TrackOutput, TrackState};
