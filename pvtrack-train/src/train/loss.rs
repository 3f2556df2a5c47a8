//! The losses of eq. 7–8: binary cross-entropy for the seed and proposal scores, smooth-L1 on
//! `Δx/d, Δy/d, Δz/h, sin Δθ` for the votes and boxes, weighted `λ_cls = λ_reg = 0.5`.
//!
//! Labels, as P2B (which PVTrack's HPN follows): a seed is positive when its anchor lies in the
//! true box (grown by [`SEED_MARGIN`]); its vote regresses to the true centre. A proposal is
//! positive when its cluster centre is within [`POSITIVE_RADIUS`] of the true centre, negative
//! beyond [`NEGATIVE_RADIUS`], ignored between; positives regress their box.

use candle_core::{DType, Device, Tensor};
use pvtrack_geometry::Point;

use super::sample::{Sample, Target};
use crate::network::ForwardOutput;

/// λ_cls.
pub const LAMBDA_CLS: f64 = 0.5;
/// λ_reg.
pub const LAMBDA_REG: f64 = 0.5;
/// Seeds whose anchor is this close outside the box still count as the target's (m).
pub const SEED_MARGIN: f32 = 0.1;
/// Proposal cluster centres this close to the truth are positive (m).
pub const POSITIVE_RADIUS: f32 = 0.3;
/// Proposal cluster centres farther than this are negative (m).
pub const NEGATIVE_RADIUS: f32 = 0.6;

/// One sample's loss and its parts (for the progress line).
#[derive(Debug)]
pub struct Loss {
    /// The weighted total, for backward.
    pub total: Tensor,
    /// Seed BCE, proposal BCE, vote smooth-L1, box smooth-L1 (host copies).
    pub parts: [f32; 4],
}

/// `mean(softplus(x) − y·x)`, stable for large |x|.
fn bce_with_logits(logits: &Tensor, labels: &Tensor) -> candle_core::Result<Tensor> {
    let softplus = (logits.relu()? + (logits.abs()?.neg()?.exp()? + 1.0)?.log()?)?;
    (softplus - (labels * logits)?)?.mean_all()
}

/// Smooth-L1 (β = 1) of every element, summed over the last dimension, mean over rows.
fn smooth_l1(diff: &Tensor) -> candle_core::Result<Tensor> {
    let d = diff.abs()?;
    let small = d.minimum(1.0)?;
    let per = ((small.sqr()? * 0.5)? + (d - small)?)?;
    per.sum(candle_core::D::Minus1)?.mean_all()
}

/// `[(x − gx)/d, (y − gy)/d, (z − gz)/h]` rows for `positions [n, 3]`.
fn scaled_offsets(positions: &Tensor, target: &Target) -> candle_core::Result<Tensor> {
    let n = positions.dim(0)?;
    let device = positions.device();
    let centre = Tensor::from_slice(&target.center, (1, 3), device)?.repeat((n, 1))?;
    let scale = Tensor::from_slice(
        &[
            1.0 / target.diagonal,
            1.0 / target.diagonal,
            1.0 / target.height,
        ],
        (1, 3),
        device,
    )?
    .repeat((n, 1))?;
    (positions - centre)? * scale
}

fn host(t: &Tensor) -> candle_core::Result<Vec<f32>> {
    t.flatten_all()?.to_vec1::<f32>()
}

fn scalar(t: &Tensor) -> f32 {
    t.to_scalar::<f32>().unwrap_or(f32::NAN)
}

fn indices(list: &[u32]) -> candle_core::Result<Tensor> {
    Tensor::from_slice(list, list.len(), &Device::Cpu)
}

/// The loss of one forward pass on `sample`.
pub fn sample_loss(sample: &Sample, out: &ForwardOutput) -> candle_core::Result<Loss> {
    let target = &sample.target;
    let zero = Tensor::zeros((), DType::F32, &Device::Cpu)?;
    let hpn = &out.hpn;

    // Seeds: occupied cells only (empty ones cast no vote).
    let anchors = host(&out.search.fused.anchors)?;
    let occupied: Vec<u32> = sample
        .search
        .occupied_host
        .iter()
        .enumerate()
        .filter_map(|(i, &o)| o.then_some(i as u32))
        .collect();
    let (seed_cls, vote_reg) = if occupied.is_empty() {
        (zero.clone(), zero.clone())
    } else {
        let inside: Vec<u32> = occupied
            .iter()
            .copied()
            .filter(|&i| {
                let a = &anchors[3 * i as usize..3 * i as usize + 3];
                target
                    .bbox
                    .contains(&Point::new(a[0], a[1], a[2], 0.0), 1.0, SEED_MARGIN)
            })
            .collect();
        let labels: Vec<f32> = occupied
            .iter()
            .map(|i| f32::from(u8::from(inside.contains(i))))
            .collect();
        let logits = hpn.seeds.narrow(1, 3, 1)?.squeeze(1)?.contiguous()?;
        let seed_cls = bce_with_logits(
            &logits.index_select(&indices(&occupied)?, 0)?,
            &Tensor::from_vec(labels, occupied.len(), &Device::Cpu)?,
        )?;
        let vote_reg = if inside.is_empty() {
            zero.clone()
        } else {
            let votes = hpn
                .votes
                .contiguous()?
                .index_select(&indices(&inside)?, 0)?;
            smooth_l1(&scaled_offsets(&votes, target)?)?
        };
        (seed_cls, vote_reg)
    };

    // Proposals: labelled by their cluster centre's distance to the truth.
    let (proposal_cls, box_reg) = if hpn.any_vote {
        let cluster = hpn
            .votes
            .contiguous()?
            .index_select(&hpn.cluster_centres, 0)?;
        let cluster = host(&cluster)?;
        let mut labelled = Vec::new();
        let mut labels = Vec::new();
        let mut positives = Vec::new();
        for (p, c) in cluster.chunks_exact(3).enumerate() {
            let d = ((c[0] - target.center[0]).powi(2)
                + (c[1] - target.center[1]).powi(2)
                + (c[2] - target.center[2]).powi(2))
            .sqrt();
            if d <= POSITIVE_RADIUS {
                labelled.push(p as u32);
                labels.push(1.0f32);
                positives.push(p as u32);
            } else if d > NEGATIVE_RADIUS {
                labelled.push(p as u32);
                labels.push(0.0);
            }
        }
        let logits = hpn.head.narrow(1, 4, 1)?.squeeze(1)?.contiguous()?;
        let cls = if labelled.is_empty() {
            zero.clone()
        } else {
            bce_with_logits(
                &logits.index_select(&indices(&labelled)?, 0)?,
                &Tensor::from_vec(labels, labelled.len(), &Device::Cpu)?,
            )?
        };
        let reg = if positives.is_empty() {
            zero.clone()
        } else {
            let pos = indices(&positives)?;
            let centres = hpn.centres.contiguous()?.index_select(&pos, 0)?;
            let yaw = hpn.yaw.contiguous()?.index_select(&pos, 0)?;
            let dyaw = (yaw - target.yaw as f64)?.sin()?.unsqueeze(1)?;
            let diff = Tensor::cat(&[&scaled_offsets(&centres, target)?, &dyaw], 1)?;
            smooth_l1(&diff)?
        };
        (cls, reg)
    } else {
        (zero.clone(), zero.clone())
    };

    let cls = (&seed_cls + &proposal_cls)?;
    let reg = (&vote_reg + &box_reg)?;
    let total = ((cls * LAMBDA_CLS)? + (reg * LAMBDA_REG)?)?;
    Ok(Loss {
        total,
        parts: [
            scalar(&seed_cls),
            scalar(&proposal_cls),
            scalar(&vote_reg),
            scalar(&box_reg),
        ],
    })
}
