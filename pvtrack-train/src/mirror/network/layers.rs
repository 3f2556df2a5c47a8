//! Differentiable forms of the kernel mirror's attention, block and LayerNorm.
//!
//! `crate::mirror`'s `LayerNormParams::forward` and `AttentionParams::forward` call candle's
//! fused `ops::layer_norm` and `ops::softmax_last_dim`, which record no backward op (their
//! outputs are detached from the graph). The network needs gradients through every SPVT and
//! point-branch block, so these compose the same maths from basic candle ops.

use candle_core::{Result, Tensor, D};

use crate::mirror::{l2_normalize, AttentionParams, BlockParams, LayerNormParams};

/// Softmax over the last axis, max-shifted for range, with a backward pass.
pub(crate) fn softmax(x: &Tensor) -> Result<Tensor> {
    let shifted = x.broadcast_sub(&x.max_keepdim(D::Minus1)?.detach())?;
    let e = shifted.exp()?;
    e.broadcast_div(&e.sum_keepdim(D::Minus1)?)
}

/// LayerNorm over the last axis with the kernels' epsilon.
pub(crate) fn layer_norm(p: &LayerNormParams, x: &Tensor) -> Result<Tensor> {
    let mean = x.mean_keepdim(D::Minus1)?;
    let centred = x.broadcast_sub(&mean)?;
    let variance = centred.sqr()?.mean_keepdim(D::Minus1)?;
    let eps = pvtrack_nn::config::LAYER_NORM_EPS as f64;
    centred
        .broadcast_div(&(variance + eps)?.sqrt()?)?
        .broadcast_mul(&p.gamma)?
        .broadcast_add(&p.beta)
}

/// `(φ(Q − softmax(Z)·W_v V), softmax(Z) averaged over heads)`, as `AttentionParams::forward`.
pub(crate) fn attention(
    p: &AttentionParams,
    q: &Tensor,
    k: &Tensor,
    v: &Tensor,
) -> Result<(Tensor, Tensor)> {
    let (n, c) = q.dims2()?;
    let m = k.dims2()?.0;
    let head_dim = c / p.heads;
    let split = |x: Tensor, tokens: usize| {
        x.reshape((tokens, p.heads, head_dim))?
            .transpose(0, 1)?
            .contiguous()
    };
    let qh = l2_normalize(&split(p.query.forward(q)?, n)?)?;
    let kh = l2_normalize(&split(p.key.forward(k)?, m)?)?;
    let vh = split(p.value.forward(v)?, m)?;
    let scores = (qh.matmul(&kh.t()?.contiguous()?)? / p.temperature as f64)?;
    let map = softmax(&scores)?;
    let attended = map
        .matmul(&vh)?
        .transpose(0, 1)?
        .contiguous()?
        .reshape((n, c))?;
    let out = p.output.forward(&(q - attended)?)?.relu()?;
    Ok((out, map.mean(0)?))
}

/// Fig. 3's block, as `BlockParams::forward`.
pub(crate) fn block(
    p: &BlockParams,
    query: &Tensor,
    key_value: &Tensor,
) -> Result<(Tensor, Tensor)> {
    let (attended, map) = attention(&p.attention, query, key_value, key_value)?;
    let x = layer_norm(&p.norm_attention, &(query + attended)?)?;
    let hidden = p.ffn_in.forward(&x)?.gelu_erf()?;
    let out = layer_norm(&p.norm_ffn, &(&x + p.ffn_out.forward(&hidden)?)?)?;
    Ok((out, map))
}
