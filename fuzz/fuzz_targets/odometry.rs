//! The robot odometry log parser over arbitrary text: never a panic, and every
//! entry it accepts is finite (the tracker integrates it).
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use pvtrack_std::kitti::parse_odometry;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(log) = parse_odometry(text, Path::new("fuzz.txt")) {
        for o in log.values() {
            let values = [o.vx, o.vy, o.yaw_rate, o.roll, o.pitch];
            assert!(values.iter().all(|v| v.is_finite()), "{o:?}");
        }
    }
});
