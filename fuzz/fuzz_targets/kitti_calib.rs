//! The KITTI calibration parser over arbitrary text: never a panic, and what
//! parses formats back to text that parses to the same matrices.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use pvtrack_std::kitti::{format_calib, parse_calib};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = Path::new("fuzz.txt");
    if let Ok(calib) = parse_calib(text, path) {
        let again = parse_calib(&format_calib(&calib), path).expect("formatted calib parses");
        assert_eq!(again, calib);
    }
});
