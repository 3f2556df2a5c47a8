//! Allocation-free tensor kernels and the weights container for PVTrack.
#![cfg_attr(not(test), no_std)]
#![deny(missing_docs)]
