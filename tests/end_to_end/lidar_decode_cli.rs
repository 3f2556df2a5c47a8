//! `pvtrack decode` end to end on the real VLP-16 capture.

use crate::pvtrack;
use pvtrack_std::pcd::Pcd;
use pvtrack_testkit::cli::{failed, succeeded};
use pvtrack_testkit::data::require;

#[test]
fn decode_writes_numbered_pcd_scans_of_the_real_vlp16_capture() {
    let Some(pcap) = require("lidar/vlp16-rust-lidar-utils/velodyne_vlp16.pcap") else {
        return;
    };
    let out = tempfile::tempdir().unwrap();
    let run = pvtrack()
        .command()
        .args([
            "decode",
            "--lidar",
            "vlp16",
            "--cut-azimuth",
            "250",
            "--pcap",
        ])
        .arg(&pcap)
        .arg("--out-dir")
        .arg(out.path())
        .output()
        .unwrap();
    let stdout = succeeded(&run);
    // "2 scans (1 full turns), N points -> DIR" then the counters.
    assert!(stdout.starts_with("2 scans (1 full turns), "), "{stdout}");
    assert!(stdout.contains("packets 84 |"), "{stdout}");
    assert!(stdout.contains("truncated_frame 16"), "{stdout}");
    let printed: usize = stdout
        .split(", ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .unwrap()
        .parse()
        .unwrap();

    let mut files: Vec<_> = std::fs::read_dir(out.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    files.sort();
    assert_eq!(files, ["scan_000000.pcd", "scan_000001.pcd"]);
    let mut total = 0;
    for name in &files {
        let pcd = Pcd::read(&out.path().join(name)).unwrap();
        let names: Vec<&str> = pcd.fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(&names[..6], ["x", "y", "z", "intensity", "ring", "time"]);
        let ring = pcd.column("ring").unwrap();
        assert!(ring.iter().all(|&r| (0.0..16.0).contains(&r)));
        let time = pcd.column("time").unwrap();
        assert!(
            time.windows(2).all(|w| w[1] >= w[0]),
            "time grows within a scan"
        );
        total += pcd.points;
    }
    let full = Pcd::read(&out.path().join("scan_000000.pcd")).unwrap();
    let mut rings = [false; 16];
    for &r in full.column("ring").unwrap() {
        rings[r as usize] = true;
    }
    assert!(rings.iter().all(|&r| r), "the full turn has all 16 rings");
    assert_eq!(total, printed);
}

#[test]
fn decode_fails_cleanly_on_bad_arguments() {
    let out = tempfile::tempdir().unwrap();
    let missing = out.path().join("missing.pcap");
    let run = pvtrack()
        .command()
        .args(["decode", "--lidar", "qt64", "--pcap"])
        .arg(&missing)
        .arg("--out-dir")
        .arg(out.path())
        .output()
        .unwrap();
    let stderr = failed(&run);
    assert!(stderr.contains("calibration file"), "{stderr}");

    let run = pvtrack()
        .command()
        .args(["decode", "--lidar", "vlp16", "--pcap"])
        .arg(&missing)
        .arg("--out-dir")
        .arg(out.path())
        .output()
        .unwrap();
    let stderr = failed(&run);
    assert!(stderr.contains("missing.pcap"), "{stderr}");
}
