//! The candle mirror: the same computations as `pvtrack-nn`, written with candle ops, as the
//! reference for parity tests and benches (and, later, the trainable network).
//!
//! Candle keeps torch's layouts: `Linear` weights `[out, in]`, images NCHW, conv kernels OIHW.
//! [`hwc_to_nchw`], [`nchw_to_hwc`] and [`oihw_to_hwio`] convert to `pvtrack-nn`'s HWC layout.

use candle_core::{DType, Device, Module, Result, Tensor, D};

use crate::rng::{SplitMix64, UniformVec};

/// A linear layer's parameters, in torch layout.
#[derive(Debug, Clone)]
pub struct LinearParams {
    /// `[out, in]`.
    pub weight: Tensor,
    /// `[out]`.
    pub bias: Tensor,
}

impl LinearParams {
    /// Uniform in `±1/√in` as torch initialises it, from `rng`.
    pub fn random(rng: &mut SplitMix64, out: usize, inp: usize) -> Result<Self> {
        let scale = 1.0 / (inp.max(1) as f32).sqrt();
        Ok(Self {
            weight: tensor(&rng.vec(out * inp, scale), &[out, inp])?,
            bias: tensor(&rng.vec(out, scale), &[out])?,
        })
    }

    /// `x·Wᵀ + b` through candle's `Linear`.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        candle_nn::Linear::new(self.weight.clone(), Some(self.bias.clone())).forward(x)
    }
}

/// A LayerNorm's parameters.
#[derive(Debug, Clone)]
pub struct LayerNormParams {
    /// Scale `[c]`.
    pub gamma: Tensor,
    /// Shift `[c]`.
    pub beta: Tensor,
}

impl LayerNormParams {
    /// Scale near 1, shift near 0, from `rng`.
    pub fn random(rng: &mut SplitMix64, c: usize) -> Result<Self> {
        let gamma: Vec<f32> = rng.vec(c, 0.2).iter().map(|v| 1.0 + v).collect();
        Ok(Self {
            gamma: tensor(&gamma, &[c])?,
            beta: tensor(&rng.vec(c, 0.2), &[c])?,
        })
    }

    /// `candle_nn::ops::layer_norm` with torch's epsilon.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        candle_nn::ops::layer_norm(
            x,
            &self.gamma,
            &self.beta,
            pvtrack_nn::config::LAYER_NORM_EPS,
        )
    }
}

/// `x / max(‖x‖₂, ε)` over the last axis.
pub fn l2_normalize(x: &Tensor) -> Result<Tensor> {
    let norm = x
        .sqr()?
        .sum_keepdim(D::Minus1)?
        .sqrt()?
        .maximum(pvtrack_nn::config::L2_NORM_EPS as f64)?;
    x.broadcast_div(&norm)
}

/// The offset attention's parameters (eq. 3–4).
#[derive(Debug, Clone)]
pub struct AttentionParams {
    /// W_q.
    pub query: LinearParams,
    /// W_k.
    pub key: LinearParams,
    /// W_v.
    pub value: LinearParams,
    /// φ's linear layer.
    pub output: LinearParams,
    /// Heads (divides the channels).
    pub heads: usize,
    /// Softmax temperature.
    pub temperature: f32,
}

impl AttentionParams {
    /// Random projections of width `c`.
    pub fn random(rng: &mut SplitMix64, c: usize, heads: usize, temperature: f32) -> Result<Self> {
        Ok(Self {
            query: LinearParams::random(rng, c, c)?,
            key: LinearParams::random(rng, c, c)?,
            value: LinearParams::random(rng, c, c)?,
            output: LinearParams::random(rng, c, c)?,
            heads,
            temperature,
        })
    }

    /// `(φ(Q − softmax(Z)·W_v V), softmax(Z) averaged over heads)` for `q[n, c]`, `k, v[m, c]`.
    pub fn forward(&self, q: &Tensor, k: &Tensor, v: &Tensor) -> Result<(Tensor, Tensor)> {
        let (n, c) = q.dims2()?;
        let m = k.dims2()?.0;
        let head_dim = c / self.heads;
        let split = |x: Tensor, tokens: usize| {
            x.reshape((tokens, self.heads, head_dim))?
                .transpose(0, 1)?
                .contiguous()
        };
        let qh = l2_normalize(&split(self.query.forward(q)?, n)?)?;
        let kh = l2_normalize(&split(self.key.forward(k)?, m)?)?;
        let vh = split(self.value.forward(v)?, m)?;
        let scores = (qh.matmul(&kh.t()?)? / self.temperature as f64)?;
        let attention = candle_nn::ops::softmax_last_dim(&scores)?;
        let attended = attention
            .matmul(&vh)?
            .transpose(0, 1)?
            .contiguous()?
            .reshape((n, c))?;
        let out = self.output.forward(&(q - attended)?)?.relu()?;
        Ok((out, attention.mean(0)?))
    }
}

/// Fig. 3's block: attention, residual + LayerNorm, FFN (GELU, erf form), residual + LayerNorm.
#[derive(Debug, Clone)]
pub struct BlockParams {
    /// The attention layer.
    pub attention: AttentionParams,
    /// LayerNorm after the attention residual.
    pub norm_attention: LayerNormParams,
    /// FFN `[hidden, c]`.
    pub ffn_in: LinearParams,
    /// FFN `[c, hidden]`.
    pub ffn_out: LinearParams,
    /// LayerNorm after the FFN residual.
    pub norm_ffn: LayerNormParams,
}

impl BlockParams {
    /// Random parameters of width `c` and FFN width `hidden`.
    pub fn random(
        rng: &mut SplitMix64,
        c: usize,
        hidden: usize,
        heads: usize,
        temperature: f32,
    ) -> Result<Self> {
        Ok(Self {
            attention: AttentionParams::random(rng, c, heads, temperature)?,
            norm_attention: LayerNormParams::random(rng, c)?,
            ffn_in: LinearParams::random(rng, hidden, c)?,
            ffn_out: LinearParams::random(rng, c, hidden)?,
            norm_ffn: LayerNormParams::random(rng, c)?,
        })
    }

    /// The block on `query[n, c]` with `key_value[m, c]`; returns output and attention map.
    pub fn forward(&self, query: &Tensor, key_value: &Tensor) -> Result<(Tensor, Tensor)> {
        let (attended, map) = self.attention.forward(query, key_value, key_value)?;
        let x = self.norm_attention.forward(&(query + attended)?)?;
        let hidden = self.ffn_in.forward(&x)?.gelu_erf()?;
        let out = self
            .norm_ffn
            .forward(&(&x + self.ffn_out.forward(&hidden)?)?)?;
        Ok((out, map))
    }
}

/// The mini-PointNet: linear layers with ReLU between, max over each group's points.
/// `groups` is `[g, s, in]`.
pub fn mini_pointnet(layers: &[LinearParams], groups: &Tensor) -> Result<Tensor> {
    let mut x = groups.clone();
    for (i, layer) in layers.iter().enumerate() {
        x = layer.forward(&x)?;
        if i + 1 < layers.len() {
            x = x.relu()?;
        }
    }
    x.max(1)
}

/// An f32 CPU tensor of `shape` from `data`.
pub fn tensor(data: &[f32], shape: &[usize]) -> Result<Tensor> {
    Tensor::from_slice(data, shape, &Device::Cpu)
}

/// All elements, row-major.
pub fn values(t: &Tensor) -> Result<Vec<f32>> {
    t.to_dtype(DType::F32)?.flatten_all()?.to_vec1::<f32>()
}

/// `[h, w, c]` → `[1, c, h, w]`.
pub fn hwc_to_nchw(t: &Tensor) -> Result<Tensor> {
    t.permute((2, 0, 1))?.unsqueeze(0)?.contiguous()
}

/// `[1, c, h, w]` → `[h, w, c]`.
pub fn nchw_to_hwc(t: &Tensor) -> Result<Tensor> {
    t.squeeze(0)?.permute((1, 2, 0))?.contiguous()
}

/// A conv kernel `[out, in, kh, kw]` → `[kh, kw, in, out]`.
pub fn oihw_to_hwio(t: &Tensor) -> Result<Tensor> {
    t.permute((2, 3, 1, 0))?.contiguous()
}
