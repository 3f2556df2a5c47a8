//! `pvtrack-nn` against candle (CPU, one thread) on the same data at the design's shapes:
//! 64-token × 64-channel offset attention, the 1024×3→32→64 point MLP with max-pool, the
//! 64×64×3 conv stem (3×3, stride 2, 16 channels) and a 64→64 linear over 64 tokens.
//!
//! Run: `cargo bench -p pvtrack-train --bench kernels -- --warm-up-time 1 --measurement-time 3`

use std::hint::black_box;

use candle_core::Tensor;
use criterion::Criterion;
use pvtrack_nn as nn;
use pvtrack_nn::{Shape, TensorMut};
use pvtrack_train::mirror::{self, AttentionParams, LinearParams};
use pvtrack_train::rng::{SplitMix64, UniformVec};

fn values(t: &Tensor) -> Vec<f32> {
    mirror::values(t).unwrap()
}

fn view<'a>(data: &'a [f32], dims: &[usize]) -> nn::Tensor<'a> {
    nn::Tensor::new(data, Shape::new(dims).unwrap()).unwrap()
}

fn view_mut<'a>(data: &'a mut [f32], dims: &[usize]) -> TensorMut<'a> {
    TensorMut::new(data, Shape::new(dims).unwrap()).unwrap()
}

struct Owned {
    weight: Vec<f32>,
    bias: Vec<f32>,
    dims: [usize; 2],
}

impl Owned {
    fn from(p: &LinearParams) -> Self {
        let (o, i) = p.weight.dims2().unwrap();
        Self {
            weight: values(&p.weight),
            bias: values(&p.bias),
            dims: [o, i],
        }
    }

    fn layer(&self) -> nn::Linear<'_> {
        nn::Linear::new(
            view(&self.weight, &self.dims),
            view(&self.bias, &self.dims[..1]),
        )
        .unwrap()
    }
}

fn linear(c: &mut Criterion, rng: &mut SplitMix64) {
    let (tokens, width) = (64, 64);
    let p = LinearParams::random(rng, width, width).unwrap();
    let x = rng.vec(tokens * width, 1.0);
    let xt = mirror::tensor(&x, &[tokens, width]).unwrap();
    let owned = Owned::from(&p);
    let layer = owned.layer();
    let mut y = vec![0.0; tokens * width];
    let mut group = c.benchmark_group("linear 64x64 -> 64");
    group.bench_function("pvtrack-nn", |b| {
        b.iter(|| {
            let mut out = view_mut(&mut y, &[tokens, width]);
            layer
                .forward(view(black_box(&x), &[tokens, width]), &mut out)
                .unwrap();
        })
    });
    group.bench_function("candle", |b| b.iter(|| p.forward(black_box(&xt)).unwrap()));
    group.finish();
}

fn attention(c: &mut Criterion, rng: &mut SplitMix64) {
    let (tokens, width) = (64, 64);
    let p = AttentionParams::random(rng, width, 1, 0.1).unwrap();
    let x = rng.vec(tokens * width, 1.0);
    let xt = mirror::tensor(&x, &[tokens, width]).unwrap();
    let owned = [&p.query, &p.key, &p.value, &p.output].map(Owned::from);
    let [q, k, v, o] = owned.each_ref().map(Owned::layer);
    let layer = nn::OffsetAttention::new(q, k, v, o, 1, 0.1).unwrap();
    let mut scratch = vec![0.0; layer.scratch_len(tokens, tokens)];
    let mut y = vec![0.0; tokens * width];
    let mut group = c.benchmark_group("offset attention 64 tokens x 64 ch");
    group.bench_function("pvtrack-nn", |b| {
        b.iter(|| {
            let x = view(black_box(&x), &[tokens, width]);
            let mut out = view_mut(&mut y, &[tokens, width]);
            layer.forward(x, x, x, &mut out, &mut scratch).unwrap();
        })
    });
    group.bench_function("candle", |b| {
        b.iter(|| p.forward(black_box(&xt), &xt, &xt).unwrap())
    });
    group.finish();
}

fn point_mlp(c: &mut Criterion, rng: &mut SplitMix64) {
    let (groups, size) = (64, 16);
    let params = [
        LinearParams::random(rng, 32, 3).unwrap(),
        LinearParams::random(rng, 64, 32).unwrap(),
    ];
    let x = rng.vec(groups * size * 3, 1.0);
    let xt = mirror::tensor(&x, &[groups, size, 3]).unwrap();
    let owned = params.each_ref().map(Owned::from);
    let net = nn::MiniPointNet::new(owned.each_ref().map(Owned::layer)).unwrap();
    let mut scratch = vec![0.0; net.scratch_len(size, groups)];
    let mut y = vec![0.0; groups * 64];
    let mut group = c.benchmark_group("point MLP 1024x3 -> 32 -> 64 + max-pool");
    group.bench_function("pvtrack-nn", |b| {
        b.iter(|| {
            let mut out = view_mut(&mut y, &[groups, 64]);
            net.forward(
                view(black_box(&x), &[groups, size, 3]),
                &mut out,
                &mut scratch,
            )
            .unwrap();
        })
    });
    group.bench_function("candle", |b| {
        b.iter(|| mirror::mini_pointnet(&params, black_box(&xt)).unwrap())
    });
    group.finish();
}

fn conv_stem(c: &mut Criterion, rng: &mut SplitMix64) {
    let (side, cin, cout) = (64, 3, 16);
    let x = rng.vec(side * side * cin, 1.0);
    let kernel = mirror::tensor(&rng.vec(cout * cin * 9, 0.3), &[cout, cin, 3, 3]).unwrap();
    let bias = rng.vec(cout, 0.1);
    let bias_t = mirror::tensor(&bias, &[1, cout, 1, 1]).unwrap();
    let hwio = values(&mirror::oihw_to_hwio(&kernel).unwrap());
    let conv = nn::Conv3x3::new(view(&hwio, &[3, 3, cin, cout]), view(&bias, &[cout]), 2).unwrap();
    // Each side gets its native layout: HWC for us, NCHW for candle.
    let nchw = mirror::hwc_to_nchw(&mirror::tensor(&x, &[side, side, cin]).unwrap()).unwrap();
    let half = side / 2;
    let mut y = vec![0.0; half * half * cout];
    let mut group = c.benchmark_group("conv stem 64x64x3 -> 3x3 s2 -> 32x32x16");
    group.bench_function("pvtrack-nn", |b| {
        b.iter(|| {
            let mut out = view_mut(&mut y, &[half, half, cout]);
            conv.forward(view(black_box(&x), &[side, side, cin]), &mut out)
                .unwrap();
        })
    });
    group.bench_function("candle", |b| {
        b.iter(|| {
            black_box(&nchw)
                .conv2d(&kernel, 1, 2, 1, 1)
                .unwrap()
                .broadcast_add(&bias_t)
                .unwrap()
        })
    });
    group.finish();
}

fn main() {
    // Single thread for candle's gemm and conv (read by candle's `get_num_threads`).
    std::env::set_var("RAYON_NUM_THREADS", "1");
    let mut c = Criterion::default().configure_from_args();
    let mut rng = SplitMix64::new(42);
    linear(&mut c, &mut rng);
    attention(&mut c, &mut rng);
    point_mlp(&mut c, &mut rng);
    conv_stem(&mut c, &mut rng);
    c.final_summary();
}
