//! The camera timestamp parser (decimal seconds or a KITTI-raw date-time) over
//! arbitrary text: never a panic, and every time it accepts is finite.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pvtrack_std::camera::parse_time;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(t) = parse_time(text) {
        assert!(t.is_finite(), "{text:?} -> {t}");
    }
});
