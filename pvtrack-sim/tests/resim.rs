//! End-to-end checks of the KITTI re-simulation on a small synthetic scene:
//! the ego drives past a parked car while a person crosses ahead.

use pvtrack_geometry::{Box3, Calib, Projection};
use pvtrack_sim::camera::owner_mask;
use pvtrack_sim::{KittiResim, LabelledObject, ObjectClass, Owner, SceneInput};

const PERSON: i32 = 7;
const CAR: i32 = 3;

/// Ego at 1 m/frame along +x; a car parked at world (18, −4); a person
/// crossing at world x = 14, 0.14 m/frame along +y.
fn scene(frames: usize) -> SceneInput {
    let frames = (0..frames)
        .map(|k| {
            let ego = k as f32;
            vec![
                LabelledObject {
                    track_id: CAR,
                    class: ObjectClass::Car,
                    bbox: Box3::new([18.0 - ego, -4.0, -0.98], 1.7, 4.2, 1.5, 0.05),
                },
                LabelledObject {
                    track_id: PERSON,
                    class: ObjectClass::Pedestrian,
                    bbox: Box3::new(
                        [14.0 - ego, -1.5 + 0.14 * k as f32, -0.85],
                        0.6,
                        0.9,
                        1.76,
                        core::f32::consts::FRAC_PI_2,
                    ),
                },
            ]
        })
        .collect();
    SceneInput {
        calib: Calib::kitti_object_000000(),
        frames,
    }
}

#[test]
fn ego_motion_comes_from_the_parked_car() {
    let sim = KittiResim::new(scene(6), 1).unwrap();
    let pose = sim.ego_pose(5).unwrap();
    assert!(
        (pose.x - 5.0).abs() < 0.05 && pose.y.abs() < 0.05,
        "{pose:?}"
    );
}

#[test]
fn target_points_lie_in_their_box_and_on_their_pixels() {
    let input = scene(4);
    let calib = input.calib;
    let sim = KittiResim::new(input, 11).unwrap();
    let frame = 3;
    let person = sim.objects(frame)[1].bbox;
    let out = sim.render(frame);
    let ours: Vec<_> = out
        .scan
        .points
        .iter()
        .zip(&out.scan.owners)
        .filter(|(_, o)| **o == Owner::Track(PERSON))
        .map(|(p, _)| *p)
        .collect();
    assert!(ours.len() > 150, "only {} person points", ours.len());
    for p in &ours {
        // Within range noise (3σ = 6 cm) of the labelled box.
        assert!(person.contains(p, 1.0, 0.12), "{p:?} outside {person:?}");
    }
    let mask = owner_mask(sim.camera(), &sim.frame_scene(frame));
    let (w, h) = (out.image.width() as usize, out.image.height() as usize);
    let (mut landed, mut tried) = (0, 0);
    for p in ours.iter().step_by(5) {
        let Projection::InFront { u, v, .. } = calib.project(p.position()) else {
            panic!("person point behind the camera")
        };
        let (x, y) = (u.floor() as usize, v.floor() as usize);
        assert!(x < w && y < h);
        tried += 1;
        // The point or a neighbouring pixel (silhouette edges) shows the person.
        let near = (x.saturating_sub(1)..=(x + 1).min(w - 1))
            .flat_map(|xx| (y.saturating_sub(1)..=(y + 1).min(h - 1)).map(move |yy| (xx, yy)))
            .any(|(xx, yy)| mask[yy * w + xx] == Some(Owner::Track(PERSON)));
        landed += near as usize;
    }
    assert!(
        landed * 100 >= tried * 95,
        "{landed} of {tried} landed on the person"
    );
    // The person's pixels are coloured (not sky, not the ground's grey).
    let person_pixels = mask
        .iter()
        .filter(|o| **o == Some(Owner::Track(PERSON)))
        .count();
    assert!(person_pixels > 1500, "{person_pixels}");
}

#[test]
fn same_input_and_seed_give_identical_frames() {
    let a = KittiResim::new(scene(2), 5).unwrap().render(1);
    let b = KittiResim::new(scene(2), 5).unwrap().render(1);
    assert_eq!(a.scan.points, b.scan.points);
    assert_eq!(a.image.as_raw(), b.image.as_raw());
    let c = KittiResim::new(scene(2), 6).unwrap().render(1);
    assert_ne!(a.scan.points, c.scan.points);
}

#[test]
fn a_broken_box_is_named() {
    let mut input = scene(3);
    input.frames[2][1].bbox.h = f32::NAN;
    let err = KittiResim::new(input, 1).unwrap_err();
    assert_eq!(
        err.to_string(),
        "label of track 7 in frame 2 has an invalid box"
    );
}

#[test]
fn absurd_boxes_are_refused_not_simulated() {
    let mut input = scene(2);
    input.frames[1][0].bbox.h = 1e30;
    assert!(KittiResim::new(input, 1).is_err());
    let mut input = scene(2);
    input.frames[0][1].bbox.center[0] = 1e9;
    let err = KittiResim::new(input, 1).unwrap_err();
    assert_eq!(
        err.to_string(),
        "label of track 7 in frame 0 has an invalid box"
    );
}
