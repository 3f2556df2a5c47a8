//! Project automation. `cargo xtask help` lists the tasks.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

mod firmware;
mod scene;

pub(crate) const NO_STD_TARGET: &str = "thumbv7em-none-eabihf";
const CORE_CRATES: [&str; 3] = ["pvtrack-geometry", "pvtrack-nn", "pvtrack-tracker"];

fn main() -> ExitCode {
    let task = std::env::args().nth(1).unwrap_or_default();
    let result = match task.as_str() {
        "no-std" => no_std(),
        "firmware" => firmware::firmware(std::env::args().nth(2).map(PathBuf::from)),
        _ => {
            eprintln!("usage: cargo xtask <task>\n\ntasks:\n  no-std              build the core crates for {NO_STD_TARGET} and link tests/no-std-check\n  firmware [REC.bin]  run the Cortex-M7 firmware under QEMU on a recorded sequence and compare with the host");
            return ExitCode::from(2);
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask {task}: {e}");
            ExitCode::FAILURE
        }
    }
}

pub(crate) fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Where the bare-metal binaries are built (their own workspaces, so an
/// inherited `CARGO_TARGET_DIR` must not scatter them).
pub(crate) fn cross_target_dir() -> PathBuf {
    root().join("target/cross")
}

pub(crate) fn cargo() -> Command {
    let mut c = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    c.current_dir(root());
    c
}

pub(crate) fn run(mut c: Command) -> Result<(), String> {
    eprintln!("+ {c:?}");
    let status = c.status().map_err(|e| format!("cannot start {c:?}: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("{c:?} failed: {status}"))
    }
}

/// Proves the core crates need neither std nor alloc: each builds for a
/// bare-metal target, and a `#![no_main]` binary with no global allocator
/// that calls into all of them links.
fn no_std() -> Result<(), String> {
    for krate in CORE_CRATES {
        let mut c = cargo();
        c.args(["build", "--release", "-p", krate, "--target", NO_STD_TARGET]);
        run(c)?;
    }
    let mut c = cargo();
    c.args([
        "build",
        "--release",
        "--manifest-path",
        "tests/no-std-check/Cargo.toml",
    ]);
    c.args(["--target", NO_STD_TARGET]);
    run(c)?;
    let elf = root()
        .join("tests/no-std-check/target")
        .join(NO_STD_TARGET)
        .join("release/no-std-check");
    let size = std::fs::metadata(&elf)
        .map_err(|e| format!("{}: {e}", elf.display()))?
        .len();
    eprintln!("no-std: linked {} ({size} bytes)", elf.display());
    Ok(())
}
