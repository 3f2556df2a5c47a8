//! The whole PVTrack network in candle (CPU, f32), layer for layer as the no_std
//! `pvtrack_tracker::network::Network`, reading its parameters by the same names from the same
//! weights container, so one file loads into both.
//!
//! Every op that carries a gradient is a candle op. Where the no_std forward makes a discrete
//! choice — FPS centres, kNN groups, cell assignment and IDW neighbours (on the inputs, in
//! `BranchTensors::prepare`), the argmax over the last attention map, FPS and ball query over
//! the votes (in the HPN) — the same `pvtrack-geometry` function runs on the host and its
//! indices enter as u32 tensors for `index_select`. Gradients therefore reach every parameter
//! but not those choices, as in PointNet++-style training.

mod branches;
mod error;
mod heads;
mod input;
mod layers;
mod params;

pub use branches::Fused;
pub use error::MirrorError;
pub use heads::{HpnOutput, SpvtLayer};
pub use input::{BranchKind, BranchTensors, PointIndices};
pub use params::Parameters;

use candle_core::Tensor;
use pvtrack_tracker::config::PROPOSALS;
use pvtrack_tracker::network::{BranchInput, Proposal, Stages};

use crate::mirror::values;
use branches::{Fusion, PointBranch, VideoBranch};
use heads::{Hpn, Spvt};

/// One branch's intermediate results.
#[derive(Debug, Clone)]
pub struct BranchOutput {
    /// Point branch output `F^p [K, C1]` (`None` with the point stage off).
    pub point_features: Option<Tensor>,
    /// Video branch output `F^v [M, C2]` (`None` without an image).
    pub video: Option<Tensor>,
    /// PVAF tokens and anchors.
    pub fused: Fused,
}

/// Everything one forward pass computes, stage by stage.
#[derive(Debug, Clone)]
pub struct ForwardOutput {
    /// Search branch.
    pub search: BranchOutput,
    /// Template branch.
    pub template: BranchOutput,
    /// Tokens after each SPVT layer (empty with the SPVT off).
    pub spvt: Vec<SpvtLayer>,
    /// Search tokens `[M_s, C]` entering the HPN.
    pub search_tokens: Tensor,
    /// Template tokens `[M_t, C]` entering the HPN.
    pub template_tokens: Tensor,
    /// The last CA's head-averaged attention map `[M_s, M_t]` (the cosine map with SPVT off).
    pub map: Tensor,
    /// Seeds, votes, clustering and proposals.
    pub hpn: HpnOutput,
}

impl ForwardOutput {
    /// The proposals as the no_std `Network::forward` answers them.
    pub fn proposals(&self) -> Result<[Proposal; PROPOSALS], MirrorError> {
        let (centres, yaw, scores) = (
            values(&self.hpn.centres)?,
            values(&self.hpn.yaw)?,
            values(&self.hpn.scores)?,
        );
        let mut out = [Proposal::EMPTY; PROPOSALS];
        for (i, p) in out.iter_mut().enumerate() {
            *p = Proposal {
                center: [centres[3 * i], centres[3 * i + 1], centres[3 * i + 2]],
                yaw: yaw[i],
                score: scores[i],
            };
        }
        Ok(out)
    }
}

/// The network over candle tensors that share storage with [`Parameters`]' `Var`s.
#[derive(Debug, Clone)]
pub struct CandleNetwork {
    parameters: Parameters,
    point: PointBranch,
    video: VideoBranch,
    fusion: Fusion,
    spvt: Spvt,
    hpn: Hpn,
}

impl CandleNetwork {
    /// Builds every layer over `parameters`.
    pub fn new(parameters: Parameters) -> Result<Self, MirrorError> {
        Ok(Self {
            point: PointBranch::load(&parameters)?,
            video: VideoBranch::load(&parameters)?,
            fusion: Fusion::load(&parameters)?,
            spvt: Spvt::load(&parameters)?,
            hpn: Hpn::load(&parameters)?,
            parameters,
        })
    }

    /// Loads a weights container (see [`Parameters::from_container`]).
    pub fn from_container(bytes: &[u8]) -> Result<Self, MirrorError> {
        Self::new(Parameters::from_container(bytes)?)
    }

    /// The parameters (for an optimiser, or to export with [`Parameters::to_container`]).
    pub fn parameters(&self) -> &Parameters {
        &self.parameters
    }

    /// One forward pass from the same inputs as `Network::forward`.
    pub fn forward(
        &self,
        search: &BranchInput<'_>,
        template: &BranchInput<'_>,
        stages: Stages,
    ) -> Result<ForwardOutput, MirrorError> {
        let search = BranchTensors::prepare(search, BranchKind::Search, stages.points)?;
        let template = BranchTensors::prepare(template, BranchKind::Template, stages.points)?;
        self.forward_prepared(&search, &template, stages)
    }

    /// One forward pass from prepared inputs (prepare once, run many times while training).
    pub fn forward_prepared(
        &self,
        search_input: &BranchTensors,
        template: &BranchTensors,
        stages: Stages,
    ) -> Result<ForwardOutput, MirrorError> {
        let search = self.branch(search_input, stages)?;
        let template_out = self.branch(template, stages)?;
        let (layers, map) = if stages.spvt {
            self.spvt
                .forward(&search.fused.tokens, &template_out.fused.tokens)?
        } else {
            let map = heads::cosine_map(&search.fused.tokens, &template_out.fused.tokens)?;
            (Vec::new(), map)
        };
        let (search_tokens, template_tokens) = match layers.last() {
            Some(last) => (last.search.clone(), last.template.clone()),
            None => (
                search.fused.tokens.clone(),
                template_out.fused.tokens.clone(),
            ),
        };
        let hpn = self.hpn.forward(
            &search_tokens,
            &template_tokens,
            &map,
            &search.fused.anchors,
            &search_input.occupied_host,
        )?;
        Ok(ForwardOutput {
            search,
            template: template_out,
            spvt: layers,
            search_tokens,
            template_tokens,
            map,
            hpn,
        })
    }

    fn branch(&self, input: &BranchTensors, stages: Stages) -> Result<BranchOutput, MirrorError> {
        let video = match &input.image {
            Some(image) => Some(self.video.forward(image)?),
            None => None,
        };
        let point_features = match (&input.point_indices, stages.points) {
            (Some(indices), true) => Some(self.point.forward(&input.points, indices)?),
            _ => None,
        };
        let fused = self
            .fusion
            .forward(input, point_features.as_ref(), video.as_ref())?;
        Ok(BranchOutput {
            point_features,
            video,
            fused,
        })
    }
}
