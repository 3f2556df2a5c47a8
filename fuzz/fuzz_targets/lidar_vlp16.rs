//! VLP-16 packets (both interpolation models) and calibration YAML.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pvtrack_std::lidar::vlp16::{self, Interpolation, Vlp16Calibration};

fuzz_target!(|data: &[u8]| {
    let Some((&selector, rest)) = data.split_first() else { return };
    if selector & 1 == 1 {
        if let Ok(text) = std::str::from_utf8(rest) {
            let _ = Vlp16Calibration::parse(text);
        }
        return;
    }
    let mut calib = Vlp16Calibration::nominal();
    if selector & 2 == 2 {
        calib.interpolation = Interpolation::Nebula;
    }
    let _ = vlp16::sensor_time_ns(rest);
    let mut n = 0usize;
    let result = vlp16::decode(rest, &calib, |p| {
        assert!(p.x.is_finite() && p.y.is_finite() && p.z.is_finite());
        assert!(p.ring < 16 && p.azimuth_cdeg < 36_000 && p.sweep_cdeg < 36_000);
        n += 1;
    });
    assert!(n <= 12 * 32);
    if result.is_err() {
        assert_eq!(n, 0, "a rejected packet gives no points");
    }
});
