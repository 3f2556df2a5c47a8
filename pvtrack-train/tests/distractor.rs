//! The pasted neighbour (`Augment::distractor`): it stands where it was put, on the target's
//! ground, outside the target's box, with the donor's visible side still toward the sensor; a
//! donor is never the target itself and must have been seen about as well; at probability 0
//! the samples are those of a run without the option.

use pvtrack_geometry::{Box3, Point};
use pvtrack_train::rng::SplitMix64;
use pvtrack_train::train::distractor::{neighbour, pasted, pick_donor, GAP};
use pvtrack_train::train::{with_sample_maker, Augment, TrackFrame, Tracklet};

/// A person seen from the sensor's side only: `n` points on the half cylinder facing the
/// origin, plus a ground patch under it.
fn person(at: [f32; 2], bottom: f32, n: usize) -> TrackFrame {
    let toward = libm::atan2f(-at[1], -at[0]);
    let mut points = Vec::new();
    for k in 0..n {
        let a = toward + (k as f32 / n as f32 - 0.5) * core::f32::consts::PI;
        let z = bottom + 0.15 + 1.5 * ((k * 7) % n) as f32 / n as f32;
        points.push(Point::new(
            at[0] + 0.2 * a.cos(),
            at[1] + 0.2 * a.sin(),
            z,
            0.5,
        ));
    }
    for i in 0..10 {
        for j in 0..10 {
            let (x, y) = (at[0] - 1.0 + 0.2 * i as f32, at[1] - 1.0 + 0.2 * j as f32);
            points.push(Point::new(x, y, bottom, 0.2));
        }
    }
    TrackFrame {
        points,
        image: None,
        calib: None,
        odometry: None,
        truth: Box3::new([at[0], at[1], bottom + 0.85], 0.5, 0.6, 1.7, 0.0),
        timestamp_us: 0,
    }
}

fn tracklet(name: &str, frames: Vec<TrackFrame>) -> Tracklet {
    Tracklet {
        name: name.into(),
        frames,
    }
}

#[test]
fn the_neighbour_stands_where_it_was_put_on_the_targets_ground() {
    let donor = person([12.0, 3.0], -1.9, 80);
    let target = Box3::new([-2.0, 9.0, -0.6], 0.5, 0.6, 1.6, 1.0);
    let out = pasted(&donor, &target, 0.8, 0.0);
    // Every person point is kept (none falls in the target's box), no ground point.
    assert_eq!(out.len(), 80);
    let n = out.len() as f32;
    let mean = |f: fn(&Point) -> f32| out.iter().map(f).sum::<f32>() / n;
    let (cx, cy) = (mean(|p| p.x), mean(|p| p.y));
    // The donor's points sit on the near half, about 0.13 m toward the sensor from the axis.
    let place = [-1.2f32, 9.0];
    let to_sensor = [-place[0], -place[1]];
    let norm = libm::hypotf(to_sensor[0], to_sensor[1]);
    let lean = ((cx - place[0]) * to_sensor[0] + (cy - place[1]) * to_sensor[1]) / norm;
    let side = ((cx - place[0]) * -to_sensor[1] + (cy - place[1]) * to_sensor[0]) / norm;
    assert!(
        (0.08..0.18).contains(&lean),
        "lean toward the sensor {lean}"
    );
    assert!(side.abs() < 0.03, "sideways {side}");
    let lowest = out.iter().map(|p| p.z).fold(f32::INFINITY, f32::min);
    let target_bottom = target.center[2] - 0.5 * target.h;
    assert!((lowest - (target_bottom + 0.15)).abs() < 1e-3, "{lowest}");
}

#[test]
fn points_inside_the_targets_box_are_left_out() {
    let donor = person([5.0, 0.0], -1.7, 60);
    let target = Box3::new([0.0, 6.0, -0.85], 0.5, 0.6, 1.7, 0.0);
    // Pasted 0.45 m beyond the target, the donor's near side reaches into the target's box.
    let out = pasted(&donor, &target, 0.45, core::f32::consts::FRAC_PI_2);
    assert!(!out.is_empty() && out.len() < 60, "{}", out.len());
    assert!(out.iter().all(|p| !target.contains(p, 1.0, 0.05)));
}

#[test]
fn a_donor_is_another_tracklet_seen_about_as_well() {
    let target = tracklet("a 0000/1", vec![person([6.0, 0.0], -1.7, 50)]);
    let sparse = tracklet("b 0000/2", vec![person([6.0, 2.0], -1.7, 5)]);
    let alike = tracklet("c 0000/3", vec![person([9.0, 2.0], -1.7, 70)]);
    let mut rng = SplitMix64::new(3);
    // Only the target itself and a person seen far worse: no donor.
    let few = [target.clone(), sparse.clone()];
    for _ in 0..20 {
        assert!(pick_donor(&few, &target, &target.frames[0], &mut rng).is_none());
    }
    let all = [target.clone(), sparse, alike];
    let mut found = 0;
    for _ in 0..20 {
        if let Some(d) = pick_donor(&all, &target, &target.frames[0], &mut rng) {
            assert_eq!(d.truth.center, [9.0, 2.0, -0.85]);
            found += 1;
        }
    }
    assert!(found > 15, "{found}");
    let points = neighbour(&all, &target, &target.frames[0], &mut rng);
    let cx = points.iter().map(|p| p.x).sum::<f32>() / points.len() as f32;
    let cy = points.iter().map(|p| p.y).sum::<f32>() / points.len() as f32;
    let gap = libm::hypotf(cx - 6.0, cy);
    assert!(gap > GAP.0 - 0.2 && gap < GAP.1 + 0.2, "gap {gap}");
}

#[test]
fn at_probability_zero_the_samples_are_unchanged_and_at_one_the_neighbour_is_in_the_search() {
    let frames = |x: f32| {
        (0..3)
            .map(|k| person([x + 0.1 * k as f32, 0.0], -1.7, 60))
            .collect()
    };
    let target = tracklet("a 0000/1", frames(6.0));
    let donors = [target.clone(), tracklet("b 0000/2", frames(6.5))];
    let with = |p: f32| Augment {
        distractor: p,
        ..Augment::TRAIN
    };
    let flat = |t: &pvtrack_train::network::BranchTensors| {
        t.points.flatten_all().unwrap().to_vec1::<f32>().unwrap()
    };
    with_sample_maker(|maker| {
        let mut make = |donors: &[Tracklet], augment: &Augment| {
            maker
                .make(&target, 2, donors, &mut SplitMix64::new(5), augment)
                .unwrap()
                .unwrap()
        };
        let plain = make(&[], &Augment::TRAIN);
        let zero = make(&donors, &with(0.0));
        assert_eq!(flat(&plain.search), flat(&zero.search));
        assert_eq!(plain.target, zero.target);
        let one = make(&donors, &with(1.0));
        assert_ne!(flat(&plain.search), flat(&one.search));
        // The template never holds the neighbour.
        assert_eq!(flat(&plain.template), flat(&one.template));
    })
    .unwrap();
}
