//! Wall-clock cost of one `PvTracker::update` on this host, with seeded random weights (the cost
//! does not depend on the weights' values: fixed loop counts).
//!
//! `cargo run --release -p pvtrack-tracker --example pvtrack_update_timing`

use std::time::Instant;

use nalgebra::{Matrix3, Matrix3x4};
use pvtrack_geometry::{Box3, Calib, Point};
use pvtrack_nn::Weights;
use pvtrack_tracker::config::{
    NET_SEARCH_POINTS, NET_TEMPLATE_POINTS, SEARCH_IMAGE_SIDE, SEARCH_TOKENS, TEMPLATE_IMAGE_SIDE,
    TEMPLATE_TOKENS,
};
use pvtrack_tracker::network::{
    container_len, macs_per_frame, random_init, write_container, BranchInput, ModelConfig, Network,
    NetworkArena, Stages,
};
use pvtrack_tracker::pvtrack::{PvStorage, PvTracker, PvTrackerConfig};
use pvtrack_tracker::{Frame, ImageView, Odometry, SingleTracker};

#[repr(C, align(16))]
struct Aligned([u8; container_len()]);

/// A person at `(x, y)` among ground and wall points, about 30 000 points in all.
fn scene(x: f32, y: f32) -> Vec<Point> {
    let mut points = Vec::new();
    for ring in 0..24 {
        for k in 0..12 {
            let a = k as f32 * core::f32::consts::TAU / 12.0;
            let z = -1.7 + 0.07 * ring as f32;
            points.push(Point::new(x + 0.2 * a.cos(), y + 0.15 * a.sin(), z, 0.4));
        }
    }
    for i in 0..200 {
        for j in 0..150 {
            points.push(Point::new(
                -20.0 + 0.2 * i as f32,
                -15.0 + 0.2 * j as f32,
                -1.75,
                0.1,
            ));
        }
    }
    points
}

/// A 1242×375 camera looking along the LiDAR's +x (KITTI-like focal length).
fn calib() -> Calib {
    Calib {
        p2: Matrix3x4::new(
            721.5, 0.0, 609.6, 44.9, 0.0, 721.5, 172.9, 0.2, 0.0, 0.0, 1.0, 0.003,
        ),
        r0_rect: Matrix3::identity(),
        tr_velo_to_cam: Matrix3x4::new(
            0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0, -0.08, 1.0, 0.0, 0.0, -0.27,
        ),
    }
}

fn main() {
    let (width, height) = (1242u16, 375u16);
    let rgb: Vec<u8> = (0..width as usize * height as usize * 3)
        .map(|i| (i * 7 % 251) as u8)
        .collect();
    let calib = calib();
    for camera in [false, true] {
        let image = ImageView::new(width, height, &rgb).expect("image");
        time(camera.then_some((image, &calib)));
    }
}

fn time(camera: Option<(ImageView<'_>, &Calib)>) {
    let mut buf = Box::new(Aligned([0; container_len()]));
    let len = write_container(&mut buf.0, random_init(1)).expect("container");
    let weights = Weights::<ModelConfig>::open(&buf.0[..len]).expect("open");
    let network = Network::load(&weights).expect("load");
    let mut arena = Box::new(NetworkArena::new());
    println!(
        "sizes: PvTracker {} KiB, PvStorage {} KiB (of it NetworkArena {} KiB)",
        std::mem::size_of::<PvTracker<'_, '_>>() / 1024,
        std::mem::size_of::<PvStorage>() / 1024,
        std::mem::size_of::<NetworkArena>() / 1024
    );
    time_forward(&network, &mut arena);
    let mut storage = Box::new(PvStorage::new());
    let mut tracker = PvTracker::new(network, &mut storage, PvTrackerConfig::DEFAULT);

    let scans: Vec<Vec<Point>> = (0..20).map(|t| scene(6.0, 0.05 * t as f32)).collect();
    let frame = |t: usize| Frame {
        points: &scans[t % scans.len()],
        image: camera.map(|c| c.0),
        calib: camera.map(|c| c.1),
        timestamp_us: t as u64 * 100_000,
    };
    tracker
        .init(&frame(0), Box3::new([6.0, 0.0, -0.9], 0.5, 0.6, 1.7, 0.0))
        .expect("init");
    let odometry = Odometry::default();
    for t in 1..10 {
        tracker.update(&frame(t), Some(&odometry));
    }
    let runs = 200;
    let start = Instant::now();
    for t in 0..runs {
        std::hint::black_box(tracker.update(&frame(t), Some(&odometry)));
    }
    let per = start.elapsed().as_secs_f64() / runs as f64;
    println!(
        "PvTracker::update ({}): {:.2} ms per scan ({} points), {:.1} fps; network {:.2} M MACs/frame",
        if camera.is_some() { "points + camera" } else { "points only" },
        per * 1e3,
        scans[0].len(),
        1.0 / per,
        macs_per_frame() as f64 / 1e6
    );
}

/// The network's forward pass alone, both modalities, on a synthetic input.
fn time_forward(network: &Network<'_>, arena: &mut NetworkArena) {
    let cloud = |n: usize, spread: f32| -> Vec<Point> {
        (0..n)
            .map(|i| {
                let t = i as f32 * 0.618;
                Point::new(spread * t.sin(), (1.7 * t).cos(), (t * 0.37) % 1.0, 0.0)
            })
            .collect()
    };
    let (search, template) = (
        cloud(NET_SEARCH_POINTS, 2.0),
        cloud(NET_TEMPLATE_POINTS, 1.0),
    );
    let cells = |n: usize, m: usize| -> Vec<u16> { (0..n).map(|i| (i % m) as u16).collect() };
    let search_cells = cells(NET_SEARCH_POINTS, SEARCH_TOKENS);
    let template_cells = cells(NET_TEMPLATE_POINTS, TEMPLATE_TOKENS);
    let search_image = vec![0.1f32; SEARCH_IMAGE_SIDE * SEARCH_IMAGE_SIDE * 3];
    let template_image = vec![0.2f32; TEMPLATE_IMAGE_SIDE * TEMPLATE_IMAGE_SIDE * 3];
    let s = BranchInput {
        points: &search,
        cells: &search_cells,
        image: Some(&search_image),
    };
    let t = BranchInput {
        points: &template,
        cells: &template_cells,
        image: Some(&template_image),
    };
    let runs = 200;
    let start = Instant::now();
    for _ in 0..runs {
        std::hint::black_box(
            network
                .forward(&s, &t, Stages::ALL, arena)
                .expect("forward"),
        );
    }
    let per = start.elapsed().as_secs_f64() / runs as f64;
    println!(
        "Network::forward: {:.2} ms per frame ({:.2} GMAC/s)",
        per * 1e3,
        macs_per_frame() as f64 / per / 1e9
    );
}
