//! `pvtrack quantize`: a model's linear weights to int8 with one scale per output channel
//! (format version 2 of the weights container); biases, norms, convolutions, embeddings and the
//! layers of `KEEP_F32` stay f32. The result loads wherever the f32 model does, in a third of
//! the bytes.

use std::path::PathBuf;

use clap::Args;
use pvtrack_nn::weights::Dtype;
use pvtrack_tracker::network::{
    container_len, for_each_tensor_with_role, largest_tensor, quantize_container, TensorRole,
    KEEP_F32,
};

use pvtrack_std::model::{ModelError, ModelFile};

/// Arguments of `pvtrack quantize`.
#[derive(Args, Debug, Clone)]
pub struct QuantizeArgs {
    /// The f32 (or already int8) model to read.
    #[arg(long, default_value = pvtrack_std::model::SHIPPED_MODEL)]
    pub model: PathBuf,
    /// Where the int8 model goes.
    #[arg(long)]
    pub out: PathBuf,
    /// Keep the linear layers whose tensor names start with this f32 (repeatable; default the
    /// HPN, `hpn.`, the one branch int8 hurts).
    #[arg(long, default_values_t = KEEP_F32.iter().map(|p| p.to_string()))]
    pub keep_f32: Vec<String>,
    /// Quantize every linear layer, the HPN's too (smallest file, lower Success).
    #[arg(long, conflicts_with = "keep_f32")]
    pub all_int8: bool,
}

/// What quantizing a model did.
#[derive(Debug, Clone, PartialEq)]
pub struct QuantizeReport {
    /// Bytes of the input container.
    pub bytes_in: usize,
    /// Bytes of the int8 container.
    pub bytes_out: usize,
    /// Weight matrices now int8.
    pub matrices: usize,
    /// Weights now int8.
    pub weights: usize,
    /// The largest `|w − dequantized(w)|` of any weight, over its row's largest `|w|`.
    pub worst_relative_error: f32,
}

/// The int8 container of `model` (the linear layers named by a prefix in `keep_f32` stay f32),
/// checked to load, and what changed.
pub fn quantize(
    model: &ModelFile,
    keep_f32: &[String],
) -> Result<(Vec<u8>, QuantizeReport), ModelError> {
    let input = model.weights()?;
    let mut out = vec![0u8; container_len()];
    let mut scratch = vec![0.0; largest_tensor()];
    let keep = |name: &str| {
        keep_f32
            .iter()
            .any(|prefix| name.starts_with(prefix.as_str()))
    };
    let len =
        quantize_container(&input, keep, &mut scratch, &mut out).map_err(|e| model.invalid(e))?;
    out.truncate(len);
    let quantized = ModelFile::from_bytes(model.path(), &out);
    // Loads as a network, and how far each weight moved.
    quantized.network()?;
    let output = quantized.weights()?;
    let mut report = QuantizeReport {
        bytes_in: model.bytes().len(),
        bytes_out: len,
        matrices: 0,
        weights: 0,
        worst_relative_error: 0.0,
    };
    let (mut before, mut after) = (Vec::new(), Vec::new());
    for_each_tensor_with_role(|name, shape, role| {
        let cols = shape.dims().last().copied().unwrap_or(1).max(1);
        let n = shape.checked_len().unwrap_or(0);
        before.resize(n, 0.0);
        after.resize(n, 0.0);
        let read = input.copy_tensor(name, shape, &mut before).is_ok()
            && output.copy_tensor(name, shape, &mut after).is_ok();
        let int8 = output.dtype(name, shape) == Ok(Dtype::I8PerRow);
        if role != TensorRole::LinearWeight || !read || !int8 {
            return;
        }
        report.matrices += 1;
        report.weights += n;
        for (w, d) in before.chunks(cols).zip(after.chunks(cols)) {
            let max = w.iter().fold(0.0f32, |m, v| m.max(v.abs()));
            for (a, b) in w.iter().zip(d) {
                if max > 0.0 {
                    let e = (a - b).abs() / max;
                    report.worst_relative_error = report.worst_relative_error.max(e);
                }
            }
        }
    });
    Ok((out, report))
}

/// Runs `pvtrack quantize`.
pub fn run_quantize(args: &QuantizeArgs) -> Result<(), Box<dyn std::error::Error>> {
    let model = ModelFile::read(&args.model)?;
    let keep: &[String] = if args.all_int8 { &[] } else { &args.keep_f32 };
    let (bytes, report) = quantize(&model, keep)?;
    std::fs::write(&args.out, &bytes).map_err(|source| ModelError::Io {
        path: args.out.clone(),
        source,
    })?;
    println!(
        "{}: {} linear weight matrices ({} weights) to int8, a scale per output channel",
        args.out.display(),
        report.matrices,
        report.weights
    );
    println!(
        "{} → {} bytes ({:.1} KiB, {:.0} % of the input); worst weight error {:.4} of its row's \
         largest",
        report.bytes_in,
        report.bytes_out,
        report.bytes_out as f64 / 1024.0,
        100.0 * report.bytes_out as f64 / report.bytes_in as f64,
        report.worst_relative_error
    );
    Ok(())
}
