//! The choice of direction: both directions (P→Q and Q→P) are registered, and the one with the
//! lower weighted residual gives T (inverted for Q→P), the per-point overlap probabilities and the
//! estimated overlap.

use crate::geometry::Rigid;
use crate::network::soft_correspondences::{Direction, DirectionResult};

/// What the chosen direction gives, in P and Q terms.
#[derive(Debug, Clone)]
pub struct Chosen {
    pub direction: Direction,
    /// T with T·P ≈ Q.
    pub transform: Rigid,
    /// Per network point of P and Q: stage-2 probabilities of the last iteration (0 outside
    /// the stage-1 set).
    pub overlap_prob_p: Vec<f64>,
    pub overlap_prob_q: Vec<f64>,
    /// Fractions of P's and Q's network points in the last iteration's stage 2.
    pub estimated_overlap: (f64, f64),
    /// The last iteration's weighted inlier fraction.
    pub confidence: f64,
}

/// The direction of lower residual (ties: P→Q) among the two results, for `np` and `nq` network
/// points of P and Q.
pub fn choose_direction(directions: &[DirectionResult], np: usize, nq: usize) -> Chosen {
    let chosen = if directions[0].residual <= directions[1].residual { Direction::PToQ } else { Direction::QToP };
    let best = directions.iter().find(|d| d.direction == chosen).expect("both directions ran");
    let transform = if chosen == Direction::PToQ { best.transform } else { best.transform.inverse() };
    let last = best.iterations.last().expect("at least one iteration");
    let mut overlap_prob_p = vec![0.0; np];
    let mut overlap_prob_q = vec![0.0; nq];
    let (src_probs, tgt_probs) = match chosen {
        Direction::PToQ => (&mut overlap_prob_p, &mut overlap_prob_q),
        Direction::QToP => (&mut overlap_prob_q, &mut overlap_prob_p),
    };
    for &(i, pr) in &last.overlap_prob_src {
        src_probs[i] = pr;
    }
    for &(j, pr) in &last.overlap_prob_tgt {
        tgt_probs[j] = pr;
    }
    let (ns, nt) = (last.stage2_src as f64, last.stage2_tgt as f64);
    let estimated_overlap = match chosen {
        Direction::PToQ => (ns / np as f64, nt / nq as f64),
        Direction::QToP => (nt / np as f64, ns / nq as f64),
    };
    Chosen { direction: chosen, transform, overlap_prob_p, overlap_prob_q, estimated_overlap, confidence: last.inlier_weight }
}
