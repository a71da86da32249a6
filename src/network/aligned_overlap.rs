//! Stage 2 again after registration: each network point's distance to the other cloud under the
//! final estimate, and the after-registration overlap head's per-point probabilities (the
//! manifest's `inference.aligned_overlap`; Python twin `imlove.infer.aligned_overlap`).

use crate::geometry::neighbours::NeighbourIndex;
use crate::geometry::sampling::dist_sq64;
use crate::geometry::se3::transform_point;
use crate::geometry::Rigid;
use crate::model::{Graphs, ModelError};
use crate::network::register::Registration;
use crate::network::selection::probability;

/// Under `t` (t·src ≈ tgt): for each source point, the distance from t·src_i to its nearest
/// target point; for each target point, the distance to its nearest moved source point (metres;
/// nearest found in f32, distance evaluated in f64).
pub fn nearest_distances(src: &[[f32; 3]], tgt: &[[f32; 3]], t: &Rigid) -> (Vec<f32>, Vec<f32>) {
    let moved64: Vec<[f64; 3]> = src.iter().map(|p| transform_point(t, &p.map(|c| c as f64))).collect();
    let moved32: Vec<[f32; 3]> = moved64.iter().map(|p| p.map(|c| c as f32)).collect();
    let dist = |a: &[f64; 3], b: &[f32; 3]| dist_sq64(a, &b.map(|c| c as f64)).sqrt() as f32;
    let (tgt_index, moved_index) = (NeighbourIndex::new(tgt), NeighbourIndex::new(&moved32));
    let near_src =
        moved64.iter().zip(&moved32).map(|(m, m32)| tgt_index.nearest(m32).map_or(f32::INFINITY, |(j, _)| dist(m, &tgt[j]))).collect();
    let near_tgt = tgt.iter().map(|q| moved_index.nearest(q).map_or(f32::INFINITY, |(i, _)| dist(&moved64[i], q))).collect();
    (near_src, near_tgt)
}

/// Per network point of P and of Q: the probability of being in the overlap after registration.
#[derive(Debug, Clone)]
pub struct AlignedOverlap {
    pub prob_p: Vec<f64>,
    pub prob_q: Vec<f64>,
    pub threshold: f64,
}

impl AlignedOverlap {
    /// Fractions of P's and of Q's network points predicted in the overlap.
    pub fn ratios(&self) -> (f64, f64) {
        let frac = |v: &[f64]| v.iter().filter(|&&p| p > self.threshold).count() as f64 / v.len().max(1) as f64;
        (frac(&self.prob_p), frac(&self.prob_q))
    }
}

/// The head on the network points `p`, `q` of `reg` under the final estimate `t` (t·P ≈ Q);
/// `None` for a model without it.
pub fn aligned_overlap(
    graphs: &mut Graphs,
    reg: &Registration,
    p: &[[f32; 3]],
    q: &[[f32; 3]],
    t: &Rigid,
) -> Result<Option<AlignedOverlap>, ModelError> {
    let (near_p, near_q) = nearest_distances(p, q, t);
    let threshold = graphs.manifest.inference.stage2.threshold;
    Ok(graphs.aligned_overlap(&reg.head_p, &reg.head_q, &near_p, &near_q)?.map(|(lp, lq)| AlignedOverlap {
        prob_p: lp.iter().map(probability).collect(),
        prob_q: lq.iter().map(probability).collect(),
        threshold,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::se3::{axis_angle, rigid};
    use nalgebra::{Point3, Vector3};

    #[test]
    fn distances_under_the_true_motion_are_zero_for_shared_points_only() {
        let t = rigid(axis_angle([0.0, 1.0, 0.0], 0.4), Vector3::new(0.3, -0.1, 0.2));
        // P: a 10 x 10 grid; Q: the moved grid's first half plus points 1 m away.
        let p: Vec<[f32; 3]> = (0..100).map(|i| [(i % 10) as f32 * 0.1, (i / 10) as f32 * 0.1, 2.0]).collect();
        let mut q: Vec<[f32; 3]> = p[..50]
            .iter()
            .map(|x| {
                let m = t * Point3::new(x[0] as f64, x[1] as f64, x[2] as f64);
                [m.x as f32, m.y as f32, m.z as f32]
            })
            .collect();
        q.push([5.0, 5.0, 5.0]);
        let (np, nq) = nearest_distances(&p, &q, &t);
        assert!(np[..50].iter().all(|&d| d < 1e-5), "shared points coincide");
        // the second half is 0.1 m per row further from the first half's last row
        assert!((np[59] - 0.1).abs() < 1e-4 && (np[99] - 0.5).abs() < 1e-4, "{} {}", np[59], np[99]);
        assert!(nq[..50].iter().all(|&d| d < 1e-5));
        // every moved P point lies within 2.7 m of the origin, (5, 5, 5) 8.66 m from it
        assert!(nq[50] > 5.9, "{}", nq[50]);
    }
}
