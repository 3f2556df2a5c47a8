//! Whole-file reads and writes that name the file when they fail.

use std::path::Path;

use super::error::KittiError;

pub(crate) fn read_text(path: &Path) -> Result<String, KittiError> {
    std::fs::read_to_string(path).map_err(|e| KittiError::io(path, e))
}

pub(crate) fn read_bytes(path: &Path) -> Result<Vec<u8>, KittiError> {
    std::fs::read(path).map_err(|e| KittiError::io(path, e))
}

/// Creates the file's folder first, so writers can fill an empty tree.
pub(crate) fn create_parent(path: &Path) -> Result<(), KittiError> {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => {
            std::fs::create_dir_all(dir).map_err(|e| KittiError::io(dir, e))
        }
        _ => Ok(()),
    }
}

pub(crate) fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), KittiError> {
    create_parent(path)?;
    std::fs::write(path, bytes).map_err(|e| KittiError::io(path, e))
}

pub(crate) fn write_text(path: &Path, text: &str) -> Result<(), KittiError> {
    write_bytes(path, text.as_bytes())
}
