//! Surface normals by principal component analysis of each point's nearest neighbours, and the
//! sensor-facing orientation the point-pair-feature encoder relies on (`imlove.indices.point_normals`).

use std::sync::OnceLock;

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

use crate::geometry::hybrid::{HybridIndex, HybridSearch};
use crate::geometry::neighbours::NeighbourIndex;

/// The unit eigenvector of the smallest eigenvalue of the neighbours' covariance (float64, the
/// sum of outer products about their mean); +z when there are fewer than three neighbours.
pub fn pca_normal(points: &[[f32; 3]], neighbours: &[usize]) -> Vector3<f64> {
    if neighbours.len() < 3 {
        return Vector3::z();
    }
    let pts: Vec<Vector3<f64>> = neighbours.iter().map(|&i| Vector3::from(points[i].map(|c| c as f64))).collect();
    let mean = pts.iter().sum::<Vector3<f64>>() / pts.len() as f64;
    let cov = pts.iter().fold(Matrix3::zeros(), |acc, x| acc + (x - mean) * (x - mean).transpose());
    let eig = SymmetricEigen::new(cov);
    let (imin, _) = eig.eigenvalues.iter().enumerate().fold((0, f64::INFINITY), |b, (i, &v)| if v < b.1 { (i, v) } else { b });
    eig.eigenvectors.column(imin).into_owned()
}

/// Unoriented unit normals of `points` over their `k` nearest neighbours in `index` (built on `points`).
pub fn estimate_normals(points: &[[f32; 3]], index: &NeighbourIndex, k: usize) -> Vec<Vector3<f64>> {
    points.iter().map(|p| pca_normal(points, &index.knn(p, k))).collect()
}

/// Unoriented unit normals as [`estimate_normals`] gives them, each estimated the first time it is
/// asked for (where only some points' normals are ever read).
pub struct NormalsOnDemand<'a> {
    points: &'a [[f32; 3]],
    index: NeighbourIndex<'a>,
    k: usize,
    normals: Vec<OnceLock<Vector3<f64>>>,
}

impl<'a> NormalsOnDemand<'a> {
    pub fn new(points: &'a [[f32; 3]], k: usize) -> NormalsOnDemand<'a> {
        NormalsOnDemand { points, index: NeighbourIndex::new(points), k, normals: (0..points.len()).map(|_| OnceLock::new()).collect() }
    }

    /// Point `i`'s normal over its `k` nearest neighbours.
    pub fn get(&self, i: usize) -> Vector3<f64> {
        *self.normals[i].get_or_init(|| pca_normal(self.points, &self.index.knn(&self.points[i], self.k)))
    }
}

/// Normals over the `k` nearest neighbours (the point itself included), each negated when it points
/// away from the sensor at the origin (n · (−p) < 0); float32, as the point encoder takes them.
pub fn sensor_facing_normals(points: &[[f32; 3]], k: usize) -> Vec<[f32; 3]> {
    let index = NeighbourIndex::new(points);
    estimate_normals(points, &index, k)
        .into_iter()
        .zip(points)
        .map(|(n, p)| {
            let towards = -(n.x * p[0] as f64 + n.y * p[1] as f64 + n.z * p[2] as f64);
            let n = if towards < 0.0 { -n } else { n };
            [n.x as f32, n.y as f32, n.z as f32]
        })
        .collect()
}

/// Normals over each point's hybrid neighbours (Open3D's `estimate_normals` with
/// `KDTreeSearchParamHybrid`; +z with fewer than three), facing the sensor at the origin as
/// [`sensor_facing_normals`]; f64, for the FPFH.
pub fn hybrid_sensor_facing_normals(points: &[[f32; 3]], search: &HybridSearch) -> Vec<[f64; 3]> {
    let wide: Vec<[f64; 3]> = points.iter().map(|p| p.map(|c| c as f64)).collect();
    let found = HybridIndex::new(&wide).search_all(search);
    sensor_facing_normals_over(points, |i| found[i].iter().map(|n| n.index).collect())
}

/// The normals of [`hybrid_sensor_facing_normals`] over the neighbours `neighbours(i)` gives
/// each point (nearest first), as read off a wider search ([`crate::geometry::hybrid::narrowed`]).
pub fn sensor_facing_normals_over(points: &[[f32; 3]], neighbours: impl Fn(usize) -> Vec<usize> + Sync) -> Vec<[f64; 3]> {
    use rayon::prelude::*;
    (0..points.len())
        .into_par_iter()
        .map(|i| {
            let n = pca_normal(points, &neighbours(i));
            let p = points[i].map(|c| c as f64);
            let n = if n.x * p[0] + n.y * p[1] + n.z * p[2] > 0.0 { -n } else { n };
            [n.x, n.y, n.z]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normals_on_demand_are_the_estimated_normals_in_any_order() {
        let mut rng = crate::rng::Rng::new(5);
        let pts: Vec<[f32; 3]> =
            (0..500).map(|i| [rng.range(0.0, 1.0) as f32, rng.range(0.0, 1.0) as f32, (i % 7) as f32 * 0.01]).collect();
        let all = estimate_normals(&pts, &NeighbourIndex::new(&pts), 10);
        let lazy = NormalsOnDemand::new(&pts, 10);
        for i in (0..pts.len()).rev().step_by(3).chain(0..pts.len()) {
            assert_eq!(lazy.get(i), all[i]);
        }
    }

    #[test]
    fn plane_normals_face_the_sensor() {
        // A plane through (0, 0, 2) with normal (0, 0.6, -0.8), sampled on a grid.
        let n = Vector3::new(0.0, 0.6, -0.8);
        let a = Vector3::x();
        let b = n.cross(&a);
        let mut pts = Vec::new();
        for i in 0..20 {
            for j in 0..20 {
                let p = Vector3::new(0.0, 0.0, 2.0) + a * (i as f64 * 0.1 - 1.0) + b * (j as f64 * 0.1 - 1.0);
                pts.push([p.x as f32, p.y as f32, p.z as f32]);
            }
        }
        let normals = sensor_facing_normals(&pts, 10);
        for m in normals {
            let d = m[0] as f64 * n.x + m[1] as f64 * n.y + m[2] as f64 * n.z;
            assert!(d > 0.999, "normal {m:?} vs {n:?}");
        }
        let hybrid = hybrid_sensor_facing_normals(&pts, &HybridSearch { radius: 0.25, max_nn: 30 });
        for m in hybrid {
            assert!(m[0] * n.x + m[1] * n.y + m[2] * n.z > 0.999, "hybrid normal {m:?} vs {n:?}");
        }
    }
}
