//! `pvtrack replay` and `pvtrack live` end to end on the real captures:
//! decode, track (the baseline: no trained model ships yet), and report
//! every scan's target state over a pty link whose far end decodes them.

use std::net::UdpSocket;
use std::process::Stdio;
use std::time::Duration;

use pvtrack_std::lidar::capture::{PacketSource, PcapSource};
use pvtrack_std::lidar::SkipStats;
use pvtrack_testkit::cli::{failed, succeeded};
use pvtrack_testkit::data::require;

use crate::pvtrack;

const INIT: &str = "4,0,-0.5,0.5,0.6,1.7,0";

#[test]
fn replay_vlp16_capture_reports_every_scan_over_a_pty() {
    let Some(dir) = require("lidar/nebula-vlp16") else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let results = tmp.path().join("replay.csv");
    let out = pvtrack()
        .command()
        .args([
            "replay", "--lidar", "vlp16", "--link", "pty", "--init", INIT,
        ])
        .arg("--pcap")
        .arg(dir.join("packets.pcap"))
        .arg("--calib")
        .arg(dir.join("VLP16.yaml"))
        .arg("--results")
        .arg(&results)
        .output()
        .unwrap();
    let stdout = succeeded(&out);
    // 603 packets of 4 bag messages assemble into 5 scans (the partial ones at both ends included).
    assert!(stdout.contains("5 scans"), "{stdout}");
    assert!(
        stdout.contains("sent 5 target states, the far end decoded 5"),
        "{stdout}"
    );
    let csv = std::fs::read_to_string(&results).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len(), 5);
    for row in rows {
        let fields: Vec<&str> = row.split(',').collect();
        assert_eq!(fields.len(), 11, "{row}");
        for f in &fields[3..] {
            assert!(f.parse::<f32>().unwrap().is_finite(), "{row}");
        }
    }
}

#[test]
fn replay_refuses_bad_arguments_with_a_reason() {
    let Some(dir) = require("lidar/nebula-qt64") else {
        return;
    };
    let pcap = dir.join("packets.pcap");
    let short = pvtrack()
        .command()
        .args([
            "replay",
            "--lidar",
            "qt64",
            "--init",
            "4,0,-0.5,0.5,0.6,1.7",
        ])
        .arg("--pcap")
        .arg(&pcap)
        .output()
        .unwrap();
    assert!(failed(&short).contains("expected 7 numbers"));
    let flat = pvtrack()
        .command()
        .args([
            "replay",
            "--lidar",
            "qt64",
            "--init",
            "4,0,-0.5,0.5,0,1.7,0",
        ])
        .arg("--pcap")
        .arg(&pcap)
        .output()
        .unwrap();
    failed(&flat);
    let no_calib = pvtrack()
        .command()
        .args(["replay", "--lidar", "qt64", "--init", INIT])
        .arg("--pcap")
        .arg(&pcap)
        .output()
        .unwrap();
    let msg = failed(&no_calib).to_lowercase();
    assert!(msg.contains("calib"), "{msg}");
    let images = pvtrack()
        .command()
        .args(["replay", "--lidar", "qt64", "--init", INIT])
        .arg("--pcap")
        .arg(&pcap)
        .arg("--calib")
        .arg(dir.join("PandarQT64.csv"))
        .args(["--images", "/nonexistent"])
        .output()
        .unwrap();
    assert!(failed(&images).contains("--camera-calib"));
}

#[test]
fn live_tracks_packets_sent_over_udp_on_loopback() {
    let Some(dir) = require("lidar/nebula-vlp16") else {
        return;
    };
    // A free port on loopback for the tracker to listen on.
    let port = UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let child = pvtrack()
        .command()
        .args([
            "live",
            "--lidar",
            "vlp16",
            "--bind",
            "127.0.0.1",
            "--idle-timeout-s",
            "1.5",
            "--link",
            "pty",
            "--init",
            INIT,
        ])
        .args(["--lidar-port", &port.to_string()])
        .arg("--calib")
        .arg(dir.join("VLP16.yaml"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(500));
    let sender = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut pcap = PcapSource::open(&dir.join("packets.pcap"), Some(2368)).unwrap();
    let (mut payload, mut stats, mut sent) = (Vec::new(), SkipStats::default(), 0);
    while let Some(_time) = pcap.next_packet(&mut payload, &mut stats).unwrap() {
        sender.send_to(&payload, ("127.0.0.1", port)).unwrap();
        sent += 1;
        if sent % 50 == 0 {
            std::thread::sleep(Duration::from_millis(5)); // do not overrun the socket buffer
        }
    }
    assert_eq!(sent, 603);
    let out = child.wait_with_output().unwrap();
    let stdout = succeeded(&out);
    let scans: usize = stdout.split_whitespace().next().unwrap().parse().unwrap();
    assert!(scans >= 4, "{stdout}");
    assert!(
        stdout.contains(&format!(
            "sent {scans} target states, the far end decoded {scans}"
        )),
        "{stdout}"
    );
}
