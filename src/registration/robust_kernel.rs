//! The robust kernel (Open3D's `RobustKernel`) that down-weights large residuals, and the
//! iteratively reweighted Kabsch it drives (RANSAC's refinement).

use crate::geometry::Rigid;
use crate::registration::correspondences::Correspondences;

/// A Geman-McClure-like kernel: weight (s² / (s² + r²))² for a residual r at scale s.
#[derive(Debug, Clone, Copy)]
pub struct GemanMcClure {
    /// Metres (RANSAC uses its inlier distance).
    pub scale: f64,
}

impl GemanMcClure {
    /// The weight of a residual whose square is `r2`.
    pub fn weight(&self, r2: f64) -> f64 {
        let s2 = self.scale * self.scale;
        (s2 / (s2 + r2)).powi(2)
    }
}

/// `iterations` rounds of weighted Kabsch from `t`, each correspondence's weight times the
/// kernel's weight of its residual under the previous estimate; stops early when an estimate
/// fails (e.g. all weights vanish).
pub fn reweighted_kabsch(mut t: Rigid, c: &Correspondences, kernel: &GemanMcClure, iterations: usize) -> Rigid {
    for _ in 0..iterations {
        let w: Vec<f64> = (0..c.len()).map(|i| c.weight[i] * kernel.weight(c.residual_sq(&t, i))).collect();
        match c.estimate_with(&w) {
            Ok(next) => t = next,
            Err(_) => break,
        }
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernel_is_one_at_zero_and_a_quarter_at_the_scale() {
        let k = GemanMcClure { scale: 0.1 };
        assert_eq!(k.weight(0.0), 1.0);
        assert!((k.weight(0.01) - 0.25).abs() < 1e-12);
        assert!(k.weight(1.0) < 1e-3);
    }
}
