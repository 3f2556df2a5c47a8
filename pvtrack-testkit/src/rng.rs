//! A seeded generator: [`SplitMix64`], the one `pvtrack-nn` gives the trainer too.

pub use pvtrack_nn::rng::SplitMix64;
