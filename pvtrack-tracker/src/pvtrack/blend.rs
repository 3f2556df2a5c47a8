//! The winning proposal's centre, averaged with its near-duplicates.
//!
//! The HPN's proposals are clusters of votes, and the same person usually gets several a few
//! centimetres apart with similar scores. Taking the best alone picks one draw of that
//! scatter; their score-weighted mean is steadier from scan to scan.

use crate::config::BLEND_FLOOR;
use crate::network::Proposal;

/// `best` with its horizontal centre replaced by the score-weighted mean of the `candidates`
/// within `radius` of it (metres, region frame) that score at least [`BLEND_FLOOR`] × its
/// score; `best` itself counts when it is among the candidates. Height, heading and score
/// stay `best`'s. A non-positive `radius`, or no candidate near enough, leaves it as it is.
pub fn blend_nearby<'p>(
    best: &Proposal,
    candidates: impl IntoIterator<Item = &'p Proposal>,
    radius: f32,
) -> Proposal {
    if radius.is_nan() || radius <= 0.0 {
        return *best;
    }
    let (mut weight, mut x, mut y) = (0.0f32, 0.0f32, 0.0f32);
    for p in candidates {
        let (dx, dy) = (p.center[0] - best.center[0], p.center[1] - best.center[1]);
        let near = dx * dx + dy * dy <= radius * radius;
        if near && p.score >= BLEND_FLOOR * best.score && p.score.is_finite() {
            weight += p.score;
            x += p.score * p.center[0];
            y += p.score * p.center[1];
        }
    }
    let mut blended = *best;
    if weight > 0.0 && (x / weight).is_finite() && (y / weight).is_finite() {
        blended.center[0] = x / weight;
        blended.center[1] = y / weight;
    }
    blended
}

#[cfg(test)]
mod tests {
    use super::*;

    fn proposal(x: f32, y: f32, score: f32) -> Proposal {
        Proposal {
            center: [x, y, 0.3],
            yaw: 0.2,
            score,
        }
    }

    #[test]
    fn near_duplicates_are_averaged_by_score() {
        let best = proposal(1.0, 0.0, 0.8);
        let others = [
            best,
            proposal(1.2, 0.0, 0.8),
            // Too weak (below half the best's score), then outside the radius.
            proposal(1.1, 0.1, 0.3),
            proposal(3.0, 0.0, 0.9),
        ];
        let b = blend_nearby(&best, &others, 0.4);
        assert!((b.center[0] - 1.1).abs() < 1e-6, "{b:?}");
        assert_eq!(b.center[1], 0.0);
        assert_eq!((b.center[2], b.yaw, b.score), (0.3, 0.2, 0.8));
    }

    #[test]
    fn no_radius_or_no_neighbour_keeps_the_best() {
        let best = proposal(1.0, 2.0, 0.8);
        let others = [proposal(1.1, 2.0, 0.8)];
        assert_eq!(blend_nearby(&best, &others, 0.0), best);
        assert_eq!(blend_nearby(&best, &others, f32::NAN), best);
        assert_eq!(blend_nearby(&best, &[], 0.4), best);
        let junk = [
            proposal(f32::NAN, 2.0, 0.8),
            proposal(1.0, 2.0, f32::INFINITY),
        ];
        assert_eq!(blend_nearby(&best, &junk, 0.4), best);
    }
}
