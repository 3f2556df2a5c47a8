//! LayerNorm and L2 normalisation over the last axis.

use crate::activation::sum;
use crate::config::{L2_NORM_EPS, LANES, LAYER_NORM_EPS};
use crate::error::{expect_dim, NnError};
use crate::linear::{dot, fold};
use crate::tensor::{dims_of, Tensor, TensorMut};

/// LayerNorm over the last axis with a learned scale and shift (torch's `nn.LayerNorm(c)`).
#[derive(Debug, Clone, Copy)]
pub struct LayerNorm<'w> {
    gamma: &'w [f32],
    beta: &'w [f32],
}

impl<'w> LayerNorm<'w> {
    /// Checks `gamma` and `beta` are both `[c]`.
    pub fn new(gamma: Tensor<'w>, beta: Tensor<'w>) -> Result<Self, NnError> {
        let [c] = dims_of::<1>("layer norm gamma", gamma.shape())?;
        let [cb] = dims_of::<1>("layer norm beta", beta.shape())?;
        expect_dim("layer norm beta length", c, cb)?;
        Ok(Self {
            gamma: gamma.data(),
            beta: beta.data(),
        })
    }

    /// Channels normalised.
    pub fn channels(&self) -> usize {
        self.gamma.len()
    }

    /// Normalises every row of `x` (last axis `c`) in place, with biased variance and
    /// [`LAYER_NORM_EPS`] as torch does.
    pub fn forward(&self, x: &mut TensorMut<'_>) -> Result<(), NnError> {
        let last = x.shape().dims().last().copied().unwrap_or(1);
        expect_dim("layer norm channels", self.channels(), last)?;
        self.forward_rows(x.data_mut());
        Ok(())
    }

    pub(crate) fn forward_rows(&self, x: &mut [f32]) {
        let c = self.channels();
        if c == 0 {
            return;
        }
        let inv_c = 1.0 / c as f32;
        for row in x.chunks_exact_mut(c) {
            let mean = sum(row) * inv_c;
            let var = centred_square_sum(row, mean) * inv_c;
            let inv_std = 1.0 / libm::sqrtf(var + LAYER_NORM_EPS);
            for ((v, g), b) in row.iter_mut().zip(self.gamma).zip(self.beta) {
                *v = (*v - mean) * inv_std * g + b;
            }
        }
    }
}

/// `Σ (x - mean)²`, two-pass so a large mean does not cancel the variance away.
fn centred_square_sum(x: &[f32], mean: f32) -> f32 {
    let mut acc = [0.0f32; LANES];
    let chunks = x.chunks_exact(LANES);
    let mut tail = 0.0;
    for v in chunks.remainder() {
        let d = v - mean;
        tail += d * d;
    }
    for c in chunks {
        for j in 0..LANES {
            let d = c[j] - mean;
            acc[j] += d * d;
        }
    }
    fold(acc) + tail
}

/// Scales every row of `width` elements to unit L2 norm, `x / max(‖x‖, ε)` as torch's
/// `F.normalize`, so an all-zero row stays zero instead of becoming NaN.
pub fn l2_normalize_rows(x: &mut [f32], width: usize) {
    if width == 0 {
        return;
    }
    for row in x.chunks_exact_mut(width) {
        let norm = libm::sqrtf(dot(row, row)).max(L2_NORM_EPS);
        let inv = 1.0 / norm;
        for v in row.iter_mut() {
            *v *= inv;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tensor::Shape;

    #[test]
    fn l2_rows_have_unit_norm_and_zero_stays_zero() {
        let mut x = [3.0, 4.0, 0.0, 0.0];
        l2_normalize_rows(&mut x, 2);
        assert_eq!(x, [0.6, 0.8, 0.0, 0.0]);
    }

    #[test]
    fn layer_norm_centres_rows() {
        let gamma = [1.0; 4];
        let beta = [0.0; 4];
        let ln = LayerNorm::new(
            Tensor::new(&gamma, Shape::of([4])).unwrap(),
            Tensor::new(&beta, Shape::of([4])).unwrap(),
        )
        .unwrap();
        let mut data = [1.0, 2.0, 3.0, 4.0];
        let mut x = TensorMut::new(&mut data, Shape::of([1, 4])).unwrap();
        ln.forward(&mut x).unwrap();
        assert!(sum(x.data()).abs() < 1e-6);
        let mut wrong = [0.0; 3];
        let mut w = TensorMut::new(&mut wrong, Shape::of([1, 3])).unwrap();
        assert!(ln.forward(&mut w).is_err());
    }
}
