//! PVAF, the point–video alignment and fusion (paper eq. 1–2).
//!
//! ```text
//! p'_i      = Σ_{j ∈ 3 nearest centres} w_ij F^p_j          (eq. 1, IDW, weights sum to 1)
//! f^p_cell  = mean of p'_i over the points projected into the cell (cell given per point)
//! token     = χ^p(f^p_cell) ⊕ χ^v(F^v_cell)                  (eq. 2), χ = Linear → ReLU
//! ```
//! A cell no point falls in takes the learned `fusion.empty` instead of χ^p; without an image
//! F^v is zero and the learned `fusion.no_image` is added to χ^v(0). The anchor of a cell is the
//! mean of its points (used by the HPN).

use pvtrack_geometry::neighbors::Idw3Walk;
use pvtrack_geometry::Point;
use pvtrack_nn::{relu, Bump, Linear, Shape, Tensor, TensorMut};

use super::layers::Loader;
use super::{NetworkError, NO_CELL};
use crate::config::{FUSED_POINT_CHANNELS, POINT_CHANNELS, TOKEN_CHANNELS, VIDEO_CHANNELS};

/// χ^p, χ^v and the two learned flags.
pub(crate) struct Fusion<'w> {
    point: Linear<'w>,
    video: Linear<'w>,
    empty: &'w [f32],
    no_image: &'w [f32],
}

/// What one branch hands to the fusion.
pub(crate) struct FusionInput<'a> {
    pub(crate) points: &'a [Point],
    pub(crate) cells: &'a [u16],
    pub(crate) centres: &'a [Point],
    /// `[K, C1]`, or `None` when the point branch is switched off.
    pub(crate) features: Option<&'a [f32]>,
    /// `[M, C2]`, or `None` without an image.
    pub(crate) video: Option<&'a [f32]>,
}

impl<'w> Fusion<'w> {
    // Not inlined (nor the other branches' `load`): inlined, `Network::load` held every
    // branch's temporaries at once, 8 KiB of the firmware's stack.
    #[inline(never)]
    pub(crate) fn load<C>(l: &Loader<'_, 'w, C>) -> Result<Self, NetworkError> {
        Ok(Self {
            point: l.linear("fusion.point")?,
            video: l.linear("fusion.video")?,
            empty: l.embedding("fusion.empty")?,
            no_image: l.embedding("fusion.no_image")?,
        })
    }

    /// Writes `tokens [M, C]`, `anchors [M, 3]` and `occupied [M]`.
    pub(crate) fn forward(
        &self,
        input: &FusionInput<'_>,
        tokens: &mut [f32],
        anchors: &mut [f32],
        occupied: &mut [bool],
        scratch: &mut [f32],
    ) -> Result<(), NetworkError> {
        let m = occupied.len();
        if input.cells.len() != input.points.len()
            || anchors.len() != 3 * m
            || tokens.len() != m * TOKEN_CHANNELS
        {
            return Err(NetworkError::InputLength);
        }
        let mut bump = Bump::new(scratch);
        let sums = bump.take(m * POINT_CHANNELS)?;
        let counts = bump.take(m)?;
        sums.fill(0.0);
        counts.fill(0.0);
        anchors.fill(0.0);

        // The points come in scan order: each one's centres are searched near the last one's.
        let mut idw = Idw3Walk::new(input.centres);
        for (p, &cell) in input.points.iter().zip(input.cells) {
            let cell = cell as usize;
            if cell == NO_CELL as usize || cell >= m || !p.is_finite() {
                continue;
            }
            counts[cell] += 1.0;
            let anchor = &mut anchors[3 * cell..3 * cell + 3];
            anchor[0] += p.x;
            anchor[1] += p.y;
            anchor[2] += p.z;
            if let Some(features) = input.features {
                let w = idw.next(p)?;
                let sum = &mut sums[cell * POINT_CHANNELS..(cell + 1) * POINT_CHANNELS];
                for (&j, &wj) in w.indices.iter().zip(&w.weights) {
                    let row = features
                        .get(j * POINT_CHANNELS..(j + 1) * POINT_CHANNELS)
                        .ok_or(NetworkError::InputLength)?;
                    for (s, f) in sum.iter_mut().zip(row) {
                        *s += wj * f;
                    }
                }
            }
        }
        for cell in 0..m {
            let count = counts[cell];
            occupied[cell] = count > 0.0;
            if count > 0.0 {
                let inv = 1.0 / count;
                for v in &mut sums[cell * POINT_CHANNELS..(cell + 1) * POINT_CHANNELS] {
                    *v *= inv;
                }
                for v in &mut anchors[3 * cell..3 * cell + 3] {
                    *v *= inv;
                }
            }
        }

        let sums = Tensor::new(sums, Shape::of([m, POINT_CHANNELS]))?;
        let mut point_half = bump.tensor(Shape::of([m, FUSED_POINT_CHANNELS]))?;
        self.point.forward(sums, &mut point_half)?;
        relu(point_half.data_mut());

        let mut video_half = bump.tensor(Shape::of([m, VIDEO_CHANNELS]))?;
        match input.video {
            Some(video) => {
                let video = Tensor::new(video, Shape::of([m, VIDEO_CHANNELS]))?;
                self.video.forward(video, &mut video_half)?;
                relu(video_half.data_mut());
            }
            None => {
                let zeros = bump.take(m * VIDEO_CHANNELS)?;
                zeros.fill(0.0);
                let zeros = Tensor::new(zeros, Shape::of([m, VIDEO_CHANNELS]))?;
                self.video.forward(zeros, &mut video_half)?;
                relu(video_half.data_mut());
                for row in video_half.data_mut().chunks_exact_mut(VIDEO_CHANNELS) {
                    for (v, flag) in row.iter_mut().zip(self.no_image) {
                        *v += flag;
                    }
                }
            }
        }

        let mut tokens = TensorMut::new(tokens, Shape::of([m, TOKEN_CHANNELS]))?;
        let rows = tokens.data_mut().chunks_exact_mut(TOKEN_CHANNELS);
        let halves = point_half
            .data()
            .chunks_exact(FUSED_POINT_CHANNELS)
            .zip(video_half.data().chunks_exact(VIDEO_CHANNELS));
        for ((row, (p, v)), &full) in rows.zip(halves).zip(occupied.iter()) {
            let (point_part, video_part) = row.split_at_mut(FUSED_POINT_CHANNELS);
            point_part.copy_from_slice(if full { p } else { self.empty });
            video_part.copy_from_slice(v);
        }
        Ok(())
    }
}
