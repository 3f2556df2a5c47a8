//! End to end: `pvtrack bench` on a few frames prints the scene, the model, frames per second
//! and the per-stage split (the shape of the report, not the times).

use pvtrack_std::model::seeded_container;
use pvtrack_testkit::cli::succeeded;

use crate::pvtrack;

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
    std::fs::write(model.path(), seeded_container(3).unwrap()).unwrap();
    let stdout = succeeded(
        &pvtrack().output(
            ["bench", "--frames", "3", "--model"]
                .map(std::ffi::OsStr::new)
                .into_iter()
                .chain([model.path().as_os_str()]),
        ),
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
    let stderr =
        pvtrack().stderr_of_failure(["bench", "--frames", "1", "--model", "no/such/model.pvw"]);
    assert!(stderr.contains("no/such/model.pvw"), "{stderr}");
}
