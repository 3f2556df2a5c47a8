//! Puts memory.x where the linker finds it and re-runs when the recording, the camera file or
//! the weights change.
use std::path::PathBuf;

fn main() {
    let out = PathBuf::from(std::env::var_os("OUT_DIR").unwrap());
    std::fs::write(out.join("memory.x"), include_bytes!("memory.x")).unwrap();
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
    for var in ["PVTRACK_RECORDING", "PVTRACK_CAMERA", "PVTRACK_WEIGHTS"] {
        println!("cargo:rerun-if-env-changed={var}");
        if let Some(p) = std::env::var_os(var) {
            println!("cargo:rerun-if-changed={}", PathBuf::from(p).display());
        }
    }
}
