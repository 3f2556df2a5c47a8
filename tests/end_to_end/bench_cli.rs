//! End to end: `pvtrack bench` on a few frames prints the scene, the model, frames per second
//! and the per-stage split (the shape of the report, not the times).

use std::process::Command;

fn number_after(line: &str, key: &str) -> f64 {
    let rest = &line[line
        .find(key)
        .unwrap_or_else(|| panic!("{key:?} in {line:?}"))
        + key.len()..];
    let word: String = rest
        .trim_start()
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == '.')
        .collect();
    word.parse()
        .unwrap_or_else(|_| panic!("a number after {key:?} in {line:?}"))
}

#[test]
fn bench_prints_fps_and_the_stage_split() {
    let model = tempfile::NamedTempFile::new().unwrap();
    // A random-init container, so the test does not depend on a trained model existing.
    let mut bytes = vec![0u8; pvtrack_tracker::network::container_len()];
    let n = pvtrack_tracker::network::write_container(
        &mut bytes,
        pvtrack_tracker::network::random_init(3),
    )
    .unwrap();
    std::fs::write(model.path(), &bytes[..n]).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_pvtrack-e2e"))
        .args(["bench", "--frames", "3", "--model"])
        .arg(model.path())
        .output()
        .expect("run pvtrack");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "pvtrack bench failed: {}\n{stdout}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line = |prefix: &str| {
        stdout
            .lines()
            .find(|l| l.starts_with(prefix))
            .unwrap_or_else(|| panic!("no {prefix:?} line in:\n{stdout}"))
    };
    assert!(line("scene: ").contains("4 frames"), "{stdout}");
    assert!(line("model: ").contains(&model.path().display().to_string()));
    let update = line("update: ");
    assert!(update.contains("3 timed"), "{update}");
    assert!(number_after(update, "median") > 0.0);
    assert!(
        number_after(update, "ms,") > 0.0,
        "frames per second in {update}"
    );
    assert!(update.ends_with("frames per second"), "{update}");
    let split = line("split (median ms): ");
    for stage in ["prepare", "network", "conclude"] {
        assert!(number_after(split, stage) >= 0.0);
    }
}

#[test]
fn bench_names_a_missing_model() {
    let out = Command::new(env!("CARGO_BIN_EXE_pvtrack-e2e"))
        .args(["bench", "--frames", "1", "--model", "no/such/model.pvw"])
        .output()
        .expect("run pvtrack");
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("no/such/model.pvw"), "{stderr}");
}
