//! Street scenes: reproducible to the byte, the caller's parameters kept,
//! labels where the points are, odometry noisy only when asked, and bad
//! options refused by name.

use super::*;
use crate::lidar::LidarModel;
use crate::street::layout::Role;

/// A short scene with cheap sensors (VLP-16, the robot's 640 × 480 camera).
fn cheap(frames: usize) -> StreetOptions {
    StreetOptions {
        frames,
        lidar: Some(LidarKind::Vlp16),
        camera: Some(CameraKind::Robot),
        ..StreetOptions::default()
    }
}

/// The scene `options` asks for under seed 5.
fn sim(options: &StreetOptions, scene: u32) -> StreetSim {
    StreetSim::new(options, 5, scene).unwrap()
}

#[test]
fn the_same_seed_and_scene_give_the_same_bytes_and_another_scene_differs() {
    let options = cheap(3);
    let (a, b) = (sim(&options, 2), sim(&options, 2));
    assert_eq!(a.describe(), b.describe());
    for k in 0..3 {
        assert_eq!(a.labels(k), b.labels(k));
        assert_eq!(a.odometry(k), b.odometry(k));
    }
    let (fa, fb) = (a.render(1), b.render(1));
    assert!(!fa.scan.points.is_empty());
    assert_eq!(fa.scan.points, fb.scan.points);
    assert_eq!(fa.scan.owners, fb.scan.owners);
    assert_eq!(fa.image.as_raw(), fb.image.as_raw());
    let other = sim(&options, 3);
    assert_ne!(other.params().scene_seed, a.params().scene_seed);
    assert_ne!(other.describe(), a.describe());
}

#[test]
fn fixed_parameters_are_kept_and_written_and_the_rest_still_drawn_alike() {
    let options = StreetOptions {
        frames: 20,
        lidar: Some(LidarKind::Pandar64),
        mount_m: Some(0.6),
        camera: Some(CameraKind::Pandaset),
        people: Some(12),
        ego_speed: Some(8.0),
        odometry: Some(OdometryMode::Exact),
    };
    let s = sim(&options, 0);
    let p = s.params();
    assert_eq!(
        (p.lidar, p.camera, p.mount_m, p.odometry, p.frames),
        (
            LidarKind::Pandar64,
            CameraKind::Pandaset,
            0.6,
            OdometryMode::Exact,
            20
        )
    );
    assert_eq!(*s.resim().lidar(), LidarModel::pandar64());
    let people = s
        .tracks()
        .iter()
        .filter(|t| t.class == ObjectClass::Pedestrian)
        .count();
    assert_eq!(people, 12);
    let text = s.describe();
    for line in [
        "lidar = pandar64",
        "camera = pandaset",
        "mount_m = 0.600",
        "people = 12",
        "ego_speed_mps = 8.000",
        "ego_motion = cruise",
        "platform = car",
        "odometry = exact",
    ] {
        assert!(text.lines().any(|l| l == line), "{line:?} not in\n{text}");
    }
    // 8 m/s held (give or take the cruise's 3 %) over 19 frame periods.
    let (a, b) = (s.ego_pose(0), s.ego_pose(19));
    let speed = (b.x - a.x).hypot(b.y - a.y) / (19.0 * FRAME_PERIOD);
    assert!((speed - 8.0).abs() < 0.35, "{speed} m/s");
    // The road 0.6 m under the LiDAR: the ground returns 3–8 m out.
    let frame = s.render(10);
    let mut ground: Vec<f32> = frame
        .scan
        .points
        .iter()
        .zip(&frame.scan.owners)
        .filter(|(q, o)| **o == Owner::Ground && (3.0..8.0).contains(&q.x.hypot(q.y)))
        .map(|(q, _)| q.z)
        .collect();
    assert!(ground.len() > 100, "{} ground returns", ground.len());
    ground.sort_by(f32::total_cmp);
    let median = ground[ground.len() / 2];
    assert!((median + 0.6).abs() < 0.1, "ground at {median} m");

    // Fixing the LiDAR leaves every other drawn parameter as it was.
    let drawn = StreetParams::draw(&StreetOptions::default(), 5, 4).unwrap();
    let fixed = StreetOptions {
        lidar: Some(if drawn.lidar == LidarKind::Rs16 {
            LidarKind::Qt64
        } else {
            LidarKind::Rs16
        }),
        ..StreetOptions::default()
    };
    let with = StreetParams::draw(&fixed, 5, 4).unwrap();
    assert_ne!(with.lidar, drawn.lidar);
    assert_eq!(
        StreetParams {
            lidar: drawn.lidar,
            ..with
        },
        drawn
    );
}

#[test]
fn drawn_scenes_stay_in_the_stated_ranges_and_cover_them() {
    let options = StreetOptions::default();
    let (mut lidars, mut cameras) = (BTreeMap::new(), BTreeMap::new());
    let (mut robots, mut standing, mut fast, mut pairs, mut look_alikes) = (0, 0, 0, 0, 0);
    for scene in 0..200 {
        let p = StreetParams::draw(&options, 1, scene).unwrap();
        let people = p.cast.people();
        assert!((5..=40).contains(&people), "scene {scene}: {people} people");
        assert!(
            (0.4..=2.0).contains(&p.mount_m),
            "scene {scene}: {} m",
            p.mount_m
        );
        assert!(
            (0.0..=15.0).contains(&p.drive.speed),
            "scene {scene}: {}",
            p.drive.speed
        );
        assert!(
            p.cast.groups.iter().all(|g| (2..=4).contains(g)),
            "{:?}",
            p.cast.groups
        );
        *lidars.entry(p.lidar.name()).or_insert(0) += 1;
        *cameras.entry(p.camera.name()).or_insert(0) += 1;
        robots += usize::from(p.drive.platform == Platform::Robot);
        standing += usize::from(p.drive.profile == SpeedProfile::Standing);
        fast += usize::from(p.drive.speed > 10.0);
        pairs += usize::from(!p.cast.groups.is_empty());
        look_alikes += usize::from(p.look_alikes > 0);
        // A car writes no odometry (as KITTI), a robot a noisy one.
        let expected = match p.drive.platform {
            Platform::Car => OdometryMode::None,
            Platform::Robot => OdometryMode::Noisy,
        };
        assert_eq!(p.odometry, expected);
    }
    assert_eq!(lidars.len(), LidarKind::ALL.len(), "{lidars:?}");
    assert_eq!(cameras.len(), CameraKind::ALL.len(), "{cameras:?}");
    // Each kind of scene is drawn, and none always (groups are in nearly every one).
    for (what, n, most) in [
        ("robots", robots, 100),
        ("standing", standing, 100),
        ("above 10 m/s", fast, 150),
        ("with look-alikes", look_alikes, 180),
        ("with groups", pairs, 200),
    ] {
        assert!((10..=most).contains(&n), "{n} of 200 scenes {what}");
    }
}

#[test]
fn people_keep_apart_groups_walk_side_by_side_and_passers_cross_a_sight_line() {
    let options = StreetOptions {
        people: Some(40),
        ..cheap(60)
    };
    let s = sim(&options, 1);
    let people: Vec<&Track> = s
        .tracks()
        .iter()
        .filter(|t| t.class == ObjectClass::Pedestrian)
        .collect();
    assert_eq!(people.len(), 40);
    assert!(people.iter().enumerate().all(|(i, t)| t.id == i as i32));
    let gap = |a: &Track, b: &Track, k: usize| {
        (a.poses[k].x - b.poses[k].x).hypot(a.poses[k].y - b.poses[k].y)
    };
    let mut grouped = 0;
    for (i, a) in people.iter().enumerate() {
        for b in &people[i + 1..] {
            let same_group = matches!((a.role, b.role), (Role::Group(x), Role::Group(y)) if x == y);
            for k in 0..60 {
                let d = gap(a, b, k);
                if same_group {
                    assert!((0.5..=3.5).contains(&d), "group {:?} at {d} m", a.role);
                } else {
                    assert!(d >= 2.0 * 0.35 - 1e-3, "{} and {} {d} m apart", a.id, b.id);
                }
            }
            grouped += usize::from(same_group);
        }
    }
    assert!(grouped > 0, "no group in a 40-person scene");
    let passers = people.iter().filter(|t| t.role == Role::Passer).count();
    assert!(passers > 0, "{}", s.describe());
    // Nobody stands or walks where the ego car drives.
    let ego: Vec<Pose2> = (0..60).map(|k| s.ego_pose(k)).collect();
    for t in &people {
        for (k, e) in ego.iter().enumerate() {
            let local = e
                .inverse()
                .apply(Vec3::new(t.poses[k].x, t.poses[k].y, 0.0));
            let inside = local.x.abs() < 2.3 + 0.35 && local.y.abs() < 0.93 + 0.35;
            assert!(!inside, "person {} under the car in frame {k}", t.id);
        }
    }
}

#[test]
fn a_labelled_visible_person_near_the_sensor_has_its_returns_inside_its_box() {
    let options = StreetOptions {
        frames: 3,
        lidar: Some(LidarKind::Hdl64e),
        camera: Some(CameraKind::Kitti),
        people: Some(30),
        ego_speed: Some(0.0),
        ..StreetOptions::default()
    };
    let mut checked = 0;
    for scene in 0..2 {
        let s = sim(&options, scene);
        for k in 0..3 {
            let frame = s.render(k);
            for l in s.labels(k) {
                let o = &l.object;
                let range = o.bbox.center_vec().xy().norm();
                if o.class != ObjectClass::Pedestrian || l.occluded > 0 || range > 25.0 {
                    continue;
                }
                let own: Vec<_> = frame
                    .scan
                    .points
                    .iter()
                    .zip(&frame.scan.owners)
                    .filter(|(_, w)| **w == Owner::Track(o.track_id))
                    .map(|(q, _)| *q)
                    .collect();
                let inside = own.iter().filter(|q| o.bbox.contains(q, 1.0, 0.1)).count();
                assert!(
                    own.len() >= 10,
                    "scene {scene} frame {k}: person {} at {range:.1} m has {} returns",
                    o.track_id,
                    own.len()
                );
                assert!(
                    inside as f32 >= 0.95 * own.len() as f32,
                    "person {}: {inside} of {} returns inside its box",
                    o.track_id,
                    own.len()
                );
                checked += 1;
            }
            // And every label lies in the image it is labelled for.
            let (w, h) = CameraKind::Kitti.calib_and_size().1;
            for l in s.labels(k) {
                let r = l.rect;
                assert!(
                    r.left >= 0.0 && r.right <= w as f32 && r.top >= 0.0 && r.bottom <= h as f32
                );
                assert!(r.right > r.left && r.bottom > r.top, "{r:?}");
            }
        }
    }
    assert!(
        checked >= 5,
        "only {checked} near, unoccluded people to check"
    );
}

#[test]
fn odometry_is_absent_exact_or_noisy_as_asked_and_noise_changes_nothing_else() {
    let with = |mode| StreetOptions {
        odometry: Some(mode),
        ego_speed: Some(10.0),
        ..cheap(30)
    };
    let none = sim(&with(OdometryMode::None), 0);
    let exact = sim(&with(OdometryMode::Exact), 0);
    let noisy = sim(&with(OdometryMode::Noisy), 0);
    assert!((0..30).all(|k| none.odometry(k).is_none()));
    assert_eq!(none.render(4).scan.points, noisy.render(4).scan.points);
    for k in 0..30 {
        assert_eq!(exact.labels(k), noisy.labels(k));
    }
    let (mut dv, mut dw, mut differ) = (0.0f32, Vec::new(), 0);
    for k in 0..30 {
        let (e, n) = (exact.odometry(k).unwrap(), noisy.odometry(k).unwrap());
        assert_eq!((e.time, e.pose), (n.time, n.pose));
        assert!((e.vx - 10.0).abs() < 0.4, "exact speed {}", e.vx);
        assert_eq!(e.pose[2], exact.params().mount_m);
        dv += n.vx - e.vx;
        dw.push(n.yaw_rate - e.yaw_rate);
        differ += usize::from(n.roll != e.roll && n.pitch != e.pitch && n.vx != e.vx);
    }
    assert_eq!(differ, 30, "a noisy reading equals the truth");
    // The gyro's bias (0.2–0.7 °/s) shows in the median of 30 readings (white σ 0.15 °/s;
    // the median, so that the latency's error where the road bends does not count).
    dw.sort_by(f32::total_cmp);
    let bias = dw[15].to_degrees().abs();
    assert!((0.1..=0.8).contains(&bias), "yaw-rate bias {bias} °/s");
    assert!((dv / 30.0).abs() < 1.0, "speed error {} m/s", dv / 30.0);
    let text = noisy.describe();
    for key in [
        "odometry_speed_scale",
        "odometry_yaw_rate_bias_dps",
        "odometry_latency_s",
    ] {
        assert!(text.contains(key), "{key} not in\n{text}");
    }
    assert!(!exact.describe().contains("odometry_latency_s"));
}

#[test]
fn options_no_scene_can_have_are_refused_by_name() {
    let cases: [(StreetOptions, &str); 9] = [
        (
            StreetOptions {
                frames: 0,
                ..cheap(1)
            },
            "frames",
        ),
        (
            StreetOptions {
                frames: MAX_FRAMES + 1,
                ..cheap(1)
            },
            "frames",
        ),
        (
            StreetOptions {
                mount_m: Some(0.1),
                ..cheap(1)
            },
            "mount_m",
        ),
        (
            StreetOptions {
                mount_m: Some(3.5),
                ..cheap(1)
            },
            "mount_m",
        ),
        (
            StreetOptions {
                mount_m: Some(f32::NAN),
                ..cheap(1)
            },
            "mount_m",
        ),
        (
            StreetOptions {
                ego_speed: Some(-1.0),
                ..cheap(1)
            },
            "ego_speed",
        ),
        (
            StreetOptions {
                ego_speed: Some(f32::INFINITY),
                ..cheap(1)
            },
            "ego_speed",
        ),
        (
            StreetOptions {
                ego_speed: Some(f32::NAN),
                ..cheap(1)
            },
            "ego_speed",
        ),
        (
            StreetOptions {
                people: Some(MAX_PEOPLE + 1),
                ..cheap(1)
            },
            "people",
        ),
    ];
    for (options, field) in cases {
        let err = StreetSim::new(&options, 0, 0).unwrap_err();
        assert!(
            matches!(err, SimError::BadParameter { name, .. } if name == field),
            "{options:?}: {err}"
        );
    }
    for (err, field) in [
        ("hdl32".parse::<LidarKind>().unwrap_err(), "lidar"),
        ("fisheye".parse::<CameraKind>().unwrap_err(), "camera"),
    ] {
        assert!(
            matches!(err, SimError::BadParameter { name, .. } if name == field),
            "{err}"
        );
    }
    for (i, name) in LidarKind::NAMES.iter().enumerate() {
        assert_eq!(name.parse::<LidarKind>().unwrap(), LidarKind::ALL[i]);
    }
    for (i, name) in CameraKind::NAMES.iter().enumerate() {
        assert_eq!(name.parse::<CameraKind>().unwrap(), CameraKind::ALL[i]);
    }
    // No people at all is a scene too.
    let empty = StreetSim::new(
        &StreetOptions {
            people: Some(0),
            ..cheap(2)
        },
        0,
        0,
    )
    .unwrap();
    assert!(empty
        .tracks()
        .iter()
        .all(|t| t.class != ObjectClass::Pedestrian));
}
