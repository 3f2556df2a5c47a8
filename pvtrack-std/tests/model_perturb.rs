//! `ModelFile::perturbed` (`pvtrack eval --perturb`): every weight moves by at most the asked
//! fraction, the draw depends only on the seed, and zero changes nothing.

use std::path::Path;

use pvtrack_nn::Shape;
use pvtrack_std::model::ModelFile;
use pvtrack_tracker::network::for_each_tensor;

const SHIPPED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/pvtrack.pvw");

/// Every tensor of `model`, as f32 values, in table order.
fn values(model: &ModelFile) -> Vec<f32> {
    let weights = model.weights().unwrap();
    let mut all = Vec::new();
    let mut shapes: Vec<(String, Shape)> = Vec::new();
    for_each_tensor(|name, shape| shapes.push((name.to_owned(), shape)));
    for (name, shape) in shapes {
        let mut buf = vec![0.0; shape.checked_len().unwrap()];
        weights.copy_tensor(&name, shape, &mut buf).unwrap();
        all.extend(buf);
    }
    all
}

#[test]
fn perturbing_moves_each_weight_by_at_most_the_fraction() {
    let model = ModelFile::read(Path::new(SHIPPED)).unwrap();
    let original = values(&model);
    let a = values(&model.perturbed(1e-3, 1).unwrap());
    let mut moved = 0;
    for (w, p) in original.iter().zip(&a) {
        // `1 + 1e-3·u` itself is rounded to f32: half an ulp of 1 more.
        assert!((p - w).abs() <= (1e-3 + 3e-7) * w.abs(), "{w} -> {p}");
        moved += usize::from(p != w);
    }
    assert!(
        moved * 10 > original.len() * 9,
        "{moved} of {} moved",
        original.len()
    );
    // The same seed draws the same model, another seed another one.
    assert_eq!(values(&model.perturbed(1e-3, 1).unwrap()), a);
    assert_ne!(values(&model.perturbed(1e-3, 2).unwrap()), a);
    // Zero is the model itself.
    assert_eq!(values(&model.perturbed(0.0, 1).unwrap()), original);
}

#[test]
fn a_corrupt_model_is_refused_by_name() {
    let mut bytes = std::fs::read(SHIPPED).unwrap();
    let n = bytes.len();
    bytes[n / 3] ^= 4;
    let model = ModelFile::from_bytes(Path::new("corrupt.pvw"), &bytes);
    let err = model.perturbed(1e-5, 1).err().expect("refused");
    assert!(err.to_string().contains("corrupt.pvw"), "{err}");
}

#[test]
fn a_perturbation_outside_zero_to_one_is_refused() {
    let model = ModelFile::read(Path::new(SHIPPED)).unwrap();
    for bad in [f32::NAN, -1e-5, 1.0, f32::INFINITY] {
        let err = model.perturbed(bad, 1).err().expect("refused");
        assert!(err.to_string().contains("[0, 1)"), "{err}");
    }
}
