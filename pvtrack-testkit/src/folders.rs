//! Output folders of the simulator and the CLI: listing them, and comparing two byte for byte.

use std::path::{Path, PathBuf};

/// Every file below `root`, relative to it, sorted.
pub fn files(root: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p.strip_prefix(root).unwrap().to_path_buf());
            }
        }
    }
    out.sort();
    out
}

/// The files below `a` ([`files`]), after asserting that `b` holds the same
/// files byte for byte.
pub fn same_files(a: &Path, b: &Path) -> Vec<PathBuf> {
    let listed = files(a);
    assert_eq!(listed, files(b));
    for f in &listed {
        let (x, y) = (
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
        );
        assert!(x == y, "{} differs between identical runs", f.display());
    }
    listed
}
