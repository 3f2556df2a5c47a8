//! Hesai Pandar QT64 packets and calibration CSV.
#![no_main]

use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use pvtrack_std::lidar::qt64::{self, Qt64Calibration};

/// A calibration with the QT64's spread of angles (−52° … +52°, ±9°).
fn calibration() -> &'static Qt64Calibration {
    static CALIB: OnceLock<Qt64Calibration> = OnceLock::new();
    CALIB.get_or_init(|| {
        let text: String = (1..=64)
            .map(|i| format!("{i},{},{}\n", -52.0 + 1.65 * i as f32, if i % 2 == 0 { 8.7 } else { -5.3 }))
            .collect();
        Qt64Calibration::parse(&text).expect("valid calibration")
    })
}

fuzz_target!(|data: &[u8]| {
    let Some((&selector, rest)) = data.split_first() else { return };
    if selector & 1 == 1 {
        if let Ok(text) = std::str::from_utf8(rest) {
            let _ = Qt64Calibration::parse(text);
        }
        return;
    }
    let _ = qt64::sensor_time_ns(rest);
    let mut n = 0usize;
    let result = qt64::decode(rest, calibration(), |p| {
        assert!(p.x.is_finite() && p.y.is_finite() && p.z.is_finite());
        assert!(p.ring < 64 && p.azimuth_cdeg < 36_000 && p.sweep_cdeg < 36_000);
        n += 1;
    });
    assert!(n <= 4 * 64);
    if result.is_err() {
        assert_eq!(n, 0, "a rejected packet gives no points");
    }
});
