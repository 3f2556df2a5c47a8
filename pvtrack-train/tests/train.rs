//! Training: samples land the truth where the tracker's frame puts it, the loss falls when the
//! network fits a few samples, a resumed run ends bit-identical to an uninterrupted one, and a
//! corrupt checkpoint is a typed error.

use pvtrack_geometry::{Box3, Point};
use pvtrack_train::network::{CandleNetwork, Parameters};
use pvtrack_train::rng::SplitMix64;
use pvtrack_train::train::loss::sample_loss;
use pvtrack_train::train::{
    train, with_sample_maker, Augment, TrackFrame, Tracklet, TrainConfig, TrainError,
};

/// Ground, a wall and a person-like column at `person` (x, y), the column's box the truth.
fn frame(rng: &mut SplitMix64, person: [f32; 2], k: u64) -> TrackFrame {
    let mut points = Vec::new();
    for i in 0..40 {
        for j in 0..40 {
            let (x, y) = (
                person[0] - 4.0 + i as f32 * 0.2,
                person[1] - 4.0 + j as f32 * 0.2,
            );
            points.push(Point::new(x, y, -1.7 + rng.uniform(0.02), 0.3));
        }
    }
    for i in 0..300 {
        let y = person[1] - 3.0 + i as f32 * 0.02;
        points.push(Point::new(person[0] + 2.5, y, rng.uniform(1.0) - 0.7, 0.5));
    }
    for n in 0..500 {
        let angle = n as f32 * 0.37;
        let (r, z) = (0.2 + rng.uniform(0.04), -1.65 + (n as f32 / 500.0) * 1.7);
        points.push(Point::new(
            person[0] + r * angle.cos(),
            person[1] + r * angle.sin(),
            z,
            0.8,
        ));
    }
    TrackFrame {
        points,
        image: None,
        calib: None,
        odometry: None,
        truth: Box3::new([person[0], person[1], -0.8], 0.5, 0.6, 1.75, 0.3),
        timestamp_us: k * 100_000,
    }
}

fn tracklet(frames: u64, step: f32) -> Tracklet {
    let mut rng = SplitMix64::new(9);
    Tracklet {
        name: "synthetic".into(),
        frames: (0..frames)
            .map(|k| frame(&mut rng, [6.0 + step * k as f32, 1.0], k))
            .collect(),
    }
}

fn config(dir: &std::path::Path, epochs: usize, batch: usize, lr: f64) -> TrainConfig {
    TrainConfig {
        epochs,
        batch,
        learning_rate: lr,
        decay_every: 100,
        workers: 1,
        seed: 4,
        validation_samples: 4,
        out: dir.join("model.pvw"),
        checkpoint: dir.join("model.ckpt"),
        resume: false,
        init: None,
        train_only: Vec::new(),
        mirror: 0.0,
        distractor: 0.0,
    }
}

#[test]
fn the_truth_is_at_the_region_centre_when_the_box_is_not_perturbed() {
    let t = tracklet(3, 0.0);
    let still = Augment {
        offset_sigma: [0.0, 0.0],
        template_sigma: 0.0,
        ..Augment::VALIDATE
    };
    with_sample_maker(|maker| {
        for seed in 0..4 {
            let mut rng = SplitMix64::new(seed);
            let s = maker.make(&t, 1, &[], &mut rng, &still).unwrap().unwrap();
            for v in s.target.center {
                assert!(v.abs() < 1e-4, "{:?}", s.target.center);
            }
            assert!(s.target.yaw.abs() < 1e-5);
            assert!((s.target.diagonal - (0.5f32 * 0.5 + 0.6 * 0.6).sqrt()).abs() < 1e-5);
        }
        // Frame 0 has no previous frame to make a template from.
        assert!(maker
            .make(&t, 0, &[], &mut SplitMix64::new(0), &still)
            .unwrap()
            .is_none());
    })
    .unwrap();
}

#[test]
fn a_mirrored_sample_still_has_its_truth_where_the_region_says() {
    // The tracklet walks off the x axis with a heading, so a half-mirrored world (points
    // mirrored, box not, or the other way) would put the truth off centre.
    let t = tracklet(3, 0.0);
    let mirrored = Augment {
        offset_sigma: [0.0, 0.0],
        template_sigma: 0.0,
        mirror: 1.0,
        ..Augment::VALIDATE
    };
    let plain = Augment {
        mirror: 0.0,
        ..mirrored
    };
    with_sample_maker(|maker| {
        let mut sample = |augment: &Augment| {
            let s = maker
                .make(&t, 2, &[], &mut SplitMix64::new(1), augment)
                .unwrap()
                .unwrap();
            let points: Vec<Vec<f32>> = s.search.points.to_vec2().unwrap();
            (s.target, points)
        };
        let (target, points) = sample(&mirrored);
        let (plain_target, plain_points) = sample(&plain);
        for v in target.center {
            assert!(v.abs() < 1e-4, "{:?}", target.center);
        }
        assert!(target.yaw.abs() < 1e-5 && plain_target.yaw.abs() < 1e-5);
        // Nothing here is drawn at random, so the mirrored region is the plain one mirrored.
        for (p, q) in points.iter().zip(&plain_points) {
            let d = (p[0] - q[0]).abs() + (p[1] + q[1]).abs() + (p[2] - q[2]).abs();
            assert!(d < 1e-4, "{p:?} vs {q:?}");
        }
        assert!(
            points.iter().any(|p| p[1].abs() > 0.1),
            "a region with width"
        );
    })
    .unwrap();
}

#[test]
fn a_perturbed_box_puts_the_truth_off_centre_by_the_perturbation() {
    let t = tracklet(3, 0.0);
    with_sample_maker(|maker| {
        let mut off = 0.0f32;
        for seed in 0..20 {
            let mut rng = SplitMix64::new(seed);
            let s = maker
                .make(&t, 2, &[], &mut rng, &Augment::VALIDATE)
                .unwrap()
                .unwrap();
            let c = s.target.center;
            off += (c[0] * c[0] + c[1] * c[1]).sqrt();
            assert!(c[2].abs() < 1e-3, "no vertical perturbation: {c:?}");
        }
        let mean = off / 20.0;
        assert!(mean > 0.05 && mean < 0.6, "mean offset {mean}");
    })
    .unwrap();
}

#[test]
fn the_loss_is_finite_and_every_part_non_negative() {
    let t = tracklet(3, 0.1);
    let net = CandleNetwork::new(Parameters::random(2).unwrap()).unwrap();
    with_sample_maker(|maker| {
        for seed in 0..3 {
            let mut rng = SplitMix64::new(seed);
            let s = maker
                .make(&t, 1, &[], &mut rng, &Augment::TRAIN)
                .unwrap()
                .unwrap();
            let out = net
                .forward_prepared(&s.search, &s.template, s.stages)
                .unwrap();
            let loss = sample_loss(&s, &out).unwrap();
            let total = loss.total.to_scalar::<f32>().unwrap();
            assert!(total.is_finite() && total > 0.0, "{total}");
            assert!(loss.parts.iter().all(|p| p.is_finite() && *p >= 0.0));
        }
    })
    .unwrap();
}

#[test]
fn training_fits_a_few_samples() {
    let dir = tempfile::tempdir().unwrap();
    let t = [tracklet(4, 0.1)];
    let reports = train(
        &t,
        &t,
        &config(dir.path(), 16, 1, 1e-3),
        &mut |_, _, _| {},
        &mut |_| {},
    )
    .unwrap();
    let mean = |r: &[pvtrack_train::train::EpochReport]| {
        r.iter().map(|e| e.train[0]).sum::<f32>() / r.len() as f32
    };
    let (first, last) = (mean(&reports[..3]), mean(&reports[13..]));
    assert!(last < 0.8 * first, "loss {first} → {last}");
    // The exported model loads into the no_std network.
    let bytes = std::fs::read(dir.path().join("model.pvw")).unwrap();
    let aligned = pvtrack_train::weights_file::AlignedBytes::new(&bytes);
    let weights = pvtrack_nn::Weights::open(aligned.as_bytes()).unwrap();
    pvtrack_tracker::network::Network::load(&weights).unwrap();
}

#[test]
fn a_resumed_run_ends_where_an_uninterrupted_one_does() {
    let t = [tracklet(3, 0.1)];
    let straight = tempfile::tempdir().unwrap();
    train(
        &t,
        &[],
        &config(straight.path(), 2, 2, 1e-3),
        &mut |_, _, _| {},
        &mut |_| {},
    )
    .unwrap();

    let resumed = tempfile::tempdir().unwrap();
    let mut first = config(resumed.path(), 1, 2, 1e-3);
    train(&t, &[], &first, &mut |_, _, _| {}, &mut |_| {}).unwrap();
    first.epochs = 2;
    first.resume = true;
    let mut epochs = Vec::new();
    train(&t, &[], &first, &mut |_, _, _| {}, &mut |r| {
        epochs.push(r.epoch)
    })
    .unwrap();
    assert_eq!(epochs, [1], "only the second epoch runs again");

    let a = std::fs::read(straight.path().join("model.pvw")).unwrap();
    let b = std::fs::read(resumed.path().join("model.pvw")).unwrap();
    assert!(a == b, "resumed weights differ");
}

#[test]
fn a_corrupt_checkpoint_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let mut c = config(dir.path(), 1, 2, 1e-3);
    std::fs::write(&c.checkpoint, b"not a checkpoint").unwrap();
    c.resume = true;
    let t = [tracklet(3, 0.1)];
    let err = train(&t, &[], &c, &mut |_, _, _| {}, &mut |_| {}).unwrap_err();
    assert!(matches!(err, TrainError::Checkpoint(_)), "{err}");
    let empty: [Tracklet; 0] = [];
    let err = train(
        &empty,
        &[],
        &config(dir.path(), 1, 2, 1e-3),
        &mut |_, _, _| {},
        &mut |_| {},
    )
    .unwrap_err();
    assert!(matches!(err, TrainError::NoSamples), "{err}");
}

#[test]
fn a_fine_tune_moves_only_the_part_it_trains() {
    let t = [tracklet(3, 0.1)];
    let start = tempfile::tempdir().unwrap();
    train(
        &t,
        &[],
        &config(start.path(), 1, 2, 1e-3),
        &mut |_, _, _| {},
        &mut |_| {},
    )
    .unwrap();
    let init = start.path().join("model.pvw");

    let tuned = tempfile::tempdir().unwrap();
    let tune = TrainConfig {
        init: Some(init.clone()),
        train_only: vec!["hpn.".into()],
        ..config(tuned.path(), 1, 2, 1e-3)
    };
    train(&t, &[], &tune, &mut |_, _, _| {}, &mut |_| {}).unwrap();

    let read = |path: &std::path::Path| {
        let p = Parameters::from_container(&std::fs::read(path).unwrap()).unwrap();
        p.named()
            .iter()
            .map(|(name, var)| {
                let values: Vec<f32> = var.as_tensor().flatten_all().unwrap().to_vec1().unwrap();
                (name.clone(), values)
            })
            .collect::<Vec<_>>()
    };
    let (before, after) = (read(&init), read(&tuned.path().join("model.pvw")));
    let mut moved = 0;
    for ((name, a), (_, b)) in before.iter().zip(&after) {
        if name.starts_with("hpn.") {
            moved += usize::from(a != b);
        } else {
            assert!(a == b, "{name} moved");
        }
    }
    assert!(moved > 0, "the HPN learned nothing");

    // Starting weights that are missing or corrupt are typed errors naming the file.
    let missing = TrainConfig {
        init: Some(start.path().join("no-such.pvw")),
        ..tune.clone()
    };
    let err = train(&t, &[], &missing, &mut |_, _, _| {}, &mut |_| {}).unwrap_err();
    assert!(matches!(err, TrainError::Io { .. }), "{err}");
    let mut bytes = std::fs::read(&init).unwrap();
    bytes[40] ^= 0xff;
    let corrupt = start.path().join("corrupt.pvw");
    std::fs::write(&corrupt, bytes).unwrap();
    let bad = TrainConfig {
        init: Some(corrupt),
        ..tune
    };
    let err = train(&t, &[], &bad, &mut |_, _, _| {}, &mut |_| {}).unwrap_err();
    assert!(err.to_string().contains("corrupt.pvw"), "{err}");
}
