//! Puts memory.x where the linker finds it and re-runs when the recording changes.
use std::path::PathBuf;

fn main() {
    let out = PathBuf::from(std::env::var_os("OUT_DIR").unwrap());
    std::fs::write(out.join("memory.x"), include_bytes!("memory.x")).unwrap();
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
    println!("cargo:rerun-if-env-changed=PVTRACK_RECORDING");
    if let Some(p) = std::env::var_os("PVTRACK_RECORDING") {
        println!("cargo:rerun-if-changed={}", PathBuf::from(p).display());
    }
}
