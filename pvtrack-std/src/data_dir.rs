//! Where the real data lives: `PVTRACK_DATA`, by default `../shared/data`.

use std::path::PathBuf;

/// Environment variable that points at the shared data folder.
pub const DATA_ENV: &str = "PVTRACK_DATA";

/// The data folder: `$PVTRACK_DATA`, or `../shared/data` relative to the
/// workspace root (so it works from `cargo test` in any crate).
pub fn data_root() -> PathBuf {
    if let Some(p) = std::env::var_os(DATA_ENV) {
        return PathBuf::from(p);
    }
    let workspace = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    workspace.join("../shared/data")
}

/// For tests: the data path `rel` under [`data_root`], if it exists.
///
/// When it is missing, a test must not pass silently: with `CI` set this
/// panics (the test fails); otherwise it prints one line saying the test was
/// skipped and why, and returns `None`.
pub fn require(rel: &str) -> Option<PathBuf> {
    let p = data_root().join(rel);
    if p.exists() {
        return Some(p);
    }
    let msg = format!(
        "real data missing: {} (set {DATA_ENV} to the shared data folder)",
        p.display()
    );
    if std::env::var_os("CI").is_some() {
        panic!("{msg}");
    }
    eprintln!("SKIPPED: {msg}");
    None
}
