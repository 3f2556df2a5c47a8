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
use crate::linear::{axpy, dot, dot4, Linear};
use crate::norm::{l2_normalize_rows, LayerNorm};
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
        if heads == 0 || c % heads != 0 {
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
        n * c + 2 * m * c + n * m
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
        let scores = &mut rest[..n * m];
        let out = out.data_mut();

        self.query.forward_rows(query.data(), projected_q);
        self.key.forward_rows(key.data(), projected_k);
        self.value.forward_rows(value.data(), projected_v);
        let head_dim = c / self.heads;
        l2_normalize_rows(projected_q, head_dim);
        l2_normalize_rows(projected_k, head_dim);

        // `out` first holds softmax(Z)·W_v V, head by head.
        out.fill(0.0);
        if let Some(map) = map.as_deref_mut() {
            map.fill(0.0);
        }
        let head_weight = 1.0 / self.heads as f32;
        for h in 0..self.heads {
            let cols = h * head_dim..(h + 1) * head_dim;
            head_scores(
                projected_q,
                projected_k,
                c,
                cols.clone(),
                self.inv_temperature,
                scores,
            );
            softmax_rows(scores, m);
            if let Some(map) = map.as_deref_mut() {
                axpy(head_weight, scores, map);
            }
            if m == 0 {
                continue;
            }
            for (weights, out_row) in scores.chunks_exact(m).zip(out.chunks_exact_mut(c)) {
                let out_head = &mut out_row[cols.clone()];
                for (&w, v_row) in weights.iter().zip(projected_v.chunks_exact(c)) {
                    axpy(w, &v_row[cols.clone()], out_head);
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

/// `scores[i, j] = q[i, cols] · k[j, cols] · inv_temperature`, four keys at a time.
fn head_scores(
    q: &[f32],
    k: &[f32],
    c: usize,
    cols: core::ops::Range<usize>,
    inv_temperature: f32,
    scores: &mut [f32],
) {
    let m = k.len() / c.max(1);
    if c == 0 || m == 0 {
        return;
    }
    let key = |j: usize| &k[j * c + cols.start..j * c + cols.end];
    for (q_row, score_row) in q.chunks_exact(c).zip(scores.chunks_exact_mut(m)) {
        let q_head = &q_row[cols.clone()];
        let blocked = m - m % 4;
        let mut j = 0;
        while j < blocked {
            let s = dot4([key(j), key(j + 1), key(j + 2), key(j + 3)], q_head);
            for (r, v) in s.iter().enumerate() {
                score_row[j + r] = v * inv_temperature;
            }
            j += 4;
        }
        while j < m {
            score_row[j] = dot(key(j), q_head) * inv_temperature;
            j += 1;
        }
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
