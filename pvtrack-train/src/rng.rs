//! A seeded generator for test inputs and initial weights: `pvtrack-nn`'s [`SplitMix64`] (the
//! same seed gives the same numbers on every machine), and [`UniformVec`] for whole vectors.

pub use pvtrack_nn::rng::SplitMix64;

/// Vectors of [`SplitMix64::uniform`] draws.
pub trait UniformVec {
    /// `len` uniform values in `[-scale, scale)`.
    fn vec(&mut self, len: usize, scale: f32) -> Vec<f32>;
}

impl UniformVec for SplitMix64 {
    fn vec(&mut self, len: usize, scale: f32) -> Vec<f32> {
        (0..len).map(|_| self.uniform(scale)).collect()
    }
}
