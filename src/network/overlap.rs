//! Stage 2 (overlap): the overlap graph (the second fusion, source with target, and the overlap
//! head) runs on the stage-1 points of both clouds; the points it predicts in the overlap (at
//! least `min_points` each) carry the soft correspondences.

use crate::model::graphs::OverlapOutput;
use crate::model::manifest::StageSpec;
use crate::network::selection::{probability, select};

/// Stage 2 of one overlap call: per stage-1 row, the overlap probabilities, and the rows kept.
#[derive(Debug, Clone)]
pub struct Stage2 {
    pub prob_src: Vec<f64>,
    pub prob_tgt: Vec<f64>,
    /// Indices into the source's and the target's stage-1 rows.
    pub src: Vec<usize>,
    pub tgt: Vec<usize>,
}

/// The overlap points of an overlap call whose `p` side is the source.
pub fn in_overlap(ov: &OverlapOutput, spec: &StageSpec) -> Stage2 {
    let prob_src: Vec<f64> = ov.logits_p.iter().map(probability).collect();
    let prob_tgt: Vec<f64> = ov.logits_q.iter().map(probability).collect();
    let src = select(&prob_src, spec.threshold, spec.min_points);
    let tgt = select(&prob_tgt, spec.threshold, spec.min_points);
    Stage2 { prob_src, prob_tgt, src, tgt }
}
