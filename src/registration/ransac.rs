//! RANSAC over correspondences (Open3D's `RegistrationRANSACBasedOnCorrespondence`): 3-point
//! samples, each hypothesis the Kabsch estimate of its sample, rejected by the checkers, scored
//! by its weighted inlier fraction, stopped by Open3D's convergence rule; the best one refined.
//! The sampling is pluggable:
//!
//! - [`Sampling::Uniform`]: three correspondences drawn uniformly;
//! - [`Sampling::EdgeLength`]: drawn among length-consistent correspondences (for hard matches
//!   with few inliers, where uniform samples almost never hit three inliers), the project's
//!   default;
//! - [`Sampling::Open3d`]: uniform samples passed through Open3D's usual checkers (the
//!   edge-length ratio of `CorrespondenceCheckerBasedOnEdgeLength` before the fit, the distance of
//!   `CorrespondenceCheckerBasedOnDistance` after it), as `registration_ransac_based_on_feature_matching`
//!   runs them.
//!
//! The refinement is pluggable too ([`Refinement`]): reweighted Kabsch under the robust kernel
//! (the default), none (Open3D's), or one Kabsch fit on the inliers.

use crate::geometry::Rigid;
use crate::registration::checkers::{EdgeLength, EdgeLengthRatio, MaxRotation};
use crate::registration::correspondences::{Correspondences, InlierScorer, RegistrationResult};
use crate::registration::robust_kernel::{reweighted_kabsch, GemanMcClure};
use crate::rng::Rng;

/// When RANSAC stops (Open3D's `RANSACConvergenceCriteria`).
#[derive(Debug, Clone, Copy)]
pub struct RansacCriteria {
    pub max_iterations: usize,
    /// Stop once the best hypothesis so far makes an all-inlier sample this likely to have been
    /// drawn; 1 = run every iteration.
    pub confidence: f64,
    pub seed: u64,
}

impl Default for RansacCriteria {
    fn default() -> Self {
        RansacCriteria { max_iterations: 1000, confidence: 1.0, seed: 0 }
    }
}

/// How the 3-point samples are drawn.
#[derive(Debug, Clone, Copy)]
pub enum Sampling {
    Uniform,
    /// A random first correspondence, a second compatible with it, a third compatible with both
    /// (uniform when no correspondence has two compatible partners).
    EdgeLength(EdgeLength),
    /// Uniform samples kept when their triangles' edges agree within the ratio (before the fit)
    /// and each of the three lands within the inlier distance under the fit (after it).
    Open3d(EdgeLengthRatio),
}

/// What is done with the best hypothesis.
#[derive(Debug, Clone, Copy)]
pub enum Refinement {
    /// Rounds of reweighted Kabsch under the kernel, on every correspondence.
    ReweightedKabsch { kernel: GemanMcClure, iterations: usize },
    /// Returned as it is (Open3D).
    None,
    /// One Kabsch fit on its inliers, kept unless it explains fewer correspondences.
    InlierRefit,
}

/// RANSAC settings: criteria, inlier distance, sampling, checkers, refinement.
#[derive(Debug, Clone, Copy)]
pub struct Ransac {
    pub criteria: RansacCriteria,
    /// Inlier distance (metres).
    pub inlier_distance: f64,
    pub sampling: Sampling,
    pub max_rotation: MaxRotation,
    /// A rotation prior: beside the best hypothesis, also the best one within it (a candidate of
    /// its own, not a filter; see [`ransac_with_prior`]).
    pub prior: Option<MaxRotation>,
    pub refinement: Refinement,
}

impl Ransac {
    /// Uniform sampling, no rotation limit, five rounds of reweighted Kabsch at the inlier
    /// distance's scale.
    pub fn new(criteria: RansacCriteria, inlier_distance: f64) -> Ransac {
        Ransac {
            criteria,
            inlier_distance,
            sampling: Sampling::Uniform,
            max_rotation: MaxRotation::default(),
            prior: None,
            refinement: Refinement::ReweightedKabsch { kernel: GemanMcClure { scale: inlier_distance }, iterations: 5 },
        }
    }

    /// Open3D's RANSAC over feature matches: its checkers (edge-length ratio 0.9, the inlier
    /// distance) and no refinement.
    pub fn open3d(criteria: RansacCriteria, inlier_distance: f64) -> Ransac {
        Ransac {
            sampling: Sampling::Open3d(EdgeLengthRatio { ratio: 0.9 }),
            refinement: Refinement::None,
            ..Ransac::new(criteria, inlier_distance)
        }
    }
}

/// Hypotheses are drawn in this many independent chunks (each with its own seed, run in
/// parallel), so the result does not depend on the number of threads.
const RANSAC_CHUNKS: u64 = 8;

/// Iterations an all-inlier sample of 3 needs at inlier fraction `fitness` to be drawn with
/// probability `confidence` (infinite at confidence 1 or fitness 0).
fn needed_iterations(fitness: f64, confidence: f64) -> f64 {
    if confidence >= 1.0 || fitness <= 0.0 {
        return f64::INFINITY;
    }
    if fitness >= 1.0 {
        return 0.0;
    }
    (1.0 - confidence).ln() / (1.0 - fitness.powi(3)).ln()
}

/// The best hypothesis, refined; `None` with fewer than 3 correspondences or when every
/// hypothesis is rejected. Scores are [`Correspondences::inlier_fraction`].
pub fn ransac(c: &Correspondences, r: &Ransac) -> Option<RegistrationResult> {
    ransac_with_prior(c, r).best
}

/// RANSAC's results: the best hypothesis, and with a rotation prior the best within it, each
/// refined.
#[derive(Debug, Clone, Default)]
pub struct RansacOutcome {
    pub best: Option<RegistrationResult>,
    pub within_prior: Option<RegistrationResult>,
}

/// [`ransac`] that also returns the best hypothesis within the settings' rotation prior (from
/// the same hypotheses: it costs no more samples; the early stop waits for both).
pub fn ransac_with_prior(c: &Correspondences, r: &Ransac) -> RansacOutcome {
    let n = c.len();
    if n < 3 || r.inlier_distance.is_nan() || r.inlier_distance <= 0.0 {
        return RansacOutcome::default();
    }
    let uniform = |rng: &mut Rng| {
        let (a, b, d) = (rng.index(n), rng.index(n), rng.index(n));
        (a != b && b != d && a != d).then_some([a, b, d])
    };
    match r.sampling {
        Sampling::Uniform => run(c, r, |rng, _| uniform(rng)),
        Sampling::Open3d(ratio) => run(c, r, |rng, _| uniform(rng).filter(|&idx| ratio.agrees(c, idx))),
        Sampling::EdgeLength(edge) => {
            let comp = edge.graph(c);
            let partners: Vec<Vec<usize>> = (0..n).map(|i| (0..n).filter(|&j| comp[i * n + j]).collect()).collect();
            let seeds: Vec<usize> = (0..n).filter(|&i| partners[i].len() >= 2).collect();
            if seeds.is_empty() {
                return ransac_with_prior(c, &Ransac { sampling: Sampling::Uniform, ..*r });
            }
            run(c, r, |rng, third| {
                let a = seeds[rng.index(seeds.len())];
                let b = partners[a][rng.index(partners[a].len())];
                third.clear();
                third.extend(partners[a].iter().copied().filter(|&d| comp[b * n + d]));
                (!third.is_empty()).then(|| [a, b, third[rng.index(third.len())]])
            })
        }
    }
}

/// The best hypothesis of a chunk, and the best within the rotation prior.
type ChunkBest = (Option<(Rigid, f64)>, Option<(Rigid, f64)>);

/// The loop shared by the samplers: `sample` proposes three correspondences (or none), given a
/// generator and a scratch buffer; the best hypothesis (ties: the earliest chunk), and the best
/// within the prior, are refined.
fn run(c: &Correspondences, r: &Ransac, sample: impl Fn(&mut Rng, &mut Vec<usize>) -> Option<[usize; 3]> + Sync) -> RansacOutcome {
    use rayon::prelude::*;
    let per_chunk = r.criteria.max_iterations.div_ceil(RANSAC_CHUNKS as usize);
    let scorer = InlierScorer::new(c);
    // Open3D's distance checker: each of the sample's three lands within the inlier distance.
    let distance_checked = matches!(r.sampling, Sampling::Open3d(_));
    let max2 = r.inlier_distance * r.inlier_distance;
    let better = |best: &Option<(Rigid, f64)>, score: f64| best.as_ref().is_none_or(|b| score > b.1);
    let best_of_chunk = |chunk: u64| -> ChunkBest {
        let mut rng = Rng::new(r.criteria.seed.wrapping_mul(RANSAC_CHUNKS).wrapping_add(chunk));
        let mut scratch = Vec::new();
        let (mut best, mut best_prior): ChunkBest = (None, None);
        let mut needed = f64::INFINITY;
        for k in 0..per_chunk {
            if (k as f64) * RANSAC_CHUNKS as f64 >= needed {
                break;
            }
            let Some(idx) = sample(&mut rng, &mut scratch) else { continue };
            let Ok(t) = c.select(&idx).estimate_with(&[1.0; 3]) else { continue };
            if !r.max_rotation.allows(&t) || (distance_checked && !idx.iter().all(|&i| c.residual_sq(&t, i) < max2)) {
                continue;
            }
            let score = scorer.fraction(&t, r.inlier_distance);
            let mut improved = false;
            if r.prior.is_some_and(|p| p.allows(&t)) && better(&best_prior, score) {
                (best_prior, improved) = (Some((t, score)), true);
            }
            if better(&best, score) {
                (best, improved) = (Some((t, score)), true);
            }
            if improved {
                // Open3D's rule on the best; with a prior, on the best within it (never better
                // than the best), so that the stop waits for both.
                let weakest = match r.prior {
                    None => best.as_ref().map_or(0.0, |b| b.1),
                    Some(_) => best_prior.as_ref().map_or(0.0, |b| b.1),
                };
                needed = needed_iterations(weakest, r.criteria.confidence);
            }
        }
        (best, best_prior)
    };
    let chunks: Vec<ChunkBest> = (0..RANSAC_CHUNKS).into_par_iter().map(best_of_chunk).collect();
    let fold = |items: Vec<Option<(Rigid, f64)>>| {
        items.into_iter().flatten().fold(None, |acc: Option<(Rigid, f64)>, b| match acc {
            Some(a) if a.1 >= b.1 => Some(a),
            _ => Some(b),
        })
    };
    let (bests, priors): (Vec<_>, Vec<_>) = chunks.into_iter().unzip();
    let finish = |t: Rigid, allowed: MaxRotation| {
        let refined = match r.refinement {
            Refinement::None => t,
            Refinement::ReweightedKabsch { kernel, iterations } => reweighted_kabsch(t, c, &kernel, iterations),
            Refinement::InlierRefit => inlier_refit(c, t, r.inlier_distance),
        };
        // The refinement may not leave the allowed rotations either.
        let kept = if allowed.allows(&refined) && r.max_rotation.allows(&refined) { refined } else { t };
        c.evaluate(kept, r.inlier_distance)
    };
    RansacOutcome {
        best: fold(bests).map(|(t, _)| finish(t, r.max_rotation)),
        within_prior: r.prior.and_then(|p| fold(priors).map(|(t, _)| finish(t, p))),
    }
}

/// One Kabsch fit on the inliers of `t`, kept unless it explains fewer correspondences.
fn inlier_refit(c: &Correspondences, t: Rigid, inlier_distance: f64) -> Rigid {
    let best = c.evaluate(t, inlier_distance);
    match c.select(&best.correspondences).estimate() {
        Ok(fit) if c.inlier_fraction(&fit, inlier_distance) >= best.fitness => fit,
        _ => t,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::kabsch::weighted_kabsch;
    use crate::geometry::se3::{axis_angle, isotropic_errors, rigid, transform_point};
    use nalgebra::Vector3;

    /// `n` random source points; every `every`-th target is `gt` of its source (plus `noise` in
    /// x), the others random.
    fn matches(seed: u64, n: usize, every: usize, gt: &Rigid, noise: f64) -> Correspondences {
        let mut rng = Rng::new(seed);
        let mut src = Vec::new();
        let mut dst = Vec::new();
        for i in 0..n {
            let p = [rng.range(-2.0, 2.0), rng.range(-2.0, 2.0), rng.range(0.5, 4.0)];
            src.push(p);
            if i % every == 0 {
                let m = transform_point(gt, &p);
                dst.push([m[0] + rng.range(-noise, noise), m[1], m[2]]);
            } else {
                dst.push([rng.range(-3.0, 3.0), rng.range(-3.0, 3.0), rng.range(0.0, 5.0)]);
            }
        }
        Correspondences::new(src, dst, vec![1.0; n])
    }

    /// `n` random source points first, then their targets: `gt` of the source where `inlier(i)`,
    /// else random.
    fn matches_after(seed: u64, n: usize, inlier: impl Fn(usize) -> bool, gt: &Rigid) -> Correspondences {
        let mut rng = Rng::new(seed);
        let src: Vec<[f64; 3]> = (0..n).map(|_| [rng.range(-2.0, 2.0), rng.range(-2.0, 2.0), rng.range(0.5, 4.0)]).collect();
        let dst =
            (0..n)
                .map(|i| {
                    if inlier(i) {
                        transform_point(gt, &src[i])
                    } else {
                        [rng.range(-3.0, 3.0), rng.range(-3.0, 3.0), rng.range(0.0, 5.0)]
                    }
                })
                .collect();
        Correspondences::new(src, dst, vec![1.0; n])
    }

    #[test]
    fn survives_half_wrong_correspondences() {
        let gt = rigid(axis_angle([0.0, 1.0, 0.3], 0.5), Vector3::new(0.5, 0.1, -0.3));
        let c = matches_after(9, 200, |i| i % 2 == 1, &gt);
        let plain = weighted_kabsch(&c.src, &c.dst, &c.weight).unwrap();
        assert!(isotropic_errors(&plain, &gt).0 > 5.0, "plain SVD is pulled off by the outliers");
        let r = ransac(&c, &Ransac::new(RansacCriteria::default(), 0.1)).unwrap();
        let (rre, rte) = isotropic_errors(&r.transform, &gt);
        assert!(rre < 0.01 && rte < 1e-3, "{rre} {rte}");
        assert!((r.fitness - 0.5).abs() < 0.05);
        assert_eq!(r.correspondences.len(), 100);
        assert!(r.inlier_rmse < 1e-3, "{}", r.inlier_rmse);
    }

    #[test]
    fn compatible_sampling_finds_five_percent_inliers() {
        // 15 true matches among 300: uniform 3-point samples are all inliers once in ~8000 draws.
        let gt = rigid(axis_angle([0.2, 1.0, -0.4], 0.7), Vector3::new(-0.4, 0.2, 0.6));
        let c = matches(4, 300, 20, &gt, 0.02);
        let uniform = Ransac::new(RansacCriteria { max_iterations: 2000, confidence: 1.0, seed: 1 }, 0.1);
        let guided = Ransac { sampling: Sampling::EdgeLength(EdgeLength { tolerance: 0.1 }), ..uniform };
        let r = ransac(&c, &guided).unwrap();
        let (rre, rte) = isotropic_errors(&r.transform, &gt);
        assert!(rre < 1.0 && rte < 0.05, "{rre} {rte}");
        assert!(r.fitness >= 14.0 / 300.0, "{}", r.fitness);
        let u = ransac(&c, &uniform).unwrap();
        assert!(isotropic_errors(&u.transform, &gt).0 > 5.0, "uniform sampling was expected to miss at this budget");
    }

    #[test]
    fn confidence_stops_early_on_an_easy_set_and_rotation_limit_rejects() {
        let gt = rigid(axis_angle([0.0, 1.0, 0.0], 0.4), Vector3::new(0.1, 0.0, 0.0));
        let c = matches(3, 100, 1, &gt, 0.0);
        // All inliers: the first hypothesis has fitness 1, and confidence < 1 needs no more.
        assert_eq!(needed_iterations(1.0, 0.99), 0.0);
        assert!(needed_iterations(0.5, 0.999) > 50.0 && needed_iterations(0.5, 1.0).is_infinite());
        let r = ransac(&c, &Ransac::new(RansacCriteria { max_iterations: 100_000, confidence: 0.999, seed: 0 }, 0.05)).unwrap();
        assert!(isotropic_errors(&r.transform, &gt).0 < 1e-6);
        // 0.4 rad is about 23 degrees: a 20-degree limit rejects every hypothesis.
        let limited = Ransac { max_rotation: MaxRotation::angle(20.0), ..Ransac::new(RansacCriteria::default(), 0.05) };
        assert!(ransac(&c, &limited).is_none());
    }

    #[test]
    fn the_result_does_not_depend_on_the_thread_count() {
        let gt = rigid(axis_angle([1.0, 0.2, 0.0], 0.3), Vector3::new(0.1, -0.2, 0.3));
        let c = matches_after(12, 120, |i| i % 3 == 0, &gt);
        let r = Ransac {
            sampling: Sampling::EdgeLength(EdgeLength { tolerance: 0.1 }),
            ..Ransac::new(RansacCriteria { max_iterations: 500, ..RansacCriteria::default() }, 0.1)
        };
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| ransac(&c, &r).unwrap())
        };
        let (a, b) = (run(1), run(3));
        assert_eq!(a.transform.to_homogeneous(), b.transform.to_homogeneous());
        assert_eq!(a.fitness, b.fitness);
        assert!(isotropic_errors(&a.transform, &gt).0 < 0.1);
    }

    #[test]
    fn open3d_sampling_finds_twenty_percent_inliers() {
        // Open3D's pipeline at 5 cm voxels: 7.5 cm, edge ratio 0.9, 100000 iterations, 0.999.
        let gt = rigid(axis_angle([0.2, 1.0, -0.4], 0.7), Vector3::new(-0.4, 0.2, 0.6));
        let c = matches(4, 500, 5, &gt, 0.01);
        let open3d = Ransac::open3d(RansacCriteria { max_iterations: 100_000, confidence: 0.999, seed: 0 }, 0.075);
        let r = ransac(&c, &open3d).unwrap();
        let (rre, rte) = isotropic_errors(&r.transform, &gt);
        assert!(rre < 1.0 && rte < 0.05, "{rre} {rte}");
        assert!((0.19..0.25).contains(&r.fitness), "{}", r.fitness);
        let again = ransac(&c, &open3d).unwrap();
        assert_eq!(r, again, "deterministic for a seed");
        let refit = ransac(&c, &Ransac { refinement: Refinement::InlierRefit, ..open3d }).unwrap();
        assert!(refit.fitness >= r.fitness);
        assert!(ransac(&c.select(&[0, 1]), &open3d).is_none());
        assert!(ransac(&Correspondences::default(), &open3d).is_none());
    }
}
