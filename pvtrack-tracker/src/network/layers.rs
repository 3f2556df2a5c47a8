//! The one place that names every layer, its shape and its op, counts parameters and MACs, and
//! looks layers up in a weights container.
//!
//! The candle mirror and the exporter follow [`LAYERS`] row by row. Tensor names are
//! `<layer>.<sublayer>.<tensor>`:
//!
//! | kind | tensors (row-major) | op |
//! |---|---|---|
//! | `Linear { inp, out }` | `.weight [out, inp]`, `.bias [out]` | `y = x·Wᵀ + b` |
//! | `Conv { inp, out }` | `.weight [3, 3, inp, out]` (HWIO), `.bias [out]` | 3×3, pad 1, stride 2 |
//! | `Depthwise { c }` | `.weight [3, 3, c]`, `.bias [c]` | depthwise 3×3, pad 1, stride 2 |
//! | `Embedding { rows, cols }` | `.weight [rows, cols]` | a learned constant |
//! | `Attention { c, heads }` | `.query/.key/.value/.output` each a `Linear { c, c }` | `pvtrack_nn::OffsetAttention` |
//! | `Block { c, heads, hidden }` | the four above, `.norm_attention` and `.norm_ffn` (`.gamma [c]`, `.beta [c]`), `.ffn_in` `Linear { c, hidden }`, `.ffn_out` `Linear { hidden, c }` | `pvtrack_nn::AttentionBlock` |
//!
//! Every attention uses [`ATTENTION_TEMPERATURE`]; ReLU follows every hidden linear layer and
//! every video convolution (see each branch's module for the exact sequence).

use pvtrack_nn::weights::Dtype;
use pvtrack_nn::{
    AttentionBlock, Conv3x3, Depthwise3x3, LayerNorm, Linear, OffsetAttention, Shape, Tensor,
    Weights,
};

use super::NetworkError;
use crate::config::*;

/// Longest tensor name the table produces (bytes).
pub const MAX_TENSOR_NAME: usize = 48;
/// A tensor name built from a layer name and its suffixes.
pub type TensorName = heapless::String<MAX_TENSOR_NAME>;

/// What a row of [`LAYERS`] is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LayerKind {
    /// A dense layer.
    Linear {
        /// Input features.
        inp: usize,
        /// Output features.
        out: usize,
    },
    /// A full 3×3 convolution, stride 2.
    Conv {
        /// Input channels.
        inp: usize,
        /// Output channels.
        out: usize,
    },
    /// A depthwise 3×3 convolution, stride 2.
    Depthwise {
        /// Channels.
        c: usize,
    },
    /// A learned table of constants.
    Embedding {
        /// Rows.
        rows: usize,
        /// Columns.
        cols: usize,
    },
    /// An L2-normalised offset attention (no norm, no FFN).
    Attention {
        /// Channels.
        c: usize,
        /// Heads.
        heads: usize,
    },
    /// An attention block: attention, LayerNorm, FFN, LayerNorm.
    Block {
        /// Channels.
        c: usize,
        /// Heads.
        heads: usize,
        /// FFN hidden width.
        hidden: usize,
    },
}

/// Input width of the HPN seed MLP: search token, best template token, anchor xyz.
pub const SEED_INPUT: usize = 2 * TOKEN_CHANNELS + 3;
/// Seed MLP outputs: vote offset xyz and the seed score logit.
pub const SEED_OUTPUT: usize = 4;
/// Per-vote input of the proposal MLP: offset to the cluster centre / radius, seed score, token.
pub const PROPOSAL_INPUT: usize = 3 + 1 + TOKEN_CHANNELS;
/// Proposal head outputs: dx, dy, dz, dyaw, score logit.
pub const PROPOSAL_OUTPUT: usize = 5;

const fn linear(inp: usize, out: usize) -> LayerKind {
    LayerKind::Linear { inp, out }
}

const fn spvt_block() -> LayerKind {
    LayerKind::Block {
        c: TOKEN_CHANNELS,
        heads: SPVT_HEADS,
        hidden: SPVT_FFN_HIDDEN,
    }
}

/// Every layer of the model, in forward order.
pub const LAYERS: [(&str, LayerKind); 28] = [
    // Point branch (search and template share it): kNN groups → MLP + max-pool, plus a
    // positional MLP of the centre, then one self-attention block over the K groups.
    ("point.mlp.0", linear(3, POINT_HIDDEN)),
    ("point.mlp.1", linear(POINT_HIDDEN, POINT_CHANNELS)),
    ("point.position.0", linear(3, POINT_HIDDEN)),
    ("point.position.1", linear(POINT_HIDDEN, POINT_CHANNELS)),
    (
        "point.attention",
        LayerKind::Block {
            c: POINT_CHANNELS,
            heads: POINT_HEADS,
            hidden: POINT_FFN_HIDDEN,
        },
    ),
    // Video branch (shared): stem → two depthwise-separable blocks → Mobile-Former bridges.
    (
        "video.stem",
        LayerKind::Conv {
            inp: 3,
            out: STEM_CHANNELS,
        },
    ),
    (
        "video.block1.depthwise",
        LayerKind::Depthwise { c: STEM_CHANNELS },
    ),
    (
        "video.block1.pointwise",
        linear(STEM_CHANNELS, BLOCK_CHANNELS),
    ),
    (
        "video.block2.depthwise",
        LayerKind::Depthwise { c: BLOCK_CHANNELS },
    ),
    (
        "video.block2.pointwise",
        linear(BLOCK_CHANNELS, VIDEO_CHANNELS),
    ),
    (
        "video.tokens",
        LayerKind::Embedding {
            rows: GLOBAL_TOKENS,
            cols: VIDEO_CHANNELS,
        },
    ),
    (
        "video.mobile_to_former",
        LayerKind::Attention {
            c: VIDEO_CHANNELS,
            heads: GLOBAL_HEADS,
        },
    ),
    (
        "video.former_to_mobile",
        LayerKind::Attention {
            c: VIDEO_CHANNELS,
            heads: GLOBAL_HEADS,
        },
    ),
    // PVAF: χ^p, χ^v and the two learned flags.
    ("fusion.point", linear(POINT_CHANNELS, FUSED_POINT_CHANNELS)),
    ("fusion.video", linear(VIDEO_CHANNELS, VIDEO_CHANNELS)),
    (
        "fusion.empty",
        LayerKind::Embedding {
            rows: 1,
            cols: FUSED_POINT_CHANNELS,
        },
    ),
    (
        "fusion.no_image",
        LayerKind::Embedding {
            rows: 1,
            cols: VIDEO_CHANNELS,
        },
    ),
    // SPVT, L = 3: per layer a self-attention block shared by search and template, then
    // cross-attention (search queries the template).
    ("spvt.0.sa", spvt_block()),
    ("spvt.0.ca", spvt_block()),
    ("spvt.1.sa", spvt_block()),
    ("spvt.1.ca", spvt_block()),
    ("spvt.2.sa", spvt_block()),
    ("spvt.2.ca", spvt_block()),
    // HPN: seed MLP (vote offset + seed score), per-proposal point MLP + head.
    ("hpn.seed.0", linear(SEED_INPUT, SEED_HIDDEN)),
    ("hpn.seed.1", linear(SEED_HIDDEN, SEED_OUTPUT)),
    ("hpn.proposal.0", linear(PROPOSAL_INPUT, PROPOSAL_HIDDEN)),
    ("hpn.proposal.1", linear(PROPOSAL_HIDDEN, PROPOSAL_HIDDEN)),
    (
        "hpn.proposal.head",
        linear(PROPOSAL_HIDDEN, PROPOSAL_OUTPUT),
    ),
];

const ATTENTION_PARTS: [&str; 4] = ["query", "key", "value", "output"];

const fn linear_parameters(inp: usize, out: usize) -> usize {
    inp * out + out
}

const fn kind_parameters(kind: LayerKind) -> usize {
    match kind {
        LayerKind::Linear { inp, out } => linear_parameters(inp, out),
        LayerKind::Conv { inp, out } => 9 * inp * out + out,
        LayerKind::Depthwise { c } => 9 * c + c,
        LayerKind::Embedding { rows, cols } => rows * cols,
        LayerKind::Attention { c, .. } => 4 * linear_parameters(c, c),
        LayerKind::Block { c, hidden, .. } => {
            4 * linear_parameters(c, c)
                + 4 * c
                + linear_parameters(c, hidden)
                + linear_parameters(hidden, c)
        }
    }
}

/// The widest input of any linear layer (attention projections and FFNs included).
pub(crate) const fn widest_linear_input() -> usize {
    let mut widest = 0;
    let mut i = 0;
    while i < LAYERS.len() {
        let inp = match LAYERS[i].1 {
            LayerKind::Linear { inp, .. } => inp,
            LayerKind::Attention { c, .. } => c,
            LayerKind::Block { c, hidden, .. } => {
                if c > hidden {
                    c
                } else {
                    hidden
                }
            }
            _ => 0,
        };
        if inp > widest {
            widest = inp;
        }
        i += 1;
    }
    widest
}

/// Floats of the largest tensor of a layer of `kind`.
pub(crate) const fn largest_tensor_of(kind: LayerKind) -> usize {
    match kind {
        LayerKind::Linear { inp, out } => inp * out,
        LayerKind::Conv { inp, out } => 9 * inp * out,
        LayerKind::Depthwise { c } => 9 * c,
        LayerKind::Embedding { rows, cols } => rows * cols,
        LayerKind::Attention { c, .. } => c * c,
        LayerKind::Block { c, hidden, .. } => {
            if c > hidden {
                c * c
            } else {
                c * hidden
            }
        }
    }
}

/// Parameters of the whole model.
pub const fn parameter_count() -> usize {
    let mut total = 0;
    let mut i = 0;
    while i < LAYERS.len() {
        total += kind_parameters(LAYERS[i].1);
        i += 1;
    }
    total
}

const _: () = assert!(parameter_count() <= MAX_PARAMETERS, "parameter budget");
const _: () = assert!(
    parameter_count() * 4 <= 1_200 * 1024,
    "f32 weights must fit 1.2 MiB"
);

/// Joins name parts with dots.
fn join(parts: &[&str]) -> TensorName {
    let mut name = TensorName::new();
    for (i, part) in parts.iter().enumerate() {
        // The table's names are short; a too-long one fails loudly in the parameter test.
        if i > 0 {
            let _ = name.push('.');
        }
        let _ = name.push_str(part);
    }
    name
}

/// What a tensor is to the model, where the precision of its storage may differ.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TensorRole {
    /// The `[out, in]` weights of a linear layer (including attention projections and FFNs):
    /// f32 or int8 with a scale per output.
    LinearWeight,
    /// Everything else (biases, norms, convolutions, embeddings): always f32.
    Other,
}

/// Calls `visit(name, shape, role)` for every tensor of `kind` under `prefix`.
fn visit_kind(prefix: &str, kind: LayerKind, visit: &mut impl FnMut(&str, Shape, TensorRole)) {
    use TensorRole::{LinearWeight, Other};
    let mut linear = |sub: &str, inp: usize, out: usize| {
        visit(
            &join(&[prefix, sub, "weight"]),
            Shape::of([out, inp]),
            LinearWeight,
        );
        visit(&join(&[prefix, sub, "bias"]), Shape::of([out]), Other);
    };
    match kind {
        LayerKind::Linear { inp, out } => {
            visit(
                &join(&[prefix, "weight"]),
                Shape::of([out, inp]),
                LinearWeight,
            );
            visit(&join(&[prefix, "bias"]), Shape::of([out]), Other);
        }
        LayerKind::Conv { inp, out } => {
            visit(
                &join(&[prefix, "weight"]),
                Shape::of([3, 3, inp, out]),
                Other,
            );
            visit(&join(&[prefix, "bias"]), Shape::of([out]), Other);
        }
        LayerKind::Depthwise { c } => {
            visit(&join(&[prefix, "weight"]), Shape::of([3, 3, c]), Other);
            visit(&join(&[prefix, "bias"]), Shape::of([c]), Other);
        }
        LayerKind::Embedding { rows, cols } => {
            visit(&join(&[prefix, "weight"]), Shape::of([rows, cols]), Other);
        }
        LayerKind::Attention { c, .. } => {
            for part in ATTENTION_PARTS {
                linear(part, c, c);
            }
        }
        LayerKind::Block { c, hidden, .. } => {
            for part in ATTENTION_PARTS {
                linear(part, c, c);
            }
            linear("ffn_in", c, hidden);
            linear("ffn_out", hidden, c);
            for norm in ["norm_attention", "norm_ffn"] {
                visit(&join(&[prefix, norm, "gamma"]), Shape::of([c]), Other);
                visit(&join(&[prefix, norm, "beta"]), Shape::of([c]), Other);
            }
        }
    }
}

/// Calls `visit(name, shape)` for every tensor the model expects, in [`LAYERS`] order: what the
/// trainer writes into a container.
pub fn for_each_tensor(mut visit: impl FnMut(&str, Shape)) {
    for_each_tensor_with_role(|name, shape, _| visit(name, shape));
}

/// [`for_each_tensor`] with each tensor's [`TensorRole`].
pub fn for_each_tensor_with_role(mut visit: impl FnMut(&str, Shape, TensorRole)) {
    for (name, kind) in LAYERS.iter() {
        visit_kind(name, *kind, &mut visit);
    }
}

/// Tensors the model expects.
pub fn tensor_count() -> usize {
    let mut n = 0;
    for_each_tensor(|_, _| n += 1);
    n
}

fn layer_kind(name: &str) -> Result<LayerKind, NetworkError> {
    LAYERS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, kind)| *kind)
        .ok_or(NetworkError::UnknownLayer)
}

/// Builds kernels from a container, taking every shape from [`LAYERS`].
pub(crate) struct Loader<'a, 'w, C> {
    pub(crate) weights: &'a Weights<'w, C>,
}

impl<'w, C> Loader<'_, 'w, C> {
    fn tensor(&self, name: &str, shape: Shape) -> Result<Tensor<'w>, NetworkError> {
        Ok(self.weights.tensor(name, shape)?)
    }

    fn linear_parts(
        &self,
        parts: &[&str],
        inp: usize,
        out: usize,
    ) -> Result<Linear<'w>, NetworkError> {
        let mut weight_name = join(parts);
        let mut bias_name = weight_name.clone();
        let _ = weight_name.push_str(".weight");
        let _ = bias_name.push_str(".bias");
        let shape = Shape::of([out, inp]);
        let bias = self.tensor(&bias_name, Shape::of([out]))?;
        // Any linear layer's weights may be int8 (`pvtrack quantize`); everything else is f32.
        Ok(match self.weights.dtype(&weight_name, shape)? {
            Dtype::I8PerRow => {
                Linear::quantized(self.weights.quantized(&weight_name, shape)?, bias)?
            }
            Dtype::F32 => Linear::new(self.tensor(&weight_name, shape)?, bias)?,
        })
    }

    fn norm(&self, prefix: &str, part: &str, c: usize) -> Result<LayerNorm<'w>, NetworkError> {
        let gamma = self.tensor(&join(&[prefix, part, "gamma"]), Shape::of([c]))?;
        let beta = self.tensor(&join(&[prefix, part, "beta"]), Shape::of([c]))?;
        Ok(LayerNorm::new(gamma, beta)?)
    }

    /// The `Linear` row `name`.
    pub(crate) fn linear(&self, name: &str) -> Result<Linear<'w>, NetworkError> {
        match layer_kind(name)? {
            LayerKind::Linear { inp, out } => self.linear_parts(&[name], inp, out),
            _ => Err(NetworkError::UnknownLayer),
        }
    }

    /// The `Conv` row `name` (stride 2).
    pub(crate) fn conv(&self, name: &str) -> Result<Conv3x3<'w>, NetworkError> {
        let LayerKind::Conv { inp, out } = layer_kind(name)? else {
            return Err(NetworkError::UnknownLayer);
        };
        let weight = self.tensor(&join(&[name, "weight"]), Shape::of([3, 3, inp, out]))?;
        let bias = self.tensor(&join(&[name, "bias"]), Shape::of([out]))?;
        Ok(Conv3x3::new(weight, bias, 2)?)
    }

    /// The `Depthwise` row `name` (stride 2).
    pub(crate) fn depthwise(&self, name: &str) -> Result<Depthwise3x3<'w>, NetworkError> {
        let LayerKind::Depthwise { c } = layer_kind(name)? else {
            return Err(NetworkError::UnknownLayer);
        };
        let weight = self.tensor(&join(&[name, "weight"]), Shape::of([3, 3, c]))?;
        let bias = self.tensor(&join(&[name, "bias"]), Shape::of([c]))?;
        Ok(Depthwise3x3::new(weight, bias, 2)?)
    }

    /// The `Embedding` row `name`, flat.
    pub(crate) fn embedding(&self, name: &str) -> Result<&'w [f32], NetworkError> {
        let LayerKind::Embedding { rows, cols } = layer_kind(name)? else {
            return Err(NetworkError::UnknownLayer);
        };
        Ok(self
            .tensor(&join(&[name, "weight"]), Shape::of([rows, cols]))?
            .data())
    }

    fn attention_parts(
        &self,
        name: &str,
        c: usize,
        heads: usize,
    ) -> Result<OffsetAttention<'w>, NetworkError> {
        let [q, k, v, o] = [
            self.linear_parts(&[name, "query"], c, c)?,
            self.linear_parts(&[name, "key"], c, c)?,
            self.linear_parts(&[name, "value"], c, c)?,
            self.linear_parts(&[name, "output"], c, c)?,
        ];
        Ok(OffsetAttention::new(
            q,
            k,
            v,
            o,
            heads,
            ATTENTION_TEMPERATURE,
        )?)
    }

    /// The `Attention` row `name`.
    pub(crate) fn attention(&self, name: &str) -> Result<OffsetAttention<'w>, NetworkError> {
        let LayerKind::Attention { c, heads } = layer_kind(name)? else {
            return Err(NetworkError::UnknownLayer);
        };
        self.attention_parts(name, c, heads)
    }

    /// The `Block` row `name`.
    pub(crate) fn block(&self, name: &str) -> Result<AttentionBlock<'w>, NetworkError> {
        let LayerKind::Block { c, heads, hidden } = layer_kind(name)? else {
            return Err(NetworkError::UnknownLayer);
        };
        Ok(AttentionBlock::new(
            self.attention_parts(name, c, heads)?,
            self.norm(name, "norm_attention", c)?,
            self.linear_parts(&[name, "ffn_in"], c, hidden)?,
            self.linear_parts(&[name, "ffn_out"], hidden, c)?,
            self.norm(name, "norm_ffn", c)?,
        )?)
    }
}

// ---- Multiply-accumulates, mirroring the forward pass step by step ----

const fn attention_macs(n: usize, m: usize, c: usize) -> u64 {
    // Q and φ projections over n rows, K and V over m, scores and the weighted sum.
    (2 * n * c * c + 2 * m * c * c + 2 * n * m * c) as u64
}

const fn block_macs(n: usize, m: usize, c: usize, hidden: usize) -> u64 {
    attention_macs(n, m, c) + (2 * n * c * hidden) as u64
}

/// FPS and kNN/ball query: one squared distance (3 MACs) per point and pick.
const fn search_macs(points: usize, picks: usize) -> u64 {
    (3 * points * picks) as u64
}

const fn point_branch_macs(points: usize, centres: usize) -> u64 {
    let mlp = centres * GROUP_POINTS * (3 * POINT_HIDDEN + POINT_HIDDEN * POINT_CHANNELS);
    let position = centres * (3 * POINT_HIDDEN + POINT_HIDDEN * POINT_CHANNELS);
    search_macs(points, centres)
        + search_macs(points, centres)
        + mlp as u64
        + position as u64
        + block_macs(centres, centres, POINT_CHANNELS, POINT_FFN_HIDDEN)
}

const fn video_branch_macs(side: usize) -> u64 {
    let (s1, s2, s3) = (side / 2, side / 4, side / 8);
    let stem = s1 * s1 * 9 * 3 * STEM_CHANNELS;
    let block1 = s2 * s2 * (9 * STEM_CHANNELS + STEM_CHANNELS * BLOCK_CHANNELS);
    let block2 = s3 * s3 * (9 * BLOCK_CHANNELS + BLOCK_CHANNELS * VIDEO_CHANNELS);
    let cells = s3 * s3;
    (stem + block1 + block2) as u64
        + attention_macs(GLOBAL_TOKENS, cells, VIDEO_CHANNELS)
        + attention_macs(cells, GLOBAL_TOKENS, VIDEO_CHANNELS)
}

const fn fusion_macs(points: usize, centres: usize, cells: usize) -> u64 {
    let interpolate = points * 3 * POINT_CHANNELS;
    let chi = cells * (POINT_CHANNELS * FUSED_POINT_CHANNELS + VIDEO_CHANNELS * VIDEO_CHANNELS);
    search_macs(points, centres) + (interpolate + chi) as u64
}

const fn hpn_macs() -> u64 {
    let seeds = SEARCH_TOKENS * (SEED_INPUT * SEED_HIDDEN + SEED_HIDDEN * SEED_OUTPUT);
    let proposals = PROPOSALS
        * (PROPOSAL_GROUP * (PROPOSAL_INPUT * PROPOSAL_HIDDEN + PROPOSAL_HIDDEN * PROPOSAL_HIDDEN)
            + PROPOSAL_HIDDEN * PROPOSAL_OUTPUT);
    let similarity = SEARCH_TOKENS * TEMPLATE_TOKENS;
    (seeds + proposals + similarity) as u64
        + search_macs(SEARCH_TOKENS, PROPOSALS)
        + search_macs(SEARCH_TOKENS, PROPOSALS)
}

const fn spvt_macs() -> u64 {
    let c = TOKEN_CHANNELS;
    let layer = block_macs(SEARCH_TOKENS, SEARCH_TOKENS, c, SPVT_FFN_HIDDEN)
        + block_macs(TEMPLATE_TOKENS, TEMPLATE_TOKENS, c, SPVT_FFN_HIDDEN)
        + block_macs(SEARCH_TOKENS, TEMPLATE_TOKENS, c, SPVT_FFN_HIDDEN);
    SPVT_LAYERS as u64 * layer
}

/// Multiply-accumulates of one full forward pass (both modalities, SPVT on): the dense layers,
/// attention products, convolutions, and the distance computations of FPS, kNN and ball query.
/// Element-wise work (activations, norms, softmax) is not counted.
pub const fn macs_per_frame() -> u64 {
    point_branch_macs(NET_SEARCH_POINTS, SEARCH_CENTRES)
        + point_branch_macs(NET_TEMPLATE_POINTS, TEMPLATE_CENTRES)
        + video_branch_macs(SEARCH_IMAGE_SIDE)
        + video_branch_macs(TEMPLATE_IMAGE_SIDE)
        + fusion_macs(NET_SEARCH_POINTS, SEARCH_CENTRES, SEARCH_TOKENS)
        + fusion_macs(NET_TEMPLATE_POINTS, TEMPLATE_CENTRES, TEMPLATE_TOKENS)
        + spvt_macs()
        + hpn_macs()
}

const _: () = assert!(macs_per_frame() <= MAX_MACS_PER_FRAME, "MAC budget");
