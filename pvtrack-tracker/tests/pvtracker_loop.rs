//! The tracking loop's mechanics with seeded random weights (no trained model yet): it never
//! panics and never answers NaN, goes Lost without points and leaves Lost when they return,
//! skips the camera cleanly, and is deterministic. Accuracy is not tested here.

#[path = "network_support.rs"]
mod network_support;

use nalgebra::{Matrix3, Matrix3x4};
use network_support::seeded_weights;
use pvtrack_geometry::{Box3, Calib, Point};
use pvtrack_nn::Weights;
use pvtrack_tracker::network::{ModelConfig, Network};
use pvtrack_tracker::pvtrack::{Ablation, PvStorage, PvTracker, PvTrackerConfig};
use pvtrack_tracker::{
    Frame, ImageView, Odometry, SingleTracker, TrackError, TrackOutput, TrackState,
};

const WIDTH: u16 = 320;
const HEIGHT: u16 = 240;

/// A camera looking along the LiDAR's +x, 200 px focal length.
fn calib() -> Calib {
    Calib {
        p2: Matrix3x4::new(
            200.0, 0.0, 160.0, 0.0, 0.0, 200.0, 120.0, 0.0, 0.0, 0.0, 1.0, 0.0,
        ),
        r0_rect: Matrix3::identity(),
        tr_velo_to_cam: Matrix3x4::new(
            0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0,
        ),
    }
}

fn image() -> Vec<u8> {
    (0..WIDTH as usize * HEIGHT as usize)
        .flat_map(|i| {
            let (x, y) = (i % WIDTH as usize, i / WIDTH as usize);
            [(x % 256) as u8, (y % 256) as u8, ((x * y) % 256) as u8]
        })
        .collect()
}

/// A person (a column of rings) at `(x, y)`, the ground, and a wall behind.
fn scene(x: f32, y: f32) -> Vec<Point> {
    let mut points = Vec::new();
    for ring in 0..24 {
        let z = -1.7 + 0.07 * ring as f32;
        for k in 0..12 {
            let a = k as f32 * core::f32::consts::TAU / 12.0;
            points.push(Point::new(x + 0.2 * a.cos(), y + 0.15 * a.sin(), z, 0.4));
        }
    }
    points.extend(network_support::flat_ground());
    for i in 0..60 {
        for j in 0..10 {
            points.push(Point::new(
                13.0,
                -3.0 + 0.1 * i as f32,
                -1.7 + 0.2 * j as f32,
                0.2,
            ));
        }
    }
    points
}

fn person_box(x: f32, y: f32) -> Box3 {
    Box3::new([x, y, -0.9], 0.5, 0.6, 1.7, 0.0)
}

struct Setup {
    weights: (Box<network_support::Aligned>, usize),
}

impl Setup {
    fn new(seed: u64) -> Self {
        Self {
            weights: seeded_weights(seed),
        }
    }

    fn with<R>(&self, config: PvTrackerConfig, run: impl FnOnce(&mut PvTracker<'_, '_>) -> R) -> R {
        let (buf, len) = &self.weights;
        let weights = Weights::<ModelConfig>::open(&buf.0[..*len]).unwrap();
        let network = Network::load(&weights).unwrap();
        let mut storage = Box::new(PvStorage::new());
        let mut tracker = PvTracker::new(network, &mut storage, config);
        run(&mut tracker)
    }
}

fn frame<'a>(
    points: &'a [Point],
    rgb: Option<&'a [u8]>,
    calib: Option<&'a Calib>,
    t: u64,
) -> Frame<'a> {
    Frame {
        points,
        image: rgb.map(|b| ImageView::new(WIDTH, HEIGHT, b).unwrap()),
        calib,
        timestamp_us: t * 100_000,
    }
}

fn assert_sane(out: &TrackOutput) {
    let b = out.bbox;
    let fields = [b.center[0], b.center[1], b.center[2], b.w, b.l, b.h, b.yaw];
    assert!(fields.iter().all(|v| v.is_finite()), "{out:?}");
    assert!((0.0..=1.0).contains(&out.confidence), "{out:?}");
}

/// Tracks a person walking along +y for `n` scans; the outputs.
fn walk(tracker: &mut PvTracker<'_, '_>, camera: bool, n: u64) -> Vec<TrackOutput> {
    let rgb = image();
    walk_seeing(tracker, camera.then_some(&rgb[..]), n)
}

/// [`walk`] with this camera frame on every scan (`None`: no camera).
fn walk_seeing(tracker: &mut PvTracker<'_, '_>, rgb: Option<&[u8]>, n: u64) -> Vec<TrackOutput> {
    let cal = calib();
    let cal = rgb.map(|_| &cal);
    let first = scene(6.0, 0.0);
    tracker
        .init(&frame(&first, rgb, cal, 0), person_box(6.0, 0.0))
        .unwrap();
    (1..=n)
        .map(|t| {
            let y = 0.1 * t as f32;
            let points = scene(6.0, y);
            let out = tracker.update(&frame(&points, rgb, cal, t), Some(&Odometry::default()));
            assert_sane(&out);
            out
        })
        .collect()
}

#[test]
fn runs_with_and_without_camera_deterministically() {
    let setup = Setup::new(21);
    let with_camera = setup.with(PvTrackerConfig::DEFAULT, |t| walk(t, true, 8));
    let without_camera = setup.with(PvTrackerConfig::DEFAULT, |t| walk(t, false, 8));
    assert_ne!(
        with_camera, without_camera,
        "the camera crop reaches the network"
    );
    for camera in [true, false] {
        let a = setup.with(PvTrackerConfig::DEFAULT, |t| walk(t, camera, 8));
        let b = setup.with(PvTrackerConfig::DEFAULT, |t| walk(t, camera, 8));
        assert_eq!(a, b, "deterministic (camera: {camera})");
        println!(
            "camera {camera}: {:?}",
            a.iter()
                .map(|o| (o.state, o.confidence, o.bbox.center))
                .collect::<Vec<_>>()
        );
    }
}

#[test]
fn update_before_init_is_lost_and_bad_box_is_refused() {
    let setup = Setup::new(22);
    setup.with(PvTrackerConfig::DEFAULT, |t| {
        let points = scene(6.0, 0.0);
        let out = t.update(&frame(&points, None, None, 1), None);
        assert_eq!(out.state, TrackState::Lost);
        assert_sane(&out);
        let bad = Box3::new([f32::NAN, 0.0, 0.0], 0.5, 0.6, 1.7, 0.0);
        assert_eq!(
            t.init(&frame(&points, None, None, 0), bad),
            Err(TrackError::InvalidBox)
        );
        // Finite but past any sensor (the box `cargo fuzz run tracker` found), or too big.
        for far in [
            Box3::new([2.0, 0.0, -1.7e38], 0.6, 0.8, 1.7, 0.0),
            Box3::new([1001.0, 0.0, -0.9], 0.6, 0.8, 1.7, 0.0),
            Box3::new([6.0, 0.0, -0.9], 0.6, 25.0, 1.7, 0.0),
        ] {
            assert_eq!(
                t.init(&frame(&points, None, None, 0), far),
                Err(TrackError::OutOfReach),
                "{far:?}"
            );
        }
    });
}

#[test]
fn empty_and_nan_scans_never_give_nan() {
    let setup = Setup::new(23);
    setup.with(PvTrackerConfig::DEFAULT, |t| {
        let nan = vec![Point::new(f32::NAN, f32::NAN, f32::NAN, f32::NAN); 5000];
        let (rgb, cal) = (image(), calib());
        t.init(&frame(&[], None, None, 0), person_box(6.0, 0.0))
            .unwrap();
        for k in 1..10 {
            let points: &[Point] = if k % 2 == 0 { &nan } else { &[] };
            let out = t.update(&frame(points, Some(&rgb), Some(&cal), k), None);
            assert_sane(&out);
            assert_ne!(out.state, TrackState::Tracking, "nothing to track");
        }
    });
}

#[test]
fn thirty_empty_scans_go_lost_then_recover() {
    let setup = Setup::new(24);
    let config = PvTrackerConfig::DEFAULT;
    setup.with(config, |t| {
        let _ = walk(t, true, 3);
        let mut states = Vec::new();
        for k in 4..34 {
            let out = t.update(&frame(&[], None, None, k), Some(&Odometry::default()));
            assert_sane(&out);
            states.push(out.state);
        }
        assert!(!states.contains(&TrackState::Tracking), "{states:?}");
        assert_eq!(states[0], TrackState::Compensating, "{states:?}");
        let lost = states.iter().filter(|s| **s == TrackState::Lost).count();
        // Lost once more than `max_missing` scans in a row were missed, and from then on.
        assert!(
            lost >= 30 - config.anti_shake.max_missing as usize - 1,
            "{states:?}"
        );
        let first_lost = states.iter().position(|s| *s == TrackState::Lost).unwrap();
        assert!(states[first_lost..].iter().all(|s| *s == TrackState::Lost));
        // The person is back: the tracker must leave Lost once responses return.
        let (rgb, cal) = (image(), calib());
        let back = (34..44).map(|k| {
            let points = scene(6.0, 0.3);
            t.update(&frame(&points, Some(&rgb), Some(&cal), k), None)
        });
        let back: Vec<_> = back.collect();
        back.iter().for_each(assert_sane);
        assert!(
            back.iter().any(|o| o.state == TrackState::Tracking),
            "{:?}",
            back.iter()
                .map(|o| (o.state, o.confidence))
                .collect::<Vec<_>>()
        );
    });
}

#[test]
fn target_leaving_the_camera_view_is_handled() {
    let setup = Setup::new(25);
    setup.with(PvTrackerConfig::DEFAULT, |t| {
        let (rgb, cal) = (image(), calib());
        let start = scene(3.0, 0.0);
        t.init(
            &frame(&start, Some(&rgb), Some(&cal), 0),
            person_box(3.0, 0.0),
        )
        .unwrap();
        // The person walks past the robot and behind the camera (x < 0).
        for k in 1..30 {
            let x = 3.0 - 0.25 * k as f32;
            let points = scene(x, 0.5);
            let out = t.update(&frame(&points, Some(&rgb), Some(&cal), k), None);
            assert_sane(&out);
        }
    });
}

#[test]
fn every_ablation_runs() {
    let setup = Setup::new(21);
    let off = |f: fn(&mut Ablation)| {
        let mut a = Ablation::NONE;
        f(&mut a);
        PvTrackerConfig {
            ablation: a,
            ..PvTrackerConfig::DEFAULT
        }
    };
    let configs = [
        off(|a| a.image = false),
        off(|a| a.points = false),
        off(|a| a.spvt = false),
        off(|a| a.priors = false),
    ];
    let full = setup.with(PvTrackerConfig::DEFAULT, |t| walk(t, true, 5));
    for config in configs {
        let outs = setup.with(config, |t| walk(t, true, 5));
        assert_eq!(outs.len(), 5);
        let confidences = |o: &[TrackOutput]| {
            o.iter()
                .map(|o| (o.confidence, o.bbox.center))
                .collect::<Vec<_>>()
        };
        assert_ne!(
            confidences(&outs),
            confidences(&full),
            "{:?} changes something",
            config.ablation
        );
    }
}

#[test]
fn tilted_and_broken_odometry_stay_finite() {
    let setup = Setup::new(27);
    setup.with(PvTrackerConfig::DEFAULT, |t| {
        let first = scene(6.0, 0.0);
        t.init(&frame(&first, None, None, 0), person_box(6.0, 0.0))
            .unwrap();
        let odometries = [
            Odometry {
                vx: 0.5,
                roll: 0.2,
                pitch: -0.15,
                ..Odometry::default()
            },
            Odometry {
                vx: f32::NAN,
                yaw_rate: f32::INFINITY,
                ..Odometry::default()
            },
            Odometry {
                yaw_rate: 0.5,
                ..Odometry::default()
            },
        ];
        for (k, odom) in odometries.iter().cycle().take(9).enumerate() {
            let points = scene(6.0 - 0.05 * k as f32, 0.0);
            let out = t.update(&frame(&points, None, None, k as u64 + 1), Some(odom));
            assert_sane(&out);
        }
    });
}

/// Walks 3 scans at y = 0, misses 12 scans, then the person stands at y = 3 m: outside the
/// ordinary region (half width 2.3 m), inside the region anti-shake has grown.
fn reappear_aside(tracker: &mut PvTracker<'_, '_>) -> Vec<TrackState> {
    let _ = walk(tracker, false, 3);
    for k in 4..16 {
        let out = tracker.update(&frame(&[], None, None, k), None);
        assert_ne!(out.state, TrackState::Tracking);
    }
    let aside = scene(6.0, 3.0);
    (16..21)
        .map(|k| {
            let out = tracker.update(&frame(&aside, None, None, k), None);
            assert_sane(&out);
            out.state
        })
        .collect()
}

/// The defaults with the winning proposal answered alone (no blending).
const UNBLENDED: PvTrackerConfig = PvTrackerConfig {
    blend_radius: 0.0,
    ..PvTrackerConfig::DEFAULT
};

#[test]
fn anti_shake_grows_the_region_to_refind_the_person() {
    let setup = Setup::new(21);
    // Seeded weights scatter their proposals at random: blending them would only move the
    // walk (and so the carry) at random. This is about the region, so the winner alone.
    let with = setup.with(UNBLENDED, reappear_aside);
    assert!(with.contains(&TrackState::Tracking), "{with:?}");
    let mut ablation = Ablation::NONE;
    ablation.anti_shake = false;
    let config = PvTrackerConfig {
        ablation,
        ..UNBLENDED
    };
    let without = setup.with(config, reappear_aside);
    assert!(!without.contains(&TrackState::Tracking), "{without:?}");
}

/// The heading follows the walking direction by `walk_gain` (here 1: all the way), from the
/// velocity of the confident boxes so far; with gain 0 (and `yaw_gain` 0) it never moves.
#[test]
fn heading_turns_toward_the_walking_direction() {
    let setup = Setup::new(26);
    let still = PvTrackerConfig {
        walk_gain: 0.0,
        ..PvTrackerConfig::DEFAULT
    };
    let outputs = setup.with(still, |t| walk(t, true, 8));
    assert!(outputs.iter().all(|o| o.bbox.yaw == 0.0), "{outputs:?}");

    let follow = PvTrackerConfig {
        walk_gain: 1.0,
        ..PvTrackerConfig::DEFAULT
    };
    let outputs = setup.with(follow, |t| walk(t, true, 8));
    // The history starts at the first update (init resets it).
    let mut found = Vec::new();
    let mut checked = 0;
    for out in &outputs {
        if out.state != TrackState::Tracking {
            continue;
        }
        found.push(out.bbox.center_vec());
        let history = &found[found.len().saturating_sub(10)..];
        if history.len() < 2 {
            continue;
        }
        let step = (history[history.len() - 1] - history[0]) / (history.len() - 1) as f32;
        if (step.x * step.x + step.y * step.y).sqrt() > 0.4 * 0.1 {
            let walking = step.y.atan2(step.x);
            let error = pvtrack_geometry::wrap_angle(out.bbox.yaw - walking).abs();
            assert!(
                error < 1e-4,
                "heading {} vs walking {walking}",
                out.bbox.yaw
            );
            checked += 1;
        }
    }
    assert!(
        checked > 0,
        "no scan walked fast enough to check: {outputs:?}"
    );
}

/// Blending moves the answered centre off the winning proposal (the seeded weights scatter
/// several proposals over the person) but never the confidence, which stays the winner's.
#[test]
fn blending_moves_the_centre_not_the_confidence() {
    let setup = Setup::new(21);
    let blended = setup.with(PvTrackerConfig::DEFAULT, |t| walk(t, true, 5));
    let winner = setup.with(UNBLENDED, |t| walk(t, true, 5));
    assert_eq!(blended.len(), 5);
    // The first update starts from the same state, so it has the same winner.
    assert_eq!(blended[0].confidence, winner[0].confidence);
    assert_eq!(blended[0].state, winner[0].state);
    let centres = |o: &[TrackOutput]| o.iter().map(|o| o.bbox.center).collect::<Vec<_>>();
    assert_ne!(centres(&blended), centres(&winner));
    for out in &blended {
        assert_sane(out);
    }
}

/// A camera frame too flat to show anything (a dark night: grey levels 10–13) is not fed to
/// the network: the tracker runs as without a camera. With the gate off it reaches the network.
#[test]
fn a_dark_camera_frame_counts_as_none() {
    let setup = Setup::new(21);
    let dark: Vec<u8> = (0..WIDTH as usize * HEIGHT as usize * 3)
        .map(|i| 10 + (i % 4) as u8)
        .collect();
    let blind = setup.with(PvTrackerConfig::DEFAULT, |t| walk_seeing(t, None, 6));
    let gated = setup.with(PvTrackerConfig::DEFAULT, |t| walk_seeing(t, Some(&dark), 6));
    assert_eq!(gated, blind);
    // A threshold of 0 (or NaN) gates nothing.
    for threshold in [0.0, f32::NAN] {
        let ungated = PvTrackerConfig {
            min_image_contrast: threshold,
            ..PvTrackerConfig::DEFAULT
        };
        let seen = setup.with(ungated, |t| walk_seeing(t, Some(&dark), 6));
        assert_ne!(
            seen, blind,
            "the dark frame reaches the network ({threshold})"
        );
    }
}
