//! A robust estimate from the network's final soft correspondences, for pairs where the
//! weighted SVD alone is pulled off by wrong matches: weighted RANSAC over 3-point samples, then
//! iteratively reweighted Kabsch on the inliers; or RANSAC whose samples are drawn among
//! length-consistent correspondences (for hard matches with few inliers). The caller keeps
//! whichever candidate (network or robust) explains more correspondence weight.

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
    /// Hypotheses that rotate by more than this (degrees) are not considered (180 = no limit).
    pub max_rotation_deg: f64,
}

impl RobustOptions {
    /// Whether `t` turns by no more than `max_rotation_deg`.
    pub fn allows(&self, t: &Rigid) -> bool {
        t.rotation.angle().to_degrees() <= self.max_rotation_deg
    }
}

impl Default for RobustOptions {
    fn default() -> Self {
        RobustOptions { iterations: 1000, threshold: 0.1, seed: 0, max_rotation_deg: 180.0 }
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
    ransac_with(src, dst, w, opts, |rng, _| {
        let (a, b, c) = (rng.index(n), rng.index(n), rng.index(n));
        (a != b && b != c && a != c).then_some([a, b, c])
    })
}

/// Hypotheses are drawn in this many independent chunks (each with its own seed, run in
/// parallel), so the result does not depend on the number of threads.
const RANSAC_CHUNKS: u64 = 8;

/// The RANSAC loop shared by both samplers: `sample` proposes three correspondences (or none),
/// given a generator and a scratch buffer; each hypothesis is scored by [`inlier_weight`]; the
/// best one (ties: the earliest chunk) is refined.
fn ransac_with(
    src: &[[f64; 3]],
    dst: &[[f64; 3]],
    w: &[f64],
    opts: &RobustOptions,
    sample: impl Fn(&mut Rng, &mut Vec<usize>) -> Option<[usize; 3]> + Sync,
) -> Option<(Rigid, f64)> {
    use rayon::prelude::*;
    let per_chunk = opts.iterations.div_ceil(RANSAC_CHUNKS as usize);
    let best_of_chunk = |chunk: u64| -> Option<(Rigid, f64)> {
        let mut rng = Rng::new(opts.seed.wrapping_mul(RANSAC_CHUNKS).wrapping_add(chunk));
        let mut scratch = Vec::new();
        let mut best: Option<(Rigid, f64)> = None;
        for _ in 0..per_chunk {
            let Some([a, b, c]) = sample(&mut rng, &mut scratch) else { continue };
            let Ok(t) = weighted_kabsch(&[src[a], src[b], src[c]], &[dst[a], dst[b], dst[c]], &[1.0; 3]) else { continue };
            if !opts.allows(&t) {
                continue;
            }
            let score = inlier_weight(&t, src, dst, w, opts.threshold);
            if best.as_ref().is_none_or(|b| score > b.1) {
                best = Some((t, score));
            }
        }
        best
    };
    let chunks: Vec<Option<(Rigid, f64)>> = (0..RANSAC_CHUNKS).into_par_iter().map(best_of_chunk).collect();
    let (t, score) = chunks.into_iter().flatten().fold(None, |acc: Option<(Rigid, f64)>, c| match acc {
        Some(a) if a.1 >= c.1 => Some(a),
        _ => Some(c),
    })?;
    let refined = refine(t, src, dst, w, opts);
    // The refinement may not leave the allowed rotations either.
    Some(if opts.allows(&refined.0) { refined } else { (t, score) })
}

/// Pairwise length consistency of correspondences: `i` and `j` are compatible when the distance
/// between their source points and between their target points differ by less than `tolerance`
/// (a rigid motion keeps lengths) and the points are at least `tolerance` apart. Row-major `n x n`.
pub fn compatibility(src: &[[f64; 3]], dst: &[[f64; 3]], tolerance: f64) -> Vec<bool> {
    let n = src.len();
    let len = |a: &[f64; 3], b: &[f64; 3]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
    let mut c = vec![false; n * n];
    for i in 0..n {
        for j in i + 1..n {
            let (ls, ld) = (len(&src[i], &src[j]), len(&dst[i], &dst[j]));
            let ok = ls > tolerance && (ls - ld).abs() < tolerance;
            c[i * n + j] = ok;
            c[j * n + i] = ok;
        }
    }
    c
}

/// RANSAC whose 3-point samples are drawn from mutually compatible correspondences (see
/// [`compatibility`], with the inlier threshold as tolerance): a random first
/// correspondence, a second compatible with it, a third compatible with both. With few inliers
/// among many matches this finds them where uniform samples almost never do. Scored and refined
/// as [`ransac_kabsch`].
pub fn compatible_ransac_kabsch(src: &[[f64; 3]], dst: &[[f64; 3]], w: &[f64], opts: &RobustOptions) -> Option<(Rigid, f64)> {
    let n = src.len();
    if n < 3 {
        return None;
    }
    let comp = compatibility(src, dst, opts.threshold);
    let partners: Vec<Vec<usize>> = (0..n).map(|i| (0..n).filter(|&j| comp[i * n + j]).collect()).collect();
    let seeds: Vec<usize> = (0..n).filter(|&i| partners[i].len() >= 2).collect();
    if seeds.is_empty() {
        return ransac_kabsch(src, dst, w, opts);
    }
    ransac_with(src, dst, w, opts, |rng, third| {
        let a = seeds[rng.index(seeds.len())];
        let b = partners[a][rng.index(partners[a].len())];
        third.clear();
        third.extend(partners[a].iter().copied().filter(|&c| comp[b * n + c]));
        (!third.is_empty()).then(|| [a, b, third[rng.index(third.len())]])
    })
}

/// Reweighted Kabsch from `t` (Geman-McClure-like weights on the residuals), and its score.
fn refine(mut t: Rigid, src: &[[f64; 3]], dst: &[[f64; 3]], w: &[f64], opts: &RobustOptions) -> (Rigid, f64) {
    let n = src.len();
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
    (t, score)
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

    #[test]
    fn compatible_sampling_finds_five_percent_inliers() {
        // 15 true matches among 300: uniform 3-point samples are all inliers once in ~8000 draws.
        let gt = rigid(axis_angle([0.2, 1.0, -0.4], 0.7), Vector3::new(-0.4, 0.2, 0.6));
        let mut rng = Rng::new(4);
        let mut src = Vec::new();
        let mut dst = Vec::new();
        for i in 0..300 {
            let p = [rng.range(-2.0, 2.0), rng.range(-2.0, 2.0), rng.range(0.5, 4.0)];
            src.push(p);
            if i % 20 == 0 {
                let m = gt * Point3::from(p);
                dst.push([m.x + rng.range(-0.02, 0.02), m.y, m.z]);
            } else {
                dst.push([rng.range(-3.0, 3.0), rng.range(-3.0, 3.0), rng.range(0.0, 5.0)]);
            }
        }
        let w = vec![1.0; 300];
        let opts = RobustOptions { iterations: 2000, threshold: 0.1, seed: 1, max_rotation_deg: 180.0 };
        let (t, score) = compatible_ransac_kabsch(&src, &dst, &w, &opts).unwrap();
        let (rre, rte) = isotropic_errors(&t, &gt);
        assert!(rre < 1.0 && rte < 0.05, "{rre} {rte}");
        assert!(score >= 14.0 / 300.0, "{score}");
        let (u, _) = ransac_kabsch(&src, &dst, &w, &opts).unwrap();
        assert!(isotropic_errors(&u, &gt).0 > 5.0, "uniform sampling was expected to miss at this budget");
    }

    #[test]
    fn the_result_does_not_depend_on_the_thread_count() {
        let mut rng = Rng::new(12);
        let gt = rigid(axis_angle([1.0, 0.2, 0.0], 0.3), Vector3::new(0.1, -0.2, 0.3));
        let src: Vec<[f64; 3]> = (0..120).map(|_| [rng.range(-2.0, 2.0), rng.range(-2.0, 2.0), rng.range(0.5, 4.0)]).collect();
        let dst: Vec<[f64; 3]> = src
            .iter()
            .enumerate()
            .map(|(i, p)| {
                if i % 3 == 0 {
                    (gt * Point3::from(*p)).coords.into()
                } else {
                    [rng.range(-3.0, 3.0), rng.range(-3.0, 3.0), rng.range(0.0, 5.0)]
                }
            })
            .collect();
        let w = vec![1.0; src.len()];
        let opts = RobustOptions { iterations: 500, ..RobustOptions::default() };
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| compatible_ransac_kabsch(&src, &dst, &w, &opts).unwrap())
        };
        let (a, b) = (run(1), run(3));
        assert_eq!(a.0.to_homogeneous(), b.0.to_homogeneous());
        assert_eq!(a.1, b.1);
        assert!(isotropic_errors(&a.0, &gt).0 < 0.1);
    }
}
