//! Packet sources on hostile captures (built here, byte by byte) and on a
//! real UDP socket over loopback.

use std::io::Cursor;
use std::net::UdpSocket;
use std::path::Path;
use std::time::Duration;

use pvtrack_std::lidar::capture::{PacketSource, PcapSource, UdpSource};
use pvtrack_std::lidar::rs16::{self, Rs16Calibration};
use pvtrack_std::lidar::scan::ScanConfig;
use pvtrack_std::lidar::source::LidarSource;
use pvtrack_std::lidar::{Decoder, LidarError, SkipStats};

const LINKTYPE_ETHERNET: u32 = 1;
const LINKTYPE_LINUX_SLL: u32 = 113;

/// A legacy pcap (µs timestamps) of `frames` as (seconds, µs, bytes).
fn pcap(linktype: u32, frames: &[(u32, u32, Vec<u8>)]) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(&0xa1b2_c3d4u32.to_le_bytes());
    out.extend_from_slice(&2u16.to_le_bytes());
    out.extend_from_slice(&4u16.to_le_bytes());
    out.extend_from_slice(&[0; 8]); // thiszone, sigfigs
    out.extend_from_slice(&65_535u32.to_le_bytes());
    out.extend_from_slice(&linktype.to_le_bytes());
    for (sec, usec, data) in frames {
        out.extend_from_slice(&sec.to_le_bytes());
        out.extend_from_slice(&usec.to_le_bytes());
        out.extend_from_slice(&(data.len() as u32).to_le_bytes());
        out.extend_from_slice(&(data.len() as u32).to_le_bytes());
        out.extend_from_slice(data);
    }
    out
}

fn ipv4(protocol: u8, body: &[u8]) -> Vec<u8> {
    let total = (20 + body.len()) as u16;
    let mut ip = vec![
        0x45, 0, 0, 0, 0, 0, 0x40, 0, 64, protocol, 0, 0, 10, 0, 0, 2, 10, 0, 0, 1,
    ];
    ip[2..4].copy_from_slice(&total.to_be_bytes());
    ip.extend_from_slice(body);
    ip
}

fn udp(port: u16, payload: &[u8]) -> Vec<u8> {
    let mut u = Vec::new();
    u.extend_from_slice(&6699u16.to_be_bytes());
    u.extend_from_slice(&port.to_be_bytes());
    u.extend_from_slice(&(8 + payload.len() as u16).to_be_bytes());
    u.extend_from_slice(&[0, 0]);
    u.extend_from_slice(payload);
    ipv4(17, &u)
}

fn ethernet(ethertype: u16, body: &[u8]) -> Vec<u8> {
    let mut f = vec![0x02; 12];
    f.extend_from_slice(&ethertype.to_be_bytes());
    f.extend_from_slice(body);
    f
}

fn cooked(body: &[u8]) -> Vec<u8> {
    let mut f = vec![0u8; 14];
    f.extend_from_slice(&0x0800u16.to_be_bytes());
    f.extend_from_slice(body);
    f
}

fn packet(k: u32) -> Vec<u8> {
    rs16::build_packet((k * 240 % 36_000) as u16, 20, |_, _| 1000)
}

fn drain(mut source: impl PacketSource) -> (Vec<(u64, usize)>, SkipStats, Option<LidarError>) {
    let (mut stats, mut payload, mut got) = (SkipStats::default(), Vec::new(), Vec::new());
    loop {
        match source.next_packet(&mut payload, &mut stats) {
            Ok(Some(t)) => got.push((t, payload.len())),
            Ok(None) => return (got, stats, None),
            Err(e) => return (got, stats, Some(e)),
        }
    }
}

fn from_bytes(bytes: Vec<u8>, port: Option<u16>) -> PcapSource {
    PcapSource::from_reader(Path::new("test.pcap"), Cursor::new(bytes), port).unwrap()
}

#[test]
fn pcap_skips_non_udp_frames_with_reasons_and_keeps_the_rest() {
    let frames = vec![
        (10, 0, ethernet(0x0800, &udp(6699, &packet(0)))),
        (10, 1, ethernet(0x0806, &[0u8; 28])),           // ARP
        (10, 2, ethernet(0x86DD, &[0x60; 60])),          // IPv6
        (10, 3, ethernet(0x0800, &ipv4(6, &[0u8; 40]))), // TCP
        (10, 4, ethernet(0x0800, &udp(7788, &[1, 2, 3]))), // DIFOP port
        (10, 5, ethernet(0x0800, &udp(6699, &packet(1))[..300])), // cut short
        (10, 6, vec![0x02; 9]),                          // runt frame
        (10, 7, ethernet(0x0800, &udp(6699, &packet(2)))),
    ];
    let (got, stats, err) = drain(from_bytes(pcap(LINKTYPE_ETHERNET, &frames), Some(6699)));
    assert!(err.is_none());
    assert_eq!(got, [(10_000_000_000, 1248), (10_000_007_000, 1248)]);
    assert_eq!(
        (stats.not_udp, stats.other_port, stats.truncated_frame),
        (3, 1, 2),
        "{stats}"
    );
    assert_eq!(stats.skipped(), 6);
}

#[test]
fn pcap_with_truncated_last_record_gives_the_packets_before_it() {
    let frames: Vec<_> = (0..3)
        .map(|k| (1, k, ethernet(0x0800, &udp(6699, &packet(k)))))
        .collect();
    let mut bytes = pcap(LINKTYPE_ETHERNET, &frames);
    bytes.truncate(bytes.len() - 500);
    let (got, stats, err) = drain(from_bytes(bytes, None));
    assert!(err.is_none(), "{err:?}");
    assert_eq!(got.len(), 2);
    assert_eq!(stats.truncated_record, 1, "{stats}");
}

#[test]
fn pcap_linux_cooked_capture_and_garbage_file() {
    let frames = vec![(5, 0, cooked(&udp(6699, &packet(0))))];
    let (got, stats, _) = drain(from_bytes(pcap(LINKTYPE_LINUX_SLL, &frames), Some(6699)));
    assert_eq!((got.len(), stats.skipped()), (1, 0));
    // A link type we do not unwrap is counted, not fatal.
    let (got, stats, _) = drain(from_bytes(pcap(147, &frames), None));
    assert_eq!((got.len(), stats.unsupported_link_type), (0, 1));
    let err = PcapSource::from_reader(Path::new("junk"), Cursor::new(vec![7u8; 100]), None).err();
    assert!(
        matches!(err, Some(LidarError::NotACapture { .. })),
        "{err:?}"
    );
}

#[test]
fn lidar_source_from_pcap_file_assembles_scans() {
    // 2.5 turns of RS-16 packets, 2.4° each, one every 1.333 ms.
    let frames: Vec<_> = (0..375u32)
        .map(|k| {
            (
                100 + k * 1333 / 1_000_000,
                k * 1333 % 1_000_000,
                ethernet(0x0800, &udp(6699, &packet(k))),
            )
        })
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("rs16.pcap");
    std::fs::write(&path, pcap(LINKTYPE_ETHERNET, &frames)).unwrap();
    let decoder = Decoder::Rs16(Rs16Calibration::nominal());
    let mut source =
        LidarSource::from_pcap(&path, Some(6699), decoder, ScanConfig::default()).unwrap();
    let scans: Vec<_> = source.by_ref().map(Result::unwrap).collect();
    assert_eq!(source.stats().packets, 375);
    // Cut at 0°: turns 0–360°, 360–720° and the half turn after.
    assert_eq!(scans.len(), 3);
    assert!(scans[0].is_full_turn() && scans[1].is_full_turn() && !scans[2].is_full_turn());
    assert_eq!(scans[1].points.len(), 150 * 12 * 32);
    // The second turn starts 150 packets after the first.
    let dt = scans[1].stamp_ns - scans[0].stamp_ns;
    assert!((199_000_000..201_000_000).contains(&dt), "{dt}");
}

#[test]
fn udp_source_receives_packets_over_loopback() {
    let decoder = Decoder::Rs16(Rs16Calibration::nominal());
    let idle = Some(Duration::from_millis(500));
    let mut source = LidarSource::from_udp(
        "127.0.0.1:0".parse().unwrap(),
        idle,
        decoder,
        ScanConfig::default(),
    )
    .unwrap();
    let target = source.packets().local_addr();
    let sender = std::thread::spawn(move || {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        for k in 0..200u32 {
            socket.send_to(&packet(k), target).unwrap();
            if k == 7 {
                socket.send_to(b"not a lidar packet", target).unwrap();
            }
            std::thread::sleep(Duration::from_micros(200));
        }
    });
    let scans: Vec<_> = source.by_ref().map(Result::unwrap).collect();
    sender.join().unwrap();
    let stats = *source.stats();
    // Loopback may drop under load, but not most of it.
    assert!(stats.packets >= 180, "{stats}");
    assert_eq!(stats.wrong_length, 1, "{stats}");
    // 200 packets × 2.4° = 480°: one full turn, then the rest.
    assert_eq!(scans.len(), 2);
    assert!(scans[0].points.len() > 140 * 12 * 32);
}

#[test]
fn udp_source_reports_a_busy_port() {
    let taken = UdpSocket::bind("127.0.0.1:0").unwrap();
    let err = UdpSource::bind(taken.local_addr().unwrap(), None).err();
    assert!(matches!(err, Some(LidarError::Io { .. })), "{err:?}");
}
