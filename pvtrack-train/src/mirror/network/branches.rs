//! Point branch, video branch and PVAF in candle, op for op as `pvtrack_tracker::network`'s
//! `point.rs`, `video.rs` and `fusion.rs` (their module docs give the sequences).

use candle_core::{Tensor, D};
use pvtrack_tracker::config::{GROUP_POINTS, POINT_CHANNELS, VIDEO_CHANNELS};

use super::input::{BranchTensors, PointIndices};
use super::layers;
use super::params::Parameters;
use super::MirrorError;
use crate::mirror::{mini_pointnet, AttentionParams, BlockParams, LinearParams};

/// `point.*`.
#[derive(Debug, Clone)]
pub(crate) struct PointBranch {
    mlp: [LinearParams; 2],
    position: [LinearParams; 2],
    attention: BlockParams,
}

impl PointBranch {
    pub(crate) fn load(p: &Parameters) -> Result<Self, MirrorError> {
        Ok(Self {
            mlp: [p.linear("point.mlp.0")?, p.linear("point.mlp.1")?],
            position: [p.linear("point.position.0")?, p.linear("point.position.1")?],
            attention: p.block("point.attention")?,
        })
    }

    /// `F^p [K, C1]`.
    pub(crate) fn forward(
        &self,
        points: &Tensor,
        indices: &PointIndices,
    ) -> Result<Tensor, MirrorError> {
        let k = indices.centres.dims1()?;
        let centres = points.index_select(&indices.centres, 0)?;
        let members = points
            .index_select(&indices.groups, 0)?
            .reshape((k, GROUP_POINTS, 3))?;
        let groups = members.broadcast_sub(&centres.unsqueeze(1)?)?;
        let pooled = mini_pointnet(&self.mlp, &groups)?;
        let position = self.position[1].forward(&self.position[0].forward(&centres)?.relu()?)?;
        let tokens = (pooled + position)?;
        Ok(layers::block(&self.attention, &tokens, &tokens)?.0)
    }
}

/// A 3×3 stride-2 pad-1 convolution from `[3, 3, in, out]` (HWIO) weights.
#[derive(Debug, Clone)]
struct Conv {
    /// OIHW, as candle wants it.
    weight: Tensor,
    /// `[1, out, 1, 1]`.
    bias: Tensor,
    groups: usize,
}

impl Conv {
    fn full(p: &Parameters, name: &str) -> Result<Self, MirrorError> {
        let weight = p.get(&format!("{name}.weight"))?.permute((3, 2, 0, 1))?;
        let bias = p.get(&format!("{name}.bias"))?;
        let out = bias.dims1()?;
        Ok(Self {
            weight: weight.contiguous()?,
            bias: bias.reshape((1, out, 1, 1))?,
            groups: 1,
        })
    }

    /// From `[3, 3, c]` depthwise weights.
    fn depthwise(p: &Parameters, name: &str) -> Result<Self, MirrorError> {
        let weight = p
            .get(&format!("{name}.weight"))?
            .permute((2, 0, 1))?
            .unsqueeze(1)?;
        let bias = p.get(&format!("{name}.bias"))?;
        let c = bias.dims1()?;
        Ok(Self {
            weight: weight.contiguous()?,
            bias: bias.reshape((1, c, 1, 1))?,
            groups: c,
        })
    }

    /// NCHW in, NCHW out, then ReLU.
    fn forward_relu(&self, x: &Tensor) -> Result<Tensor, MirrorError> {
        Ok(x.conv2d(&self.weight, 1, 2, 1, self.groups)?
            .broadcast_add(&self.bias)?
            .relu()?)
    }
}

/// `[1, c, h, w]` → rows `[h·w, c]` (HWC order, as the no_std maps).
fn rows(map: &Tensor) -> Result<Tensor, MirrorError> {
    let (_, c, h, w) = map.dims4()?;
    Ok(map.squeeze(0)?.permute((1, 2, 0))?.reshape((h * w, c))?)
}

/// Rows `[h·w, c]` → `[1, c, h, w]`.
fn map(rows: &Tensor, side: usize) -> Result<Tensor, MirrorError> {
    let c = rows.dims2()?.1;
    Ok(rows
        .reshape((side, side, c))?
        .permute((2, 0, 1))?
        .unsqueeze(0)?
        .contiguous()?)
}

/// `video.*`.
#[derive(Debug, Clone)]
pub(crate) struct VideoBranch {
    stem: Conv,
    depthwise: [Conv; 2],
    pointwise: [LinearParams; 2],
    tokens: Tensor,
    mobile_to_former: AttentionParams,
    former_to_mobile: AttentionParams,
}

impl VideoBranch {
    pub(crate) fn load(p: &Parameters) -> Result<Self, MirrorError> {
        Ok(Self {
            stem: Conv::full(p, "video.stem")?,
            depthwise: [
                Conv::depthwise(p, "video.block1.depthwise")?,
                Conv::depthwise(p, "video.block2.depthwise")?,
            ],
            pointwise: [
                p.linear("video.block1.pointwise")?,
                p.linear("video.block2.pointwise")?,
            ],
            tokens: p.embedding("video.tokens")?,
            mobile_to_former: p.attention("video.mobile_to_former")?,
            former_to_mobile: p.attention("video.former_to_mobile")?,
        })
    }

    /// `image [1, 3, S, S]` → `F^v [(S/8)², C2]`.
    pub(crate) fn forward(&self, image: &Tensor) -> Result<Tensor, MirrorError> {
        let stem = self.stem.forward_relu(image)?;
        let dw1 = self.depthwise[0].forward_relu(&stem)?;
        let side = dw1.dims4()?.2;
        let pw1 = self.pointwise[0].forward(&rows(&dw1)?)?.relu()?;
        let dw2 = self.depthwise[1].forward_relu(&map(&pw1, side)?)?;
        let features = self.pointwise[1].forward(&rows(&dw2)?)?.relu()?;
        let (read, _) =
            layers::attention(&self.mobile_to_former, &self.tokens, &features, &features)?;
        let read = (read + &self.tokens)?;
        let (written, _) = layers::attention(&self.former_to_mobile, &features, &read, &read)?;
        Ok((written + features)?)
    }
}

/// `fusion.*`: χ^p, χ^v and the two learned flags.
#[derive(Debug, Clone)]
pub(crate) struct Fusion {
    point: LinearParams,
    video: LinearParams,
    empty: Tensor,
    no_image: Tensor,
}

/// What PVAF makes of one branch.
#[derive(Debug, Clone)]
pub struct Fused {
    /// `[M, C]`.
    pub tokens: Tensor,
    /// `[M, 3]`: mean of each cell's points (0 for an empty cell).
    pub anchors: Tensor,
}

impl Fusion {
    pub(crate) fn load(p: &Parameters) -> Result<Self, MirrorError> {
        Ok(Self {
            point: p.linear("fusion.point")?,
            video: p.linear("fusion.video")?,
            empty: p.embedding("fusion.empty")?,
            no_image: p.embedding("fusion.no_image")?,
        })
    }

    /// Tokens of a branch from its point features `[K, C1]` (`None`: point stage off) and
    /// video features `[M, C2]` (`None`: no image).
    pub(crate) fn forward(
        &self,
        input: &BranchTensors,
        features: Option<&Tensor>,
        video: Option<&Tensor>,
    ) -> Result<Fused, MirrorError> {
        let m = input.kind.tokens();
        let device = input.points.device();
        let anchors = input.cell_mean.matmul(&input.points)?;
        // Eq. 1 then the per-cell mean: mean_cell Σ_j w_ij F_j = (cell_mean · idw) · F.
        let sums = match (features, &input.point_indices) {
            (Some(f), Some(ix)) => input.cell_mean.matmul(&ix.idw.matmul(f)?)?,
            _ => Tensor::zeros((m, POINT_CHANNELS), f32_type(), device)?,
        };
        let point_half = self.point.forward(&sums)?.relu()?;
        // Empty cells take the learned embedding: occupied·χ^p + (1 − occupied)·empty.
        let empty_rows = (1.0 - &input.occupied)?.broadcast_mul(&self.empty)?;
        let point_half = (point_half.broadcast_mul(&input.occupied)? + empty_rows)?;
        let video_half = match video {
            Some(v) => self.video.forward(v)?.relu()?,
            None => {
                let zeros = Tensor::zeros((m, VIDEO_CHANNELS), f32_type(), device)?;
                self.video
                    .forward(&zeros)?
                    .relu()?
                    .broadcast_add(&self.no_image)?
            }
        };
        let tokens = Tensor::cat(&[&point_half, &video_half], D::Minus1)?;
        Ok(Fused { tokens, anchors })
    }
}

fn f32_type() -> candle_core::DType {
    candle_core::DType::F32
}
