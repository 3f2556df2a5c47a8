//! A branch's inputs as tensors, with every discrete choice the no_std forward makes on its
//! inputs taken here on the host by the same `pvtrack-geometry` functions: FPS centres, kNN
//! groups, the cell of each point, and the three IDW neighbours (with their weights, which
//! depend on the input points only, never on a parameter). The forward pass then gathers and
//! averages with candle ops, so gradients reach every parameter.

use candle_core::{DType, Device, Tensor};
use pvtrack_geometry::neighbors::{idw3, knn};
use pvtrack_geometry::sampling::farthest_point_sample;
use pvtrack_geometry::Point;
use pvtrack_tracker::config::*;
use pvtrack_tracker::network::{BranchInput, NO_CELL};

use super::MirrorError;

/// Search region or template: the sizes that differ.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BranchKind {
    /// N_s points, K_s centres, the search grid and crop.
    Search,
    /// N_t points, K_t centres, the template grid and crop.
    Template,
}

impl BranchKind {
    /// Points the branch takes.
    pub const fn points(self) -> usize {
        match self {
            Self::Search => NET_SEARCH_POINTS,
            Self::Template => NET_TEMPLATE_POINTS,
        }
    }

    /// FPS centres of the point branch.
    pub const fn centres(self) -> usize {
        match self {
            Self::Search => SEARCH_CENTRES,
            Self::Template => TEMPLATE_CENTRES,
        }
    }

    /// Token cells M.
    pub const fn tokens(self) -> usize {
        match self {
            Self::Search => SEARCH_TOKENS,
            Self::Template => TEMPLATE_TOKENS,
        }
    }

    /// Side of the camera crop.
    pub const fn image_side(self) -> usize {
        match self {
            Self::Search => SEARCH_IMAGE_SIDE,
            Self::Template => TEMPLATE_IMAGE_SIDE,
        }
    }
}

/// The point branch's host-side choices (present when the point stage runs).
#[derive(Debug, Clone)]
pub struct PointIndices {
    /// FPS picks `[K]` (u32), indices into the points.
    pub centres: Tensor,
    /// kNN members `[K·GROUP_POINTS]` (u32), row by row.
    pub groups: Tensor,
    /// IDW weights `[N, K]`: row i holds point i's three weights at its nearest centres (zero
    /// for points in no cell).
    pub idw: Tensor,
}

/// One branch's inputs, ready for the candle forward.
#[derive(Debug, Clone)]
pub struct BranchTensors {
    /// Which branch.
    pub kind: BranchKind,
    /// `[N, 3]`; non-finite points read as 0 (they are in no cell and never picked).
    pub points: Tensor,
    /// `[M, N]`: `1/count` where point i falls in cell m, else 0 — the per-cell mean.
    pub cell_mean: Tensor,
    /// `[M, 1]`: 1 for a cell with points, else 0.
    pub occupied: Tensor,
    /// Host copy of `occupied`.
    pub occupied_host: Vec<bool>,
    /// `[1, 3, S, S]` (NCHW) camera crop, if any.
    pub image: Option<Tensor>,
    /// FPS/kNN/IDW choices, `None` with the point stage off.
    pub point_indices: Option<PointIndices>,
}

fn check(what: &'static str, expected: usize, actual: usize) -> Result<(), MirrorError> {
    if expected == actual {
        Ok(())
    } else {
        Err(MirrorError::InputLength {
            what,
            expected,
            actual,
        })
    }
}

impl BranchTensors {
    /// Prepares `input` for branch `kind`; `with_points` runs the point stage's FPS/kNN/IDW
    /// (as `Stages::points`).
    pub fn prepare(
        input: &BranchInput<'_>,
        kind: BranchKind,
        with_points: bool,
    ) -> Result<Self, MirrorError> {
        let (n, m, side) = (kind.points(), kind.tokens(), kind.image_side());
        check("points", n, input.points.len())?;
        check("cells", n, input.cells.len())?;
        if let Some(image) = input.image {
            check("image", side * side * 3, image.len())?;
        }
        let device = &Device::Cpu;
        let xyz: Vec<f32> = input
            .points
            .iter()
            .flat_map(|p| {
                if p.is_finite() {
                    [p.x, p.y, p.z]
                } else {
                    [0.0; 3]
                }
            })
            .collect();
        let points = Tensor::from_vec(xyz, (n, 3), device)?;

        // The fusion's rule: a point counts in its cell when the cell is valid and it is finite.
        let counted = |p: &Point, cell: u16| -> Option<usize> {
            let cell = cell as usize;
            (cell != NO_CELL as usize && cell < m && p.is_finite()).then_some(cell)
        };
        let mut counts = vec![0usize; m];
        for (p, &cell) in input.points.iter().zip(input.cells) {
            if let Some(cell) = counted(p, cell) {
                counts[cell] += 1;
            }
        }
        let mut mean = vec![0.0f32; m * n];
        for (i, (p, &cell)) in input.points.iter().zip(input.cells).enumerate() {
            if let Some(cell) = counted(p, cell) {
                mean[cell * n + i] = 1.0 / counts[cell] as f32;
            }
        }
        let occupied_host: Vec<bool> = counts.iter().map(|&c| c > 0).collect();
        let occupied: Vec<f32> = occupied_host.iter().map(|&o| o as u8 as f32).collect();

        let point_indices = if with_points {
            let k = kind.centres();
            let mut picked = vec![0usize; k];
            let mut scratch = vec![0.0f32; n];
            farthest_point_sample(input.points, &mut scratch, &mut picked)?;
            let centres: Vec<Point> = picked.iter().map(|&i| input.points[i]).collect();
            let mut groups = Vec::with_capacity(k * GROUP_POINTS);
            let (mut members, mut d2) = ([0usize; GROUP_POINTS], [0.0f32; GROUP_POINTS]);
            for centre in &centres {
                knn(input.points, centre, &mut members, &mut d2)?;
                groups.extend(members.iter().map(|&i| i as u32));
            }
            let mut idw = vec![0.0f32; n * k];
            for (i, (p, &cell)) in input.points.iter().zip(input.cells).enumerate() {
                if counted(p, cell).is_some() {
                    let w = idw3(&centres, p)?;
                    for (&j, &wj) in w.indices.iter().zip(&w.weights) {
                        // Repeated neighbours (fewer than three centres) add up, as in the sum.
                        idw[i * k + j] += wj;
                    }
                }
            }
            let picked: Vec<u32> = picked.iter().map(|&i| i as u32).collect();
            Some(PointIndices {
                centres: Tensor::from_vec(picked, k, device)?,
                groups: Tensor::from_vec(groups, k * GROUP_POINTS, device)?,
                idw: Tensor::from_vec(idw, (n, k), device)?,
            })
        } else {
            None
        };

        let image = match input.image {
            Some(image) => Some(
                Tensor::from_slice(image, (side, side, 3), device)?
                    .permute((2, 0, 1))?
                    .unsqueeze(0)?
                    .contiguous()?,
            ),
            None => None,
        };
        Ok(Self {
            kind,
            points,
            cell_mean: Tensor::from_vec(mean, (m, n), device)?,
            occupied: Tensor::from_vec(occupied, (m, 1), device)?.to_dtype(DType::F32)?,
            occupied_host,
            image,
            point_indices,
        })
    }
}
