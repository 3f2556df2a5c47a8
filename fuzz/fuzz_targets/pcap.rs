//! Capture files: pcap / pcapng framing, link layers, IPv4 and UDP, then the
//! VLP-16 decoder and the scan assembler on whatever payloads come out.
#![no_main]

use std::io::Cursor;
use std::path::Path;

use libfuzzer_sys::fuzz_target;
use pvtrack_std::lidar::capture::PcapSource;
use pvtrack_std::lidar::scan::ScanConfig;
use pvtrack_std::lidar::source::LidarSource;
use pvtrack_std::lidar::vlp16::Vlp16Calibration;
use pvtrack_std::lidar::Decoder;

fuzz_target!(|data: &[u8]| {
    let Ok(packets) = PcapSource::from_reader(Path::new("fuzz.pcap"), Cursor::new(data.to_vec()), None) else {
        return;
    };
    let decoder = Decoder::Vlp16(Vlp16Calibration::nominal());
    let mut scans = LidarSource::new(packets, decoder, ScanConfig::default());
    // Bounded: a capture this size cannot hold more scans than frames.
    for scan in scans.by_ref().take(10_000) {
        let Ok(scan) = scan else { break };
        assert!(scan.points.iter().all(|p| p.distance > 0.3 && p.distance < 300.0));
    }
});
