//! Correspondence checkers (Open3D's `CorrespondenceChecker`): cheap tests that reject a RANSAC
//! sample or hypothesis before it is scored.

use crate::geometry::sampling::dist_sq64;
use crate::geometry::se3::{rotation_angle_deg, view_axis_angle_deg};
use crate::geometry::Rigid;
use crate::registration::correspondences::Correspondences;

/// Edge length: a rigid motion keeps lengths, so correspondences `i` and `j` may be sampled
/// together when their source points are more than `tolerance` apart and that length differs
/// from their target points' by less than `tolerance`.
#[derive(Debug, Clone, Copy)]
pub struct EdgeLength {
    /// Metres.
    pub tolerance: f64,
}

impl EdgeLength {
    pub fn compatible(&self, c: &Correspondences, i: usize, j: usize) -> bool {
        let ls = dist_sq64(&c.src[i], &c.src[j]).sqrt();
        let ld = dist_sq64(&c.dst[i], &c.dst[j]).sqrt();
        ls > self.tolerance && (ls - ld).abs() < self.tolerance
    }

    /// [`Self::compatible`] for every pair, row-major `n x n` (false on the diagonal).
    pub fn graph(&self, c: &Correspondences) -> Vec<bool> {
        let n = c.len();
        let mut g = vec![false; n * n];
        for i in 0..n {
            for j in i + 1..n {
                let ok = self.compatible(c, i, j);
                g[i * n + j] = ok;
                g[j * n + i] = ok;
            }
        }
        g
    }
}

/// Open3D's edge-length checker (`CorrespondenceCheckerBasedOnEdgeLength`): three
/// correspondences may be fitted together when, for each pair of them, the source edge and the
/// target edge each exceed `ratio` times the other.
#[derive(Debug, Clone, Copy)]
pub struct EdgeLengthRatio {
    /// In (0, 1]; Open3D's pipeline uses 0.9.
    pub ratio: f64,
}

impl EdgeLengthRatio {
    /// Whether the triangles of `idx` in the source and in the target agree.
    pub fn agrees(&self, c: &Correspondences, idx: [usize; 3]) -> bool {
        [(0, 1), (0, 2), (1, 2)].iter().all(|&(a, b)| {
            let (i, j) = (idx[a], idx[b]);
            let ls = dist_sq64(&c.src[i], &c.src[j]).sqrt();
            let lt = dist_sq64(&c.dst[i], &c.dst[j]).sqrt();
            ls >= lt * self.ratio && lt >= ls * self.ratio
        })
    }
}

/// Maximum rotation: hypotheses that turn by more than `degrees` are not considered (180 = any).
#[derive(Debug, Clone, Copy)]
pub struct MaxRotation {
    pub degrees: f64,
    /// How a turn is measured.
    pub measure: RotationMeasure,
}

/// How far a rotation turns, for [`MaxRotation`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RotationMeasure {
    /// Its angle.
    Angle,
    /// The angle it turns +z by (a sensor's view axis), any turn about the axis free: for clouds
    /// in sensor frames that were found, whose turns about the view axis are not known.
    ViewAxis,
}

impl MaxRotation {
    /// At most `degrees`, measured by the rotation's angle.
    pub fn angle(degrees: f64) -> MaxRotation {
        MaxRotation { degrees, measure: RotationMeasure::Angle }
    }

    /// Whether `t` turns by no more than the limit.
    pub fn allows(&self, t: &Rigid) -> bool {
        let turn = match self.measure {
            RotationMeasure::Angle => rotation_angle_deg(&t.rotation),
            RotationMeasure::ViewAxis => view_axis_angle_deg(&t.rotation),
        };
        turn <= self.degrees
    }
}

impl Default for MaxRotation {
    fn default() -> Self {
        MaxRotation::angle(180.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::se3::{axis_angle, rigid};
    use nalgebra::Vector3;

    #[test]
    fn edge_length_keeps_rigid_pairs_and_rotation_limit_is_inclusive() {
        // 0 and 1 keep their 1 m distance; 2 is 0.5 m further from 0 in the target.
        let c = Correspondences::new(
            vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.01, 0.0, 0.0]],
            vec![[5.0, 0.0, 0.0], [5.0, 1.0, 0.0], [5.0, 0.0, 1.5], [5.0, 0.0, 0.0]],
            vec![1.0; 4],
        );
        let e = EdgeLength { tolerance: 0.1 };
        assert!(e.compatible(&c, 0, 1));
        assert!(!e.compatible(&c, 0, 2), "length changed by 0.5 m");
        assert!(!e.compatible(&c, 0, 3), "source points closer than the tolerance");
        assert_eq!(e.graph(&c)[1], e.graph(&c)[4]);
        let t = rigid(axis_angle([0.0, 1.0, 0.0], 30f64.to_radians()), Vector3::zeros());
        assert!(MaxRotation::angle(30.0 + 1e-9).allows(&t));
        assert!(!MaxRotation::angle(29.0).allows(&t));
        // About the view axis (+z) any turn is free; turning +z by 30 degrees is not.
        let about_z = rigid(axis_angle([0.0, 0.0, 1.0], 170f64.to_radians()), Vector3::zeros());
        let axes = MaxRotation { degrees: 29.0, measure: RotationMeasure::ViewAxis };
        assert!(axes.allows(&about_z) && !MaxRotation::angle(29.0).allows(&about_z));
        assert!(!axes.allows(&t) && MaxRotation { degrees: 31.0, ..axes }.allows(&t));
    }

    #[test]
    fn edge_length_ratio_checks_every_edge_of_the_triangle() {
        let a = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let c = Correspondences::new(a.clone(), vec![[5.0, 0.0, 0.0], [5.0, 1.0, 0.0], [4.0, 0.0, 0.0]], vec![1.0; 3]);
        assert!(EdgeLengthRatio { ratio: 0.9 }.agrees(&c, [0, 1, 2]));
        let stretched = Correspondences::new(a, vec![[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 1.0, 0.0]], vec![1.0; 3]);
        assert!(!EdgeLengthRatio { ratio: 0.9 }.agrees(&stretched, [0, 1, 2]));
    }
}
