//! Registration errors of one pair and their summary over many (OMNet's metrics):
//! RMSE and MAE of the Euler-angle (extrinsic xyz, degrees) and translation component errors,
//! the mean isotropic errors (MIE) of R (angle of inv(R_gt)·R) and t (|t − t_gt|),
//! registration recall (RRE and RTE under thresholds), medians.

use serde::{Deserialize, Serialize};

use crate::geometry::se3::{euler_xyz_deg, isotropic_errors};
use crate::geometry::Rigid;

/// Errors of one estimate against its ground truth.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PairErrors {
    /// Euler xyz of the estimate minus that of the ground truth, wrapped to [-180, 180).
    pub euler_deg: [f64; 3],
    /// t − t_gt.
    pub translation: [f64; 3],
    /// Isotropic rotation error (degrees) and translation error (metres).
    pub rre_deg: f64,
    pub rte_m: f64,
}

fn wrap_deg(d: f64) -> f64 {
    (d + 180.0).rem_euclid(360.0) - 180.0
}

pub fn pair_errors(est: &Rigid, gt: &Rigid) -> PairErrors {
    let e = euler_xyz_deg(&est.rotation.to_rotation_matrix());
    let g = euler_xyz_deg(&gt.rotation.to_rotation_matrix());
    let (rre, rte) = isotropic_errors(est, gt);
    let dt = est.translation.vector - gt.translation.vector;
    PairErrors { euler_deg: [0, 1, 2].map(|k| wrap_deg(e[k] - g[k])), translation: [dt.x, dt.y, dt.z], rre_deg: rre, rte_m: rte }
}

/// Thresholds of registration recall.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct Recall {
    pub rre_deg: f64,
    pub rte_m: f64,
}

impl Default for Recall {
    fn default() -> Self {
        Recall { rre_deg: 15.0, rte_m: 0.3 }
    }
}

impl Recall {
    pub fn success(&self, e: &PairErrors) -> bool {
        e.rre_deg < self.rre_deg && e.rte_m < self.rte_m
    }
}

/// Counts of a predicted per-point mask against labels: true positives, predicted, labelled,
/// all points. Summed over pairs they give micro-averaged precision and recall.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct MaskCounts {
    pub true_positive: u64,
    pub predicted: u64,
    pub labelled: u64,
    pub points: u64,
}

impl MaskCounts {
    /// Counts of `prob > threshold` against `labels` (1 = positive).
    pub fn of(prob: &[f64], threshold: f64, labels: &[u8]) -> MaskCounts {
        assert_eq!(prob.len(), labels.len(), "one label per point");
        let mut c = MaskCounts { points: prob.len() as u64, ..MaskCounts::default() };
        for (&p, &l) in prob.iter().zip(labels) {
            let (pred, lab) = (p > threshold, l > 0);
            c.predicted += pred as u64;
            c.labelled += lab as u64;
            c.true_positive += (pred && lab) as u64;
        }
        c
    }

    pub fn add(&mut self, o: &MaskCounts) {
        self.true_positive += o.true_positive;
        self.predicted += o.predicted;
        self.labelled += o.labelled;
        self.points += o.points;
    }

    /// Precision (0 when nothing is predicted), recall, and the label rate (the precision of
    /// predicting every point).
    pub fn rates(&self) -> (f64, f64, f64) {
        let div = |a: u64, b: u64| if b == 0 { 0.0 } else { a as f64 / b as f64 };
        (div(self.true_positive, self.predicted), div(self.true_positive, self.labelled), div(self.labelled, self.points))
    }
}

/// The metrics over a set of pairs. `failures` are pairs without an estimate (errors); they count
/// as unregistered in the recall and are left out of the error statistics.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Summary {
    pub pairs: usize,
    pub failures: usize,
    pub rmse_rot_deg: f64,
    pub mae_rot_deg: f64,
    pub rmse_trans_m: f64,
    pub mae_trans_m: f64,
    pub mie_rot_deg: f64,
    pub mie_trans_m: f64,
    pub median_rre_deg: f64,
    pub median_rte_m: f64,
    pub registration_recall: f64,
    pub seconds_per_pair: f64,
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// RMSE = sqrt(mean over pairs of the mean squared component error); MAE likewise with |·|.
pub fn summarise(errors: &[PairErrors], failures: usize, seconds: &[f64], recall: &Recall) -> Summary {
    let n = errors.len() as f64;
    let comp = |f: &dyn Fn(&PairErrors) -> [f64; 3], sq: bool| -> f64 {
        let s: f64 = errors.iter().map(|e| f(e).iter().map(|x| if sq { x * x } else { x.abs() }).sum::<f64>() / 3.0).sum();
        if sq {
            (s / n).sqrt()
        } else {
            s / n
        }
    };
    let rot = |e: &PairErrors| e.euler_deg;
    let tr = |e: &PairErrors| e.translation;
    let ok = errors.iter().filter(|e| recall.success(e)).count();
    Summary {
        pairs: errors.len() + failures,
        failures,
        rmse_rot_deg: comp(&rot, true),
        mae_rot_deg: comp(&rot, false),
        rmse_trans_m: comp(&tr, true),
        mae_trans_m: comp(&tr, false),
        mie_rot_deg: errors.iter().map(|e| e.rre_deg).sum::<f64>() / n,
        mie_trans_m: errors.iter().map(|e| e.rte_m).sum::<f64>() / n,
        median_rre_deg: median(errors.iter().map(|e| e.rre_deg).collect()),
        median_rte_m: median(errors.iter().map(|e| e.rte_m).collect()),
        registration_recall: ok as f64 / (errors.len() + failures).max(1) as f64,
        seconds_per_pair: if seconds.is_empty() { f64::NAN } else { seconds.iter().sum::<f64>() / seconds.len() as f64 },
    }
}

/// The area under the ROC curve of a score that should be higher for `positives` than for
/// `negatives`: the chance that a random positive scores above a random negative (ties count
/// half); `None` without both.
pub fn auroc(positives: &[f64], negatives: &[f64]) -> Option<f64> {
    if positives.is_empty() || negatives.is_empty() {
        return None;
    }
    let mut wins = 0.0;
    for p in positives {
        for n in negatives {
            wins += if p > n {
                1.0
            } else if p == n {
                0.5
            } else {
                0.0
            };
        }
    }
    Some(wins / (positives.len() * negatives.len()) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mask_counts_by_hand() {
        let mut c = MaskCounts::of(&[0.9, 0.6, 0.2, 0.7, 0.5], 0.5, &[1, 0, 1, 1, 0]);
        assert_eq!(c, MaskCounts { true_positive: 2, predicted: 3, labelled: 3, points: 5 });
        let (p, r, rate) = c.rates();
        assert!((p - 2.0 / 3.0).abs() < 1e-12 && (r - 2.0 / 3.0).abs() < 1e-12 && (rate - 0.6).abs() < 1e-12);
        // Nothing predicted: precision 0, not NaN; counts add up over pairs.
        c.add(&MaskCounts::of(&[0.1, 0.2], 0.5, &[1, 1]));
        assert_eq!(c, MaskCounts { true_positive: 2, predicted: 3, labelled: 5, points: 7 });
        assert_eq!(MaskCounts::of(&[0.1], 0.5, &[1]).rates().0, 0.0);
    }
    use crate::geometry::se3::{axis_angle, rigid};
    use nalgebra::Vector3;

    #[test]
    fn euler_errors_follow_scipy_xyz() {
        // scipy: Rotation.from_rotvec(v).as_euler('xyz', degrees=True), computed once by hand.
        let cases = [
            ([0.3, -0.2, 0.5], [13.95927759771787, -15.083514975195893, 27.101157674418545]),
            ([2.5, 0.1, -0.4], [144.55123829932333, 17.82839622903433, -1.1585277166177537]),
            ([0.0, 3.0, 0.2], [172.3369681861572, 7.713885543073271, 179.48260409046028]),
        ];
        for (rv, want) in cases {
            let v = Vector3::new(rv[0], rv[1], rv[2]);
            let r = axis_angle(rv, v.norm());
            let e = pair_errors(&rigid(r, Vector3::zeros()), &Rigid::identity());
            for k in 0..3 {
                assert!((e.euler_deg[k] - want[k]).abs() < 1e-9, "{rv:?}: {:?} vs {want:?}", e.euler_deg);
            }
        }
    }

    #[test]
    fn summary_against_hand_computed_values() {
        // Pair 1: 10 degrees about z, 0.1 m along x. Pair 2: exact. Pair 3: 20 degrees about z, 0.5 m along y.
        let gt = Rigid::identity();
        let e1 = pair_errors(&rigid(axis_angle([0.0, 0.0, 1.0], 10f64.to_radians()), Vector3::new(0.1, 0.0, 0.0)), &gt);
        let e2 = pair_errors(&gt, &gt);
        let e3 = pair_errors(&rigid(axis_angle([0.0, 0.0, 1.0], 20f64.to_radians()), Vector3::new(0.0, 0.5, 0.0)), &gt);
        let s = summarise(&[e1, e2, e3], 1, &[1.0, 2.0, 3.0], &Recall::default());
        // Euler errors (0,0,10), (0,0,0), (0,0,20): RMSE = sqrt(mean(100/3, 0, 400/3)) = sqrt(500/9).
        assert!((s.rmse_rot_deg - (500.0f64 / 9.0).sqrt()).abs() < 1e-9);
        assert!((s.mae_rot_deg - 10.0 / 3.0).abs() < 1e-9); // mean(10/3, 0, 20/3)
        assert!((s.rmse_trans_m - ((0.01 / 3.0 + 0.25 / 3.0) / 3.0f64).sqrt()).abs() < 1e-12);
        assert!((s.mie_rot_deg - 10.0).abs() < 1e-9 && (s.mie_trans_m - 0.2).abs() < 1e-12);
        assert!((s.median_rre_deg - 10.0).abs() < 1e-9 && (s.median_rte_m - 0.1).abs() < 1e-12);
        // Pairs 1 and 2 pass (RRE < 15, RTE < 0.3); pair 3 and the failure do not: 2 of 4.
        assert_eq!(s.pairs, 4);
        assert!((s.registration_recall - 0.5).abs() < 1e-12);
        assert!((s.seconds_per_pair - 2.0).abs() < 1e-12);
    }

    #[test]
    fn auroc_counts_the_ordered_pairs() {
        // Positives 0.9, 0.8, 0.4 against negatives 0.5, 0.1: 5 of the 6 pairs are ordered.
        assert_eq!(auroc(&[0.9, 0.8, 0.4], &[0.5, 0.1]), Some(5.0 / 6.0));
        assert_eq!(auroc(&[0.5], &[0.5]), Some(0.5));
        assert_eq!(auroc(&[0.5], &[]), None);
    }
}
