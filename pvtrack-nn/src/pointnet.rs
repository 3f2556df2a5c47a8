//! The mini-PointNet of the point branch: a shared point-wise MLP, then a max-pool per group.

use crate::activation::relu;
use crate::error::{expect_dim, NnError};
use crate::linear::Linear;
use crate::tensor::{dims_of, Tensor, TensorMut};

/// `L` linear layers applied to every point of a group, ReLU between layers (none after the
/// last, as in Point-MAE's encoder), then the channel-wise maximum over the group's points.
#[derive(Debug, Clone, Copy)]
pub struct MiniPointNet<'w, const L: usize> {
    layers: [Linear<'w>; L],
    widest: usize,
}

impl<'w, const L: usize> MiniPointNet<'w, L> {
    /// Checks that each layer's input is the previous layer's output.
    pub fn new(layers: [Linear<'w>; L]) -> Result<Self, NnError> {
        const { assert!(L > 0, "a MiniPointNet needs at least one layer") };
        for pair in layers.windows(2) {
            expect_dim(
                "point MLP layer input",
                pair[0].out_features(),
                pair[1].in_features(),
            )?;
        }
        let widest = layers.iter().map(Linear::out_features).max().unwrap_or(0);
        Ok(Self { layers, widest })
    }

    /// Width of a point's coordinates or features on input.
    pub fn in_features(&self) -> usize {
        self.layers[0].in_features()
    }

    /// Width of a group's feature on output.
    pub fn out_features(&self) -> usize {
        self.layers[L - 1].out_features()
    }

    /// Scratch floats for `batch` groups of `group_size` points at a time (two ping-pong
    /// activations of that many points).
    pub fn scratch_len(&self, group_size: usize, batch: usize) -> usize {
        2 * batch * group_size * self.widest
    }

    /// `out[g, out] = max over s of MLP(groups[g, s, in])`. As many groups as `scratch` holds
    /// (at least one, see [`Self::scratch_len`]) go through each layer as one matrix product:
    /// the layer's weights are packed once per batch, where one group at a time packed them
    /// for every 8 or 16 rows (about as much work as the products themselves).
    pub fn forward(
        &self,
        groups: Tensor<'_>,
        out: &mut TensorMut<'_>,
        scratch: &mut [f32],
    ) -> Result<(), NnError> {
        let [g, s, cin] = dims_of::<3>("point MLP input", groups.shape())?;
        let [og, oc] = dims_of::<2>("point MLP output", out.shape())?;
        expect_dim("point MLP input features", self.in_features(), cin)?;
        expect_dim("point MLP output groups", g, og)?;
        expect_dim("point MLP output features", self.out_features(), oc)?;
        let needed = self.scratch_len(s, 1);
        if scratch.len() < needed {
            return Err(NnError::ScratchTooSmall {
                needed,
                found: scratch.len(),
            });
        }
        if s == 0 {
            return Err(NnError::InvalidParameter {
                what: "point groups must not be empty",
            });
        }
        let batch = (scratch.len() / needed).min(g.max(1));
        let (ping, pong) = scratch[..needed * batch].split_at_mut(batch * s * self.widest);
        let width_out = self.out_features();
        if width_out == 0 || cin == 0 {
            out.data_mut().fill(0.0);
            return Ok(());
        }
        for (groups, pooled) in groups
            .data()
            .chunks(batch * s * cin)
            .zip(out.data_mut().chunks_mut(batch * width_out))
        {
            let rows = groups.len() / cin;
            let mut input: &[f32] = groups;
            let (mut current, mut next) = (&mut *ping, &mut *pong);
            for (i, layer) in self.layers.iter().enumerate() {
                let produced = &mut current[..rows * layer.out_features()];
                layer.forward_rows(input, produced);
                if i + 1 < L {
                    relu(produced);
                }
                core::mem::swap(&mut current, &mut next);
                input = &next[..rows * layer.out_features()];
            }
            for (group, pooled) in input
                .chunks_exact(s * width_out)
                .zip(pooled.chunks_exact_mut(width_out))
            {
                pooled.fill(f32::NEG_INFINITY);
                for point in group.chunks_exact(width_out) {
                    for (m, v) in pooled.iter_mut().zip(point) {
                        *m = m.max(*v);
                    }
                }
            }
        }
        Ok(())
    }
}
