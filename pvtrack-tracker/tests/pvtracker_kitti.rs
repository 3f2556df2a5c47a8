//! The tracking loop and the token-grid projection on a real KITTI frame (object 000000, one
//! pedestrian), with seeded random weights: mechanics on real geometry, not accuracy.

#[path = "network_support.rs"]
mod network_support;

use std::path::PathBuf;

use nalgebra::{Matrix3, Matrix3x4};
use network_support::seeded_weights;
use pvtrack_geometry::{Box3, Calib, Point, Vec3};
use pvtrack_nn::Weights;
use pvtrack_tracker::network::view::View;
use pvtrack_tracker::network::{ModelConfig, Network, NO_CELL};
use pvtrack_tracker::pvtrack::{PvStorage, PvTracker, PvTrackerConfig};
use pvtrack_tracker::{Frame, ImageView, Odometry, SingleTracker, TrackState};

/// `pvtrack_std::data_dir::require`, which this crate cannot depend on: the shared data path
/// `rel`, or `None` after printing SKIPPED (a panic under `CI`).
fn require(rel: &str) -> Option<PathBuf> {
    let root = std::env::var_os("PVTRACK_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data"));
    let p = root.join(rel);
    if p.exists() {
        return Some(p);
    }
    let msg = format!("real data missing: {}", p.display());
    if std::env::var_os("CI").is_some() {
        panic!("{msg}");
    }
    eprintln!("SKIPPED: {msg}");
    None
}

fn numbers(line: &str) -> Vec<f32> {
    line.split_whitespace()
        .skip(1)
        .map(|v| v.parse().expect("calib number"))
        .collect()
}

fn read_calib(path: &PathBuf) -> Calib {
    let text = std::fs::read_to_string(path).unwrap();
    let row = |key: &str| {
        numbers(
            text.lines()
                .find(|l| l.starts_with(key))
                .unwrap_or_else(|| panic!("{}: no {key}", path.display())),
        )
    };
    Calib {
        p2: Matrix3x4::from_row_slice(&row("P2:")),
        r0_rect: Matrix3::from_row_slice(&row("R0_rect:")),
        tr_velo_to_cam: Matrix3x4::from_row_slice(&row("Tr_velo_to_cam:")),
    }
}

fn read_scan(path: &PathBuf) -> Vec<Point> {
    std::fs::read(path)
        .unwrap()
        .chunks_exact(16)
        .map(|c| {
            let f = |i: usize| f32::from_le_bytes([c[i], c[i + 1], c[i + 2], c[i + 3]]);
            Point::new(f(0), f(4), f(8), f(12))
        })
        .collect()
}

/// The label's pedestrian in the LiDAR frame, the Open3DSOT way (R_rect ignored).
fn pedestrian(calib: &Calib) -> Box3 {
    // h w l, bottom centre x y z (camera), rotation_y, from label_2/000000.txt.
    let (h, w, l) = (1.89, 0.48, 1.20);
    let bottom = Vec3::new(1.84, 1.47, 8.41);
    let centre = calib
        .cam_to_velo()
        .transform_point(&Vec3::new(bottom.x, bottom.y - h / 2.0, bottom.z).into());
    let yaw = -0.01 - core::f32::consts::FRAC_PI_2;
    Box3::new([centre.x, centre.y, centre.z], w, l, h, yaw)
}

struct Kitti {
    scan: Vec<Point>,
    calib: Calib,
    target: Box3,
}

fn load() -> Option<Kitti> {
    let base = "kitti/object/training";
    let scan = read_scan(&require(&format!("{base}/velodyne/000000.bin"))?);
    let calib = read_calib(&require(&format!("{base}/calib/000000.txt"))?);
    let target = pedestrian(&calib);
    Some(Kitti {
        scan,
        calib,
        target,
    })
}

#[test]
fn pedestrian_points_fall_in_the_camera_grid_around_its_2d_box() {
    let Some(k) = load() else { return };
    let inside: Vec<Point> = k
        .scan
        .iter()
        .filter(|p| k.target.contains(p, 1.0, 0.0))
        .map(|p| k.target.to_local(p))
        .collect();
    assert!(inside.len() > 100, "{} pedestrian points", inside.len());
    let view_box = Box3 {
        center: [0.0; 3],
        yaw: 0.0,
        ..k.target.enlarged(1.25, 0.6)
    };
    let view = View::camera(&k.calib, &view_box, &k.target.pose()).expect("in front");
    let rect = view.rect().unwrap();
    // The view box holds the person, so its crop holds the labelled 2D box (712, 143, 811, 308).
    let slack = 10.0;
    assert!(
        rect.left <= 712.4 + slack && rect.top <= 143.0 + slack,
        "{rect:?}"
    );
    assert!(
        rect.right >= 810.7 - slack && rect.bottom >= 307.9 - slack,
        "{rect:?}"
    );
    let cells: Vec<u16> = inside.iter().map(|p| view.cell(&view_box, p, 8)).collect();
    assert!(
        cells.iter().all(|&c| c != NO_CELL),
        "every person point has a cell"
    );
    let mut used = cells.clone();
    used.sort();
    used.dedup();
    assert!(used.len() >= 6, "the person spans several cells: {used:?}");
}

#[test]
fn tracks_the_real_pedestrian_without_nan() {
    let Some(k) = load() else { return };
    let (buf, len) = seeded_weights(31);
    let weights = Weights::<ModelConfig>::open(&buf.0[..len]).unwrap();
    let rgb = vec![128u8; 1242 * 375 * 3];
    for camera in [true, false] {
        let network = Network::load(&weights).unwrap();
        let mut storage = Box::new(PvStorage::new());
        let mut tracker = PvTracker::new(network, &mut storage, PvTrackerConfig::DEFAULT);
        let frame = |t: u64| Frame {
            points: &k.scan,
            image: camera.then(|| ImageView::new(1242, 375, &rgb).unwrap()),
            calib: camera.then_some(&k.calib),
            timestamp_us: t * 100_000,
        };
        tracker.init(&frame(0), k.target).unwrap();
        let mut tracking = 0;
        for t in 1..8 {
            let out = tracker.update(&frame(t), Some(&Odometry::default()));
            let b = out.bbox;
            assert!(
                b.center.iter().chain([&b.yaw]).all(|v| v.is_finite()),
                "{out:?}"
            );
            // A box never leaves the search region it was found in.
            let moved = pvtrack_geometry::center_distance(&b, &k.target);
            assert!(moved < 2.0 * t as f32 + 3.0, "{moved} m after {t} scans");
            tracking += (out.state == TrackState::Tracking) as usize;
        }
        println!("camera {camera}: {tracking}/7 scans Tracking");
    }
}

#[test]
fn human_prior_accepts_the_real_pedestrian_and_rejects_a_wall() {
    use pvtrack_tracker::pvtrack::{person_sized, Sight};
    let Some(path) = require("kitti/gt_database/0_Pedestrian_0.bin") else {
        return;
    };
    let person = read_scan(&path);
    assert_eq!(person.len(), 377);
    // Box-local, z from 0 (feet) up: centre the footprint.
    let n = person.len() as f32;
    let (mx, my) = (
        person.iter().map(|p| p.x).sum::<f32>() / n,
        person.iter().map(|p| p.y).sum::<f32>() / n,
    );
    let centre = [mx, my, 0.9];
    assert!(
        person_sized(&person, &centre, 0.0, &Sight::UNBOUNDED),
        "the real pedestrian"
    );
    // Standing on ground: the ground is not counted as the person.
    let mut on_ground = person.clone();
    for i in 0..30 {
        for j in 0..30 {
            let (x, y) = (mx - 1.5 + 0.1 * i as f32, my - 1.5 + 0.1 * j as f32);
            on_ground.push(Point::new(x, y, -0.05, 0.1));
        }
    }
    assert!(
        person_sized(&on_ground, &centre, 0.0, &Sight::UNBOUNDED),
        "on the ground"
    );
    // A partial scan (a dozen points of the legs) only has to respect the upper limits.
    let legs: Vec<Point> = person
        .iter()
        .filter(|p| p.z > 0.3 && p.z < 1.0)
        .step_by(5)
        .take(12)
        .copied()
        .collect();
    assert!(
        person_sized(&legs, &centre, 0.0, &Sight::UNBOUNDED),
        "partial"
    );
    // A wall 2 m wide and 2 m tall is not a person.
    let wall: Vec<Point> = (0..400)
        .map(|i| {
            Point::new(
                0.0,
                -1.0 + 0.1 * (i % 20) as f32,
                0.1 * (i / 20) as f32,
                0.2,
            )
        })
        .collect();
    assert!(
        !person_sized(&wall, &[0.0, 0.0, 1.0], 0.0, &Sight::UNBOUNDED),
        "a wall"
    );
    assert!(
        !person_sized(&[], &centre, 0.0, &Sight::UNBOUNDED),
        "no support"
    );
}
