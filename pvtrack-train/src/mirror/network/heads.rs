//! SPVT and the HPN in candle, op for op as `pvtrack_tracker::network`'s `spvt.rs` and
//! `hpn.rs`. The HPN's discrete steps (argmax over the last attention map, FPS over the votes,
//! ball query) run on the host with the same functions; their indices gather with candle ops.

use candle_core::{Device, Tensor, D};
use pvtrack_geometry::neighbors::ball_query;
use pvtrack_geometry::sampling::farthest_point_sample;
use pvtrack_geometry::Point;
use pvtrack_tracker::config::{
    ATTENTION_TEMPERATURE, PROPOSALS, PROPOSAL_GROUP, SPVT_LAYERS, VOTE_RADIUS,
};
use pvtrack_tracker::network::layers::PROPOSAL_INPUT;

use super::layers;
use super::params::Parameters;
use super::MirrorError;
use crate::mirror::{l2_normalize, mini_pointnet, values, BlockParams, LinearParams};

/// Tokens after one SPVT layer.
#[derive(Debug, Clone)]
pub struct SpvtLayer {
    /// Search tokens `[M_s, C]` after the layer's CA.
    pub search: Tensor,
    /// Template tokens `[M_t, C]` after the layer's SA.
    pub template: Tensor,
}

/// `spvt.*`.
#[derive(Debug, Clone)]
pub(crate) struct Spvt {
    layers: Vec<[BlockParams; 2]>,
}

impl Spvt {
    pub(crate) fn load(p: &Parameters) -> Result<Self, MirrorError> {
        let layers = (0..SPVT_LAYERS)
            .map(|l| {
                Ok([
                    p.block(&format!("spvt.{l}.sa"))?,
                    p.block(&format!("spvt.{l}.ca"))?,
                ])
            })
            .collect::<Result<_, MirrorError>>()?;
        Ok(Self { layers })
    }

    /// Every layer's tokens and the last CA's head-averaged map `[M_s, M_t]`.
    pub(crate) fn forward(
        &self,
        search: &Tensor,
        template: &Tensor,
    ) -> Result<(Vec<SpvtLayer>, Tensor), MirrorError> {
        let (mut s, mut t) = (search.clone(), template.clone());
        let mut layers = Vec::with_capacity(self.layers.len());
        let mut map = None;
        for [sa, ca] in &self.layers {
            let s_sa = layers::block(sa, &s, &s)?.0;
            t = layers::block(sa, &t, &t)?.0;
            let (s_ca, attention) = layers::block(ca, &s_sa, &t)?;
            s = s_ca;
            map = Some(attention);
            layers.push(SpvtLayer {
                search: s.clone(),
                template: t.clone(),
            });
        }
        match map {
            Some(map) => Ok((layers, map)),
            None => Ok((layers, cosine_map(search, template)?)),
        }
    }
}

/// With the SPVT off: `softmax(cos(S_i, T_j) / temperature)` row by row.
pub(crate) fn cosine_map(search: &Tensor, template: &Tensor) -> Result<Tensor, MirrorError> {
    let scores = l2_normalize(search)?.matmul(&l2_normalize(template)?.t()?)?;
    Ok(layers::softmax(&(scores / ATTENTION_TEMPERATURE as f64)?)?)
}

/// The HPN's outputs (search region frame).
#[derive(Debug, Clone)]
pub struct HpnOutput {
    /// Per search token, the template token its map row scores highest (host, u32 `[M_s]`).
    pub best_template: Tensor,
    /// Raw seed MLP output `[M_s, 4]`: vote offset xyz, seed logit.
    pub seeds: Tensor,
    /// `anchor + offset` `[M_s, 3]` (only occupied cells vote).
    pub votes: Tensor,
    /// `σ(seed logit)` `[M_s]`.
    pub seed_scores: Tensor,
    /// Whether any cell voted (else every proposal scores 0).
    pub any_vote: bool,
    /// FPS picks over the votes `[P]` (u32).
    pub cluster_centres: Tensor,
    /// Ball-query members `[P·PROPOSAL_GROUP]` (u32).
    pub cluster_members: Tensor,
    /// Proposal head output `[P, 5]`: dx, dy, dz, dyaw, logit.
    pub head: Tensor,
    /// Box centres `[P, 3]`.
    pub centres: Tensor,
    /// Yaw `[P]`.
    pub yaw: Tensor,
    /// Scores `[P]` (0 when no cell voted).
    pub scores: Tensor,
}

/// `hpn.*`.
#[derive(Debug, Clone)]
pub(crate) struct Hpn {
    seed: [LinearParams; 2],
    proposal: [LinearParams; 2],
    head: LinearParams,
}

/// `argmax` of each row, first index on ties (as the no_std loop).
fn row_argmax(map: &Tensor) -> Result<Vec<u32>, MirrorError> {
    let (rows, cols) = map.dims2()?;
    let v = values(map)?;
    Ok((0..rows)
        .map(|i| {
            let row = &v[i * cols..(i + 1) * cols];
            let mut best = 0;
            for (j, &s) in row.iter().enumerate() {
                if s > row[best] {
                    best = j;
                }
            }
            best as u32
        })
        .collect())
}

impl Hpn {
    pub(crate) fn load(p: &Parameters) -> Result<Self, MirrorError> {
        Ok(Self {
            seed: [p.linear("hpn.seed.0")?, p.linear("hpn.seed.1")?],
            proposal: [p.linear("hpn.proposal.0")?, p.linear("hpn.proposal.1")?],
            head: p.linear("hpn.proposal.head")?,
        })
    }

    pub(crate) fn forward(
        &self,
        search: &Tensor,
        template: &Tensor,
        map: &Tensor,
        anchors: &Tensor,
        occupied: &[bool],
    ) -> Result<HpnOutput, MirrorError> {
        let device = &Device::Cpu;
        let best = row_argmax(map)?;
        let ms = best.len();
        let best_template = Tensor::from_vec(best, ms, device)?;
        let seed_in = Tensor::cat(
            &[search, &template.index_select(&best_template, 0)?, anchors],
            D::Minus1,
        )?;
        let seeds = self.seed[1].forward(&self.seed[0].forward(&seed_in)?.relu()?)?;
        let votes = (anchors + seeds.narrow(1, 0, 3)?)?;
        let seed_scores = candle_nn::ops::sigmoid(&seeds.narrow(1, 3, 1)?.squeeze(1)?)?;

        // Clustering on the host: cells without points cast no vote (NaN is never picked).
        let vote_values = values(&votes)?;
        let host_votes: Vec<Point> = (0..ms)
            .map(|i| match occupied.get(i) {
                Some(true) => {
                    let v = &vote_values[3 * i..3 * i + 3];
                    Point::new(v[0], v[1], v[2], 0.0)
                }
                _ => Point::new(f32::NAN, f32::NAN, f32::NAN, 0.0),
            })
            .collect();
        let mut scratch = vec![0.0f32; ms];
        let mut picked = [0usize; PROPOSALS];
        let any_vote = farthest_point_sample(&host_votes, &mut scratch, &mut picked).is_ok();
        let mut members = vec![0u32; PROPOSALS * PROPOSAL_GROUP];
        if any_vote {
            let mut group = [0usize; PROPOSAL_GROUP];
            for (p, slot) in members.chunks_exact_mut(PROPOSAL_GROUP).enumerate() {
                ball_query(&host_votes, &host_votes[picked[p]], VOTE_RADIUS, &mut group)?;
                for (s, &g) in slot.iter_mut().zip(&group) {
                    *s = g as u32;
                }
            }
        }
        let picked: Vec<u32> = picked.iter().map(|&i| i as u32).collect();
        let cluster_centres = Tensor::from_vec(picked, PROPOSALS, device)?;
        let cluster_members = Tensor::from_vec(members, PROPOSALS * PROPOSAL_GROUP, device)?;

        // member = [(vote − centre) / R ⊕ score ⊕ S_member]; no vote at all: zero groups.
        let (centres, groups) = if any_vote {
            let centres = votes.index_select(&cluster_centres, 0)?;
            let gathered_votes = votes.index_select(&cluster_members, 0)?;
            let repeated = centres
                .unsqueeze(1)?
                .repeat((1, PROPOSAL_GROUP, 1))?
                .reshape((PROPOSALS * PROPOSAL_GROUP, 3))?;
            let offsets = ((gathered_votes - repeated)? / VOTE_RADIUS as f64)?;
            let scores = seed_scores
                .index_select(&cluster_members, 0)?
                .unsqueeze(1)?;
            let tokens = search.index_select(&cluster_members, 0)?;
            let groups = Tensor::cat(&[&offsets, &scores, &tokens], D::Minus1)?.reshape((
                PROPOSALS,
                PROPOSAL_GROUP,
                PROPOSAL_INPUT,
            ))?;
            (centres, groups)
        } else {
            (
                Tensor::zeros((PROPOSALS, 3), votes.dtype(), device)?,
                Tensor::zeros(
                    (PROPOSALS, PROPOSAL_GROUP, PROPOSAL_INPUT),
                    votes.dtype(),
                    device,
                )?,
            )
        };
        let pooled = mini_pointnet(&self.proposal, &groups)?.relu()?;
        let head = self.head.forward(&pooled)?;
        let box_centres = (&centres + head.narrow(1, 0, 3)?)?;
        let yaw = head.narrow(1, 3, 1)?.squeeze(1)?;
        let logits = head.narrow(1, 4, 1)?.squeeze(1)?;
        let scores = if any_vote {
            candle_nn::ops::sigmoid(&logits)?
        } else {
            logits.zeros_like()?
        };
        Ok(HpnOutput {
            best_template,
            seeds,
            votes,
            seed_scores,
            any_vote,
            cluster_centres,
            cluster_members,
            head,
            centres: box_centres,
            yaw,
            scores,
        })
    }
}
