//! 3×3 convolutions (full and depthwise), pointwise 1×1 convolution and pooling.
//!
//! Feature maps are **HWC** everywhere in this crate: `[height, width, channels]`, channels
//! contiguous, so the inner loops run over channels (vectorisable) and a 1×1 convolution is a
//! [`Linear`] over pixels. Kernels are stored `[3, 3, in, out]` (HWIO) for the same reason; the
//! exporter permutes torch/candle's `[out, in, 3, 3]` (OIHW) once.

use crate::error::{expect_dim, NnError};
use crate::linear::{axpy, Linear};
use crate::tensor::{dims_of, Tensor, TensorMut};

/// Output length of a 3×3 window with padding 1 along an axis of `len` (`ceil(len / stride)`).
pub const fn conv3x3_output_len(len: usize, stride: usize) -> usize {
    if len == 0 || stride == 0 {
        0
    } else {
        (len - 1) / stride + 1
    }
}

fn check_stride(stride: usize) -> Result<(), NnError> {
    if stride == 1 || stride == 2 {
        Ok(())
    } else {
        Err(NnError::InvalidParameter {
            what: "convolution stride must be 1 or 2",
        })
    }
}

/// Checks `input` `[h, w, cin]` against `out` `[ho, wo, cout]` for a padded 3×3 window.
fn check_maps(
    input: &Tensor<'_>,
    out: &TensorMut<'_>,
    in_channels: usize,
    out_channels: usize,
    stride: usize,
) -> Result<[usize; 5], NnError> {
    let [h, w, cin] = dims_of::<3>("convolution input", input.shape())?;
    let [ho, wo, cout] = dims_of::<3>("convolution output", out.shape())?;
    expect_dim("convolution input channels", in_channels, cin)?;
    expect_dim("convolution output channels", out_channels, cout)?;
    expect_dim(
        "convolution output height",
        conv3x3_output_len(h, stride),
        ho,
    )?;
    expect_dim(
        "convolution output width",
        conv3x3_output_len(w, stride),
        wo,
    )?;
    Ok([h, w, ho, wo, cin])
}

/// The input row/column under tap `k` (0..3) of output `o`, if inside the map (padding is zero).
#[inline(always)]
fn tap(o: usize, k: usize, stride: usize, len: usize) -> Option<usize> {
    (o * stride + k).checked_sub(1).filter(|&i| i < len)
}

/// A full 3×3 convolution with zero padding 1 and stride 1 or 2.
#[derive(Debug, Clone, Copy)]
pub struct Conv3x3<'w> {
    weight: &'w [f32],
    bias: &'w [f32],
    in_channels: usize,
    out_channels: usize,
    stride: usize,
}

impl<'w> Conv3x3<'w> {
    /// `weight` is `[3, 3, in, out]`, `bias` is `[out]`.
    pub fn new(weight: Tensor<'w>, bias: Tensor<'w>, stride: usize) -> Result<Self, NnError> {
        check_stride(stride)?;
        let [kh, kw, in_channels, out_channels] = dims_of::<4>("conv weight", weight.shape())?;
        expect_dim("conv kernel height", 3, kh)?;
        expect_dim("conv kernel width", 3, kw)?;
        let [nb] = dims_of::<1>("conv bias", bias.shape())?;
        expect_dim("conv bias length", out_channels, nb)?;
        Ok(Self {
            weight: weight.data(),
            bias: bias.data(),
            in_channels,
            out_channels,
            stride,
        })
    }

    /// `out[ho, wo, out] = conv(input[h, w, in])`, `ho = ceil(h / stride)`.
    pub fn forward(&self, input: Tensor<'_>, out: &mut TensorMut<'_>) -> Result<(), NnError> {
        let (cin, cout, s) = (self.in_channels, self.out_channels, self.stride);
        let [h, w, _, wo, _] = check_maps(&input, out, cin, cout, s)?;
        if cout == 0 {
            return Ok(());
        }
        let maps = Maps { h, w, wo };
        let (x, out) = (input.data(), out.data_mut());
        // With AVX where the CPU has it (the stem's 16 outputs are two registers, not four).
        conv_avx(self, x, maps, out);
        Ok(())
    }

    /// The convolution over maps checked by `forward`: for each output pixel, blocks of
    /// [`CONV_BLOCK`] outputs summed in a local array that stays in registers over all the
    /// taps (summed into the output row in memory, the stem ran at 4.5 GMAC/s); the last
    /// `cout % CONV_BLOCK` outputs as before. Each output is its bias plus the taps in
    /// (ky, kx, channel) order either way, so the same bits.
    #[inline(always)]
    fn run(&self, x: &[f32], maps: Maps, out: &mut [f32]) {
        let (cin, cout, s) = (self.in_channels, self.out_channels, self.stride);
        let Maps { h, w, wo } = maps;
        let blocked = cout - cout % CONV_BLOCK;
        for (p, out_px) in out.chunks_exact_mut(cout).enumerate() {
            let (oy, ox) = (p / wo.max(1), p % wo.max(1));
            // The in-bounds taps of this pixel: input offset and weight offset.
            let mut taps = [(0usize, 0usize); 9];
            let mut n = 0;
            for ky in 0..3 {
                let Some(iy) = tap(oy, ky, s, h) else {
                    continue;
                };
                for kx in 0..3 {
                    let Some(ix) = tap(ox, kx, s, w) else {
                        continue;
                    };
                    taps[n] = ((iy * w + ix) * cin, (ky * 3 + kx) * cin * cout);
                    n += 1;
                }
            }
            let taps = &taps[..n];
            for o0 in (0..blocked).step_by(CONV_BLOCK) {
                let mut acc: [f32; CONV_BLOCK] = core::array::from_fn(|j| self.bias[o0 + j]);
                for &(xi, wi) in taps {
                    let in_px = &x[xi..][..cin];
                    let weights = &self.weight[wi + o0..];
                    for (c, &a) in in_px.iter().enumerate() {
                        let row = &weights[c * cout..][..CONV_BLOCK];
                        for j in 0..CONV_BLOCK {
                            acc[j] += a * row[j];
                        }
                    }
                }
                out_px[o0..o0 + CONV_BLOCK].copy_from_slice(&acc);
            }
            if blocked < cout {
                let rest = &mut out_px[blocked..];
                rest.copy_from_slice(&self.bias[blocked..]);
                for &(xi, wi) in taps {
                    let in_px = &x[xi..][..cin];
                    let weights = &self.weight[wi..][..cin * cout];
                    for (&a, w_row) in in_px.iter().zip(weights.chunks_exact(cout)) {
                        axpy(a, &w_row[blocked..], rest);
                    }
                }
            }
        }
    }
}

/// Outputs of a [`Conv3x3`] pixel summed together in registers (two AVX registers).
const CONV_BLOCK: usize = 16;

crate::cpu::with_avx!(fn conv_avx(conv: &Conv3x3<'_>, x: &[f32], maps: Maps, out: &mut [f32]) = Conv3x3::run);

/// Input height and width and output width of a checked convolution.
#[derive(Clone, Copy)]
struct Maps {
    h: usize,
    w: usize,
    wo: usize,
}

/// A depthwise 3×3 convolution (one filter per channel), zero padding 1, stride 1 or 2.
#[derive(Debug, Clone, Copy)]
pub struct Depthwise3x3<'w> {
    weight: &'w [f32],
    bias: &'w [f32],
    channels: usize,
    stride: usize,
}

impl<'w> Depthwise3x3<'w> {
    /// `weight` is `[3, 3, c]`, `bias` is `[c]`.
    pub fn new(weight: Tensor<'w>, bias: Tensor<'w>, stride: usize) -> Result<Self, NnError> {
        check_stride(stride)?;
        let [kh, kw, channels] = dims_of::<3>("depthwise weight", weight.shape())?;
        expect_dim("depthwise kernel height", 3, kh)?;
        expect_dim("depthwise kernel width", 3, kw)?;
        let [nb] = dims_of::<1>("depthwise bias", bias.shape())?;
        expect_dim("depthwise bias length", channels, nb)?;
        Ok(Self {
            weight: weight.data(),
            bias: bias.data(),
            channels,
            stride,
        })
    }

    /// `out[ho, wo, c] = depthwise(input[h, w, c])`.
    pub fn forward(&self, input: Tensor<'_>, out: &mut TensorMut<'_>) -> Result<(), NnError> {
        let (c, s) = (self.channels, self.stride);
        let [h, w, _, wo, _] = check_maps(&input, out, c, c, s)?;
        if c == 0 {
            return Ok(());
        }
        let x = input.data();
        for (p, out_px) in out.data_mut().chunks_exact_mut(c).enumerate() {
            let (oy, ox) = (p / wo.max(1), p % wo.max(1));
            out_px.copy_from_slice(self.bias);
            for ky in 0..3 {
                let Some(iy) = tap(oy, ky, s, h) else {
                    continue;
                };
                for kx in 0..3 {
                    let Some(ix) = tap(ox, kx, s, w) else {
                        continue;
                    };
                    let in_px = &x[(iy * w + ix) * c..][..c];
                    let taps = &self.weight[(ky * 3 + kx) * c..][..c];
                    for ((o, a), k) in out_px.iter_mut().zip(in_px).zip(taps) {
                        *o += a * k;
                    }
                }
            }
        }
        Ok(())
    }
}

/// A 1×1 convolution: `layer` (`[out, in]`, as torch's `[out, in, 1, 1]` squeezed) applied to
/// every pixel of `input[h, w, in]`, giving `out[h, w, out]`.
pub fn pointwise(
    layer: &Linear<'_>,
    input: Tensor<'_>,
    out: &mut TensorMut<'_>,
) -> Result<(), NnError> {
    let [h, w, _] = dims_of::<3>("pointwise input", input.shape())?;
    let [ho, wo, _] = dims_of::<3>("pointwise output", out.shape())?;
    expect_dim("pointwise output height", h, ho)?;
    expect_dim("pointwise output width", w, wo)?;
    layer.forward(input, out)
}

/// How a pooling window is reduced.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum PoolKind {
    /// The largest value.
    Max,
    /// The mean of the window.
    Average,
}

/// Pools `input[h, w, c]` with a `size`×`size` window every `stride` pixels, no padding:
/// `out[(h - size) / stride + 1, (w - size) / stride + 1, c]`.
pub fn pool2d(
    kind: PoolKind,
    size: usize,
    stride: usize,
    input: Tensor<'_>,
    out: &mut TensorMut<'_>,
) -> Result<(), NnError> {
    if size == 0 || stride == 0 {
        return Err(NnError::InvalidParameter {
            what: "pool size and stride must be positive",
        });
    }
    let [h, w, c] = dims_of::<3>("pool input", input.shape())?;
    let [ho, wo, oc] = dims_of::<3>("pool output", out.shape())?;
    if h < size || w < size {
        return Err(NnError::InvalidParameter {
            what: "pool window larger than the map",
        });
    }
    expect_dim("pool output height", (h - size) / stride + 1, ho)?;
    expect_dim("pool output width", (w - size) / stride + 1, wo)?;
    expect_dim("pool channels", c, oc)?;
    if c == 0 {
        return Ok(());
    }
    let x = input.data();
    let scale = 1.0 / (size * size) as f32;
    for (p, out_px) in out.data_mut().chunks_exact_mut(c).enumerate() {
        let (y0, x0) = ((p / wo) * stride, (p % wo) * stride);
        let init = match kind {
            PoolKind::Max => f32::NEG_INFINITY,
            PoolKind::Average => 0.0,
        };
        out_px.fill(init);
        for iy in y0..y0 + size {
            let row = &x[(iy * w + x0) * c..][..size * c];
            for in_px in row.chunks_exact(c) {
                match kind {
                    PoolKind::Max => {
                        for (o, v) in out_px.iter_mut().zip(in_px) {
                            *o = o.max(*v);
                        }
                    }
                    PoolKind::Average => {
                        for (o, v) in out_px.iter_mut().zip(in_px) {
                            *o += v;
                        }
                    }
                }
            }
        }
        if kind == PoolKind::Average {
            for o in out_px.iter_mut() {
                *o *= scale;
            }
        }
    }
    Ok(())
}
