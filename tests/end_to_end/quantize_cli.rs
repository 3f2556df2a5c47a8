//! `pvtrack quantize` on the shipped model: the int8 file fits 256 KiB (all int8 or with the
//! default f32 layers), loads as a network, tracks, and every weight is within half a step of
//! its f32 value; bad input is refused.

use std::path::Path;

use pvtrack_cli::quantize::quantize;
use pvtrack_std::model::ModelFile;
use pvtrack_testkit::cli::{failed, succeeded};

use crate::pvtrack;

const SHIPPED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/pvtrack.pvw");

#[test]
fn the_shipped_model_quantizes_into_256_kib() {
    let model = ModelFile::read(Path::new(SHIPPED)).unwrap();
    let (bytes, report) = quantize(&model, &[]).unwrap();
    assert_eq!(report.bytes_in, model.bytes().len());
    assert_eq!(report.bytes_out, bytes.len());
    assert!(bytes.len() <= 256 * 1024, "{} bytes", bytes.len());
    // 63 weight matrices: every linear layer, attention projection and FFN.
    assert_eq!(report.matrices, 63);
    assert!(report.weights * 10 > pvtrack_tracker::network::parameter_count() * 9);
    // Rounding to the nearest of 127 steps a side: at most half a step, 1/254 of the row's max.
    assert!(report.worst_relative_error > 0.0);
    assert!(
        report.worst_relative_error <= 0.5 / 127.0 * 1.001,
        "{report:?}"
    );
    // Quantizing the int8 model again moves no weight: its values are already on the grid.
    let again = ModelFile::from_bytes(Path::new("int8"), &bytes);
    let (twice, report) = quantize(&again, &[]).unwrap();
    assert_eq!(twice.len(), bytes.len());
    assert!(report.worst_relative_error < 1e-6, "{report:?}");
}

#[test]
fn the_command_writes_a_model_that_tracks() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("int8.pvw");
    let run = pvtrack()
        .command()
        .args(["quantize", "--model", SHIPPED, "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = succeeded(&run);
    // By default the five matrices of the HPN stay f32.
    assert!(stdout.contains("58 linear weight matrices"), "{stdout}");
    let len = std::fs::metadata(&out).unwrap().len();
    assert!(len <= 256 * 1024, "{len} bytes");
    assert!(stdout.contains(&format!("→ {len} bytes")), "{stdout}");
    // The int8 model runs the tracker: a few frames of the bench scene.
    let bench = pvtrack()
        .command()
        .args(["bench", "--frames", "3", "--model"])
        .arg(&out)
        .output()
        .unwrap();
    succeeded(&bench);
}

#[test]
fn a_corrupt_or_missing_model_is_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.pvw");
    let mut bytes = std::fs::read(SHIPPED).unwrap();
    let n = bytes.len();
    bytes[n / 2] ^= 1;
    std::fs::write(&bad, &bytes).unwrap();
    for input in [bad, dir.path().join("absent.pvw")] {
        let run = pvtrack()
            .command()
            .args(["quantize", "--model"])
            .arg(&input)
            .arg("--out")
            .arg(dir.path().join("out.pvw"))
            .output()
            .unwrap();
        let stderr = failed(&run);
        let name = input.file_name().unwrap().to_string_lossy().into_owned();
        assert!(stderr.contains(&name), "{stderr}");
        assert!(!dir.path().join("out.pvw").exists());
    }
}
