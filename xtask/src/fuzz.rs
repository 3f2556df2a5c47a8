//! `cargo xtask fuzz`: every target of `fuzz/` (or the ones named) for a while each, through
//! `cargo +nightly fuzz run`, and one line per target of what it did.

use std::process::Command;

use crate::root;

/// How long each target runs unless told, seconds.
const DEFAULT_SECONDS: u32 = 60;

/// What `cargo xtask fuzz` was asked.
#[derive(Debug, PartialEq)]
pub(crate) struct Options {
    seconds: u32,
    targets: Vec<String>,
}

/// `[--seconds N] [TARGET...]`.
pub(crate) fn options(args: &[String]) -> Result<Options, String> {
    let mut o = Options {
        seconds: DEFAULT_SECONDS,
        targets: Vec::new(),
    };
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--seconds" => {
                let n = it.next().ok_or("--seconds needs a value")?;
                o.seconds = match n.parse() {
                    Ok(s) if s > 0 => s,
                    _ => return Err(format!("--seconds {n:?} is not a positive whole number")),
                };
            }
            flag if flag.starts_with('-') => return Err(format!("unknown argument {flag:?}")),
            target => o.targets.push(target.to_string()),
        }
    }
    Ok(o)
}

/// The `[[bin]]` names of a cargo-fuzz manifest, in order.
fn targets_of(manifest: &str) -> Vec<String> {
    let mut names = Vec::new();
    let mut in_bin = false;
    for line in manifest.lines().map(str::trim) {
        if line.starts_with('[') {
            in_bin = line == "[[bin]]";
        } else if let (true, Some(value)) = (in_bin, line.strip_prefix("name")) {
            if let Some(name) = value.trim_start().strip_prefix('=') {
                names.push(name.trim().trim_matches('"').to_string());
            }
        }
    }
    names
}

/// libFuzzer's closing "Done N runs in S second(s)", if it printed one.
fn runs_done(stderr: &str) -> Option<&str> {
    stderr.lines().rev().find_map(|l| {
        l.strip_prefix("Done ")
            .and_then(|rest| rest.split(" runs").next())
    })
}

/// Where libFuzzer wrote the input that failed, if it did.
fn crash_input(stderr: &str) -> Option<&str> {
    stderr
        .lines()
        .find_map(|l| l.split("Test unit written to ").nth(1).map(str::trim))
}

pub(crate) fn fuzz(o: Options) -> Result<(), String> {
    let dir = root().join("fuzz");
    let manifest = std::fs::read_to_string(dir.join("Cargo.toml"))
        .map_err(|e| format!("{}: {e}", dir.join("Cargo.toml").display()))?;
    let all = targets_of(&manifest);
    let targets = if o.targets.is_empty() {
        all
    } else {
        if let Some(unknown) = o.targets.iter().find(|t| !all.contains(t)) {
            return Err(format!(
                "no fuzz target {unknown:?} (there are: {})",
                all.join(", ")
            ));
        }
        o.targets
    };
    // The rustup proxy `cargo`, not `$CARGO` (this toolchain's own binary): only the proxy
    // understands `+nightly`.
    let ready = Command::new("cargo")
        .args(["+nightly", "fuzz", "--version"])
        .current_dir(&dir)
        .output()
        .is_ok_and(|out| out.status.success());
    if !ready {
        return Err(
            "needs nightly and cargo-fuzz: `rustup toolchain install nightly` and \
                    `cargo install cargo-fuzz`"
                .into(),
        );
    }
    let mut failed = Vec::new();
    for t in &targets {
        let mut c = Command::new("cargo");
        c.current_dir(&dir)
            .args(["+nightly", "fuzz", "run", t, "--"]);
        // The tracker target holds the model and its arena; 2 GiB is libFuzzer's default.
        c.args([
            format!("-max_total_time={}", o.seconds),
            "-rss_limit_mb=4096".into(),
        ]);
        eprintln!("+ {c:?}");
        let out = c.output().map_err(|e| format!("cannot start {c:?}: {e}"))?;
        let stderr = String::from_utf8_lossy(&out.stderr);
        if out.status.success() {
            let runs = runs_done(&stderr).unwrap_or("?");
            eprintln!("fuzz {t}: {runs} runs in {} s, no failure", o.seconds);
        } else {
            let input = crash_input(&stderr).unwrap_or("(no input written: see the output above)");
            eprintln!("{stderr}");
            eprintln!("fuzz {t}: FAILED ({}), input {input}", out.status);
            failed.push(t.clone());
        }
    }
    if failed.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "{} of {} targets failed: {}",
            failed.len(),
            targets.len(),
            failed.join(", ")
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_targets_are_the_bin_names_in_order() {
        let manifest = "[package]\nname = \"pvtrack-fuzz\"\n\n[dependencies]\nname = 1\n\n\
                        [[bin]]\nname = \"kitti_label\"\npath = \"a.rs\"\n\n[[bin]]\n\
                        path = \"b.rs\"\nname=\"tracker\"\n";
        assert_eq!(targets_of(manifest), ["kitti_label", "tracker"]);
    }

    #[test]
    fn every_target_of_the_fuzz_manifest_has_its_source() {
        let dir = root().join("fuzz");
        let manifest = std::fs::read_to_string(dir.join("Cargo.toml")).unwrap();
        let targets = targets_of(&manifest);
        assert!(targets.len() >= 13, "{targets:?}");
        for t in targets {
            let source = dir.join("fuzz_targets").join(format!("{t}.rs"));
            assert!(source.is_file(), "{} is missing", source.display());
        }
    }

    #[test]
    fn libfuzzer_output_is_read_for_runs_and_crashes() {
        let ok = "#1024 pulse\nDone 12646 runs in 121 second(s)\n";
        assert_eq!(runs_done(ok), Some("12646"));
        assert_eq!(crash_input(ok), None);
        let crash = "==1== ERROR: libFuzzer: deadly signal\n\
                     artifact_prefix='a/'; Test unit written to a/crash-ab12\nBase64: AA==\n";
        assert_eq!(crash_input(crash), Some("a/crash-ab12"));
        assert_eq!(runs_done(crash), None);
    }

    #[test]
    fn options_take_seconds_and_targets_and_refuse_the_rest() {
        let args = |s: &[&str]| s.iter().map(|a| a.to_string()).collect::<Vec<_>>();
        let o = options(&args(&["--seconds", "5", "tracker", "pcap"])).unwrap();
        assert_eq!(
            o,
            Options {
                seconds: 5,
                targets: args(&["tracker", "pcap"])
            }
        );
        assert_eq!(options(&[]).unwrap().seconds, DEFAULT_SECONDS);
        for bad in [
            &["--seconds"][..],
            &["--seconds", "0"],
            &["--seconds", "x"],
            &["--jobs", "2"],
        ] {
            assert!(options(&args(bad)).is_err(), "{bad:?}");
        }
    }
}
