//! Fixtures and helpers shared by PVTrack's tests, so that each lives once:
//!
//! - [`data`]: where the real data lives, and a test's way to skip (or, on CI, fail) when it
//!   is missing;
//! - [`rng`]: a seeded generator ([`SplitMix64`](rng::SplitMix64), `pvtrack-nn`'s);
//! - [`link_noise`]: a noisy channel for robot-link frames;
//! - [`cli`]: running a program under test and checking how it ended;
//! - [`folders`]: the files of an output folder, and two folders compared byte for byte.
//!
//! Seeded weights are `pvtrack_tracker::network::random_init` written by
//! `pvtrack_std::model::seeded_model` (the app makes them too, when no model file is given).
//!
//! Not published. It depends on `pvtrack-nn` (the generator) and `pvtrack-link` (the noisy
//! channel's frames) alone, so every crate of the workspace but those two may take it as a
//! dev-dependency without a cycle.

pub mod cli;
pub mod data;
pub mod folders;
pub mod link_noise;
pub mod rng;
