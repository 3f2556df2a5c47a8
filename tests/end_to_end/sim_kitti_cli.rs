//! `pvtrack sim kitti` on real KITTI tracking labels: the folder it writes,
//! byte-identical reruns, and errors that name what was wrong.

use std::path::{Path, PathBuf};

use pvtrack_cli::sim_cli::{scene_input, sim_kitti, FrameRange, SimCliError, SimKittiArgs};
use pvtrack_geometry::Projection;
use pvtrack_sim::camera::owner_mask;
use pvtrack_sim::{KittiResim, ObjectClass, Owner};
use pvtrack_std::kitti::{read_calib, read_label_02, TrackingDir};
use pvtrack_testkit::data::require;

fn tracking() -> Option<PathBuf> {
    require("kitti/tracking/training")
}

fn args(labels: &Path, scene: u32, frames: &str, out: &Path) -> SimKittiArgs {
    SimKittiArgs {
        labels: labels.to_path_buf(),
        scenes: scene.to_string().parse().unwrap(),
        frames: Some(frames.parse().unwrap()),
        out: out.to_path_buf(),
        preview: false,
        seed: 4,
    }
}

#[test]
fn writes_a_kitti_tracking_folder_and_reruns_byte_identically() {
    let Some(labels) = tracking() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let report = sim_kitti(&args(&labels, 17, "10-11", &a), false).unwrap();
    assert_eq!(report.frames, 2);
    sim_kitti(&args(&labels, 17, "10-11", &b), false).unwrap();
    let listed = pvtrack_testkit::folders::same_files(&a, &b);
    let expect: Vec<PathBuf> = [
        "calib/0017.txt",
        "image_02/0017/000010.png",
        "image_02/0017/000011.png",
        "label_02/0017.txt",
        "velodyne/0017/000010.bin",
        "velodyne/0017/000011.bin",
    ]
    .iter()
    .map(PathBuf::from)
    .collect();
    assert_eq!(listed, expect);
    assert!(!tmp.path().join("a.partial").exists());

    // The folder reads back with the KITTI readers, and holds only the range's labels.
    let dir = TrackingDir::new(&a);
    let points = dir.points(17, 10).unwrap();
    assert!(points.len() > 60_000, "{} points", points.len());
    let image = dir.image(17, 10).unwrap();
    assert_eq!(image.dimensions(), (1242, 375));
    let copied = dir.labels(17).unwrap();
    let real = read_label_02(&labels.join("label_02/0017.txt")).unwrap();
    let in_range: Vec<_> = real
        .into_iter()
        .filter(|t| (10..=11).contains(&t.frame))
        .collect();
    assert_eq!(copied, in_range);
    assert_eq!(
        dir.calib(17).unwrap(),
        read_calib(&labels.join("calib/0017.txt")).unwrap()
    );
}

/// On a real KITTI trajectory: each pedestrian's points sit in its labelled
/// box and, projected through the scene's own P2, land on its pixels.
#[test]
fn real_pedestrians_points_sit_in_their_boxes_and_on_their_pixels() {
    let Some(labels) = tracking() else { return };
    let calib = read_calib(&labels.join("calib/0017.txt")).unwrap();
    let input = scene_input(
        calib,
        &read_label_02(&labels.join("label_02/0017.txt")).unwrap(),
    )
    .unwrap();
    let sim = KittiResim::new(input, 9).unwrap();
    let frame = 10;
    let out = sim.render(frame);
    let mask = owner_mask(sim.camera(), &sim.frame_scene(frame));
    let w = out.image.width() as usize;
    let (mut checked, mut hits) = (0, 0);
    for o in sim
        .objects(frame)
        .iter()
        .filter(|o| o.class == ObjectClass::Pedestrian)
    {
        let ours: Vec<_> = out
            .scan
            .points
            .iter()
            .zip(&out.scan.owners)
            .filter(|(_, who)| **who == Owner::Track(o.track_id))
            .map(|(p, _)| *p)
            .collect();
        for p in &ours {
            assert!(
                o.bbox.contains(p, 1.0, 0.12),
                "track {}: {p:?} outside {:?}",
                o.track_id,
                o.bbox
            );
        }
        let (mut tried, mut landed) = (0, 0);
        for p in ours.iter().step_by(7) {
            let Projection::InFront { u, v, .. } = calib.project(p.position()) else {
                continue;
            };
            let (x, y) = (u.floor(), v.floor());
            if x < 1.0 || y < 1.0 || x >= w as f32 - 1.0 || y >= out.image.height() as f32 - 1.0 {
                continue;
            }
            tried += 1;
            let (x, y) = (x as usize, y as usize);
            let near = (x - 1..=x + 1)
                .flat_map(|xx| (y - 1..=y + 1).map(move |yy| (xx, yy)))
                .any(|(xx, yy)| mask[yy * w + xx] == Some(Owner::Track(o.track_id)));
            landed += near as usize;
        }
        checked += tried;
        hits += landed;
    }
    // LiDAR and camera sit 0.27 m apart: a few points hide behind another person.
    assert!(
        hits * 100 >= checked * 90,
        "{hits} of {checked} points landed on their person"
    );
    assert!(checked > 50, "only {checked} pedestrian points checked");
}

#[test]
fn a_broken_label_line_is_named_with_its_file_and_line() {
    let Some(labels) = tracking() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let input = tmp.path().join("in");
    std::fs::create_dir_all(input.join("label_02")).unwrap();
    std::fs::create_dir_all(input.join("calib")).unwrap();
    std::fs::copy(labels.join("calib/0000.txt"), input.join("calib/0000.txt")).unwrap();
    let good = std::fs::read_to_string(labels.join("label_02/0000.txt")).unwrap();
    let mut lines: Vec<&str> = good.lines().take(5).collect();
    lines.push("1 3 Pedestrian 0 0 -2.5 1106 166 1204 323 1.71 0.76 oops 6.3 1.6 8.4 -1.9");
    std::fs::write(input.join("label_02/0000.txt"), lines.join("\n")).unwrap();
    let out = tmp.path().join("out");
    let err = sim_kitti(&args(&input, 0, "0-1", &out), false).unwrap_err();
    let text = err.to_string();
    assert!(text.contains("label_02/0000.txt:6"), "{text}");
    assert!(text.contains("length"), "{text}");
    assert!(!out.exists() && !tmp.path().join("out.partial").exists());
    // A frame number far past any real scene is refused, not allocated.
    lines.pop();
    lines.push("200000 3 Pedestrian 0 0 -2.5 1106 166 1204 323 1.71 0.76 0.97 6.3 1.6 8.4 -1.9");
    std::fs::write(input.join("label_02/0000.txt"), lines.join("\n")).unwrap();
    let err = sim_kitti(&args(&input, 0, "0-1", &out), false).unwrap_err();
    assert_eq!(
        err.to_string(),
        "scene 0000: bad frame: frame 200000 is past the 100000-frame limit"
    );
}

#[test]
fn unwritable_or_occupied_outputs_are_refused_by_name() {
    let Some(labels) = tracking() else { return };
    let tmp = tempfile::tempdir().unwrap();
    // A path below a regular file cannot be created.
    let file = tmp.path().join("a-file");
    std::fs::write(&file, b"x").unwrap();
    let out = file.join("sim");
    let err = sim_kitti(&args(&labels, 17, "0-0", &out), false).unwrap_err();
    assert!(matches!(err, SimCliError::Io { .. }), "{err:?}");
    assert!(err.to_string().contains("a-file"), "{err}");
    // An existing folder with something in it is not overwritten.
    let busy = tmp.path().join("busy");
    std::fs::create_dir_all(&busy).unwrap();
    std::fs::write(busy.join("keep.txt"), b"mine").unwrap();
    let err = sim_kitti(&args(&labels, 17, "0-0", &busy), false).unwrap_err();
    assert!(err.to_string().contains("exists and is not empty"), "{err}");
    assert_eq!(std::fs::read(busy.join("keep.txt")).unwrap(), b"mine");
    // A frame range past the scene's end names the scene.
    let err = sim_kitti(
        &args(&labels, 17, "5000-5001", &tmp.path().join("none")),
        false,
    )
    .unwrap_err();
    assert_eq!(
        err.to_string(),
        "scene 0017 has 145 frames: the frame range selects none"
    );
}

#[test]
fn frame_ranges_parse_and_reject_nonsense() {
    assert_eq!(
        "3-9".parse::<FrameRange>().unwrap(),
        FrameRange { first: 3, last: 9 }
    );
    assert_eq!(
        "4".parse::<FrameRange>().unwrap(),
        FrameRange { first: 4, last: 4 }
    );
    assert!("9-3".parse::<FrameRange>().is_err());
    assert!("a-3".parse::<FrameRange>().is_err());
}
