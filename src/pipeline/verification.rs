//! Verification: what a candidate transform makes of evidence other than the matches that
//! proposed it. Each match set is measured on its own (so that a large set of wrong matches cannot
//! outvote a small right one), and the clouds themselves are measured: how much of each lies
//! near the other under the candidate, at a loose and a tight distance.

use std::collections::HashMap;
use std::sync::Mutex;

use serde::{Deserialize, Serialize};

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

use crate::geometry::icp::{point_to_plane, IcpOptions};
use crate::geometry::normals::NormalsOnDemand;
use crate::geometry::radius_grid::NearestWithin;
use crate::geometry::sampling::{voxel_downsample_shifted, GridShift};
use crate::geometry::se3::{rotation_angle_deg, RigidExt};
use crate::geometry::{PointCloud, Rigid};
use crate::registration::correspondences::Correspondences;

/// Voxel size (metres) of the clouds the overlap is measured on.
const CHECK_VOXEL: f32 = 0.05;
/// A point is in the overlap when the other cloud has a point this near (metres), loosely...
const LOOSE: f32 = 0.075;
/// ...and tightly.
const TIGHT: f32 = 0.025;

/// The evidence about one candidate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Evidence {
    /// Weighted fraction of the pooled matches (learned and FPFH) within the inlier distance.
    pub pooled: f64,
    /// Fraction of the learned matches within the inlier distance, and their number (`None`
    /// without learned matches).
    pub learned: Option<f64>,
    pub learned_inliers: Option<usize>,
    /// The same for the FPFH matches.
    pub fpfh: Option<f64>,
    pub fpfh_inliers: Option<usize>,
    /// The mean of P's and Q's fractions of 5 cm voxel points within 7.5 cm of the other cloud.
    pub overlap: f64,
    /// The same within 2.5 cm.
    pub tight_overlap: f64,
    /// Over the points within 2.5 cm of the other cloud: the mean |cos| of the angle between a
    /// point's normal and its nearest neighbour's (normals unoriented; 0 without such points).
    pub normal_agreement: f64,
    /// Over the same points: the mean absolute colour difference (0-1 per channel), when both
    /// clouds have colours.
    pub colour_difference: Option<f64>,
    /// The spread of the pooled inliers (their P points): the square roots of the largest and
    /// smallest eigenvalues of their covariance (metres); a wrong candidate's inliers often lie
    /// on one plane.
    pub inlier_spread: f64,
    pub inlier_thickness: f64,
    /// The candidate's rotation angle (degrees).
    pub rotation_deg: f64,
    /// With a photo-pose candidate: how far the photo supports this candidate
    /// ([`crate::photo::PhotoCandidate::support`]); `None` without one.
    #[serde(default)]
    pub photo_support: Option<usize>,
}

/// The clouds on 5 cm voxels (on a draw's grid), for measuring the overlap a candidate makes
/// (built while the network runs).
pub struct OverlapCheck {
    p: PointCloud,
    q: PointCloud,
}

/// [`OverlapCheck`]'s clouds with their neighbour indices and unoriented normals (estimated for
/// the points some candidate puts in the tight overlap: only those are read), built once for all
/// candidates, and what each transform measured (a pair's passes judge many of the same
/// candidates again).
pub struct IndexedOverlap<'a> {
    check: &'a OverlapCheck,
    p: NearestWithin<'a>,
    q: NearestWithin<'a>,
    normals_p: NormalsOnDemand<'a>,
    normals_q: NormalsOnDemand<'a>,
    measured: Mutex<HashMap<[u64; 7], Measured>>,
}

/// [`IndexedOverlap::measure`]'s result: the loose and tight overlaps, the normal agreement and
/// the colour difference.
type Measured = (f64, f64, f64, Option<f64>);

/// What one direction of the overlap measure counts.
#[derive(Default)]
struct OverlapCounts {
    points: usize,
    loose: usize,
    tight: usize,
    normal_cos: f64,
    colour: f64,
}

impl OverlapCounts {
    fn add(&mut self, o: &OverlapCounts) {
        self.points += o.points;
        self.loose += o.loose;
        self.tight += o.tight;
        self.normal_cos += o.normal_cos;
        self.colour += o.colour;
    }
}

/// The correspondence distances (metres, coarse to fine) of [`IndexedOverlap::polished`]: from 30
/// cm it slid right kitchen poses 0.6-0.8 m along their walls, from 20 cm right poses of very low
/// overlap 0.4 m (docs/results.md).
const POLISH_DISTANCES: [f32; 2] = [0.1, 0.05];
/// [`IndexedOverlap::polished`] leaves a candidate that makes less overlap than this as it is:
/// where the clouds hardly overlap, ICP slid right photo poses onto larger wrong overlaps nearby
/// (chosen on the validation splits' records, docs/results.md).
const POLISH_MIN_OVERLAP: f64 = 0.08;

/// The neighbours a voxel point's normal is estimated over.
const NORMAL_NEIGHBOURS: usize = 10;

impl OverlapCheck {
    pub fn new(p: &PointCloud, q: &PointCloud, grid: GridShift) -> OverlapCheck {
        let (p, q) = rayon::join(|| voxel_downsample_shifted(p, CHECK_VOXEL, grid), || voxel_downsample_shifted(q, CHECK_VOXEL, grid));
        OverlapCheck { p, q }
    }

    pub fn indexed(&self) -> IndexedOverlap<'_> {
        let (p, q) = (NearestWithin::new(&self.p.points, LOOSE), NearestWithin::new(&self.q.points, LOOSE));
        let (normals_p, normals_q) =
            (NormalsOnDemand::new(&self.p.points, NORMAL_NEIGHBOURS), NormalsOnDemand::new(&self.q.points, NORMAL_NEIGHBOURS));
        IndexedOverlap { check: self, p, q, normals_p, normals_q, measured: Mutex::default() }
    }
}

impl IndexedOverlap<'_> {
    /// `t` (P to Q) polished by point-to-plane ICP on these clouds, its correspondences within
    /// [`POLISH_DISTANCES`], where `t` already makes an [`overlap`](Self::overlap) of at least
    /// [`POLISH_MIN_OVERLAP`]; `None` where it makes less or did not move.
    pub fn polished(&self, t: &Rigid) -> Option<Rigid> {
        if self.overlap(t) < POLISH_MIN_OVERLAP {
            return None;
        }
        let opts = IcpOptions { distances: POLISH_DISTANCES.to_vec(), ..IcpOptions::default() };
        let r = point_to_plane(&self.check.p.points, &self.check.q.points, t, &opts);
        (r.transform != *t).then_some(r.transform)
    }

    /// The mean of P's fraction of points within `LOOSE` of Q under `t` and Q's of P.
    pub fn overlap(&self, t: &Rigid) -> f64 {
        self.measure(t).0
    }

    /// Under `t`: the loose and tight overlaps, the normal agreement and the colour difference
    /// ([`Evidence`]'s fields); measured once per transform.
    fn measure(&self, t: &Rigid) -> Measured {
        let (r, v) = (t.rotation.coords, t.translation.vector);
        let key = [r[0], r[1], r[2], r[3], v[0], v[1], v[2]].map(f64::to_bits);
        if let Some(m) = self.measured.lock().expect("no measure panics").get(&key) {
            return *m;
        }
        let m = self.measure_anew(t);
        self.measured.lock().expect("no measure panics").insert(key, m);
        m
    }

    fn measure_anew(&self, t: &Rigid) -> Measured {
        let (p, q) = (&self.check.p, &self.check.q);
        let (np, nq) = (&self.normals_p, &self.normals_q);
        let mut c = self.counts(p, np, q, &self.q, nq, t);
        let (lp, tp) = (c.loose as f64 / c.points.max(1) as f64, c.tight as f64 / c.points.max(1) as f64);
        let back = self.counts(q, nq, p, &self.p, np, &t.inverse());
        let (lq, tq) = (back.loose as f64 / back.points.max(1) as f64, back.tight as f64 / back.points.max(1) as f64);
        c.add(&back);
        let tight = c.tight.max(1) as f64;
        let colour = (p.colors.is_some() && q.colors.is_some()).then(|| c.colour / tight);
        ((lp + lq) / 2.0, (tp + tq) / 2.0, c.normal_cos / tight, colour)
    }

    /// `src` moved by `t` against `dst`.
    fn counts(
        &self,
        src: &PointCloud,
        src_normals: &NormalsOnDemand,
        dst: &PointCloud,
        dst_index: &NearestWithin,
        dst_normals: &NormalsOnDemand,
        t: &Rigid,
    ) -> OverlapCounts {
        let mut c = OverlapCounts { points: src.points.len(), ..OverlapCounts::default() };
        for (i, x) in t.apply_all(&src.points).iter().enumerate() {
            // Nothing within LOOSE: neither loosely nor tightly in the overlap.
            let Some((j, d2)) = dst_index.nearest(x) else { continue };
            c.loose += 1;
            if d2 > TIGHT * TIGHT {
                continue;
            }
            c.tight += 1;
            c.normal_cos += (t.rotation * src_normals.get(i)).dot(&dst_normals.get(j)).abs();
            if let (Some(a), Some(b)) = (&src.colors, &dst.colors) {
                c.colour += (0..3).map(|k| (a[i][k] as f64 - b[j][k] as f64).abs()).sum::<f64>() / (3.0 * 255.0);
            }
        }
        c
    }
}

/// The match sets a candidate is measured on.
pub struct MatchSets<'a> {
    pub pooled: &'a Correspondences,
    pub learned: Option<&'a Correspondences>,
    pub fpfh: Option<&'a Correspondences>,
    pub inlier_distance: f64,
}

impl MatchSets<'_> {
    /// The evidence about `t`.
    pub fn evidence(&self, t: &Rigid, clouds: &IndexedOverlap) -> Evidence {
        let d = self.inlier_distance;
        // One pass a set: its inlier fraction (the result's fitness) and its inliers.
        let of = |m: Option<&Correspondences>| m.map(|m| m.evaluate(*t, d)).map(|r| (r.fitness, r.correspondences.len()));
        let (learned, fpfh) = (of(self.learned), of(self.fpfh));
        let (overlap, tight_overlap, normal_agreement, colour_difference) = clouds.measure(t);
        let pooled = self.pooled.evaluate(*t, d);
        let (inlier_spread, inlier_thickness) = spread(pooled.correspondences.iter().map(|&i| self.pooled.src[i]));
        Evidence {
            pooled: pooled.fitness,
            learned: learned.map(|x| x.0),
            learned_inliers: learned.map(|x| x.1),
            fpfh: fpfh.map(|x| x.0),
            fpfh_inliers: fpfh.map(|x| x.1),
            overlap,
            tight_overlap,
            normal_agreement,
            colour_difference,
            inlier_spread,
            inlier_thickness,
            rotation_deg: rotation_angle_deg(&t.rotation),
            photo_support: None,
        }
    }
}

/// The square roots of the largest and smallest eigenvalues of the points' covariance (0 for
/// fewer than 3 points).
fn spread(points: impl Iterator<Item = [f64; 3]>) -> (f64, f64) {
    let pts: Vec<Vector3<f64>> = points.map(Vector3::from).collect();
    if pts.len() < 3 {
        return (0.0, 0.0);
    }
    let mean = pts.iter().sum::<Vector3<f64>>() / pts.len() as f64;
    let cov = pts.iter().fold(Matrix3::zeros(), |acc, x| acc + (x - mean) * (x - mean).transpose()) / pts.len() as f64;
    let eig = SymmetricEigen::new(cov).eigenvalues;
    (eig.max().max(0.0).sqrt(), eig.min().max(0.0).sqrt())
}

/// Two candidates agree when they differ by less than this rotation (degrees)...
const AGREE_DEG: f64 = 10.0;
/// ...and this translation (metres).
const AGREE_M: f64 = 0.2;

/// The verifier's features: a logistic regression's inputs, in the order of its weights
/// (`python -m imlove.verifier` computes the same ones from `eval`'s records and fits them).
pub const FEATURES: usize = 15;

/// The features of each of a pair's candidates (`NaN` for a missing colour difference).
pub fn features(candidates: &[(Rigid, Evidence)]) -> Vec<[f64; FEATURES]> {
    let best_pooled = candidates.iter().map(|c| c.1.pooled).fold(f64::NEG_INFINITY, f64::max);
    candidates
        .iter()
        .enumerate()
        .map(|(i, (t, e))| {
            let agreeing = candidates.iter().enumerate().filter(|&(j, (o, _))| j != i && agree(t, o)).count();
            let count = |n: Option<usize>| (n.unwrap_or(0) as f64).ln_1p();
            [
                e.learned.unwrap_or(0.0),
                e.fpfh.unwrap_or(0.0),
                count(e.learned_inliers),
                count(e.fpfh_inliers),
                e.overlap,
                e.tight_overlap,
                if e.overlap > 0.0 { e.tight_overlap / e.overlap } else { 0.0 },
                e.normal_agreement,
                e.colour_difference.unwrap_or(f64::NAN),
                e.inlier_spread,
                e.inlier_thickness,
                agreeing as f64,
                e.pooled,
                if e.pooled >= best_pooled { 1.0 } else { 0.0 },
                e.photo_support.map_or(f64::NAN, |n| (n as f64).ln_1p()),
            ]
        })
        .collect()
}

/// Whether two candidates agree: within [`AGREE_DEG`] and [`AGREE_M`] of each other.
pub fn agree(a: &Rigid, b: &Rigid) -> bool {
    (a.rotation.inverse() * b.rotation).angle().to_degrees() < AGREE_DEG && (a.translation.vector - b.translation.vector).norm() < AGREE_M
}

/// A logistic regression on standardised features: P(right | x); a missing (NaN) feature takes
/// its mean, so that it weighs nothing.
pub struct Logistic<const N: usize> {
    pub mean: [f64; N],
    pub scale: [f64; N],
    pub weights: [f64; N],
    pub bias: f64,
}

impl<const N: usize> Logistic<N> {
    /// The probability that what has these features is right.
    pub fn probability(&self, x: &[f64; N]) -> f64 {
        let z: f64 = (0..N)
            .map(|k| {
                let v = if x[k].is_nan() { self.mean[k] } else { x[k] };
                (v - self.mean[k]) / self.scale[k] * self.weights[k]
            })
            .sum::<f64>()
            + self.bias;
        1.0 / (1.0 + (-z).exp())
    }
}

/// The confidence's features: the chosen candidate's [`FEATURES`] and the verifier's logit.
pub const CONFIDENCE_FEATURES: usize = FEATURES + 1;

/// The verifier's probability is clipped to [LOGIT_CLIP, 1 − LOGIT_CLIP] before its logit.
const LOGIT_CLIP: f64 = 1e-9;

/// The confidence in a pair's chosen candidate, with features `x` and the verifier's probability
/// `p`: [`CONFIDENCE`], which says how sure the choice is across pairs (the verifier only ranks
/// one pair's candidates).
pub fn confidence(x: &[f64; FEATURES], p: f64) -> f64 {
    let p = p.clamp(LOGIT_CLIP, 1.0 - LOGIT_CLIP);
    let mut row = [0.0; CONFIDENCE_FEATURES];
    row[..FEATURES].copy_from_slice(x);
    row[FEATURES] = (p / (1.0 - p)).ln();
    CONFIDENCE.probability(&row)
}

// The shipped models. The verifier was fitted by `python -m imlove.verifier --ranking --rust` on
// the default model's candidates over every validation domain, unmoved and moved
// (`scripts/verifier.sh`; docs/results.md, "A ranking verifier"); the confidence then refitted on
// what the default keeps (`scripts/confidence.sh`; docs/results.md, "The confidence refitted").

/// The verifier: a ranking of a pair's candidates (a conditional logit over each pair's
/// candidates; its bias then set over every candidate, so that its probability is on the scale of
/// P(a candidate is right | its features)). The pair's highest is chosen.
pub const VERIFIER: Logistic<FEATURES> = Logistic {
    mean: [
        0.046487, 0.0653599, 1.55465, 1.7991, 0.241068, 0.0906354, 0.29581, 0.685929, 0.171932, 0.29265, 0.0460245, 0.312718, 0.0570337,
        0.185786, 0.576417,
    ],
    scale: [
        0.070365, 0.140784, 1.51472, 1.84258, 0.182798, 0.120757, 0.177141, 0.231728, 0.109401, 0.264099, 0.0539853, 0.792712, 0.104786,
        0.388934, 0.950847,
    ],
    weights: [
        -0.232098, -0.100657, 0.35489, 0.775219, 0.18599, -0.36477, 0.140279, 1.02639, -0.768152, -0.434341, 0.574799, 0.136711,
        -0.0202351, 0.214305, 0.38938,
    ],
    bias: -1.76531,
};
/// The confidence: P(the kept estimate is right | its candidate's features, the verifier's logit),
/// fitted by `python -m imlove.draws refit` on the estimates the default keeps (draws 0 and 1, with
/// its second draw where unsure) on every validation split, as they are and moved
/// (`scripts/confidence.sh`). The features its fit dropped (the learned inliers, the normals'
/// agreement, the colour difference, the inliers' thickness) weigh nothing: weight 0.
pub const CONFIDENCE: Logistic<CONFIDENCE_FEATURES> = Logistic {
    mean: [
        0.0549452, 0.121084, 0.0, 3.25016, 0.289236, 0.154058, 0.508491, 0.0, 0.0, 0.36711, 0.0, 0.413993, 0.0971436, 0.729501, 2.07009,
        1.13002,
    ],
    scale: [
        0.076297, 0.16043, 1.0, 1.45069, 0.181086, 0.12648, 0.176347, 1.0, 1.0, 0.196514, 1.0, 0.747664, 0.115198, 0.444218, 1.48233,
        1.35448,
    ],
    weights: [
        0.848563, 0.72083, 0.0, 0.366906, -0.750663, -0.198785, 0.327826, 0.0, 0.0, 0.423075, 0.0, 0.359901, 0.850087, -0.349921, 0.745179,
        1.26703,
    ],
    bias: 2.7014,
};

/// An estimate whose verified confidence is below this is likely wrong: `register` warns, and
/// `eval` reports how many registered pairs stay above it and how many failures fall below.
pub const LIKELY_WRONG_BELOW: f64 = 0.5;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::se3::{axis_angle, isotropic_errors, rigid};

    /// A corner of a room: floor and two walls, 2 cm apart.
    fn corner() -> PointCloud {
        crate::geometry::cloud::room_corner(60, 0.02)
    }

    #[test]
    fn the_right_transform_makes_more_overlap_than_a_wrong_one() {
        let p = corner();
        let truth = rigid(axis_angle([0.0, 0.0, 1.0], 0.4), Vector3::new(0.3, -0.2, 0.1));
        let q = PointCloud::new(truth.apply_all(&p.points));
        let check = OverlapCheck::new(&p, &q, GridShift::NONE);
        let clouds = check.indexed();
        let (ov, tight, normals, colour) = clouds.measure(&truth);
        assert!(ov > 0.99 && tight > 0.9 && normals > 0.95 && colour.is_none(), "{ov} {tight} {normals}");
        let wrong = truth * rigid(axis_angle([0.0, 0.0, 1.0], 0.5), Vector3::new(0.2, 0.0, 0.0));
        let (ov_w, tight_w, _, _) = clouds.measure(&wrong);
        assert!(ov_w < 0.6 && tight_w < ov_w && tight_w < 0.5 * tight, "{ov_w} {tight_w}");
    }

    #[test]
    fn a_candidate_a_few_centimetres_off_is_polished_onto_the_truth() {
        // The photo pose is often right to a few degrees but centimetres to decimetres off.
        let p = corner();
        let truth = rigid(axis_angle([0.0, 0.0, 1.0], 0.4), Vector3::new(0.3, -0.2, 0.1));
        let q = PointCloud::new(truth.apply_all(&p.points));
        let check = OverlapCheck::new(&p, &q, GridShift::NONE);
        let start = rigid(axis_angle([1.0, 2.0, 0.5], 3f64.to_radians()), Vector3::new(0.06, 0.04, -0.03)) * truth;
        let (rre, rte) = isotropic_errors(&start, &truth);
        assert!(rre > 2.0 && rte > 0.07, "{rre} {rte}");
        let clouds = check.indexed();
        let polished = clouds.polished(&start).expect("it moves");
        let (rre, rte) = isotropic_errors(&polished, &truth);
        assert!(rre < 0.5 && rte < 0.01, "{rre} deg, {rte} m");
        // Already there: nothing to polish.
        assert!(clouds.polished(&polished).is_none_or(|t| isotropic_errors(&t, &truth).1 < 0.01));
        // Where the candidate makes hardly any overlap, it is left as it is.
        let apart = Rigid::translation(3.0, 0.0, 0.0) * truth;
        assert!(clouds.overlap(&apart) < POLISH_MIN_OVERLAP && clouds.polished(&apart).is_none());
    }

    #[test]
    fn features_count_agreeing_candidates() {
        let e = Evidence {
            pooled: 0.1,
            learned: Some(0.1),
            learned_inliers: Some(20),
            fpfh: None,
            fpfh_inliers: None,
            overlap: 0.2,
            tight_overlap: 0.1,
            normal_agreement: 0.9,
            colour_difference: None,
            inlier_spread: 0.5,
            inlier_thickness: 0.1,
            rotation_deg: 3.0,
            photo_support: None,
        };
        let at = |x: f64| Rigid::translation(x, 0.0, 0.0);
        let f = features(&[(at(0.0), e), (at(0.1), e), (at(1.0), e)]);
        assert_eq!([f[0][11], f[1][11], f[2][11]], [1.0, 1.0, 0.0]);
        assert_eq!((f[0][12], f[0][13]), (0.1, 1.0));
        assert!((f[0][2] - 21f64.ln()).abs() < 1e-12 && f[0][3] == 0.0 && (f[0][6] - 0.5).abs() < 1e-12);
        assert!(f[0][8].is_nan());
        // A missing feature weighs nothing: the probability is that of its mean.
        let v = Logistic { mean: [0.5; FEATURES], scale: [2.0; FEATURES], weights: [1.0; FEATURES], bias: 0.0 };
        let mut at_mean = f[0];
        at_mean[8] = 0.5;
        assert_eq!(v.probability(&f[0]), v.probability(&at_mean));
        let zero = Logistic { weights: [0.0; FEATURES], ..v };
        assert_eq!(zero.probability(&f[0]), 0.5);
    }

    #[test]
    fn the_confidence_rises_with_the_verifiers_probability() {
        // At the confidence's mean features, only the verifier's logit (the last slot) moves it.
        let mut x = [0.0; FEATURES];
        x.copy_from_slice(&CONFIDENCE.mean[..FEATURES]);
        let c: Vec<f64> = [0.0, 0.1, 0.5, 0.9, 1.0].iter().map(|&p| confidence(&x, p)).collect();
        assert!(c.windows(2).all(|w| w[0] < w[1]) && c[0] > 0.0 && c[4] < 1.0, "{c:?}");
        // A missing feature takes its mean.
        let mut missing = x;
        missing[8] = f64::NAN;
        assert_eq!(confidence(&missing, 0.7), confidence(&x, 0.7));
    }
}
