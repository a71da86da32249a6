//! RANSAC over correspondences as Open3D's `registration_ransac_based_on_correspondence` runs
//! it with the usual checkers: uniform 3-correspondence samples, rejected unless every edge of
//! the source triangle and of the target triangle agree in length within a ratio
//! (`CorrespondenceCheckerBasedOnEdgeLength`), estimated by Kabsch, rejected unless each of the
//! three lands within the distance threshold (`CorrespondenceCheckerBasedOnDistance`), scored
//! by the fraction of all correspondences within that threshold (ties: lower inlier RMSE), and
//! stopped once `RANSACConvergenceCriteria(max_iterations, confidence)` is met. As in Open3D,
//! the best hypothesis is returned unrefined, unless `refit` asks for one least-squares fit on
//! its inliers (not in Open3D).

use nalgebra::Point3;
use rayon::prelude::*;

use crate::geometry::kabsch::weighted_kabsch;
use crate::geometry::Rigid;
use crate::rng::Rng;

/// Settings, named after Open3D's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CheckedRansacOptions {
    /// Inlier distance and distance-checker threshold (metres); Open3D's pipeline uses 1.5 voxels.
    pub distance: f64,
    /// Edge-length checker ratio in (0, 1]: both edges must exceed `ratio` times the other.
    pub edge_length_ratio: f64,
    pub max_iterations: usize,
    /// The loop stops after log(1 − confidence) / log(1 − fitness³) samples.
    pub confidence: f64,
    pub seed: u64,
    /// Re-estimate the best hypothesis by Kabsch on its inliers (kept when it scores no worse).
    pub refit: bool,
}

impl Default for CheckedRansacOptions {
    /// Open3D's FPFH pipeline at 5 cm voxels: 7.5 cm, 0.9, 100000 iterations, 0.999.
    fn default() -> Self {
        CheckedRansacOptions { distance: 0.075, edge_length_ratio: 0.9, max_iterations: 100_000, confidence: 0.999, seed: 0, refit: false }
    }
}

/// The best hypothesis and its score.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RansacResult {
    pub transform: Rigid,
    /// Fraction of the correspondences within `distance` under `transform`.
    pub fitness: f64,
    /// RMS distance of those inliers.
    pub inlier_rmse: f64,
}

impl RansacResult {
    /// Open3D's `IsBetterRANSACThan`: higher fitness, then lower RMSE.
    fn is_better_than(&self, other: &Option<RansacResult>) -> bool {
        match other {
            None => true,
            Some(o) => self.fitness > o.fitness || (self.fitness == o.fitness && self.inlier_rmse < o.inlier_rmse),
        }
    }
}

/// Hypotheses are drawn in this many independent chunks (each with its own seed, run in
/// parallel), so that the result does not depend on the number of threads.
const CHUNKS: u64 = 8;

/// RANSAC with Open3D's checkers over correspondences `src[i] ↔ dst[i]`. `None` with fewer than
/// three, or when no sample passes the checkers.
pub fn checked_ransac(src: &[[f64; 3]], dst: &[[f64; 3]], opts: &CheckedRansacOptions) -> Option<RansacResult> {
    let n = src.len().min(dst.len());
    if n < 3 || opts.distance.is_nan() || opts.distance <= 0.0 {
        return None;
    }
    let per_chunk = opts.max_iterations.div_ceil(CHUNKS as usize);
    let run_chunk = |chunk: u64| -> Option<RansacResult> {
        let mut rng = Rng::new(opts.seed.wrapping_mul(CHUNKS).wrapping_add(chunk));
        let mut best: Option<RansacResult> = None;
        // This chunk's share of the samples the best fitness so far says are enough.
        let mut budget = per_chunk;
        let mut it = 0;
        while it < budget {
            it += 1;
            let s = [rng.index(n), rng.index(n), rng.index(n)];
            let (a, b) = (s.map(|i| src[i]), s.map(|i| dst[i]));
            if !edge_lengths_agree(&a, &b, opts.edge_length_ratio) {
                continue;
            }
            let Ok(t) = weighted_kabsch(&a, &b, &[1.0; 3]) else { continue };
            if !(0..3).all(|k| dist2(&apply(&t, &a[k]), &b[k]) < opts.distance * opts.distance) {
                continue;
            }
            let r = evaluate(&t, &src[..n], &dst[..n], opts.distance);
            if r.is_better_than(&best) {
                best = Some(r);
                let needed = (1.0 - opts.confidence).ln() / (1.0 - r.fitness.powi(3)).ln();
                if needed.is_finite() && needed < opts.max_iterations as f64 {
                    budget = (needed.ceil() as usize).div_ceil(CHUNKS as usize).min(per_chunk);
                }
            }
        }
        best
    };
    let chunks: Vec<Option<RansacResult>> = (0..CHUNKS).into_par_iter().map(run_chunk).collect();
    let best = chunks.into_iter().flatten().fold(None, |acc, r| if r.is_better_than(&acc) { Some(r) } else { acc })?;
    Some(if opts.refit { refit(best, &src[..n], &dst[..n], opts.distance) } else { best })
}

/// One Kabsch fit on the inliers of `best`, kept unless it explains fewer correspondences.
fn refit(best: RansacResult, src: &[[f64; 3]], dst: &[[f64; 3]], distance: f64) -> RansacResult {
    let inliers: Vec<usize> = (0..src.len()).filter(|&i| dist2(&apply(&best.transform, &src[i]), &dst[i]) < distance * distance).collect();
    let (s, d): (Vec<[f64; 3]>, Vec<[f64; 3]>) = inliers.iter().map(|&i| (src[i], dst[i])).unzip();
    match weighted_kabsch(&s, &d, &vec![1.0; s.len()]) {
        Ok(t) => {
            let r = evaluate(&t, src, dst, distance);
            if r.fitness >= best.fitness {
                r
            } else {
                best
            }
        }
        Err(_) => best,
    }
}

/// Open3D's edge-length checker: for every pair of the three correspondences, the source edge
/// and the target edge each exceed `ratio` times the other.
pub fn edge_lengths_agree(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3], ratio: f64) -> bool {
    [(0, 1), (0, 2), (1, 2)].iter().all(|&(i, j)| {
        let (ls, lt) = (dist2(&a[i], &a[j]).sqrt(), dist2(&b[i], &b[j]).sqrt());
        ls >= lt * ratio && lt >= ls * ratio
    })
}

/// Fitness (fraction within `distance`, strictly) and inlier RMSE of `t` on the correspondences.
fn evaluate(t: &Rigid, src: &[[f64; 3]], dst: &[[f64; 3]], distance: f64) -> RansacResult {
    let max2 = distance * distance;
    let (mut good, mut err2) = (0usize, 0.0);
    for (s, d) in src.iter().zip(dst) {
        let e = dist2(&apply(t, s), d);
        if e < max2 {
            good += 1;
            err2 += e;
        }
    }
    let (fitness, inlier_rmse) = if good == 0 { (0.0, 0.0) } else { (good as f64 / src.len() as f64, (err2 / good as f64).sqrt()) };
    RansacResult { transform: *t, fitness, inlier_rmse }
}

fn apply(t: &Rigid, p: &[f64; 3]) -> [f64; 3] {
    (t * Point3::from(*p)).coords.into()
}

fn dist2(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::se3::{axis_angle, isotropic_errors, rigid};
    use nalgebra::Vector3;

    #[test]
    fn finds_twenty_percent_inliers() {
        let gt = rigid(axis_angle([0.2, 1.0, -0.4], 0.7), Vector3::new(-0.4, 0.2, 0.6));
        let mut rng = Rng::new(4);
        let (mut src, mut dst) = (Vec::new(), Vec::new());
        for i in 0..500 {
            let p = [rng.range(-2.0, 2.0), rng.range(-2.0, 2.0), rng.range(0.5, 4.0)];
            src.push(p);
            dst.push(if i % 5 == 0 {
                let m = apply(&gt, &p);
                [m[0] + rng.range(-0.01, 0.01), m[1], m[2]]
            } else {
                [rng.range(-3.0, 3.0), rng.range(-3.0, 3.0), rng.range(0.0, 5.0)]
            });
        }
        let r = checked_ransac(&src, &dst, &CheckedRansacOptions::default()).unwrap();
        let (rre, rte) = isotropic_errors(&r.transform, &gt);
        assert!(rre < 1.0 && rte < 0.05, "{rre} {rte}");
        assert!((0.19..0.25).contains(&r.fitness), "{}", r.fitness);
        let again = checked_ransac(&src, &dst, &CheckedRansacOptions::default()).unwrap();
        assert_eq!(r, again, "deterministic for a seed");
    }

    #[test]
    fn edge_checker_and_degenerate_input() {
        let a = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let b = [[5.0, 0.0, 0.0], [5.0, 1.0, 0.0], [4.0, 0.0, 0.0]];
        assert!(edge_lengths_agree(&a, &b, 0.9));
        let stretched = [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        assert!(!edge_lengths_agree(&a, &stretched, 0.9));
        assert!(checked_ransac(&a[..2], &b[..2], &CheckedRansacOptions::default()).is_none());
        assert!(checked_ransac(&[], &[], &CheckedRansacOptions::default()).is_none());
    }
}
