//! Point correspondences (Open3D's correspondence set with weights) and what a transform does on
//! them: residuals, the weighted inlier fraction (the fitness every candidate is scored by), the
//! inlier RMSE, and the weighted Kabsch estimate. Every estimator (soft SVD, RANSAC, the checkers)
//! works on this one type, so a new source of correspondences (e.g. FPFH matches) only has to
//! produce one.

use crate::cpu::avx2_where_present;
use crate::geometry::kabsch::{weighted_kabsch, KabschError};
use crate::geometry::sampling::dist_sq64;
use crate::geometry::se3::transform_point;
use crate::geometry::Rigid;

/// Pairs `src[i] ↔ dst[i]` with a weight each (1 for hard matches, a probability for soft ones).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Correspondences {
    pub src: Vec<[f64; 3]>,
    pub dst: Vec<[f64; 3]>,
    pub weight: Vec<f64>,
}

/// One estimate and how well it explains a set of correspondences (Open3D's `RegistrationResult`).
#[derive(Debug, Clone, PartialEq)]
pub struct RegistrationResult {
    /// Source to target.
    pub transform: Rigid,
    /// Weighted fraction of the correspondences within the inlier distance.
    pub fitness: f64,
    /// RMS distance of those inliers (0 when there are none).
    pub inlier_rmse: f64,
    /// Indices of the inlier correspondences.
    pub correspondences: Vec<usize>,
}

impl RegistrationResult {
    /// Whether this estimate explains strictly more correspondence weight than `other` (both
    /// measured on the same correspondences): ties keep `other`.
    pub fn is_better_than(&self, other: &RegistrationResult) -> bool {
        self.fitness > other.fitness
    }
}

impl Correspondences {
    /// `src`, `dst` and `weight` must have one entry per correspondence.
    pub fn new(src: Vec<[f64; 3]>, dst: Vec<[f64; 3]>, weight: Vec<f64>) -> Correspondences {
        debug_assert!(src.len() == dst.len() && src.len() == weight.len());
        Correspondences { src, dst, weight }
    }

    /// Hard matches `(source point, target point)`, each of weight 1.
    pub fn from_pairs(pairs: &[([f64; 3], [f64; 3])]) -> Correspondences {
        let (src, dst): (Vec<[f64; 3]>, Vec<[f64; 3]>) = pairs.iter().copied().unzip();
        let weight = vec![1.0; src.len()];
        Correspondences { src, dst, weight }
    }

    pub fn len(&self) -> usize {
        self.src.len()
    }

    /// These correspondences followed by `other`'s.
    pub fn joined(&self, other: &Correspondences) -> Correspondences {
        let cat = |a: &[[f64; 3]], b: &[[f64; 3]]| a.iter().chain(b).copied().collect::<Vec<_>>();
        Correspondences {
            src: cat(&self.src, &other.src),
            dst: cat(&self.dst, &other.dst),
            weight: self.weight.iter().chain(&other.weight).copied().collect(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.src.is_empty()
    }

    /// The correspondences at `idx`, in that order.
    pub fn select(&self, idx: &[usize]) -> Correspondences {
        Correspondences {
            src: idx.iter().map(|&i| self.src[i]).collect(),
            dst: idx.iter().map(|&i| self.dst[i]).collect(),
            weight: idx.iter().map(|&i| self.weight[i]).collect(),
        }
    }

    /// The same pairs with every source point moved by `t`.
    pub fn moved_src(&self, t: &Rigid) -> Correspondences {
        Correspondences { src: self.src.iter().map(|p| transform_point(t, p)).collect(), ..self.clone() }
    }

    /// |t·src_i − dst_i|².
    pub fn residual_sq(&self, t: &Rigid, i: usize) -> f64 {
        dist_sq64(&transform_point(t, &self.src[i]), &self.dst[i])
    }

    /// Σ w_i |t·src_i − dst_i| / Σ w_i (infinite when the weights sum to about 0): the soft
    /// registration's residual, which picks the direction.
    pub fn weighted_mean_residual(&self, t: &Rigid) -> f64 {
        let (mut res_sum, mut w_sum) = (0.0, 0.0);
        for (i, w) in self.weight.iter().enumerate() {
            res_sum += w * self.residual_sq(t, i).sqrt();
            w_sum += w;
        }
        if w_sum > 1e-12 {
            res_sum / w_sum
        } else {
            f64::INFINITY
        }
    }

    /// Weighted fraction of correspondences within `threshold` under `t` (0 without weight).
    pub fn inlier_fraction(&self, t: &Rigid, threshold: f64) -> f64 {
        let total: f64 = self.weight.iter().sum();
        if total <= 0.0 {
            return 0.0;
        }
        let th2 = threshold * threshold;
        let mut inl = 0.0;
        for (i, w) in self.weight.iter().enumerate() {
            if self.residual_sq(t, i) < th2 {
                inl += w;
            }
        }
        inl / total
    }

    /// `t` measured on these correspondences with inlier distance `threshold`.
    pub fn evaluate(&self, t: Rigid, threshold: f64) -> RegistrationResult {
        let th2 = threshold * threshold;
        let mut inliers = Vec::new();
        let mut sq = 0.0;
        for i in 0..self.len() {
            let r2 = self.residual_sq(&t, i);
            if r2 < th2 {
                inliers.push(i);
                sq += r2;
            }
        }
        let inlier_rmse = if inliers.is_empty() { 0.0 } else { (sq / inliers.len() as f64).sqrt() };
        RegistrationResult { transform: t, fitness: self.inlier_fraction(&t, threshold), inlier_rmse, correspondences: inliers }
    }

    /// The weighted Kabsch estimate: R, t minimising Σ w_i |R src_i + t − dst_i|².
    pub fn estimate(&self) -> Result<Rigid, KabschError> {
        weighted_kabsch(&self.src, &self.dst, &self.weight)
    }

    /// [`Self::estimate`] with other weights (the robust kernel's).
    pub fn estimate_with(&self, weight: &[f64]) -> Result<Rigid, KabschError> {
        weighted_kabsch(&self.src, &self.dst, weight)
    }
}

/// [`Correspondences::inlier_fraction`] for many transforms of the same correspondences, as
/// RANSAC scores its hypotheses: the points are copied once into f32 coordinate arrays and each
/// score is taken in lanes of [`SCORE_LANES`] correspondences, which vectorises. f32 is ample
/// for ranking hypotheses (a residual near the inlier distance is off by about 1e-7 m); the kept
/// hypothesis is measured again in f64 by [`Correspondences::evaluate`].
pub struct InlierScorer {
    src: [Vec<f32>; 3],
    dst: [Vec<f32>; 3],
    weight: Vec<f32>,
    total: f64,
}

/// Correspondences per lane group of [`InlierScorer::fraction`].
const SCORE_LANES: usize = 16;

fn lanes(v: &[f32]) -> std::slice::ChunksExact<'_, f32> {
    v.chunks_exact(SCORE_LANES)
}

impl InlierScorer {
    pub fn new(c: &Correspondences) -> InlierScorer {
        // Padded to whole lane groups with weight-0 correspondences.
        let n = c.len().div_ceil(SCORE_LANES) * SCORE_LANES;
        let axis = |pts: &[[f64; 3]], k: usize| {
            let mut v: Vec<f32> = pts.iter().map(|p| p[k] as f32).collect();
            v.resize(n, 0.0);
            v
        };
        let mut weight: Vec<f32> = c.weight.iter().map(|&w| w as f32).collect();
        weight.resize(n, 0.0);
        InlierScorer {
            src: [axis(&c.src, 0), axis(&c.src, 1), axis(&c.src, 2)],
            dst: [axis(&c.dst, 0), axis(&c.dst, 1), axis(&c.dst, 2)],
            weight,
            total: c.weight.iter().sum(),
        }
    }

    /// The weighted fraction of correspondences with |t·src − dst| < `threshold`.
    pub fn fraction(&self, t: &Rigid, threshold: f64) -> f64 {
        if self.total <= 0.0 {
            return 0.0;
        }
        let m = t.rotation.to_rotation_matrix();
        let r = m.matrix();
        // R row-major, then t.
        let rt = std::array::from_fn(|k| if k < 9 { r[(k / 3, k % 3)] as f32 } else { t.translation.vector[k - 9] as f32 });
        let acc = inlier_weights(&self.src, &self.dst, &self.weight, rt, (threshold * threshold) as f32);
        acc.iter().map(|&a| a as f64).sum::<f64>() / self.total
    }
}

avx2_where_present! {
    /// Per lane, the weight of the correspondences that `[r | t]` (row-major, then t) brings within
    /// √`th2` (f32; wide where the CPU allows, the same bits).
    fn inlier_weights(src: &[Vec<f32>; 3], dst: &[Vec<f32>; 3], weight: &[f32], rt: [f32; 12], th2: f32) -> [f32; SCORE_LANES] {
        let [r00, r01, r02, r10, r11, r12, r20, r21, r22, t0, t1, t2] = rt;
        let mut acc = [0f32; SCORE_LANES];
        let [sx, sy, sz] = src;
        let [dx, dy, dz] = dst;
        let groups = lanes(sx).zip(lanes(sy)).zip(lanes(sz)).zip(lanes(dx)).zip(lanes(dy)).zip(lanes(dz)).zip(lanes(weight));
        for ((((((sx, sy), sz), dx), dy), dz), w) in groups {
            for l in 0..SCORE_LANES {
                let ex = r00 * sx[l] + r01 * sy[l] + r02 * sz[l] + t0 - dx[l];
                let ey = r10 * sx[l] + r11 * sy[l] + r12 * sz[l] + t1 - dy[l];
                let ez = r20 * sx[l] + r21 * sy[l] + r22 * sz[l] + t2 - dz[l];
                // Branch-free, so that the lanes vectorise.
                acc[l] += f32::from(u8::from(ex * ex + ey * ey + ez * ez < th2)) * w[l];
            }
        }
        acc
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::se3::{axis_angle, rigid};
    use nalgebra::Vector3;

    #[test]
    fn the_scorer_agrees_with_the_f64_inlier_fraction() {
        // 203 soft-weighted correspondences (not a whole number of lanes), half of them moved
        // by t plus noise around the inlier distance: the f32 lanes give the f64 fraction.
        let mut rng = crate::rng::Rng::new(3);
        let t = rigid(axis_angle([0.3, 1.0, -0.2], 0.6), Vector3::new(0.4, -0.1, 0.2));
        let (mut src, mut dst, mut weight) = (Vec::new(), Vec::new(), Vec::new());
        for i in 0..203 {
            let s = [rng.range(-2.0, 2.0), rng.range(-1.0, 1.0), rng.range(0.5, 4.0)];
            let m = crate::geometry::se3::transform_point(&t, &s);
            let d = if i % 2 == 0 { m.map(|c| c + rng.range(-0.09, 0.09)) } else { [rng.range(-3.0, 3.0), 0.0, rng.range(0.0, 5.0)] };
            src.push(s);
            dst.push(d);
            weight.push(rng.range(0.0, 1.0));
        }
        let c = Correspondences::new(src, dst, weight);
        let scorer = InlierScorer::new(&c);
        for (tt, th) in [(t, 0.1), (t, 0.05), (Rigid::identity(), 0.5), (t.inverse(), 0.1)] {
            let (a, b) = (scorer.fraction(&tt, th), c.inlier_fraction(&tt, th));
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
        assert!(scorer.fraction(&t, 0.1) > 0.2, "about half the weight is within 0.1 m under t");
    }

    #[test]
    fn fitness_rmse_and_residual_under_a_known_motion() {
        let t = rigid(axis_angle([0.0, 0.0, 1.0], 0.3), Vector3::new(0.2, 0.0, 0.0));
        let src = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 1.0]];
        let mut dst: Vec<[f64; 3]> = src.iter().map(|p| transform_point(&t, p)).collect();
        dst[1][0] += 0.05; // an inlier 5 cm off
        dst[3][2] += 1.0; // an outlier 1 m off
        let c = Correspondences::new(src, dst, vec![1.0, 1.0, 1.0, 2.0]);
        let r = c.evaluate(t, 0.1);
        assert_eq!(r.correspondences, vec![0, 1, 2]);
        assert!((r.fitness - 3.0 / 5.0).abs() < 1e-12, "{}", r.fitness);
        assert!((r.inlier_rmse - (0.05f64 * 0.05 / 3.0).sqrt()).abs() < 1e-9);
        assert!((c.weighted_mean_residual(&t) - (0.05 + 2.0) / 5.0).abs() < 1e-9);
        assert_eq!(Correspondences::default().inlier_fraction(&t, 0.1), 0.0);
        assert_eq!(Correspondences::default().weighted_mean_residual(&t), f64::INFINITY);
    }
}
