//! Point branch (Point-MAE style), shared by search and template.
//!
//! ```text
//! points [N, xyz] ─FPS→ centres [K, xyz]
//! kNN(16) groups, centre-relative ─ point.mlp.0 → ReLU → point.mlp.1 → max-pool → [K, C1]
//! + point.position.1(ReLU(point.position.0(centre)))
//! → point.attention (self-attention block) → F^p [K, C1]
//! ```

use pvtrack_geometry::neighbors::knn;
use pvtrack_geometry::sampling::farthest_point_sample;
use pvtrack_geometry::Point;
use pvtrack_nn::{relu, AttentionBlock, Bump, Linear, MiniPointNet, Shape, Tensor, TensorMut};

use super::layers::Loader;
use super::NetworkError;
use crate::config::{GROUP_POINTS, POINT_CHANNELS, POINT_HIDDEN, POINT_MLP_BATCH, SEARCH_CENTRES};

/// The branch's layers.
pub(crate) struct PointBranch<'w> {
    mlp: MiniPointNet<'w, 2>,
    position: [Linear<'w>; 2],
    attention: AttentionBlock<'w>,
}

impl<'w> PointBranch<'w> {
    // Not inlined (nor the other branches' `load`): inlined, `Network::load` held every
    // branch's temporaries at once, 8 KiB of the firmware's stack.
    #[inline(never)]
    pub(crate) fn load<C>(l: &Loader<'_, 'w, C>) -> Result<Self, NetworkError> {
        Ok(Self {
            mlp: MiniPointNet::new([l.linear("point.mlp.0")?, l.linear("point.mlp.1")?])?,
            position: [l.linear("point.position.0")?, l.linear("point.position.1")?],
            attention: l.block("point.attention")?,
        })
    }

    /// Writes the `centres.len()` group centres and their features `out [K, C1]`.
    ///
    /// `points` must hold at least one finite point (the tracker resamples its crops to a full
    /// buffer, or passes zeros when a region is empty).
    pub(crate) fn forward(
        &self,
        points: &[Point],
        centres: &mut [Point],
        out: &mut [f32],
        scratch: &mut [f32],
    ) -> Result<(), NetworkError> {
        let k = centres.len();
        let mut bump = Bump::new(scratch);
        let mut pooled = bump.tensor(Shape::of([k, POINT_CHANNELS]))?;
        let xyz = bump.take(k * 3)?;
        let mut hidden = bump.tensor(Shape::of([k, POINT_HIDDEN]))?;
        let mut position = bump.tensor(Shape::of([k, POINT_CHANNELS]))?;
        // FPS distances, the groups and the MLP's activations are dead once the groups are
        // pooled, so the attention's scratch reuses their room (the MLP's batches of groups
        // would not fit beside it).
        let shared = bump.take(bump.remaining())?;
        let mut early = Bump::new(&mut *shared);

        // FPS: fixed K picks (repeats when the cloud has fewer distinct points).
        let mut picked = [0usize; SEARCH_CENTRES];
        let picked = picked.get_mut(..k).ok_or(NetworkError::InputLength)?;
        let min_distance = early.take(points.len())?;
        farthest_point_sample(points, min_distance, picked)?;
        for (c, &i) in centres.iter_mut().zip(picked.iter()) {
            *c = points.get(i).copied().unwrap_or_default();
        }

        // kNN groups in centre-relative coordinates.
        let groups = early.take(k * GROUP_POINTS * 3)?;
        let (mut members, mut d2) = ([0usize; GROUP_POINTS], [0.0f32; GROUP_POINTS]);
        for (centre, group) in centres
            .iter()
            .zip(groups.chunks_exact_mut(GROUP_POINTS * 3))
        {
            knn(points, centre, &mut members, &mut d2)?;
            for (&i, xyz) in members.iter().zip(group.chunks_exact_mut(3)) {
                let p = points.get(i).copied().unwrap_or(*centre);
                xyz.copy_from_slice(&[p.x - centre.x, p.y - centre.y, p.z - centre.z]);
            }
        }
        let groups = Tensor::new(groups, Shape::of([k, GROUP_POINTS, 3]))?;
        let mlp_scratch = early.take(self.mlp.scratch_len(GROUP_POINTS, POINT_MLP_BATCH))?;
        self.mlp.forward(groups, &mut pooled, mlp_scratch)?;

        // Positional embedding of the centres, added to the group features.
        for (c, row) in centres.iter().zip(xyz.chunks_exact_mut(3)) {
            row.copy_from_slice(&[c.x, c.y, c.z]);
        }
        let xyz = Tensor::new(xyz, Shape::of([k, 3]))?;
        self.position[0].forward(xyz, &mut hidden)?;
        relu(hidden.data_mut());
        self.position[1].forward(hidden.view(), &mut position)?;
        for (f, p) in pooled.data_mut().iter_mut().zip(position.data()) {
            *f += p;
        }

        let mut out = TensorMut::new(out, Shape::of([k, POINT_CHANNELS]))?;
        let block_scratch = Bump::new(shared).take(self.attention.scratch_len(k, k))?;
        let tokens = pooled.view();
        self.attention
            .forward(tokens, tokens, &mut out, None, block_scratch)?;
        Ok(())
    }
}
