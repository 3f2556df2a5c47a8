//! Both KITTI label parsers over arbitrary text: never a panic, and what
//! parses formats back to text that parses to the same labels.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use pvtrack_std::kitti::{format_label_02, format_label_2, parse_label_02, parse_label_2};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = Path::new("fuzz.txt");
    if let Ok(labels) = parse_label_2(text, path) {
        let again =
            parse_label_2(&format_label_2(&labels), path).expect("formatted label_2 parses");
        assert_eq!(again, labels);
    }
    if let Ok(labels) = parse_label_02(text, path) {
        let again =
            parse_label_02(&format_label_02(&labels), path).expect("formatted label_02 parses");
        assert_eq!(again, labels);
    }
});
