//! The Human-aware Proposal Network's learned part (the size priors run in the tracking loop).
//!
//! ```text
//! j*_i     = argmax_j A_st[i, j]            (last CA map; first index on ties)
//! seed_i   = hpn.seed.1(ReLU(hpn.seed.0([S_i ⊕ T_j*_i ⊕ anchor_i])))  → offset xyz, logit
//! vote_i   = anchor_i + offset_i, score_i = σ(logit_i)   (cells without points cast no vote)
//! centres  = FPS over the votes (PROPOSALS), groups = ball query (VOTE_RADIUS, PROPOSAL_GROUP)
//! member   = [(vote − centre) / VOTE_RADIUS ⊕ score ⊕ S_member]
//! proposal = hpn.proposal.head(ReLU(maxpool(hpn.proposal.1(ReLU(hpn.proposal.0(member))))))
//!            → dx, dy, dz, dyaw, logit;  box centre = centre + d, yaw = dyaw, score = σ(logit)
//! ```
//! Coordinates are those of the search region's frame.

use pvtrack_geometry::neighbors::ball_query;
use pvtrack_geometry::sampling::farthest_point_sample;
use pvtrack_geometry::Point;
use pvtrack_nn::{relu, Bump, Linear, MiniPointNet, Shape, Tensor};

use super::layers::{Loader, PROPOSAL_INPUT, PROPOSAL_OUTPUT, SEED_INPUT, SEED_OUTPUT};
use super::{NetworkError, Proposal};
use crate::config::{
    POINT_MLP_BATCH, PROPOSALS, PROPOSAL_GROUP, PROPOSAL_HIDDEN, SEARCH_TOKENS, SEED_HIDDEN,
    TEMPLATE_TOKENS, TOKEN_CHANNELS, VOTE_RADIUS,
};

/// The logistic function, saturating cleanly for large |x|.
pub(crate) fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + pvtrack_nn::exp::exp(-x))
}

/// The seed and proposal MLPs.
pub(crate) struct Hpn<'w> {
    seed: [Linear<'w>; 2],
    proposal: MiniPointNet<'w, 2>,
    head: Linear<'w>,
}

/// What the SPVT hands to the HPN.
pub(crate) struct HpnInput<'a> {
    pub(crate) search: &'a [f32],
    pub(crate) template: &'a [f32],
    pub(crate) map: &'a [f32],
    pub(crate) anchors: &'a [f32],
    pub(crate) occupied: &'a [bool; SEARCH_TOKENS],
}

impl<'w> Hpn<'w> {
    // Not inlined (nor the other branches' `load`): inlined, `Network::load` held every
    // branch's temporaries at once, 8 KiB of the firmware's stack.
    #[inline(never)]
    pub(crate) fn load<C>(l: &Loader<'_, 'w, C>) -> Result<Self, NetworkError> {
        Ok(Self {
            seed: [l.linear("hpn.seed.0")?, l.linear("hpn.seed.1")?],
            proposal: MiniPointNet::new([
                l.linear("hpn.proposal.0")?,
                l.linear("hpn.proposal.1")?,
            ])?,
            head: l.linear("hpn.proposal.head")?,
        })
    }

    pub(crate) fn forward(
        &self,
        input: &HpnInput<'_>,
        scratch: &mut [f32],
    ) -> Result<[Proposal; PROPOSALS], NetworkError> {
        let (ms, c) = (SEARCH_TOKENS, TOKEN_CHANNELS);
        if input.search.len() != ms * c
            || input.template.len() != TEMPLATE_TOKENS * c
            || input.map.len() != ms * TEMPLATE_TOKENS
            || input.anchors.len() != ms * 3
        {
            return Err(NetworkError::InputLength);
        }
        let mut bump = Bump::new(scratch);

        // Seeds: each search token with its best-matching template token and its anchor.
        let seed_in = bump.take(ms * SEED_INPUT)?;
        for (i, row) in seed_in.chunks_exact_mut(SEED_INPUT).enumerate() {
            let scores = &input.map[i * TEMPLATE_TOKENS..(i + 1) * TEMPLATE_TOKENS];
            let mut best = 0;
            for (j, &s) in scores.iter().enumerate() {
                if s > scores[best] {
                    best = j;
                }
            }
            row[..c].copy_from_slice(&input.search[i * c..(i + 1) * c]);
            row[c..2 * c].copy_from_slice(&input.template[best * c..(best + 1) * c]);
            row[2 * c..].copy_from_slice(&input.anchors[3 * i..3 * i + 3]);
        }
        let seed_in = Tensor::new(seed_in, Shape::of([ms, SEED_INPUT]))?;
        let mut hidden = bump.tensor(Shape::of([ms, SEED_HIDDEN]))?;
        self.seed[0].forward(seed_in, &mut hidden)?;
        relu(hidden.data_mut());
        let mut seeds = bump.tensor(Shape::of([ms, SEED_OUTPUT]))?;
        self.seed[1].forward(hidden.view(), &mut seeds)?;

        let mut votes = [Point::new(f32::NAN, f32::NAN, f32::NAN, 0.0); SEARCH_TOKENS];
        let mut scores = [0.0f32; SEARCH_TOKENS];
        for i in 0..ms {
            if !input.occupied[i] {
                continue;
            }
            let s = &seeds.data()[i * SEED_OUTPUT..(i + 1) * SEED_OUTPUT];
            let a = &input.anchors[3 * i..3 * i + 3];
            votes[i] = Point::new(a[0] + s[0], a[1] + s[1], a[2] + s[2], 0.0);
            scores[i] = sigmoid(s[3]);
        }

        // Cluster: FPS centres over the votes, a ball of members around each.
        let fps_scratch = bump.take(ms)?;
        let mut centre_index = [0usize; PROPOSALS];
        let any_vote = farthest_point_sample(&votes, fps_scratch, &mut centre_index).is_ok();
        let groups = bump.take(PROPOSALS * PROPOSAL_GROUP * PROPOSAL_INPUT)?;
        groups.fill(0.0);
        let mut centres = [[0.0f32; 3]; PROPOSALS];
        let mut members = [0usize; PROPOSAL_GROUP];
        let per_proposal = PROPOSAL_GROUP * PROPOSAL_INPUT;
        for (p, group) in groups.chunks_exact_mut(per_proposal).enumerate() {
            if !any_vote {
                continue;
            }
            let centre = votes[centre_index[p]];
            centres[p] = [centre.x, centre.y, centre.z];
            ball_query(&votes, &centre, VOTE_RADIUS, &mut members)?;
            for (&v, row) in members.iter().zip(group.chunks_exact_mut(PROPOSAL_INPUT)) {
                let vote = votes[v];
                row[0] = (vote.x - centre.x) / VOTE_RADIUS;
                row[1] = (vote.y - centre.y) / VOTE_RADIUS;
                row[2] = (vote.z - centre.z) / VOTE_RADIUS;
                row[3] = scores[v];
                row[4..].copy_from_slice(&input.search[v * c..(v + 1) * c]);
            }
        }
        let groups = Tensor::new(
            groups,
            Shape::of([PROPOSALS, PROPOSAL_GROUP, PROPOSAL_INPUT]),
        )?;
        let mut pooled = bump.tensor(Shape::of([PROPOSALS, PROPOSAL_HIDDEN]))?;
        let mlp_scratch = bump.take(self.proposal.scratch_len(PROPOSAL_GROUP, POINT_MLP_BATCH))?;
        self.proposal.forward(groups, &mut pooled, mlp_scratch)?;
        relu(pooled.data_mut());
        let mut head = bump.tensor(Shape::of([PROPOSALS, PROPOSAL_OUTPUT]))?;
        self.head.forward(pooled.view(), &mut head)?;

        let mut proposals = [Proposal::EMPTY; PROPOSALS];
        for ((proposal, out), centre) in proposals
            .iter_mut()
            .zip(head.data().chunks_exact(PROPOSAL_OUTPUT))
            .zip(centres)
        {
            *proposal = Proposal {
                center: [centre[0] + out[0], centre[1] + out[1], centre[2] + out[2]],
                yaw: out[3],
                score: if any_vote { sigmoid(out[4]) } else { 0.0 },
            };
        }
        Ok(proposals)
    }
}
