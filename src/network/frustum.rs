//! Stage 1 (frustum): the fusion graph's head gives each network point's probability of lying in
//! the image's view frustum; the points above the threshold (at least `min_points`) go on to
//! stage 2.

use crate::model::manifest::StageSpec;
use crate::network::selection::{probability, select};

/// Per point: the probability of being in the frustum, from the fusion's frustum logits.
pub fn frustum_probabilities(logits: &[[f32; 2]]) -> Vec<f64> {
    logits.iter().map(probability).collect()
}

/// The stage-1 points: indices (ascending) of the points kept.
pub fn in_frustum(prob: &[f64], spec: &StageSpec) -> Vec<usize> {
    select(prob, spec.threshold, spec.min_points)
}
