//! A robust estimate from the network's final soft correspondences, for pairs where the
//! weighted SVD alone is pulled off by wrong matches: weighted RANSAC over 3-point samples, then
//! iteratively reweighted Kabsch on the inliers. The caller keeps whichever candidate (network
//! or robust) explains more correspondence weight.

use nalgebra::Point3;

use crate::geometry::kabsch::weighted_kabsch;
use crate::geometry::Rigid;
use crate::rng::Rng;

/// RANSAC settings.
#[derive(Debug, Clone, Copy)]
pub struct RobustOptions {
    pub iterations: usize,
    /// Inlier distance (metres).
    pub threshold: f64,
    pub seed: u64,
}

impl Default for RobustOptions {
    fn default() -> Self {
        RobustOptions { iterations: 1000, threshold: 0.1, seed: 0 }
    }
}

/// Weighted fraction of correspondences within `threshold` under `t`.
pub fn inlier_weight(t: &Rigid, src: &[[f64; 3]], dst: &[[f64; 3]], w: &[f64], threshold: f64) -> f64 {
    let total: f64 = w.iter().sum();
    if total <= 0.0 {
        return 0.0;
    }
    let th2 = threshold * threshold;
    let mut inl = 0.0;
    for i in 0..src.len() {
        let m = t * Point3::from(src[i]);
        let d2 = (m.x - dst[i][0]).powi(2) + (m.y - dst[i][1]).powi(2) + (m.z - dst[i][2]).powi(2);
        if d2 < th2 {
            inl += w[i];
        }
    }
    inl / total
}

/// The best RANSAC hypothesis, refined by reweighted Kabsch on its inliers; `None` when there
/// are too few correspondences.
pub fn ransac_kabsch(src: &[[f64; 3]], dst: &[[f64; 3]], w: &[f64], opts: &RobustOptions) -> Option<(Rigid, f64)> {
    let n = src.len();
    if n < 3 {
        return None;
    }
    let mut rng = Rng::new(opts.seed);
    let mut best: Option<(Rigid, f64)> = None;
    for _ in 0..opts.iterations {
        let (a, b, c) = (rng.index(n), rng.index(n), rng.index(n));
        if a == b || b == c || a == c {
            continue;
        }
        let Ok(t) = weighted_kabsch(&[src[a], src[b], src[c]], &[dst[a], dst[b], dst[c]], &[1.0; 3]) else { continue };
        let score = inlier_weight(&t, src, dst, w, opts.threshold);
        if best.as_ref().is_none_or(|b| score > b.1) {
            best = Some((t, score));
        }
    }
    let (mut t, _) = best?;
    // Reweighted refinement: Geman-McClure-like weights on the residuals.
    for _ in 0..5 {
        let mut ww = Vec::with_capacity(n);
        for i in 0..n {
            let m = t * Point3::from(src[i]);
            let r2 = (m.x - dst[i][0]).powi(2) + (m.y - dst[i][1]).powi(2) + (m.z - dst[i][2]).powi(2);
            let s2 = opts.threshold * opts.threshold;
            ww.push(w[i] * (s2 / (s2 + r2)).powi(2));
        }
        match weighted_kabsch(src, dst, &ww) {
            Ok(next) => t = next,
            Err(_) => break,
        }
    }
    let score = inlier_weight(&t, src, dst, w, opts.threshold);
    Some((t, score))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::se3::{axis_angle, isotropic_errors, rigid};
    use nalgebra::Vector3;

    #[test]
    fn survives_half_wrong_correspondences() {
        let gt = rigid(axis_angle([0.0, 1.0, 0.3], 0.5), Vector3::new(0.5, 0.1, -0.3));
        let mut rng = Rng::new(9);
        let src: Vec<[f64; 3]> = (0..200).map(|_| [rng.range(-2.0, 2.0), rng.range(-2.0, 2.0), rng.range(0.5, 4.0)]).collect();
        let dst: Vec<[f64; 3]> = src
            .iter()
            .enumerate()
            .map(|(i, p)| {
                if i % 2 == 0 {
                    [rng.range(-3.0, 3.0), rng.range(-3.0, 3.0), rng.range(0.0, 5.0)]
                } else {
                    (gt * Point3::from(*p)).coords.into()
                }
            })
            .collect();
        let w = vec![1.0; 200];
        let plain = weighted_kabsch(&src, &dst, &w).unwrap();
        assert!(isotropic_errors(&plain, &gt).0 > 5.0, "plain SVD is pulled off by the outliers");
        let (t, score) = ransac_kabsch(&src, &dst, &w, &RobustOptions::default()).unwrap();
        let (rre, rte) = isotropic_errors(&t, &gt);
        assert!(rre < 0.01 && rte < 1e-3, "{rre} {rte}");
        assert!((score - 0.5).abs() < 0.05);
    }
}
