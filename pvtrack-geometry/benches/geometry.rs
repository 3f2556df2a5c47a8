//! Host timings of the per-frame geometry, at the tracker's sizes.
//!
//! `cargo bench -p pvtrack-geometry --bench geometry`

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use pvtrack_geometry::config::{SEARCH_POINTS, TEMPLATE_POINTS};
use pvtrack_geometry::crop::{crop_search_region, resample};
use pvtrack_geometry::neighbors::{ball_query, idw3, knn};
use pvtrack_geometry::sampling::farthest_point_sample;
use pvtrack_geometry::{iou_3d, Box3, Point};

/// A deterministic cloud: `n` points spread over a `side`-metre cube at `centre`.
fn cloud(n: usize, centre: [f32; 3], side: f32) -> Vec<Point> {
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / (1u64 << 24) as f32 - 0.5
    };
    (0..n)
        .map(|_| {
            Point::new(
                centre[0] + side * next(),
                centre[1] + side * next(),
                centre[2] + side * next(),
                0.5,
            )
        })
        .collect()
}

fn sampling(c: &mut Criterion) {
    let search = cloud(SEARCH_POINTS, [0.0; 3], 4.0);
    let template = cloud(TEMPLATE_POINTS, [0.0; 3], 2.0);
    let mut scratch = vec![0.0f32; SEARCH_POINTS];
    c.bench_function("fps 1024 -> 64", |b| {
        let mut out = [0usize; 64];
        b.iter(|| farthest_point_sample(black_box(&search), &mut scratch, &mut out))
    });
    c.bench_function("fps 512 -> 32", |b| {
        let mut out = [0usize; 32];
        b.iter(|| farthest_point_sample(black_box(&template), &mut scratch, &mut out))
    });
}

fn neighbours(c: &mut Criterion) {
    let search = cloud(SEARCH_POINTS, [0.0; 3], 4.0);
    let centres: Vec<Point> = search.iter().step_by(16).copied().collect();
    c.bench_function("knn k=16 for 64 centres over 1024", |b| {
        let (mut idx, mut d2) = ([0usize; 16], [0.0f32; 16]);
        b.iter(|| {
            for centre in &centres {
                knn(black_box(&search), centre, &mut idx, &mut d2).unwrap();
            }
        })
    });
    c.bench_function("ball query r=0.3 k=16 for 64 centres over 1024", |b| {
        let mut idx = [0usize; 16];
        b.iter(|| {
            for centre in &centres {
                ball_query(black_box(&search), centre, 0.3, &mut idx).unwrap();
            }
        })
    });
    c.bench_function("idw3 for 1024 points over 64 centres", |b| {
        b.iter(|| {
            for p in &search {
                black_box(idw3(black_box(&centres), p).unwrap());
            }
        })
    });
}

fn crops(c: &mut Criterion) {
    // KITTI-sized scan (≈ 115 k points), most far from the person.
    let scan = cloud(120_000, [0.0, 0.0, 0.0], 80.0);
    let person = Box3::new([8.75, -1.8, -0.6], 0.48, 1.2, 1.89, 0.2);
    let mut region = vec![Point::default(); 8192];
    c.bench_function("search crop over 120k points", |b| {
        b.iter(|| crop_search_region(black_box(&scan), &person, &mut region))
    });
    let many = cloud(4000, [0.0; 3], 4.0);
    let mut out = vec![Point::default(); SEARCH_POINTS];
    c.bench_function("resample 4000 -> 1024", |b| {
        b.iter(|| resample(black_box(&many), &mut out))
    });
}

fn overlap(c: &mut Criterion) {
    let a = Box3::new([8.75, -1.8, -0.6], 0.48, 1.2, 1.89, 0.2);
    let b = Box3::new([8.9, -1.7, -0.5], 0.5, 1.1, 1.8, 0.9);
    c.bench_function("iou_3d rotated pair", |bench| {
        bench.iter(|| iou_3d(black_box(&a), black_box(&b)))
    });
}

criterion_group!(benches, sampling, neighbours, crops, overlap);
criterion_main!(benches);
