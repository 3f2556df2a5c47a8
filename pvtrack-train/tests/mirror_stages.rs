//! Per-stage references for the mirror tests, from the `pvtrack-nn` kernels the no_std network
//! is built of, each fed with the candle network's own input to that stage, so every stage's
//! error is its own. The stage sequences follow `pvtrack_tracker::network`'s module docs.
#![allow(dead_code)]

use candle_core::Tensor;
use pvtrack_geometry::neighbors::{idw3, knn};
use pvtrack_geometry::sampling::farthest_point_sample;
use pvtrack_geometry::Point;
use pvtrack_nn as nn;
use pvtrack_nn::{relu, Shape, TensorMut, Weights};
use pvtrack_tracker::config::*;
use pvtrack_tracker::network::layers::{SEED_INPUT, SEED_OUTPUT};
use pvtrack_tracker::network::{BranchInput, ModelConfig, Stages, NO_CELL};
use pvtrack_train::mirror::values;
use pvtrack_train::network::{BranchOutput, ForwardOutput};

/// `(stage, candle values, reference values)`.
pub type Stage = (String, Vec<f32>, Vec<f32>);

struct Layers<'a, 'w> {
    weights: &'a Weights<'w, ModelConfig>,
}

impl<'w> Layers<'_, 'w> {
    fn tensor(&self, name: &str) -> nn::Tensor<'w> {
        let entry = self
            .weights
            .entries()
            .iter()
            .find(|e| e.name == name)
            .unwrap_or_else(|| panic!("no tensor {name}"));
        self.weights.tensor(name, entry.shape()).unwrap()
    }

    fn linear(&self, p: &str) -> nn::Linear<'w> {
        nn::Linear::new(
            self.tensor(&format!("{p}.weight")),
            self.tensor(&format!("{p}.bias")),
        )
        .unwrap()
    }

    fn norm(&self, p: &str) -> nn::LayerNorm<'w> {
        nn::LayerNorm::new(
            self.tensor(&format!("{p}.gamma")),
            self.tensor(&format!("{p}.beta")),
        )
        .unwrap()
    }

    fn attention(&self, p: &str, heads: usize) -> nn::OffsetAttention<'w> {
        let part = |s: &str| self.linear(&format!("{p}.{s}"));
        nn::OffsetAttention::new(
            part("query"),
            part("key"),
            part("value"),
            part("output"),
            heads,
            ATTENTION_TEMPERATURE,
        )
        .unwrap()
    }

    fn block(&self, p: &str, heads: usize) -> nn::AttentionBlock<'w> {
        nn::AttentionBlock::new(
            self.attention(p, heads),
            self.norm(&format!("{p}.norm_attention")),
            self.linear(&format!("{p}.ffn_in")),
            self.linear(&format!("{p}.ffn_out")),
            self.norm(&format!("{p}.norm_ffn")),
        )
        .unwrap()
    }
}

fn t<'a>(data: &'a [f32], dims: &[usize]) -> nn::Tensor<'a> {
    nn::Tensor::new(data, Shape::new(dims).unwrap()).unwrap()
}

fn run_linear(l: &nn::Linear<'_>, x: &[f32], rows: usize, inp: usize, out: usize) -> Vec<f32> {
    let mut y = vec![0.0; rows * out];
    l.forward(
        t(x, &[rows, inp]),
        &mut TensorMut::new(&mut y, Shape::of([rows, out])).unwrap(),
    )
    .unwrap();
    y
}

fn run_block(
    b: &nn::AttentionBlock<'_>,
    q: &[f32],
    kv: &[f32],
    c: usize,
    map: bool,
) -> (Vec<f32>, Vec<f32>) {
    let (n, m) = (q.len() / c, kv.len() / c);
    let mut out = vec![0.0; n * c];
    let mut attention = vec![0.0; n * m];
    let mut scratch = vec![0.0; b.scratch_len(n, m)];
    let mut map_out = TensorMut::new(&mut attention, Shape::of([n, m])).unwrap();
    b.forward(
        t(q, &[n, c]),
        t(kv, &[m, c]),
        &mut TensorMut::new(&mut out, Shape::of([n, c])).unwrap(),
        if map { Some(&mut map_out) } else { None },
        &mut scratch,
    )
    .unwrap();
    (out, attention)
}

fn run_attention(a: &nn::OffsetAttention<'_>, q: &[f32], kv: &[f32], c: usize) -> Vec<f32> {
    let (n, m) = (q.len() / c, kv.len() / c);
    let mut out = vec![0.0; n * c];
    let mut scratch = vec![0.0; a.scratch_len(n, m)];
    a.forward(
        t(q, &[n, c]),
        t(kv, &[m, c]),
        t(kv, &[m, c]),
        &mut TensorMut::new(&mut out, Shape::of([n, c])).unwrap(),
        &mut scratch,
    )
    .unwrap();
    out
}

/// `point.rs` from the raw points (FPS, kNN, MLP + max-pool, position, block).
fn point_branch(l: &Layers<'_, '_>, points: &[Point], k: usize) -> (Vec<Point>, Vec<f32>) {
    let mut picked = vec![0usize; k];
    farthest_point_sample(points, &mut vec![0.0; points.len()], &mut picked).unwrap();
    let centres: Vec<Point> = picked.iter().map(|&i| points[i]).collect();
    let mut groups = Vec::new();
    let (mut members, mut d2) = ([0usize; GROUP_POINTS], [0.0f32; GROUP_POINTS]);
    for c in &centres {
        knn(points, c, &mut members, &mut d2).unwrap();
        for &i in &members {
            groups.extend([points[i].x - c.x, points[i].y - c.y, points[i].z - c.z]);
        }
    }
    let mlp = nn::MiniPointNet::new([l.linear("point.mlp.0"), l.linear("point.mlp.1")]).unwrap();
    let mut pooled = vec![0.0; k * POINT_CHANNELS];
    let mut scratch = vec![0.0; mlp.scratch_len(GROUP_POINTS, 1)];
    mlp.forward(
        t(&groups, &[k, GROUP_POINTS, 3]),
        &mut TensorMut::new(&mut pooled, Shape::of([k, POINT_CHANNELS])).unwrap(),
        &mut scratch,
    )
    .unwrap();
    let xyz: Vec<f32> = centres.iter().flat_map(|c| [c.x, c.y, c.z]).collect();
    let mut hidden = run_linear(&l.linear("point.position.0"), &xyz, k, 3, POINT_HIDDEN);
    relu(&mut hidden);
    let position = run_linear(
        &l.linear("point.position.1"),
        &hidden,
        k,
        POINT_HIDDEN,
        POINT_CHANNELS,
    );
    for (p, q) in pooled.iter_mut().zip(&position) {
        *p += q;
    }
    let block = l.block("point.attention", POINT_HEADS);
    (
        centres,
        run_block(&block, &pooled, &pooled, POINT_CHANNELS, false).0,
    )
}

/// `video.rs` from the normalised HWC crop.
fn video_branch(l: &Layers<'_, '_>, image: &[f32], side: usize) -> Vec<f32> {
    let conv = |name: &str| {
        nn::Conv3x3::new(
            l.tensor(&format!("{name}.weight")),
            l.tensor(&format!("{name}.bias")),
            2,
        )
        .unwrap()
    };
    let dw = |name: &str| {
        nn::Depthwise3x3::new(
            l.tensor(&format!("{name}.weight")),
            l.tensor(&format!("{name}.bias")),
            2,
        )
        .unwrap()
    };
    let (s1, s2, s3) = (side / 2, side / 4, side / 8);
    let mut stem = vec![0.0; s1 * s1 * STEM_CHANNELS];
    conv("video.stem")
        .forward(
            t(image, &[side, side, 3]),
            &mut TensorMut::new(&mut stem, Shape::of([s1, s1, STEM_CHANNELS])).unwrap(),
        )
        .unwrap();
    relu(&mut stem);
    let mut dw1 = vec![0.0; s2 * s2 * STEM_CHANNELS];
    dw("video.block1.depthwise")
        .forward(
            t(&stem, &[s1, s1, STEM_CHANNELS]),
            &mut TensorMut::new(&mut dw1, Shape::of([s2, s2, STEM_CHANNELS])).unwrap(),
        )
        .unwrap();
    relu(&mut dw1);
    let mut pw1 = run_linear(
        &l.linear("video.block1.pointwise"),
        &dw1,
        s2 * s2,
        STEM_CHANNELS,
        BLOCK_CHANNELS,
    );
    relu(&mut pw1);
    let mut dw2 = vec![0.0; s3 * s3 * BLOCK_CHANNELS];
    dw("video.block2.depthwise")
        .forward(
            t(&pw1, &[s2, s2, BLOCK_CHANNELS]),
            &mut TensorMut::new(&mut dw2, Shape::of([s3, s3, BLOCK_CHANNELS])).unwrap(),
        )
        .unwrap();
    relu(&mut dw2);
    let mut features = run_linear(
        &l.linear("video.block2.pointwise"),
        &dw2,
        s3 * s3,
        BLOCK_CHANNELS,
        VIDEO_CHANNELS,
    );
    relu(&mut features);
    let tokens = l.tensor("video.tokens.weight").data();
    let mut read = run_attention(
        &l.attention("video.mobile_to_former", GLOBAL_HEADS),
        tokens,
        &features,
        VIDEO_CHANNELS,
    );
    for (r, t) in read.iter_mut().zip(tokens) {
        *r += t;
    }
    let mut out = run_attention(
        &l.attention("video.former_to_mobile", GLOBAL_HEADS),
        &features,
        &read,
        VIDEO_CHANNELS,
    );
    for (o, f) in out.iter_mut().zip(&features) {
        *o += f;
    }
    out
}

/// `fusion.rs`'s loops from given point features and video features.
fn fusion(
    l: &Layers<'_, '_>,
    input: &BranchInput<'_>,
    centres: &[Point],
    features: Option<&[f32]>,
    video: Option<&[f32]>,
    m: usize,
) -> (Vec<f32>, Vec<f32>) {
    let mut sums = vec![0.0f32; m * POINT_CHANNELS];
    let mut counts = vec![0.0f32; m];
    let mut anchors = vec![0.0f32; m * 3];
    for (p, &cell) in input.points.iter().zip(input.cells) {
        let cell = cell as usize;
        if cell == NO_CELL as usize || cell >= m || !p.is_finite() {
            continue;
        }
        counts[cell] += 1.0;
        for (a, v) in anchors[3 * cell..3 * cell + 3]
            .iter_mut()
            .zip([p.x, p.y, p.z])
        {
            *a += v;
        }
        if let Some(f) = features {
            let w = idw3(centres, p).unwrap();
            for (&j, &wj) in w.indices.iter().zip(&w.weights) {
                for (s, v) in sums[cell * POINT_CHANNELS..(cell + 1) * POINT_CHANNELS]
                    .iter_mut()
                    .zip(&f[j * POINT_CHANNELS..(j + 1) * POINT_CHANNELS])
                {
                    *s += wj * v;
                }
            }
        }
    }
    for cell in 0..m {
        if counts[cell] > 0.0 {
            let inv = 1.0 / counts[cell];
            sums[cell * POINT_CHANNELS..(cell + 1) * POINT_CHANNELS]
                .iter_mut()
                .for_each(|v| *v *= inv);
            anchors[3 * cell..3 * cell + 3]
                .iter_mut()
                .for_each(|v| *v *= inv);
        }
    }
    let mut point_half = run_linear(
        &l.linear("fusion.point"),
        &sums,
        m,
        POINT_CHANNELS,
        FUSED_POINT_CHANNELS,
    );
    relu(&mut point_half);
    let zeros = vec![0.0; m * VIDEO_CHANNELS];
    let mut video_half = run_linear(
        &l.linear("fusion.video"),
        video.unwrap_or(&zeros),
        m,
        VIDEO_CHANNELS,
        VIDEO_CHANNELS,
    );
    relu(&mut video_half);
    if video.is_none() {
        let flag = l.tensor("fusion.no_image.weight").data();
        for row in video_half.chunks_exact_mut(VIDEO_CHANNELS) {
            row.iter_mut().zip(flag).for_each(|(v, f)| *v += f);
        }
    }
    let empty = l.tensor("fusion.empty.weight").data();
    let mut tokens = Vec::with_capacity(m * TOKEN_CHANNELS);
    for cell in 0..m {
        let p = &point_half[cell * FUSED_POINT_CHANNELS..(cell + 1) * FUSED_POINT_CHANNELS];
        tokens.extend_from_slice(if counts[cell] > 0.0 { p } else { empty });
        tokens.extend_from_slice(&video_half[cell * VIDEO_CHANNELS..(cell + 1) * VIDEO_CHANNELS]);
    }
    (tokens, anchors)
}

fn v(t: &Tensor) -> Vec<f32> {
    values(t).unwrap()
}

/// Every stage of `out` against its reference.
pub fn compare_stages(
    weights: &Weights<'_, ModelConfig>,
    search: &BranchInput<'_>,
    template: &BranchInput<'_>,
    out: &ForwardOutput,
    stages: Stages,
) -> Vec<Stage> {
    let l = Layers { weights };
    let mut found = Vec::new();
    let branches: [(&str, &BranchInput<'_>, &BranchOutput, usize, usize, usize); 2] = [
        (
            "search",
            search,
            &out.search,
            SEARCH_CENTRES,
            SEARCH_IMAGE_SIDE,
            SEARCH_TOKENS,
        ),
        (
            "template",
            template,
            &out.template,
            TEMPLATE_CENTRES,
            TEMPLATE_IMAGE_SIDE,
            TEMPLATE_TOKENS,
        ),
    ];
    for (name, input, branch, k, side, m) in branches {
        let mut centres = vec![Point::default(); k];
        if stages.points {
            let (c, reference) = point_branch(&l, input.points, k);
            centres = c;
            let candle = v(branch.point_features.as_ref().expect("point features"));
            found.push((format!("{name} point branch F^p"), candle, reference));
        }
        if let Some(image) = input.image {
            let candle = v(branch.video.as_ref().expect("video features"));
            found.push((
                format!("{name} video branch F^v"),
                candle,
                video_branch(&l, image, side),
            ));
        }
        let features = branch.point_features.as_ref().map(v);
        let video = branch.video.as_ref().map(v);
        let (tokens, anchors) = fusion(
            &l,
            input,
            &centres,
            features.as_deref(),
            video.as_deref(),
            m,
        );
        found.push((
            format!("{name} PVAF tokens"),
            v(&branch.fused.tokens),
            tokens,
        ));
        found.push((format!("{name} anchors"), v(&branch.fused.anchors), anchors));
    }
    let c = TOKEN_CHANNELS;
    let (mut s, mut t) = (v(&out.search.fused.tokens), v(&out.template.fused.tokens));
    for (layer, candle) in out.spvt.iter().enumerate() {
        let sa = l.block(&format!("spvt.{layer}.sa"), SPVT_HEADS);
        let ca = l.block(&format!("spvt.{layer}.ca"), SPVT_HEADS);
        let s_sa = run_block(&sa, &s, &s, c, false).0;
        let t_sa = run_block(&sa, &t, &t, c, false).0;
        let (s_ca, map) = run_block(&ca, &s_sa, &t_sa, c, true);
        found.push((
            format!("SPVT layer {layer} search"),
            v(&candle.search),
            s_ca,
        ));
        found.push((
            format!("SPVT layer {layer} template"),
            v(&candle.template),
            t_sa,
        ));
        if layer + 1 == out.spvt.len() {
            found.push(("SPVT last CA map".to_owned(), v(&out.map), map));
        }
        // The next layer starts from the candle tokens, so each layer's error is its own.
        (s, t) = (v(&candle.search), v(&candle.template));
    }

    // HPN seeds from the candle's tokens, map and anchors.
    let (s, t, map, anchors) = (
        v(&out.search_tokens),
        v(&out.template_tokens),
        v(&out.map),
        v(&out.search.fused.anchors),
    );
    let mut seed_in = Vec::with_capacity(SEARCH_TOKENS * SEED_INPUT);
    for i in 0..SEARCH_TOKENS {
        let row = &map[i * TEMPLATE_TOKENS..(i + 1) * TEMPLATE_TOKENS];
        let mut best = 0;
        for (j, &x) in row.iter().enumerate() {
            if x > row[best] {
                best = j;
            }
        }
        seed_in.extend_from_slice(&s[i * c..(i + 1) * c]);
        seed_in.extend_from_slice(&t[best * c..(best + 1) * c]);
        seed_in.extend_from_slice(&anchors[3 * i..3 * i + 3]);
    }
    let mut hidden = run_linear(
        &l.linear("hpn.seed.0"),
        &seed_in,
        SEARCH_TOKENS,
        SEED_INPUT,
        SEED_HIDDEN,
    );
    relu(&mut hidden);
    let seeds = run_linear(
        &l.linear("hpn.seed.1"),
        &hidden,
        SEARCH_TOKENS,
        SEED_HIDDEN,
        SEED_OUTPUT,
    );
    let votes: Vec<f32> = (0..SEARCH_TOKENS * 3)
        .map(|i| anchors[i] + seeds[(i / 3) * SEED_OUTPUT + i % 3])
        .collect();
    let scores: Vec<f32> = (0..SEARCH_TOKENS)
        .map(|i| 1.0 / (1.0 + (-seeds[i * SEED_OUTPUT + 3]).exp()))
        .collect();
    found.push((
        "HPN seeds (offset, logit)".to_owned(),
        v(&out.hpn.seeds),
        seeds,
    ));
    found.push(("HPN votes".to_owned(), v(&out.hpn.votes), votes));
    found.push((
        "HPN seed scores".to_owned(),
        v(&out.hpn.seed_scores),
        scores,
    ));
    found
}
