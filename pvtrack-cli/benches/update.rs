//! One `PvTracker::update` on a representative frame, and the network forward in `pvtrack-nn`
//! against candle (pvtrack-train's mirror) on the same weights and inputs, single thread.
//!
//! The frame is `pvtrack bench`'s simulated robot scene (open-field, seed 7, VLP-16 scan,
//! 640×480 camera, N_s = 1024): the tracker is started on frame 0 and tracks frames 1–9, then
//! frame 10 is updated over and over (without odometry, so the region stays on the person).
//! The weights are the shipped model when `models/pvtrack.pvw` exists, else seeded random-init
//! weights (the same cost to run; printed at start).
//!
//! Run: `cargo bench -p pvtrack-cli --bench update -- --warm-up-time 1 --measurement-time 3`

use std::hint::black_box;

use criterion::Criterion;
use pvtrack_cli::bench::{bench_model, robot_scene};
use pvtrack_geometry::Point;
use pvtrack_tracker::network::{BranchInput, NetworkArena, Stages};
use pvtrack_tracker::pvtrack::{PvStorage, PvTracker, PvTrackerConfig};
use pvtrack_tracker::SingleTracker;
use pvtrack_train::network::{BranchKind, BranchTensors, CandleNetwork};

/// The frame timed (the ones before it are tracked once, to reach a steady state).
const FRAME: usize = 10;

type OwnedBranch = (Vec<Point>, Vec<u16>, Option<Vec<f32>>);

fn view(o: &OwnedBranch) -> BranchInput<'_> {
    BranchInput {
        points: &o.0,
        cells: &o.1,
        image: o.2.as_deref(),
    }
}

fn main() {
    // Single thread for candle's gemm and conv (read by candle's `get_num_threads`); ours never
    // spawns threads.
    std::env::set_var("RAYON_NUM_THREADS", "1");
    let mut c = Criterion::default().configure_from_args();
    let scene = robot_scene(FRAME + 1).expect("simulate the scene");
    let (model, name) = bench_model(None).expect("load the model");
    eprintln!("update bench: weights {name}");

    let mut storage = Box::new(PvStorage::new());
    let mut tracker = Box::new(PvTracker::new(
        model.network().expect("the model loads"),
        &mut storage,
        PvTrackerConfig::DEFAULT,
    ));
    let frames = &scene.frames;
    tracker
        .init(&frames[0].frame(&scene.calib), scene.init)
        .expect("init");
    for f in &frames[1..FRAME] {
        tracker.update(&f.frame(&scene.calib), f.odometry.as_ref());
    }
    let frame = frames[FRAME].frame(&scene.calib);
    assert!(frame.image.is_some(), "the frame has its camera image");

    // The network's inputs as the first update of that frame prepares them (copied, so the
    // forward benches see the same inputs however many updates criterion runs).
    tracker.prepare(&frame, None).expect("initialised");
    let (search, template) = tracker.inputs();
    let own = |b: &BranchInput<'_>| {
        (
            b.points.to_vec(),
            b.cells.to_vec(),
            b.image.map(<[f32]>::to_vec),
        )
    };
    let (search_owned, template_owned) = (own(&search), own(&template));
    let (search, template) = (view(&search_owned), view(&template_owned));

    c.bench_function(
        "PvTracker::update (sim robot, VLP-16 + 640x480 camera, N_s 1024)",
        |b| b.iter(|| tracker.update(black_box(&frame), None)),
    );

    let network = model.network().expect("the model loads");
    let mut forward_arena = Box::new(NetworkArena::new());
    let candle = CandleNetwork::from_container(model.bytes()).expect("candle loads the model");
    let search_t = BranchTensors::prepare(&search, BranchKind::Search, true).unwrap();
    let template_t = BranchTensors::prepare(&template, BranchKind::Template, true).unwrap();
    let ours = network
        .forward(&search, &template, Stages::ALL, &mut forward_arena)
        .unwrap();
    let theirs = candle
        .forward_prepared(&search_t, &template_t, Stages::ALL)
        .unwrap()
        .proposals()
        .unwrap();
    let worst = ours
        .iter()
        .zip(&theirs)
        .flat_map(|(a, b)| {
            let d = |x: f32, y: f32| (x - y).abs();
            [
                d(a.center[0], b.center[0]),
                d(a.center[1], b.center[1]),
                d(a.center[2], b.center[2]),
                d(a.yaw, b.yaw),
                d(a.score, b.score),
            ]
        })
        .fold(0.0f32, f32::max);
    eprintln!("update bench: ours vs candle proposals differ by at most {worst:.2e}");

    let mut group = c.benchmark_group("network forward (same weights and inputs, one thread)");
    group.bench_function("pvtrack-nn Network::forward", |b| {
        b.iter(|| {
            network
                .forward(
                    black_box(&search),
                    black_box(&template),
                    Stages::ALL,
                    &mut forward_arena,
                )
                .unwrap()
        })
    });
    group.bench_function("candle CandleNetwork::forward_prepared", |b| {
        b.iter(|| {
            candle
                .forward_prepared(black_box(&search_t), black_box(&template_t), Stages::ALL)
                .unwrap()
        })
    });
    group.finish();
    c.final_summary();
}
