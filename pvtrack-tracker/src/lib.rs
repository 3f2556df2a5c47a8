//! The PVTrack tracker: tracking loop, OPE metrics and the robot link.
#![cfg_attr(not(test), no_std)]
#![deny(missing_docs)]

pub mod metrics;
