//! Dense products: dot products, matmul and the torch-style `Linear` layer.
//!
//! Every sum runs over `LANES` independent accumulators (element `i` goes to lane `i % LANES`,
//! the tail after the last full chunk is summed separately), then the lanes are folded in a
//! fixed tree. The order never depends on the data, and the x86-64 SSE2 path performs the same
//! per-lane multiply and add as the portable loop, so Cortex-M7 and x86-64 give the same bits.

use crate::config::LANES;
use crate::error::{expect_dim, NnError};
use crate::quant::{QuantizedMatrix, WeightRows};
use crate::tensor::{dims_of, Shape, Tensor, TensorMut};

/// Folds the lanes in a fixed tree.
#[inline(always)]
pub(crate) fn fold(acc: [f32; LANES]) -> f32 {
    const { assert!(LANES == 16, "fold is written for 16 lanes") };
    // Four vectors of four lanes are added vertically, then the four sums horizontally.
    let mut quad = [0.0f32; 4];
    for (j, q) in quad.iter_mut().enumerate() {
        *q = (acc[j] + acc[j + 4]) + (acc[j + 8] + acc[j + 12]);
    }
    (quad[0] + quad[2]) + (quad[1] + quad[3])
}

/// `Σ a[i]·b[i]` over the shorter of the two.
#[inline]
pub fn dot(a: &[f32], b: &[f32]) -> f32 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f32; LANES];
    let chunks_a = a.chunks_exact(LANES);
    let chunks_b = b.chunks_exact(LANES);
    let tail = dot_tail(chunks_a.remainder(), chunks_b.remainder());
    for (x, y) in chunks_a.zip(chunks_b) {
        mul_add_lanes(&mut acc, lanes(x), lanes(y));
    }
    fold(acc) + tail
}

#[inline(always)]
fn dot_tail(a: &[f32], b: &[f32]) -> f32 {
    let mut sum = 0.0;
    for (x, y) in a.iter().zip(b) {
        sum += x * y;
    }
    sum
}

/// A chunk as a fixed-size array, so the lane loops below have a known trip count.
#[inline(always)]
fn lanes(chunk: &[f32]) -> &[f32; LANES] {
    const ZERO: [f32; LANES] = [0.0; LANES];
    chunk.try_into().unwrap_or(&ZERO)
}

/// `acc[j] += a[j]·b[j]` for one chunk: a multiply, then an add, per lane.
///
/// On x86-64 this is written with SSE2 (part of the x86-64 baseline, so no detection is
/// needed) because LLVM's SLP vectoriser splits these lanes into 2-wide pieces. Per lane it is
/// the same IEEE multiply and add as the portable loop, so both give the same bits.
#[inline(always)]
fn mul_add_lanes(acc: &mut [f32; LANES], a: &[f32; LANES], b: &[f32; LANES]) {
    #[cfg(target_arch = "x86_64")]
    {
        use core::arch::x86_64::{_mm_add_ps, _mm_loadu_ps, _mm_mul_ps, _mm_storeu_ps};
        for k in (0..LANES).step_by(4) {
            // SAFETY: SSE2 is always present on x86-64; `k + 4 <= LANES`, so every unaligned
            // load and store stays inside the three arrays.
            unsafe {
                let product = _mm_mul_ps(
                    _mm_loadu_ps(a.as_ptr().add(k)),
                    _mm_loadu_ps(b.as_ptr().add(k)),
                );
                let sum = _mm_add_ps(_mm_loadu_ps(acc.as_ptr().add(k)), product);
                _mm_storeu_ps(acc.as_mut_ptr().add(k), sum);
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    for j in 0..LANES {
        acc[j] += a[j] * b[j];
    }
}

/// `out[r][o] = bias[o] + Σ_i input[r][i]·weight[o][i]` over rows of `input` (summed in input
/// order, see [`crate::gemm`]); the caller has checked the lengths (`weight` is `[out_f, in_f]`,
/// row-major as in torch).
pub(crate) fn linear_rows(
    weight: WeightRows<'_>,
    bias: Option<&[f32]>,
    input: &[f32],
    in_f: usize,
    output: &mut [f32],
    out_f: usize,
) {
    if out_f == 0 {
        return;
    }
    if in_f == 0 {
        // An empty sum: every row is the bias alone.
        for row in output.chunks_exact_mut(out_f) {
            match bias {
                Some(bias) => row.copy_from_slice(bias),
                None => row.fill(0.0),
            }
        }
        return;
    }
    crate::gemm::linear_tiled(weight, bias, input, in_f, output, out_f);
}

/// `out[m, n] = a[m, k] · b[k, n]`.
pub fn matmul(a: Tensor<'_>, b: Tensor<'_>, out: &mut TensorMut<'_>) -> Result<(), NnError> {
    let [m, k] = dims_of::<2>("matmul lhs", a.shape())?;
    let [kb, n] = dims_of::<2>("matmul rhs", b.shape())?;
    expect_dim("matmul inner dimension", k, kb)?;
    let out_dims = dims_of::<2>("matmul output", out.shape())?;
    expect_dim("matmul output rows", m, out_dims[0])?;
    expect_dim("matmul output columns", n, out_dims[1])?;
    matmul_rows(a.data(), b.data(), k, n, out.data_mut());
    Ok(())
}

/// Row by row, `out_row = Σ_p a[p]·b_row[p]`: the inner loop is an axpy over `n`, which
/// vectorises without a horizontal sum.
pub(crate) fn matmul_rows(a: &[f32], b: &[f32], k: usize, n: usize, out: &mut [f32]) {
    if n == 0 {
        return;
    }
    if k == 0 {
        out.fill(0.0);
        return;
    }
    for (a_row, out_row) in a.chunks_exact(k).zip(out.chunks_exact_mut(n)) {
        out_row.fill(0.0);
        for (&s, b_row) in a_row.iter().zip(b.chunks_exact(n)) {
            axpy(s, b_row, out_row);
        }
    }
}

/// `y += s·x`.
#[inline(always)]
pub(crate) fn axpy(s: f32, x: &[f32], y: &mut [f32]) {
    for (yv, xv) in y.iter_mut().zip(x) {
        *yv += s * xv;
    }
}

/// `out[m, n] = a[m, k] · b[n, k]ᵀ` (dot products of rows, as in attention scores).
pub fn matmul_transposed(
    a: Tensor<'_>,
    b: Tensor<'_>,
    out: &mut TensorMut<'_>,
) -> Result<(), NnError> {
    let [m, k] = dims_of::<2>("matmul_transposed lhs", a.shape())?;
    let [n, kb] = dims_of::<2>("matmul_transposed rhs", b.shape())?;
    expect_dim("matmul_transposed inner dimension", k, kb)?;
    let out_dims = dims_of::<2>("matmul_transposed output", out.shape())?;
    expect_dim("matmul_transposed output rows", m, out_dims[0])?;
    expect_dim("matmul_transposed output columns", n, out_dims[1])?;
    linear_rows(
        WeightRows::F32(b.data()),
        None,
        a.data(),
        k,
        out.data_mut(),
        n,
    );
    Ok(())
}

/// A fully connected layer, `y = x·Wᵀ + b`, with `W` as `[out, in]` exactly as torch and candle
/// store it, so exported weights are used as they are; `W` may also be int8 with a scale per
/// output ([`Linear::quantized`]).
#[derive(Debug, Clone, Copy)]
pub struct Linear<'w> {
    weight: WeightRows<'w>,
    bias: &'w [f32],
    in_features: usize,
    out_features: usize,
}

impl<'w> Linear<'w> {
    /// Checks `weight` is `[out, in]` and `bias` is `[out]`.
    pub fn new(weight: Tensor<'w>, bias: Tensor<'w>) -> Result<Self, NnError> {
        Self::with_weights(WeightRows::F32(weight.data()), weight.shape(), bias)
    }

    /// A layer with int8 weights `[out, in]`, one scale per output, and an `f32` bias `[out]`.
    /// It gives exactly the bits of [`Linear::new`] over the dequantized weights.
    pub fn quantized(weight: QuantizedMatrix<'w>, bias: Tensor<'w>) -> Result<Self, NnError> {
        let rows = WeightRows::I8 {
            values: weight.values(),
            scales: weight.scales(),
        };
        Self::with_weights(rows, &weight.shape(), bias)
    }

    /// The shape checks both constructors share: `shape` is `[out, in]`, `bias` is `[out]`.
    fn with_weights(
        weight: WeightRows<'w>,
        shape: &Shape,
        bias: Tensor<'w>,
    ) -> Result<Self, NnError> {
        let [out_features, in_features] = dims_of::<2>("linear weight", shape)?;
        let bias_dims = dims_of::<1>("linear bias", bias.shape())?;
        expect_dim("linear bias length", out_features, bias_dims[0])?;
        Ok(Self {
            weight,
            bias: bias.data(),
            in_features,
            out_features,
        })
    }

    /// Input width.
    pub fn in_features(&self) -> usize {
        self.in_features
    }

    /// Output width.
    pub fn out_features(&self) -> usize {
        self.out_features
    }

    /// Applies the layer to every row: `input` is `[rows, in]` (or any shape whose last axis is
    /// `in`), `out` has the same leading axes and last axis `out`.
    pub fn forward(&self, input: Tensor<'_>, out: &mut TensorMut<'_>) -> Result<(), NnError> {
        let in_dims = input.shape().dims();
        let out_shape = *out.shape();
        let out_dims = out_shape.dims();
        let in_last = in_dims.last().copied().unwrap_or(1);
        let out_last = out_dims.last().copied().unwrap_or(1);
        expect_dim("linear input features", self.in_features, in_last)?;
        expect_dim("linear output features", self.out_features, out_last)?;
        let rows_in = row_count(in_dims);
        expect_dim("linear output rows", rows_in, row_count(out_dims))?;
        self.forward_rows(input.data(), out.data_mut());
        Ok(())
    }

    /// The unchecked core for callers inside the crate that already validated the lengths.
    pub(crate) fn forward_rows(&self, input: &[f32], out: &mut [f32]) {
        linear_rows(
            self.weight,
            Some(self.bias),
            input,
            self.in_features,
            out,
            self.out_features,
        );
    }
}

/// Product of all but the last dimension.
fn row_count(dims: &[usize]) -> usize {
    match dims.split_last() {
        Some((_, lead)) => lead.iter().product(),
        None => 1,
    }
}
