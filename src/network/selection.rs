//! The rule both classification stages share (stage 1: in the image frustum, `frustum.rs`;
//! stage 2: in the P-Q overlap, `overlap.rs`): from a head's logits to probabilities, and from
//! probabilities to the indices kept.

/// Positive-class probability of a 2-class logit pair: 1 / (1 + exp(l0 − l1)), in f64.
pub fn probability(logits: &[f32; 2]) -> f64 {
    1.0 / (1.0 + (logits[0] as f64 - logits[1] as f64).exp())
}

/// Indices (ascending) with probability above `threshold`; when fewer than
/// `min(min_points, n)` pass, the `min(min_points, n)` most probable instead (ties to the lower
/// index), ascending.
pub fn select(prob: &[f64], threshold: f64, min_points: usize) -> Vec<usize> {
    let keep: Vec<usize> = (0..prob.len()).filter(|&i| prob[i] > threshold).collect();
    let m = min_points.min(prob.len());
    if keep.len() >= m {
        return keep;
    }
    let mut order: Vec<usize> = (0..prob.len()).collect();
    order.sort_by(|&a, &b| prob[b].total_cmp(&prob[a]).then(a.cmp(&b)));
    let mut top = order[..m].to_vec();
    top.sort_unstable();
    top
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threshold_then_top_k_fallback() {
        let p = [0.9, 0.2, 0.7, 0.2, 0.1];
        assert_eq!(select(&p, 0.5, 2), vec![0, 2]);
        // Too few above threshold: the 4 most probable, the 0.2 tie going to index 1 before 3.
        assert_eq!(select(&p, 0.5, 4), vec![0, 1, 2, 3]);
        assert_eq!(select(&p, 0.95, 10), vec![0, 1, 2, 3, 4]);
        assert!((probability(&[0.0, 0.0]) - 0.5).abs() < 1e-12);
        assert!(probability(&[-3.0, 3.0]) > 0.99);
    }
}
