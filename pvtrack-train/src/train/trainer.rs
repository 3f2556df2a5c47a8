//! The training loop: epochs of shuffled samples in mini-batches, each batch split over worker
//! threads (every worker builds its samples, runs forward and backward, and the gradients are
//! summed), Adam with the paper's step decay scaled to our epochs, a validation pass after every
//! epoch, the best model exported, a checkpoint after every epoch to resume from.

use std::path::{Path, PathBuf};
use std::time::Instant;

use candle_core::backprop::GradStore;
use candle_core::Tensor;
use serde::{Deserialize, Serialize};

use super::adam::{Adam, AdamState};
use super::data::Tracklet;
use super::loss::sample_loss;
use super::sample::{with_sample_maker, Augment, SampleMaker};
use super::TrainError;
use crate::network::{CandleNetwork, Parameters};
use crate::rng::SplitMix64;

/// Settings of one training run.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainConfig {
    /// Passes over the training samples.
    pub epochs: usize,
    /// Samples per Adam step.
    pub batch: usize,
    /// Initial learning rate (the paper's 0.001).
    pub learning_rate: f64,
    /// The learning rate falls ×10 every this many epochs (the paper: 20 of its epochs).
    pub decay_every: usize,
    /// Worker threads (this machine: 2).
    pub workers: usize,
    /// Seed of the initial weights, the shuffling and every perturbation.
    pub seed: u64,
    /// Validation samples per epoch (evenly spread over the validation tracklets).
    pub validation_samples: usize,
    /// Where the exported model goes (the epoch with the lowest validation loss).
    pub out: PathBuf,
    /// Where the checkpoint goes after every epoch.
    pub checkpoint: PathBuf,
    /// Continue from `checkpoint` if it exists.
    pub resume: bool,
    /// Start from these weights instead of the random initialisation (a fine-tune): a weights
    /// container this build loads. A checkpoint resumed takes precedence.
    pub init: Option<PathBuf>,
    /// Train only the parameters whose names start with one of these (`"video."`: the video
    /// branch); the others keep their values. Empty: every parameter.
    pub train_only: Vec<String>,
    /// Probability that a training sample is mirrored left-right (`Augment::mirror`).
    pub mirror: f32,
    /// Probability that a training sample gets a pasted neighbour (`Augment::distractor`).
    pub distractor: f32,
}

/// What a checkpoint holds.
#[derive(Debug, Serialize, Deserialize)]
struct Checkpoint {
    /// Epochs finished.
    epochs_done: usize,
    /// Lowest validation loss so far.
    best_validation: f32,
    /// The weights container.
    weights: Vec<u8>,
    /// Adam's moments.
    adam: AdamState,
}

/// One epoch's figures.
#[derive(Clone, Debug, PartialEq)]
pub struct EpochReport {
    /// Epoch number (from 0).
    pub epoch: usize,
    /// Mean training loss and its parts (seed BCE, proposal BCE, vote, box).
    pub train: [f32; 5],
    /// Mean validation loss and its parts.
    pub validation: [f32; 5],
    /// Validation: mean distance from the best-scoring proposal to the true centre (m).
    pub validation_centre_error: f32,
    /// Learning rate used.
    pub learning_rate: f64,
    /// Samples trained on.
    pub samples: usize,
    /// Wall time (s).
    pub seconds: f32,
}

/// The sample list: every (tracklet, frame ≥ 1).
fn sample_list(tracklets: &[Tracklet]) -> Vec<(usize, usize)> {
    tracklets
        .iter()
        .enumerate()
        .flat_map(|(k, t)| (1..t.frames.len()).map(move |f| (k, f)))
        .collect()
}

fn shuffle(list: &mut [(usize, usize)], rng: &mut SplitMix64) {
    for i in (1..list.len()).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        list.swap(i, j);
    }
}

/// The seed of one sample's randomness: fixed by run seed, epoch and position.
fn sample_seed(seed: u64, epoch: usize, index: usize) -> u64 {
    seed ^ ((epoch as u64) << 40) ^ (index as u64).wrapping_mul(0x9E37_79B9)
}

/// Sums and counts of a worker's samples.
#[derive(Default)]
struct WorkerResult {
    grads: Option<GradStore>,
    sums: [f32; 5],
    centre_error: f32,
    count: usize,
}

/// Runs the samples `chunk` on one worker: forward, loss, and (with `scale`) backward of
/// `scale · Σ loss`.
fn run_chunk(
    maker: &mut SampleMaker<'_, '_>,
    net: &CandleNetwork,
    tracklets: &[Tracklet],
    chunk: &[(usize, usize, u64)],
    augment: &Augment,
    backward_scale: Option<f64>,
) -> Result<WorkerResult, TrainError> {
    let mut total: Option<Tensor> = None;
    let mut sums = [0.0f32; 5];
    let mut centre_error = 0.0f32;
    let mut count = 0;
    for &(k, f, seed) in chunk {
        let mut rng = SplitMix64::new(seed);
        let Some(sample) = maker.make(&tracklets[k], f, tracklets, &mut rng, augment)? else {
            continue;
        };
        let out = net.forward_prepared(&sample.search, &sample.template, sample.stages)?;
        let loss = sample_loss(&sample, &out)?;
        let value = loss.total.to_scalar::<f32>()?;
        if !value.is_finite() {
            return Err(TrainError::Diverged(format!(
                "{} frame {f}: loss {value}",
                tracklets[k].name
            )));
        }
        sums[0] += value;
        for (s, p) in sums[1..].iter_mut().zip(loss.parts) {
            *s += p;
        }
        count += 1;
        if backward_scale.is_some() {
            total = Some(match total {
                Some(t) => (t + loss.total)?,
                None => loss.total,
            });
        } else {
            // Validation only: how far the best-scoring proposal lands from the truth.
            let best = out
                .proposals()?
                .into_iter()
                .max_by(|a, b| a.score.total_cmp(&b.score));
            if let Some(p) = best {
                let c = sample.target.center;
                centre_error +=
                    ((p.center[0] - c[0]).powi(2) + (p.center[1] - c[1]).powi(2)).sqrt();
            }
        }
    }
    let grads = match (total, backward_scale) {
        (Some(t), Some(scale)) => Some((t * scale)?.backward()?),
        _ => None,
    };
    Ok(WorkerResult {
        grads,
        sums,
        centre_error,
        count,
    })
}

/// Splits `items` over `workers` threads, each with its own sample maker.
fn parallel(
    net: &CandleNetwork,
    tracklets: &[Tracklet],
    items: &[(usize, usize, u64)],
    workers: usize,
    augment: &Augment,
    backward_scale: Option<f64>,
) -> Result<WorkerResult, TrainError> {
    let per = items.len().div_ceil(workers.max(1)).max(1);
    let results: Vec<Result<WorkerResult, TrainError>> = std::thread::scope(|scope| {
        let handles: Vec<_> = items
            .chunks(per)
            .map(|chunk| {
                scope.spawn(move || {
                    with_sample_maker(|maker| {
                        run_chunk(maker, net, tracklets, chunk, augment, backward_scale)
                    })?
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(TrainError::Diverged("a worker panicked".into())))
            })
            .collect()
    });
    let mut merged = WorkerResult::default();
    for r in results {
        let r = r?;
        for (m, s) in merged.sums.iter_mut().zip(r.sums) {
            *m += s;
        }
        merged.centre_error += r.centre_error;
        merged.count += r.count;
        merged.grads = match (merged.grads.take(), r.grads) {
            (Some(mut a), Some(b)) => {
                a.extend(b)?;
                Some(a)
            }
            (a, b) => a.or(b),
        };
    }
    Ok(merged)
}

fn means(r: &WorkerResult) -> [f32; 5] {
    let n = r.count.max(1) as f32;
    r.sums.map(|s| s / n)
}

/// The validation samples: `n` spread evenly over every (tracklet, frame ≥ 1), fixed seeds.
fn validation_items(tracklets: &[Tracklet], n: usize, seed: u64) -> Vec<(usize, usize, u64)> {
    let all = sample_list(tracklets);
    let step = (all.len() / n.max(1)).max(1);
    all.iter()
        .step_by(step)
        .take(n)
        .enumerate()
        .map(|(i, &(k, f))| (k, f, sample_seed(seed ^ 0x5A5A, usize::MAX >> 24, i)))
        .collect()
}

fn read_checkpoint(path: &Path) -> Result<Checkpoint, TrainError> {
    let bytes = std::fs::read(path).map_err(|e| TrainError::io(path, e))?;
    postcard::from_bytes(&bytes)
        .map_err(|e| TrainError::Checkpoint(format!("{}: {e}", path.display())))
}

/// Writes `bytes` to `path` through a temporary file, so a crash never leaves half a file.
fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), TrainError> {
    let partial = path.with_extension("partial");
    std::fs::write(&partial, bytes).map_err(|e| TrainError::io(&partial, e))?;
    std::fs::rename(&partial, path).map_err(|e| TrainError::io(path, e))
}

/// Trains on `train`, validates on `validation` after every epoch, and calls `progress` with
/// `(samples done this epoch, samples per epoch, running loss)` as it goes and `report` after
/// each epoch. Answers every epoch's report.
pub fn train(
    train: &[Tracklet],
    validation: &[Tracklet],
    config: &TrainConfig,
    progress: &mut dyn FnMut(usize, usize, f32),
    report: &mut dyn FnMut(&EpochReport),
) -> Result<Vec<EpochReport>, TrainError> {
    let samples = sample_list(train);
    if samples.is_empty() {
        return Err(TrainError::NoSamples);
    }
    let resumed = if config.resume && config.checkpoint.exists() {
        Some(read_checkpoint(&config.checkpoint)?)
    } else {
        None
    };
    let (net, mut adam, first_epoch, mut best) = match resumed {
        Some(c) => {
            let net = CandleNetwork::from_container(&c.weights)?;
            let mut adam = Adam::new(net.parameters())?.train_only(&config.train_only);
            adam.restore(c.adam)?;
            (net, adam, c.epochs_done, c.best_validation)
        }
        None => {
            let parameters = match &config.init {
                Some(path) => {
                    let bytes = std::fs::read(path).map_err(|e| TrainError::io(path, e))?;
                    Parameters::from_container(&bytes).map_err(|e| {
                        TrainError::Network(format!("starting weights {}: {e:?}", path.display()))
                    })?
                }
                None => Parameters::random(config.seed)?,
            };
            let net = CandleNetwork::new(parameters)?;
            let adam = Adam::new(net.parameters())?.train_only(&config.train_only);
            (net, adam, 0, f32::INFINITY)
        }
    };
    let validation_set = validation_items(validation, config.validation_samples, config.seed);
    let augment = Augment {
        mirror: config.mirror,
        distractor: config.distractor,
        ..Augment::TRAIN
    };
    let mut reports = Vec::new();
    for epoch in first_epoch..config.epochs {
        let start = Instant::now();
        let lr = config.learning_rate * 0.1f64.powi((epoch / config.decay_every.max(1)) as i32);
        // Each epoch's order depends on the epoch alone, so a resumed run repeats it.
        let mut rng = SplitMix64::new(config.seed ^ (epoch as u64).wrapping_mul(0x1234_5677));
        let mut list = samples.clone();
        shuffle(&mut list, &mut rng);
        let mut totals = WorkerResult::default();
        for (b, batch) in list.chunks(config.batch.max(1)).enumerate() {
            let items: Vec<(usize, usize, u64)> = batch
                .iter()
                .enumerate()
                .map(|(i, &(k, f))| (k, f, sample_seed(config.seed, epoch, b * config.batch + i)))
                .collect();
            let scale = 1.0 / items.len() as f64;
            let r = parallel(&net, train, &items, config.workers, &augment, Some(scale))?;
            if let Some(grads) = &r.grads {
                adam.step(grads, lr)?;
            }
            for (t, s) in totals.sums.iter_mut().zip(r.sums) {
                *t += s;
            }
            totals.count += r.count;
            progress(
                (b * config.batch + batch.len()).min(list.len()),
                list.len(),
                totals.sums[0] / totals.count.max(1) as f32,
            );
        }
        let v = parallel(
            &net,
            validation,
            &validation_set,
            config.workers,
            &Augment::VALIDATE,
            None,
        )?;
        let validation_means = means(&v);
        let epoch_report = EpochReport {
            epoch,
            train: means(&totals),
            validation: validation_means,
            validation_centre_error: v.centre_error / v.count.max(1) as f32,
            learning_rate: lr,
            samples: totals.count,
            seconds: start.elapsed().as_secs_f32(),
        };
        let weights = net.parameters().to_container()?;
        if v.count == 0 || validation_means[0] < best {
            best = validation_means[0];
            write_atomically(&config.out, &weights)?;
        }
        let checkpoint = Checkpoint {
            epochs_done: epoch + 1,
            best_validation: best,
            weights,
            adam: adam.state()?,
        };
        let bytes = postcard::to_allocvec(&checkpoint)
            .map_err(|e| TrainError::Checkpoint(e.to_string()))?;
        write_atomically(&config.checkpoint, &bytes)?;
        report(&epoch_report);
        reports.push(epoch_report);
    }
    Ok(reports)
}
