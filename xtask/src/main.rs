//! Project automation. `cargo xtask help` lists the tasks.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

mod camera;
mod firmware;
mod fuzz;
mod host;
mod scene;

pub(crate) const NO_STD_TARGET: &str = "thumbv7em-none-eabihf";
const CORE_CRATES: [&str; 4] = [
    "pvtrack-geometry",
    "pvtrack-nn",
    "pvtrack-link",
    "pvtrack-tracker",
];

fn main() -> ExitCode {
    let task = std::env::args().nth(1).unwrap_or_default();
    let args: Vec<String> = std::env::args().skip(2).collect();
    let result = match task.as_str() {
        "no-std" => no_std(),
        "firmware" => firmware_options(&args).and_then(firmware::firmware),
        "random-model" => random_model(&args),
        "fuzz" => fuzz::options(&args).and_then(fuzz::fuzz),
        _ => {
            eprintln!("usage: cargo xtask <task>\n\ntasks:\n  no-std         build the core crates for {NO_STD_TARGET} and link tests/no-std-check\n  firmware [--model FILE [--int8] | --baseline] [--recording REC.bin --camera CAM.bin]\n                 run the Cortex-M7 firmware under QEMU on a recorded sequence and compare with\n                 the host; PvTracker over FILE (default {}, the baseline if it is absent),\n                 with --int8 over FILE quantized as `pvtrack quantize` does\n  random-model FILE [--seed N]\n                 write a seeded random-init weights container (for development, not a model)\n  fuzz [--seconds N] [TARGET...]\n                 run every target of fuzz/ (or those named) N seconds each (default 60) with\n                 cargo-fuzz on nightly; fails naming any target that found a failing input", firmware::DEFAULT_MODEL);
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

fn firmware_options(args: &[String]) -> Result<firmware::Options, String> {
    let mut o = firmware::Options::default();
    let (mut recording, mut camera) = (None, None);
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = || {
            it.next()
                .map(PathBuf::from)
                .ok_or_else(|| format!("{a} needs a value"))
        };
        match a.as_str() {
            "--model" => o.model = Some(value()?),
            "--recording" => recording = Some(value()?),
            "--camera" => camera = Some(value()?),
            "--baseline" => o.baseline = true,
            "--int8" => o.int8 = true,
            other => return Err(format!("unknown argument {other:?}")),
        }
    }
    o.recording = match (recording, camera) {
        (Some(r), Some(c)) => Some((r, c)),
        (None, None) => None,
        _ => return Err("--recording and --camera go together".into()),
    };
    Ok(o)
}

/// `cargo xtask random-model FILE [--seed N]`: `random_init(seed)` weights in the container
/// format, for developing and benchmarking before a trained model exists.
fn random_model(args: &[String]) -> Result<(), String> {
    use pvtrack_tracker::network::{container_len, random_init, write_container};
    let path = args.first().ok_or("random-model needs an output FILE")?;
    let seed = match args.get(1..) {
        Some([flag, n]) if flag == "--seed" => n.parse().map_err(|_| format!("bad seed {n:?}"))?,
        Some([]) | None => 1,
        _ => return Err("usage: random-model FILE [--seed N]".into()),
    };
    let mut bytes = vec![0u8; container_len()];
    let n = write_container(&mut bytes, random_init(seed)).map_err(|e| e.to_string())?;
    std::fs::write(path, &bytes[..n]).map_err(|e| format!("{path}: {e}"))?;
    eprintln!(
        "random-model: wrote {path} ({n} bytes, random_init seed {seed}: NOT a trained model)"
    );
    Ok(())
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
