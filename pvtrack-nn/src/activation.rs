//! Element-wise activations and the row softmax, all in place.

use crate::config::LANES;
use crate::linear::fold;

/// `x = max(x, 0)`.
pub fn relu(x: &mut [f32]) {
    for v in x.iter_mut() {
        *v = v.max(0.0);
    }
}

/// GELU in its exact erf form, `0.5·x·(1 + erf(x/√2))` (torch's default, candle's `gelu_erf`),
/// not the tanh approximation.
pub fn gelu(x: &mut [f32]) {
    for v in x.iter_mut() {
        *v = 0.5 * *v * (1.0 + libm::erff(*v * core::f32::consts::FRAC_1_SQRT_2));
    }
}

/// Softmax over each row of `width` elements, stable: the row's maximum is subtracted before
/// `exp`, so no term overflows. A trailing partial row is left as it is.
pub fn softmax_rows(x: &mut [f32], width: usize) {
    if width == 0 {
        return;
    }
    for row in x.chunks_exact_mut(width) {
        let max = row.iter().fold(f32::NEG_INFINITY, |m, &v| m.max(v));
        for v in row.iter_mut() {
            *v = libm::expf(*v - max);
        }
        let inv = 1.0 / sum(row);
        for v in row.iter_mut() {
            *v *= inv;
        }
    }
}

/// `Σ x` over [`LANES`] accumulators, in the same fixed order as the dot products.
pub(crate) fn sum(x: &[f32]) -> f32 {
    let mut acc = [0.0f32; LANES];
    let chunks = x.chunks_exact(LANES);
    let mut tail = 0.0;
    for v in chunks.remainder() {
        tail += v;
    }
    for c in chunks {
        for j in 0..LANES {
            acc[j] += c[j];
        }
    }
    fold(acc) + tail
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn softmax_is_stable_and_normalised() {
        let mut x = [1000.0, 1001.0, 999.0, 0.0, 0.0, 0.0];
        softmax_rows(&mut x, 3);
        assert!(x.iter().all(|v| v.is_finite()));
        assert!((x[0] + x[1] + x[2] - 1.0).abs() < 1e-6);
        assert!(x[1] > x[0] && x[0] > x[2]);
        assert!((x[3] - 1.0 / 3.0).abs() < 1e-6);
    }

    #[test]
    fn gelu_matches_known_values() {
        let mut x = [0.0, 1.0, -1.0];
        gelu(&mut x);
        assert_eq!(x[0], 0.0);
        assert!((x[1] - 0.841_344_7).abs() < 1e-6);
        assert!((x[2] + 0.158_655_3).abs() < 1e-6);
    }
}
