//! The shared data folder (`PVTRACK_DATA`, by default `../shared/data` beside
//! the workspace), read in place.

use std::path::{Path, PathBuf};

/// Environment variable that points at the shared data folder.
pub const DATA_ENV: &str = "PVTRACK_DATA";

/// The workspace this kit was built in.
const WORKSPACE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/..");

/// The data folder: `$PVTRACK_DATA`, else `../shared/data` from the workspace root.
pub fn data_root() -> PathBuf {
    std::env::var_os(DATA_ENV).map_or_else(
        || Path::new(WORKSPACE).join("../shared/data"),
        PathBuf::from,
    )
}

/// The data path `rel` under [`data_root`], if it exists.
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
