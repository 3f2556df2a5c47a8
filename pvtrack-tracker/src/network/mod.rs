//! The PVTrack network: point branch, video branch, PVAF, SPVT and HPN, assembled from
//! `pvtrack-nn` kernels, every dimension a compile-time constant (`crate::config`), every
//! activation in one [`NetworkArena`].
//!
//! [`layers::LAYERS`] names every layer with its shape and op, in forward order; each branch's
//! module documents its exact sequence. The forward pass has fixed loop counts and no early exit:
//! an empty cell, a missing image or a switched-off stage changes values, never the work done
//! (apart from the switched-off stage itself).

mod error;
mod fusion;
mod hpn;
pub mod layers;
mod point;
mod spvt;
mod video;
pub mod view;
mod writer;

pub use error::NetworkError;
pub use layers::{
    for_each_tensor, for_each_tensor_with_role, macs_per_frame, parameter_count, tensor_count,
    TensorRole,
};
pub use writer::{
    container_len, largest_tensor, quantize_container, random_init, rewrite_container,
    write_container, write_container_as, KEEP_F32,
};

use pvtrack_geometry::Point;
use pvtrack_nn::{Arena, Weights};
use serde::{Deserialize, Serialize};

use crate::config::*;
use fusion::{Fusion, FusionInput};
use hpn::{Hpn, HpnInput};
use layers::Loader;
use point::PointBranch;
use spvt::Spvt;
use video::VideoBranch;

/// A point's cell when it falls in no token cell (outside the crop, behind the camera, padding).
pub const NO_CELL: u16 = u16::MAX;

/// The one block of activation memory the forward pass uses.
pub type NetworkArena = Arena<NETWORK_ARENA_FLOATS>;

const _: () = assert!(
    NETWORK_ARENA_FLOATS <= pvtrack_nn::config::ARENA_BUDGET_FLOATS,
    "the network's arena must stay within the 384 KiB budget"
);
const _: () = assert!(SEARCH_TOKENS < NO_CELL as usize, "cell indices fit u16");

/// The model configuration stored in a weights container's header; loading refuses a file made
/// for other dimensions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ModelConfig {
    /// Format of this struct.
    pub revision: u32,
    /// N_s, N_t.
    pub points: [u32; 2],
    /// K_s, K_t, kNN group size.
    pub centres: [u32; 3],
    /// C1, C2, C3, C.
    pub channels: [u32; 4],
    /// Search and template image sides.
    pub image_sides: [u32; 2],
    /// SPVT layers, heads, FFN hidden.
    pub spvt: [u32; 3],
    /// Proposals, votes per proposal.
    pub proposals: [u32; 2],
    /// Parameters in total.
    pub parameters: u32,
}

impl ModelConfig {
    /// The configuration this build was compiled with.
    pub const COMPILED: Self = Self {
        revision: 1,
        points: [NET_SEARCH_POINTS as u32, NET_TEMPLATE_POINTS as u32],
        centres: [
            SEARCH_CENTRES as u32,
            TEMPLATE_CENTRES as u32,
            GROUP_POINTS as u32,
        ],
        channels: [
            POINT_CHANNELS as u32,
            VIDEO_CHANNELS as u32,
            FUSED_POINT_CHANNELS as u32,
            TOKEN_CHANNELS as u32,
        ],
        image_sides: [SEARCH_IMAGE_SIDE as u32, TEMPLATE_IMAGE_SIDE as u32],
        spvt: [
            SPVT_LAYERS as u32,
            SPVT_HEADS as u32,
            SPVT_FFN_HIDDEN as u32,
        ],
        proposals: [PROPOSALS as u32, PROPOSAL_GROUP as u32],
        parameters: parameter_count() as u32,
    };
}

/// One branch's input (search or template), all in the region's (or template box's) frame.
#[derive(Clone, Copy, Debug)]
pub struct BranchInput<'a> {
    /// Exactly N_s (search) or N_t (template) points.
    pub points: &'a [Point],
    /// Per point, its token cell (row-major in the H'×W' grid) or [`NO_CELL`].
    pub cells: &'a [u16],
    /// The camera crop, `side × side × 3` floats HWC (normalised as the tracker does), if any.
    pub image: Option<&'a [f32]>,
}

/// Stages the ablations switch off.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Stages {
    /// Run the point branch (off: image + depth only — point features are zero, cells and
    /// anchors still come from the points).
    pub points: bool,
    /// Run the SPVT (off: tokens go straight to the HPN).
    pub spvt: bool,
}

impl Stages {
    /// Everything on.
    pub const ALL: Self = Self {
        points: true,
        spvt: true,
    };
}

/// One proposal, in the search region's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Proposal {
    /// Box centre.
    pub center: [f32; 3],
    /// Heading relative to the region's frame, radians.
    pub yaw: f32,
    /// Score in [0, 1].
    pub score: f32,
}

impl Proposal {
    /// A proposal that never wins.
    pub const EMPTY: Self = Self {
        center: [0.0; 3],
        yaw: 0.0,
        score: 0.0,
    };
}

/// The network, borrowing its weights.
pub struct Network<'w> {
    point: PointBranch<'w>,
    video: VideoBranch<'w>,
    fusion: Fusion<'w>,
    spvt: Spvt<'w>,
    hpn: Hpn<'w>,
}

impl<'w> Network<'w> {
    /// Checks that `weights` holds exactly the tensors of [`for_each_tensor`] with their shapes
    /// and this build's [`ModelConfig`], and builds every layer over them (no copy).
    pub fn load(weights: &Weights<'w, ModelConfig>) -> Result<Self, NetworkError> {
        if *weights.config() != ModelConfig::COMPILED {
            return Err(NetworkError::ConfigMismatch);
        }
        let mut check = Ok(());
        for_each_tensor(|name, shape| {
            if check.is_ok() {
                check = weights.dtype(name, shape).map(|_| ());
            }
        });
        check?;
        // Every expected name was found, and names are unique: any other row is extra.
        if weights.entries().len() != tensor_count() {
            for (index, entry) in weights.entries().iter().enumerate() {
                let mut expected = false;
                for_each_tensor(|name, _| expected |= name == entry.name);
                if !expected {
                    return Err(pvtrack_nn::WeightsError::UnexpectedTensor { index }.into());
                }
            }
        }
        let loader = Loader { weights };
        Ok(Self {
            point: PointBranch::load(&loader)?,
            video: VideoBranch::load(&loader)?,
            fusion: Fusion::load(&loader)?,
            spvt: Spvt::load(&loader)?,
            hpn: Hpn::load(&loader)?,
        })
    }

    /// One forward pass: the proposals, in the search region's frame. Any arena size works
    /// that holds the activations ([`NetworkArena`] does; a smaller one answers
    /// `NetworkError::Nn(NnError::ArenaExhausted { .. })`).
    pub fn forward<const N: usize>(
        &self,
        search: &BranchInput<'_>,
        template: &BranchInput<'_>,
        stages: Stages,
        arena: &mut Arena<N>,
    ) -> Result<[Proposal; PROPOSALS], NetworkError> {
        check_branch(search, NET_SEARCH_POINTS, SEARCH_IMAGE_SIDE)?;
        check_branch(template, NET_TEMPLATE_POINTS, TEMPLATE_IMAGE_SIDE)?;
        let c = TOKEN_CHANNELS;
        let mut bump = arena.bump();
        // Results that cross stages; everything else lives in `scratch`, reused stage by stage.
        let search_video = bump.take(SEARCH_TOKENS * VIDEO_CHANNELS)?;
        let template_video = bump.take(TEMPLATE_TOKENS * VIDEO_CHANNELS)?;
        let search_features = bump.take(SEARCH_CENTRES * POINT_CHANNELS)?;
        let template_features = bump.take(TEMPLATE_CENTRES * POINT_CHANNELS)?;
        let search_tokens = bump.take(SEARCH_TOKENS * c)?;
        let template_tokens = bump.take(TEMPLATE_TOKENS * c)?;
        let search_anchors = bump.take(SEARCH_TOKENS * 3)?;
        let template_anchors = bump.take(TEMPLATE_TOKENS * 3)?;
        let map = bump.take(SEARCH_TOKENS * TEMPLATE_TOKENS)?;
        let scratch = bump.take(bump.remaining())?;

        if let Some(image) = search.image {
            self.video
                .forward(image, SEARCH_IMAGE_SIDE, search_video, scratch)?;
        }
        if let Some(image) = template.image {
            self.video
                .forward(image, TEMPLATE_IMAGE_SIDE, template_video, scratch)?;
        }
        let mut search_centres = [Point::default(); SEARCH_CENTRES];
        let mut template_centres = [Point::default(); TEMPLATE_CENTRES];
        if stages.points {
            self.point
                .forward(search.points, &mut search_centres, search_features, scratch)?;
            self.point.forward(
                template.points,
                &mut template_centres,
                template_features,
                scratch,
            )?;
        }

        let mut search_occupied = [false; SEARCH_TOKENS];
        let mut template_occupied = [false; TEMPLATE_TOKENS];
        let search_fusion = FusionInput {
            points: search.points,
            cells: search.cells,
            centres: &search_centres,
            features: stages.points.then_some(&*search_features),
            video: search.image.map(|_| &*search_video),
        };
        self.fusion.forward(
            &search_fusion,
            search_tokens,
            search_anchors,
            &mut search_occupied,
            scratch,
        )?;
        let template_fusion = FusionInput {
            points: template.points,
            cells: template.cells,
            centres: &template_centres,
            features: stages.points.then_some(&*template_features),
            video: template.image.map(|_| &*template_video),
        };
        self.fusion.forward(
            &template_fusion,
            template_tokens,
            template_anchors,
            &mut template_occupied,
            scratch,
        )?;

        if stages.spvt {
            self.spvt
                .forward(search_tokens, template_tokens, map, scratch)?;
        } else {
            spvt::cosine_map(search_tokens, template_tokens, map, scratch)?;
        }
        self.hpn.forward(
            &HpnInput {
                search: search_tokens,
                template: template_tokens,
                map,
                anchors: search_anchors,
                occupied: &search_occupied,
            },
            scratch,
        )
    }
}

fn check_branch(input: &BranchInput<'_>, points: usize, side: usize) -> Result<(), NetworkError> {
    let image_ok = input.image.is_none_or(|im| im.len() == side * side * 3);
    if input.points.len() != points || input.cells.len() != points || !image_ok {
        return Err(NetworkError::InputLength);
    }
    Ok(())
}
