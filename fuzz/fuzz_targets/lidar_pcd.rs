//! PCD files (header and ascii / binary bodies).
#![no_main]

use libfuzzer_sys::fuzz_target;
use pvtrack_std::pcd::Pcd;

fuzz_target!(|data: &[u8]| {
    if let Ok(pcd) = Pcd::parse(data) {
        let elements: usize = pcd.fields.iter().map(|f| f.count).sum();
        assert_eq!(pcd.columns.len(), elements);
        assert!(pcd.columns.iter().all(|c| c.len() == pcd.points));
    }
});
