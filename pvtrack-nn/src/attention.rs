//! The paper's L2-normalised offset attention (eq. 3–4), as self- or cross-attention (eq. 5–6),
//! and the transformer block around it (Fig. 3).
//!
//! ```text
//! Z   = (W_q Q / ‖W_q Q‖)(W_k K / ‖W_k K‖)ᵀ / temperature      (per head, rows normalised)
//! SA  = φ(Q − softmax(Z)·W_v V),  φ = Linear + ReLU
//! out = LN₂(x + FFN(x)),  x = LN₁(Q + SA),  FFN = Linear → GELU → Linear
//! ```
//! All tensors are `[tokens, channels]`. Self-attention passes the same tokens as query, key
//! and value; cross-attention passes search tokens as query and template tokens as key/value.

use crate::activation::{gelu, relu, softmax_rows};
use crate::error::{expect_dim, NnError};
use crate::linear::{axpy, linear_rows, Linear};
use crate::norm::{l2_normalize_rows, LayerNorm};
use crate::quant::WeightRows;
use crate::tensor::{dims_of, Tensor, TensorMut};

/// The projections of one offset-attention layer.
#[derive(Debug, Clone, Copy)]
pub struct OffsetAttention<'w> {
    query: Linear<'w>,
    key: Linear<'w>,
    value: Linear<'w>,
    output: Linear<'w>,
    heads: usize,
    inv_temperature: f32,
}

impl<'w> OffsetAttention<'w> {
    /// `query`, `key`, `value` are W_q, W_k, W_v and `output` is φ's linear layer, all `[c, c]`;
    /// `heads` must divide `c`; `temperature` (fixed or learned) must be finite and positive.
    pub fn new(
        query: Linear<'w>,
        key: Linear<'w>,
        value: Linear<'w>,
        output: Linear<'w>,
        heads: usize,
        temperature: f32,
    ) -> Result<Self, NnError> {
        let c = query.in_features();
        for (what, layer) in [
            ("attention query projection", &query),
            ("attention key projection", &key),
            ("attention value projection", &value),
            ("attention output projection", &output),
        ] {
            expect_dim(what, c, layer.in_features())?;
            expect_dim(what, c, layer.out_features())?;
        }
        if heads == 0 || !c.is_multiple_of(heads) {
            return Err(NnError::InvalidParameter {
                what: "attention heads must divide the channels",
            });
        }
        if !(temperature.is_finite() && temperature > 0.0) {
            return Err(NnError::InvalidParameter {
                what: "attention temperature must be finite and positive",
            });
        }
        Ok(Self {
            query,
            key,
            value,
            output,
            heads,
            inv_temperature: 1.0 / temperature,
        })
    }

    /// Channels `c`.
    pub fn channels(&self) -> usize {
        self.query.in_features()
    }

    /// Scratch floats for `n` query and `m` key/value tokens.
    pub fn scratch_len(&self, n: usize, m: usize) -> usize {
        let c = self.channels();
        let head_dim = c / self.heads;
        // Projections, scores, and one head's query, key, value (transposed) and output.
        n * c + 2 * m * c + n * m + 2 * (n + m) * head_dim
    }

    /// `out[n, c] = SA(query[n, c], key[m, c], value[m, c])`.
    pub fn forward(
        &self,
        query: Tensor<'_>,
        key: Tensor<'_>,
        value: Tensor<'_>,
        out: &mut TensorMut<'_>,
        scratch: &mut [f32],
    ) -> Result<(), NnError> {
        self.run(query, key, value, out, scratch, None)
    }

    /// As [`forward`](Self::forward), and also writes `softmax(Z)` averaged over the heads to
    /// `map[n, m]`: row `i` scores every key token for query token `i`.
    pub fn forward_with_map(
        &self,
        query: Tensor<'_>,
        key: Tensor<'_>,
        value: Tensor<'_>,
        out: &mut TensorMut<'_>,
        map: &mut TensorMut<'_>,
        scratch: &mut [f32],
    ) -> Result<(), NnError> {
        let [n, _] = dims_of::<2>("attention query", query.shape())?;
        let [m, _] = dims_of::<2>("attention key", key.shape())?;
        let [map_n, map_m] = dims_of::<2>("attention map", map.shape())?;
        expect_dim("attention map rows", n, map_n)?;
        expect_dim("attention map columns", m, map_m)?;
        self.run(query, key, value, out, scratch, Some(map.data_mut()))
    }

    fn run(
        &self,
        query: Tensor<'_>,
        key: Tensor<'_>,
        value: Tensor<'_>,
        out: &mut TensorMut<'_>,
        scratch: &mut [f32],
        mut map: Option<&mut [f32]>,
    ) -> Result<(), NnError> {
        let c = self.channels();
        let [n, qc] = dims_of::<2>("attention query", query.shape())?;
        let [m, kc] = dims_of::<2>("attention key", key.shape())?;
        let [mv, vc] = dims_of::<2>("attention value", value.shape())?;
        let [on, oc] = dims_of::<2>("attention output", out.shape())?;
        expect_dim("attention query channels", c, qc)?;
        expect_dim("attention key channels", c, kc)?;
        expect_dim("attention value channels", c, vc)?;
        expect_dim("attention value tokens", m, mv)?;
        expect_dim("attention output tokens", n, on)?;
        expect_dim("attention output channels", c, oc)?;
        let needed = self.scratch_len(n, m);
        if scratch.len() < needed {
            return Err(NnError::ScratchTooSmall {
                needed,
                found: scratch.len(),
            });
        }
        let (projected_q, rest) = scratch.split_at_mut(n * c);
        let (projected_k, rest) = rest.split_at_mut(m * c);
        let (projected_v, rest) = rest.split_at_mut(m * c);
        let (scores, rest) = rest.split_at_mut(n * m);
        let head_dim = c / self.heads;
        let (head_q, rest) = rest.split_at_mut(n * head_dim);
        let (head_k, rest) = rest.split_at_mut(m * head_dim);
        let (head_v_t, rest) = rest.split_at_mut(m * head_dim);
        let head_out = &mut rest[..n * head_dim];
        let out = out.data_mut();
        if c == 0 {
            return Ok(());
        }

        self.query.forward_rows(query.data(), projected_q);
        self.key.forward_rows(key.data(), projected_k);
        self.value.forward_rows(value.data(), projected_v);
        l2_normalize_rows(projected_q, head_dim);
        l2_normalize_rows(projected_k, head_dim);

        // `out` first holds softmax(Z)·W_v V, head by head.
        if let Some(map) = map.as_deref_mut() {
            map.fill(0.0);
        }
        let head_weight = 1.0 / self.heads as f32;
        for h in 0..self.heads {
            // Each head is copied out contiguous so both products run on the tiled kernel.
            let cols = h * head_dim..(h + 1) * head_dim;
            gather_columns(projected_q, c, cols.clone(), head_q);
            gather_columns(projected_k, c, cols.clone(), head_k);
            linear_rows(WeightRows::F32(head_k), None, head_q, head_dim, scores, m);
            for s in scores.iter_mut() {
                *s *= self.inv_temperature;
            }
            softmax_rows(scores, m);
            if let Some(map) = map.as_deref_mut() {
                axpy(head_weight, scores, map);
            }
            // head_v_t[d][j] = V[j][cols.start + d], so softmax(Z)·V is rows · [d, m]ᵀ.
            for (j, v_row) in projected_v.chunks_exact(c).enumerate() {
                for (d, &v) in v_row[cols.clone()].iter().enumerate() {
                    head_v_t[d * m + j] = v;
                }
            }
            linear_rows(
                WeightRows::F32(head_v_t),
                None,
                scores,
                m,
                head_out,
                head_dim,
            );
            if head_dim > 0 {
                for (out_row, head_row) in
                    out.chunks_exact_mut(c).zip(head_out.chunks_exact(head_dim))
                {
                    out_row[cols.clone()].copy_from_slice(head_row);
                }
            }
        }

        // The offset Q − softmax(Z)·W_v V, then φ.
        for ((d, q), a) in projected_q.iter_mut().zip(query.data()).zip(out.iter()) {
            *d = q - a;
        }
        self.output.forward_rows(projected_q, out);
        relu(out);
        Ok(())
    }
}

/// Copies columns `cols` of every `c`-wide row of `x` into consecutive rows of `out`.
fn gather_columns(x: &[f32], c: usize, cols: core::ops::Range<usize>, out: &mut [f32]) {
    let width = cols.len();
    if width == 0 {
        return;
    }
    for (row, out_row) in x.chunks_exact(c).zip(out.chunks_exact_mut(width)) {
        out_row.copy_from_slice(&row[cols.clone()]);
    }
}

/// One SA-Trans / CA-Trans layer of Fig. 3: attention, residual, LayerNorm, FFN, residual,
/// LayerNorm.
#[derive(Debug, Clone, Copy)]
pub struct AttentionBlock<'w> {
    attention: OffsetAttention<'w>,
    norm_attention: LayerNorm<'w>,
    ffn_in: Linear<'w>,
    ffn_out: Linear<'w>,
    norm_ffn: LayerNorm<'w>,
}

impl<'w> AttentionBlock<'w> {
    /// `ffn_in` is `[hidden, c]`, `ffn_out` is `[c, hidden]`, both norms are over `c`.
    pub fn new(
        attention: OffsetAttention<'w>,
        norm_attention: LayerNorm<'w>,
        ffn_in: Linear<'w>,
        ffn_out: Linear<'w>,
        norm_ffn: LayerNorm<'w>,
    ) -> Result<Self, NnError> {
        let c = attention.channels();
        expect_dim("block attention norm", c, norm_attention.channels())?;
        expect_dim("block ffn norm", c, norm_ffn.channels())?;
        expect_dim("block ffn input", c, ffn_in.in_features())?;
        expect_dim(
            "block ffn hidden",
            ffn_in.out_features(),
            ffn_out.in_features(),
        )?;
        expect_dim("block ffn output", c, ffn_out.out_features())?;
        Ok(Self {
            attention,
            norm_attention,
            ffn_in,
            ffn_out,
            norm_ffn,
        })
    }

    /// The attention layer inside.
    pub fn attention(&self) -> &OffsetAttention<'w> {
        &self.attention
    }

    /// Scratch floats for `n` query and `m` key/value tokens.
    pub fn scratch_len(&self, n: usize, m: usize) -> usize {
        let c = self.attention.channels();
        self.attention.scratch_len(n, m) + n * c + n * self.ffn_in.out_features()
    }

    /// `out[n, c] = block(query[n, c], key_value[m, c])`; pass the same tokens twice for
    /// self-attention. With `map`, also writes the attention map as
    /// [`OffsetAttention::forward_with_map`] does.
    pub fn forward(
        &self,
        query: Tensor<'_>,
        key_value: Tensor<'_>,
        out: &mut TensorMut<'_>,
        map: Option<&mut TensorMut<'_>>,
        scratch: &mut [f32],
    ) -> Result<(), NnError> {
        let needed = self.scratch_len(
            query.shape().dims().first().copied().unwrap_or(0),
            key_value.shape().dims().first().copied().unwrap_or(0),
        );
        if scratch.len() < needed {
            return Err(NnError::ScratchTooSmall {
                needed,
                found: scratch.len(),
            });
        }
        let [n, c] = dims_of::<2>("block query", query.shape())?;
        let (attended, rest) = scratch.split_at_mut(n * c);
        let (hidden, rest) = rest.split_at_mut(n * self.ffn_in.out_features());
        {
            let mut attended = TensorMut::new(attended, *query.shape())?;
            match map {
                Some(map) => self.attention.forward_with_map(
                    query,
                    key_value,
                    key_value,
                    &mut attended,
                    map,
                    rest,
                )?,
                None => self
                    .attention
                    .forward(query, key_value, key_value, &mut attended, rest)?,
            }
        }
        let [on, oc] = dims_of::<2>("block output", out.shape())?;
        expect_dim("block output tokens", n, on)?;
        expect_dim("block output channels", c, oc)?;
        let out = out.data_mut();
        for ((o, q), a) in out.iter_mut().zip(query.data()).zip(attended.iter()) {
            *o = q + a;
        }
        self.norm_attention.forward_rows(out);
        self.ffn_in.forward_rows(out, hidden);
        gelu(hidden);
        self.ffn_out.forward_rows(hidden, attended);
        for (o, f) in out.iter_mut().zip(attended.iter()) {
            *o += f;
        }
        self.norm_ffn.forward_rows(out);
        Ok(())
    }
}
