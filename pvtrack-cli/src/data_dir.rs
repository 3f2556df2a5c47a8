//! Where the real data lives: `PVTRACK_DATA`, by default `../shared/data`
//! (the default of the commands that read the shared data).

use std::path::PathBuf;

/// Environment variable that points at the shared data folder.
pub const DATA_ENV: &str = "PVTRACK_DATA";

/// The data folder: `$PVTRACK_DATA`, or `../shared/data` relative to the
/// workspace root this binary was built from.
pub fn data_root() -> PathBuf {
    if let Some(p) = std::env::var_os(DATA_ENV) {
        return PathBuf::from(p);
    }
    let workspace = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    workspace.join("../shared/data")
}
