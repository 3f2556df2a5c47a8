//! Parity of every `pvtrack-nn` kernel with the same computation in candle (CPU): seeded random
//! inputs and weights, max difference ≤ 1e-4, relative to the value where it exceeds 1.

use candle_core::{Result, Tensor};
use pvtrack_nn as nn;
use pvtrack_nn::{Shape, TensorMut};
use pvtrack_train::mirror::{self, AttentionParams, BlockParams, LayerNormParams, LinearParams};
use pvtrack_train::rng::{SplitMix64, UniformVec};

const TOLERANCE: f32 = 1e-4;

/// Largest `|ours − theirs| / max(1, |theirs|)`.
fn max_error(ours: &[f32], theirs: &[f32]) -> f32 {
    assert_eq!(ours.len(), theirs.len(), "length");
    ours.iter()
        .zip(theirs)
        .map(|(a, b)| (a - b).abs() / b.abs().max(1.0))
        .fold(0.0, f32::max)
}

fn assert_close(what: &str, ours: &[f32], theirs: &Tensor) {
    let theirs = mirror::values(theirs).unwrap();
    let err = max_error(ours, &theirs);
    assert!(
        ours.iter().all(|v| v.is_finite()),
        "{what}: non-finite output"
    );
    assert!(
        err <= TOLERANCE,
        "{what}: max error {err:e} > {TOLERANCE:e}"
    );
}

fn t<'a>(data: &'a [f32], shape: &[usize]) -> nn::Tensor<'a> {
    nn::Tensor::new(data, Shape::new(shape).unwrap()).unwrap()
}

fn out<'a>(data: &'a mut Vec<f32>, shape: &[usize]) -> TensorMut<'a> {
    let shape = Shape::new(shape).unwrap();
    data.resize(shape.checked_len().unwrap(), f32::NAN);
    TensorMut::new(data, shape).unwrap()
}

/// A candle layer's parameters copied out, so `pvtrack-nn` views can borrow them.
struct OwnedLinear {
    weight: Vec<f32>,
    bias: Vec<f32>,
    dims: [usize; 2],
}

impl OwnedLinear {
    fn from(p: &LinearParams) -> Self {
        let (o, i) = p.weight.dims2().unwrap();
        Self {
            weight: mirror::values(&p.weight).unwrap(),
            bias: mirror::values(&p.bias).unwrap(),
            dims: [o, i],
        }
    }

    fn layer(&self) -> nn::Linear<'_> {
        nn::Linear::new(t(&self.weight, &self.dims), t(&self.bias, &self.dims[..1])).unwrap()
    }
}

struct OwnedNorm {
    gamma: Vec<f32>,
    beta: Vec<f32>,
}

impl OwnedNorm {
    fn from(p: &LayerNormParams) -> Self {
        Self {
            gamma: mirror::values(&p.gamma).unwrap(),
            beta: mirror::values(&p.beta).unwrap(),
        }
    }

    fn layer(&self) -> nn::LayerNorm<'_> {
        let c = self.gamma.len();
        nn::LayerNorm::new(t(&self.gamma, &[c]), t(&self.beta, &[c])).unwrap()
    }
}

struct OwnedAttention {
    layers: [OwnedLinear; 4],
    heads: usize,
    temperature: f32,
}

impl OwnedAttention {
    fn from(p: &AttentionParams) -> Self {
        Self {
            layers: [&p.query, &p.key, &p.value, &p.output].map(OwnedLinear::from),
            heads: p.heads,
            temperature: p.temperature,
        }
    }

    fn layer(&self) -> nn::OffsetAttention<'_> {
        let [q, k, v, o] = &self.layers;
        nn::OffsetAttention::new(
            q.layer(),
            k.layer(),
            v.layer(),
            o.layer(),
            self.heads,
            self.temperature,
        )
        .unwrap()
    }
}

fn random_tensor(rng: &mut SplitMix64, shape: &[usize], scale: f32) -> (Vec<f32>, Tensor) {
    let data = rng.vec(shape.iter().product(), scale);
    let tensor = mirror::tensor(&data, shape).unwrap();
    (data, tensor)
}

#[test]
fn linear_matches_candle() -> Result<()> {
    let mut rng = SplitMix64::new(1);
    for (rows, inp, outp) in [
        (64, 64, 64),
        (5, 3, 32),
        (7, 13, 11),
        (1, 1, 1),
        (3, 32, 64),
    ] {
        let p = LinearParams::random(&mut rng, outp, inp)?;
        let (x, xt) = random_tensor(&mut rng, &[rows, inp], 2.0);
        let owned = OwnedLinear::from(&p);
        let mut y = Vec::new();
        let mut yt = out(&mut y, &[rows, outp]);
        owned.layer().forward(t(&x, &[rows, inp]), &mut yt).unwrap();
        assert_close("linear", &y, &p.forward(&xt)?);
    }
    Ok(())
}

#[test]
fn matmul_and_transposed_match_candle() -> Result<()> {
    let mut rng = SplitMix64::new(2);
    for (m, k, n) in [(64, 64, 64), (5, 9, 17), (1, 3, 2)] {
        let (a, at) = random_tensor(&mut rng, &[m, k], 1.0);
        let (b, bt) = random_tensor(&mut rng, &[k, n], 1.0);
        let (bn, bnt) = random_tensor(&mut rng, &[n, k], 1.0);
        let mut c = Vec::new();
        nn::matmul(t(&a, &[m, k]), t(&b, &[k, n]), &mut out(&mut c, &[m, n])).unwrap();
        assert_close("matmul", &c, &at.matmul(&bt)?);
        let mut ct = Vec::new();
        nn::matmul_transposed(t(&a, &[m, k]), t(&bn, &[n, k]), &mut out(&mut ct, &[m, n])).unwrap();
        assert_close("matmul_transposed", &ct, &at.matmul(&bnt.t()?)?);
    }
    Ok(())
}

#[test]
fn elementwise_and_row_ops_match_candle() -> Result<()> {
    let mut rng = SplitMix64::new(3);
    let (rows, c) = (64, 67);
    let (x, xt) = random_tensor(&mut rng, &[rows, c], 6.0);

    let mut y = x.clone();
    nn::relu(&mut y);
    assert_close("relu", &y, &xt.relu()?);

    let mut y = x.clone();
    nn::gelu(&mut y);
    assert_close("gelu (erf)", &y, &xt.gelu_erf()?);

    let mut y = x.clone();
    nn::softmax_rows(&mut y, c);
    assert_close("softmax", &y, &candle_nn::ops::softmax_last_dim(&xt)?);
    // Large logits: stability.
    let big: Vec<f32> = x.iter().map(|v| v * 100.0).collect();
    let mut y = big.clone();
    nn::softmax_rows(&mut y, c);
    let big_t = mirror::tensor(&big, &[rows, c])?;
    assert_close(
        "softmax large",
        &y,
        &candle_nn::ops::softmax_last_dim(&big_t)?,
    );

    let mut y = x.clone();
    nn::l2_normalize_rows(&mut y, c);
    assert_close("l2 normalise", &y, &mirror::l2_normalize(&xt)?);

    let norm = LayerNormParams::random(&mut rng, c)?;
    let owned = OwnedNorm::from(&norm);
    // An offset mean checks the two-pass variance.
    let shifted: Vec<f32> = x.iter().map(|v| v + 50.0).collect();
    let mut y = shifted.clone();
    owned.layer().forward(&mut out(&mut y, &[rows, c])).unwrap();
    let shifted_t = mirror::tensor(&shifted, &[rows, c])?;
    assert_close("layer norm", &y, &norm.forward(&shifted_t)?);
    Ok(())
}

fn check_attention(seed: u64, n: usize, m: usize, c: usize, heads: usize, cross: bool) {
    let mut rng = SplitMix64::new(seed);
    let p = AttentionParams::random(&mut rng, c, heads, 0.1).unwrap();
    let (q, qt) = random_tensor(&mut rng, &[n, c], 1.0);
    let (kv, kvt) = if cross {
        random_tensor(&mut rng, &[m, c], 1.0)
    } else {
        (q.clone(), qt.clone())
    };
    let owned = OwnedAttention::from(&p);
    let layer = owned.layer();
    let (mut y, mut map) = (Vec::new(), Vec::new());
    let mut scratch = vec![f32::NAN; layer.scratch_len(n, m)];
    let (query, key_value) = (t(&q, &[n, c]), t(&kv, &[m, c]));
    layer
        .forward_with_map(
            query,
            key_value,
            key_value,
            &mut out(&mut y, &[n, c]),
            &mut out(&mut map, &[n, m]),
            &mut scratch,
        )
        .unwrap();
    let (yt, mapt) = p.forward(&qt, &kvt, &kvt).unwrap();
    let what = format!("attention n={n} m={m} c={c} heads={heads} cross={cross}");
    assert_close(&what, &y, &yt);
    assert_close(&format!("{what} map"), &map, &mapt);
}

#[test]
fn self_attention_matches_candle() {
    check_attention(4, 64, 64, 64, 1, false);
    check_attention(5, 32, 32, 64, 4, false);
}

#[test]
fn cross_attention_matches_candle() {
    check_attention(6, 64, 32, 64, 1, true);
    check_attention(7, 9, 5, 24, 3, true);
}

#[test]
fn attention_block_matches_candle() -> Result<()> {
    for (seed, n, m, heads, cross) in [(8, 64, 64, 1, false), (9, 64, 32, 2, true)] {
        let (c, hidden) = (64, 128);
        let mut rng = SplitMix64::new(seed);
        let p = BlockParams::random(&mut rng, c, hidden, heads, 0.1)?;
        let (q, qt) = random_tensor(&mut rng, &[n, c], 1.0);
        let (kv, kvt) = if cross {
            random_tensor(&mut rng, &[m, c], 1.0)
        } else {
            (q.clone(), qt.clone())
        };
        let attention = OwnedAttention::from(&p.attention);
        let (n1, n2) = (
            OwnedNorm::from(&p.norm_attention),
            OwnedNorm::from(&p.norm_ffn),
        );
        let (f1, f2) = (OwnedLinear::from(&p.ffn_in), OwnedLinear::from(&p.ffn_out));
        let block = nn::AttentionBlock::new(
            attention.layer(),
            n1.layer(),
            f1.layer(),
            f2.layer(),
            n2.layer(),
        )
        .unwrap();
        let (mut y, mut map) = (Vec::new(), Vec::new());
        let mut scratch = vec![f32::NAN; block.scratch_len(n, m)];
        block
            .forward(
                t(&q, &[n, c]),
                t(&kv, &[m, c]),
                &mut out(&mut y, &[n, c]),
                Some(&mut out(&mut map, &[n, m])),
                &mut scratch,
            )
            .unwrap();
        let (yt, mapt) = p.forward(&qt, &kvt)?;
        assert_close("attention block", &y, &yt);
        assert_close("attention block map", &map, &mapt);
    }
    Ok(())
}

#[test]
fn conv3x3_matches_candle() -> Result<()> {
    let mut rng = SplitMix64::new(10);
    for (h, w, cin, cout, stride) in [
        (64, 64, 3, 16, 2),
        (9, 7, 5, 6, 1),
        (8, 8, 16, 16, 1),
        (7, 9, 4, 12, 2),
    ] {
        let (x, xt) = random_tensor(&mut rng, &[h, w, cin], 1.0);
        let (k, kt) = random_tensor(&mut rng, &[cout, cin, 3, 3], 0.3);
        let (b, bt) = random_tensor(&mut rng, &[cout], 0.3);
        let _ = k;
        let hwio = mirror::values(&mirror::oihw_to_hwio(&kt)?)?;
        let conv = nn::Conv3x3::new(t(&hwio, &[3, 3, cin, cout]), t(&b, &[cout]), stride).unwrap();
        let (ho, wo) = (
            nn::conv3x3_output_len(h, stride),
            nn::conv3x3_output_len(w, stride),
        );
        let mut y = Vec::new();
        conv.forward(t(&x, &[h, w, cin]), &mut out(&mut y, &[ho, wo, cout]))
            .unwrap();
        let theirs = mirror::hwc_to_nchw(&xt)?
            .conv2d(&kt, 1, stride, 1, 1)?
            .broadcast_add(&bt.reshape((1, cout, 1, 1))?)?;
        assert_close("conv3x3", &y, &mirror::nchw_to_hwc(&theirs)?);
    }
    Ok(())
}

#[test]
fn depthwise_and_pointwise_match_candle() -> Result<()> {
    let mut rng = SplitMix64::new(11);
    for (h, w, c, stride) in [(32, 32, 16, 1), (32, 32, 16, 2), (5, 6, 3, 2)] {
        let (x, xt) = random_tensor(&mut rng, &[h, w, c], 1.0);
        let (_, kt) = random_tensor(&mut rng, &[c, 1, 3, 3], 0.5);
        let (b, bt) = random_tensor(&mut rng, &[c], 0.3);
        // [c, 1, 3, 3] → [3, 3, c].
        let hwc = mirror::values(&kt.squeeze(1)?.permute((1, 2, 0))?.contiguous()?)?;
        let dw = nn::Depthwise3x3::new(t(&hwc, &[3, 3, c]), t(&b, &[c]), stride).unwrap();
        let (ho, wo) = (
            nn::conv3x3_output_len(h, stride),
            nn::conv3x3_output_len(w, stride),
        );
        let mut y = Vec::new();
        dw.forward(t(&x, &[h, w, c]), &mut out(&mut y, &[ho, wo, c]))
            .unwrap();
        let theirs = mirror::hwc_to_nchw(&xt)?
            .conv2d(&kt, 1, stride, 1, c)?
            .broadcast_add(&bt.reshape((1, c, 1, 1))?)?;
        assert_close("depthwise", &y, &mirror::nchw_to_hwc(&theirs)?);

        let p = LinearParams::random(&mut rng, 2 * c, c)?;
        let owned = OwnedLinear::from(&p);
        let mut y = Vec::new();
        nn::pointwise(
            &owned.layer(),
            t(&x, &[h, w, c]),
            &mut out(&mut y, &[h, w, 2 * c]),
        )
        .unwrap();
        let theirs = mirror::hwc_to_nchw(&xt)?
            .conv2d(&p.weight.reshape((2 * c, c, 1, 1))?, 0, 1, 1, 1)?
            .broadcast_add(&p.bias.reshape((1, 2 * c, 1, 1))?)?;
        assert_close("pointwise", &y, &mirror::nchw_to_hwc(&theirs)?);
    }
    Ok(())
}

#[test]
fn pooling_matches_candle() -> Result<()> {
    let mut rng = SplitMix64::new(12);
    for (h, w, c, size, stride) in [(32, 32, 16, 2, 2), (9, 7, 5, 3, 2), (8, 8, 4, 8, 1)] {
        let (x, xt) = random_tensor(&mut rng, &[h, w, c], 3.0);
        let nchw = mirror::hwc_to_nchw(&xt)?;
        let (ho, wo) = ((h - size) / stride + 1, (w - size) / stride + 1);
        for kind in [nn::PoolKind::Max, nn::PoolKind::Average] {
            let mut y = Vec::new();
            nn::pool2d(
                kind,
                size,
                stride,
                t(&x, &[h, w, c]),
                &mut out(&mut y, &[ho, wo, c]),
            )
            .unwrap();
            let theirs = match kind {
                nn::PoolKind::Max => nchw.max_pool2d_with_stride(size, stride)?,
                nn::PoolKind::Average => nchw.avg_pool2d_with_stride(size, stride)?,
            };
            assert_close("pool", &y, &mirror::nchw_to_hwc(&theirs)?);
        }
    }
    Ok(())
}

#[test]
fn resize_bilinear_matches_candle() -> Result<()> {
    let mut rng = SplitMix64::new(13);
    for (h, w, ho, wo) in [
        (37, 50, 64, 64),
        (128, 96, 64, 64),
        (4, 4, 8, 8),
        (5, 3, 5, 3),
    ] {
        let c = 3;
        let (x, xt) = random_tensor(&mut rng, &[h, w, c], 1.0);
        let mut y = Vec::new();
        nn::resize_bilinear(t(&x, &[h, w, c]), &mut out(&mut y, &[ho, wo, c])).unwrap();
        let theirs = mirror::hwc_to_nchw(&xt)?.upsample_bilinear2d(ho, wo, false)?;
        assert_close("resize bilinear", &y, &mirror::nchw_to_hwc(&theirs)?);
    }
    Ok(())
}

/// Candle has no point sampler, so the reference blends the four gathered pixels with candle
/// ops; corners and weights come from plain float arithmetic here, independently of the kernel.
#[test]
fn sample_bilinear_matches_candle() -> Result<()> {
    let mut rng = SplitMix64::new(14);
    let (h, w, c, p) = (8, 8, 32, 200);
    let (map, mapt) = random_tensor(&mut rng, &[h, w, c], 1.0);
    // Points spread past the border on every side, plus exact pixel centres.
    let mut points: Vec<f32> = (0..p * 2).map(|_| rng.uniform(5.0) + 3.5).collect();
    points.extend_from_slice(&[0.0, 0.0, 7.0, 7.0, 3.0, 4.0]);
    let p = points.len() / 2;
    let mut y = Vec::new();
    nn::sample_bilinear(
        t(&map, &[h, w, c]),
        t(&points, &[p, 2]),
        &mut out(&mut y, &[p, c]),
    )
    .unwrap();

    let pixels = mapt.reshape((h * w, c))?;
    let mut corner_index = vec![Vec::new(); 4];
    let mut corner_weight = vec![Vec::new(); 4];
    for xy in points.chunks_exact(2) {
        let x = xy[0].clamp(0.0, (w - 1) as f32);
        let y = xy[1].clamp(0.0, (h - 1) as f32);
        let (x0, y0) = (x.floor(), y.floor());
        let (x1, y1) = (
            (x0 + 1.0).min((w - 1) as f32),
            (y0 + 1.0).min((h - 1) as f32),
        );
        let (fx, fy) = (x - x0, y - y0);
        let corners = [
            (y0, x0, (1.0 - fy) * (1.0 - fx)),
            (y0, x1, (1.0 - fy) * fx),
            (y1, x0, fy * (1.0 - fx)),
            (y1, x1, fy * fx),
        ];
        for (k, (cy, cx, wt)) in corners.into_iter().enumerate() {
            corner_index[k].push((cy as usize * w + cx as usize) as u32);
            corner_weight[k].push(wt);
        }
    }
    let mut theirs = Tensor::zeros((p, c), candle_core::DType::F32, &candle_core::Device::Cpu)?;
    for k in 0..4 {
        let index = Tensor::new(corner_index[k].as_slice(), &candle_core::Device::Cpu)?;
        let weight = mirror::tensor(&corner_weight[k], &[p, 1])?;
        theirs = (theirs + pixels.index_select(&index, 0)?.broadcast_mul(&weight)?)?;
    }
    assert_close("sample bilinear", &y, &theirs);
    Ok(())
}

#[test]
fn mini_pointnet_matches_candle() -> Result<()> {
    let mut rng = SplitMix64::new(15);
    let (g, s) = (64, 16);
    let params = [
        LinearParams::random(&mut rng, 32, 3)?,
        LinearParams::random(&mut rng, 64, 32)?,
    ];
    let (x, xt) = random_tensor(&mut rng, &[g, s, 3], 1.0);
    let owned = params.each_ref().map(OwnedLinear::from);
    let net = nn::MiniPointNet::new(owned.each_ref().map(OwnedLinear::layer)).unwrap();
    let theirs = mirror::mini_pointnet(&params, &xt)?;
    // One group at a time, batches of 5 (the last one ragged: 64 = 12 · 5 + 4), all at once:
    // the same bits each way, as every output sums its inputs in the same order.
    let mut first: Option<Vec<f32>> = None;
    for batch in [1, 5, g] {
        let mut y = Vec::new();
        let mut scratch = vec![f32::NAN; net.scratch_len(s, batch)];
        net.forward(t(&x, &[g, s, 3]), &mut out(&mut y, &[g, 64]), &mut scratch)
            .unwrap();
        assert_close("mini-PointNet", &y, &theirs);
        let first = first.get_or_insert_with(|| y.clone());
        assert!(
            first
                .iter()
                .zip(&y)
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "batch {batch} changed the bits"
        );
    }
    Ok(())
}
