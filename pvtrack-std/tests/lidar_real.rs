//! The LiDAR decoders on the real captures in the shared data folder.

use std::collections::HashMap;
use std::path::Path;

use pvtrack_std::lidar::capture::{PacketSource, PcapSource};
use pvtrack_std::lidar::scan::{ReturnSelection, Scan, ScanAssembler, ScanConfig};
use pvtrack_std::lidar::source::LidarSource;
use pvtrack_std::lidar::vlp16::{Interpolation, Vlp16Calibration};
use pvtrack_std::lidar::{Decoder, LidarModel, ReturnType, SkipStats};
use pvtrack_std::pcd::Pcd;
use pvtrack_testkit::data::require;

/// Every packet of a capture through one assembler: (index of the packet
/// that completed it, scan), the final partial scan with index `usize::MAX`.
fn scans_by_packet(
    pcap: &Path,
    decoder: &Decoder,
    config: ScanConfig,
) -> (Vec<(usize, Scan)>, SkipStats) {
    let mut source = PcapSource::open(pcap, None).unwrap();
    let mut asm = ScanAssembler::new(config);
    let (mut stats, mut payload, mut out) = (SkipStats::default(), Vec::new(), Vec::new());
    let mut index = 0;
    while let Some(t) = source.next_packet(&mut payload, &mut stats).unwrap() {
        if let Some(scan) = asm.push_packet(decoder, &payload, t, &mut stats) {
            out.push((index, scan));
        }
        index += 1;
    }
    out.extend(asm.finish().map(|s| (usize::MAX, s)));
    (out, stats)
}

/// nebula's VLP-16 decoder calls the *farther* echo of a dual pair "first"
/// (it compares `current > other`); its codes are ours with first and last
/// swapped.
fn nebula_vlp16_code(t: ReturnType) -> u8 {
    let swapped = match t {
        ReturnType::FirstStrongest => ReturnType::LastStrongest,
        ReturnType::FirstWeak => ReturnType::LastWeak,
        ReturnType::LastStrongest => ReturnType::FirstStrongest,
        ReturnType::LastWeak => ReturnType::FirstWeak,
        other => other,
    };
    swapped.nebula_code()
}

#[test]
fn vlp16_agrees_with_nebula() {
    let Some(dir) = require("lidar/nebula-vlp16") else {
        return;
    };
    let mut calib = Vlp16Calibration::from_file(&dir.join("VLP16.yaml")).unwrap();
    calib.interpolation = Interpolation::Nebula;
    let decoder = Decoder::Vlp16(calib);
    // nebula's settings: dual return, scan phase 0°, 0.3 m … 300 m, and its
    // default field of view cloud_min_angle 0° … cloud_max_angle 359°.
    let config = ScanConfig {
        cut_cdeg: 0,
        min_range_m: 0.3,
        max_range_m: 300.0,
        returns: ReturnSelection::All,
        azimuth_window: Some((0, 35_900)),
    };
    let (scans, stats) = scans_by_packet(&dir.join("packets.pcap"), &decoder, config);
    assert_eq!((stats.packets, stats.skipped()), (603, 0), "{stats}");
    // scans.txt: the 4th message holds packets 453..=602.
    let in_fourth: Vec<&Scan> = scans
        .iter()
        .filter(|(i, _)| (453..=602).contains(i))
        .map(|(_, s)| s)
        .collect();
    assert_eq!(
        in_fourth.len(),
        1,
        "exactly one scan completes in the 4th message"
    );
    let ours = in_fourth[0];

    let expected = Pcd::read(&dir.join("expected-1673400472138016708.pcd")).unwrap();
    let col = |n: &str| expected.column(n).unwrap_or_else(|| panic!("field {n}"));
    let (x, y, z) = (col("x"), col("y"), col("z"));
    let (channel, azimuth, return_type) = (col("channel"), col("azimuth"), col("return_type"));
    assert_eq!(expected.points, 14_831);

    let mut index: HashMap<(u16, u16, u8), Vec<usize>> = HashMap::new();
    for (i, p) in ours.points.iter().enumerate() {
        index
            .entry((p.ring, p.azimuth_cdeg, nebula_vlp16_code(p.return_type)))
            .or_default()
            .push(i);
    }
    let mut used = vec![false; ours.points.len()];
    let mut missing = Vec::new();
    let mut worst = 0f64;
    for i in 0..expected.points {
        let cdeg = (azimuth[i].to_degrees() * 100.0).round() as u16 % 36_000;
        let key = (channel[i] as u16, cdeg, return_type[i] as u8);
        let hit = index.get(&key).and_then(|cands| {
            cands.iter().copied().find(|&j| {
                let p = &ours.points[j];
                let d = (p.x as f64 - x[i])
                    .abs()
                    .max((p.y as f64 - y[i]).abs())
                    .max((p.z as f64 - z[i]).abs());
                !used[j] && d <= 1e-3
            })
        });
        match hit {
            Some(j) => {
                used[j] = true;
                let p = &ours.points[j];
                worst = worst.max(
                    (p.x as f64 - x[i])
                        .abs()
                        .max((p.y as f64 - y[i]).abs())
                        .max((p.z as f64 - z[i]).abs()),
                );
            }
            None => missing.push(i),
        }
    }
    let shown: Vec<_> = missing
        .iter()
        .take(5)
        .map(|&i| {
            (
                channel[i],
                azimuth[i].to_degrees(),
                return_type[i],
                x[i],
                y[i],
                z[i],
            )
        })
        .collect();
    assert!(
        missing.is_empty(),
        "{} of {} expected points not found, e.g. {shown:?}",
        missing.len(),
        expected.points
    );
    assert_eq!(ours.points.len(), expected.points, "point counts differ");
    println!(
        "nebula agreement: {} points, worst xyz difference {:.2e} m",
        expected.points, worst
    );
}

/// Histogram of z in 5 cm bins: the fullest bin's centre.
fn z_mode(scan: &Scan) -> f32 {
    let mut bins: HashMap<i32, usize> = HashMap::new();
    for p in &scan.points {
        *bins.entry((p.z / 0.05).floor() as i32).or_default() += 1;
    }
    let (&bin, _) = bins.iter().max_by_key(|&(b, n)| (*n, -*b)).unwrap();
    (bin as f32 + 0.5) * 0.05
}

#[test]
fn vlp16_rust_lidar_utils_capture_is_one_plausible_scan() {
    let Some(pcap) = require("lidar/vlp16-rust-lidar-utils/velodyne_vlp16.pcap") else {
        return;
    };
    let decoder = Decoder::new(LidarModel::Vlp16, None).unwrap();
    // The capture starts at azimuth 250.35° and runs just over a turn: cut there.
    let config = ScanConfig {
        cut_cdeg: 25_000,
        ..ScanConfig::default()
    };
    let source = LidarSource::from_pcap(&pcap, Some(2368), decoder, config).unwrap();
    let mut source = source;
    let scans: Vec<Scan> = source.by_ref().map(Result::unwrap).collect();
    let stats = *source.stats();
    // 84 data packets; the 16 position packets' IPv4 headers claim 1234
    // bytes in 554-byte frames, so they are skipped as truncated.
    assert_eq!(
        (stats.packets, stats.truncated_frame, stats.skipped()),
        (84, 16, 16),
        "{stats}"
    );
    let full: Vec<&Scan> = scans.iter().filter(|s| s.is_full_turn()).collect();
    assert_eq!(full.len(), 1, "one full turn");
    let scan = full[0];
    let mut rings = [0usize; 16];
    for p in &scan.points {
        rings[p.ring as usize] += 1;
    }
    assert!(
        rings.iter().all(|&n| n > 100),
        "all 16 rings populated: {rings:?}"
    );
    // Duration of one turn at 10 Hz.
    let span_ms = scan.points.last().unwrap().time_ns as f64 / 1e6;
    assert!((90.0..110.0).contains(&span_ms), "turn took {span_ms} ms");
    // The ground: the most populated height band, below the sensor.
    let ground = z_mode(scan);
    println!(
        "rings {rings:?}, ground at z = {ground:.3} m, {} points",
        scan.points.len()
    );
    assert!((-2.5..-0.3).contains(&ground), "ground at {ground} m");
}

#[test]
fn qt64_capture_gives_one_turn_per_message() {
    let Some(dir) = require("lidar/nebula-qt64") else {
        return;
    };
    let decoder = Decoder::new(LidarModel::Qt64, Some(&dir.join("PandarQT64.csv"))).unwrap();
    let pcap = dir.join("packets.pcap");
    // Cut where the 2nd message (packets 300..599) begins.
    let mut src = PcapSource::open(&pcap, None).unwrap();
    let (mut stats, mut payload) = (SkipStats::default(), Vec::new());
    let mut first_azimuth = Vec::new();
    while src.next_packet(&mut payload, &mut stats).unwrap().is_some() {
        first_azimuth.push(u16::from_le_bytes([payload[12], payload[13]]));
    }
    assert_eq!(first_azimuth.len(), 1200);
    let cut = first_azimuth[300];
    // No near-range filter: the lowest beams see mostly the housing (3–8 cm),
    // and every ring should show up.
    let config = ScanConfig {
        cut_cdeg: cut,
        min_range_m: 0.0,
        max_range_m: 60.0,
        ..ScanConfig::default()
    };
    let (scans, stats) = scans_by_packet(&pcap, &decoder, config);
    assert_eq!((stats.packets, stats.skipped()), (1200, 0), "{stats}");
    // Each message boundary completes a turn: packets 300, 600 and 900 start new scans.
    let ends: Vec<usize> = scans.iter().map(|(i, _)| *i).collect();
    assert_eq!(ends, [300, 600, 900, usize::MAX]);
    for (_, scan) in &scans[1..3] {
        assert!(scan.is_full_turn());
        let mut rings = vec![0usize; 64];
        for p in &scan.points {
            rings[p.ring as usize] += 1;
        }
        assert!(rings.iter().all(|&n| n > 0), "all 64 rings: {rings:?}");
        // 600 rpm: one turn in 100 ms.
        let span_ms = scan.points.last().unwrap().time_ns as f64 / 1e6;
        assert!((95.0..105.0).contains(&span_ms), "turn took {span_ms} ms");
        // Dual return: both echoes of some firings differ and both are kept.
        let dual = scan
            .points
            .iter()
            .filter(|p| p.return_type.nebula_code() != 6)
            .count();
        assert!(dual > 0, "no distinct second echoes");
        // The calibrated elevations span −52° … +52°.
        let elevation =
            |p: &&pvtrack_std::lidar::LidarPoint| (p.z / p.distance).asin().to_degrees();
        let (lo, hi) = scan
            .points
            .iter()
            .map(|p| elevation(&p))
            .fold((90f32, -90f32), |(l, h), e| (l.min(e), h.max(e)));
        assert!(lo < -50.0 && hi > 50.0, "elevations {lo}..{hi}");
        let far = scan.points.iter().filter(|p| p.distance > 0.1).count();
        println!(
            "QT64 turn: {} points ({far} beyond 0.1 m), {dual} distinct dual echoes",
            scan.points.len()
        );
    }
}
