//! Fixtures and helpers shared by PVTrack's tests, so that each lives once:
//!
//! - [`data`]: where the real data lives, and a test's way to skip (or, on
//!   CI, fail) when it is missing.
//!
//! Not published; every crate of the workspace may take it as a
//! dev-dependency (it depends on none of them).
#![deny(missing_docs)]

pub mod data;
