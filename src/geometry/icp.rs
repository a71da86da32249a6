//! Point-to-plane ICP: refines a rigid transform on two clouds, with target normals from a
//! principal component analysis of each point's neighbours, over a coarse-to-fine schedule of
//! correspondence distances.

use nalgebra::{Matrix6, Vector3, Vector6};

use crate::geometry::neighbours::NeighbourIndex;
use crate::geometry::normals::estimate_normals;
use crate::geometry::se3::{axis_angle, rigid, Rigid, RigidExt};

/// ICP settings.
#[derive(Debug, Clone)]
pub struct IcpOptions {
    /// Correspondence distances (metres), coarse to fine; each stage runs to convergence.
    pub distances: Vec<f32>,
    pub max_iterations: usize,
    /// Neighbours used for each target normal.
    pub normal_k: usize,
}

impl Default for IcpOptions {
    fn default() -> Self {
        IcpOptions { distances: vec![0.2, 0.1, 0.05], max_iterations: 20, normal_k: 16 }
    }
}

/// Outcome of ICP.
#[derive(Debug, Clone)]
pub struct IcpResult {
    pub transform: Rigid,
    /// Fraction of source points with a target within the finest distance at the end.
    pub fitness: f64,
    /// RMS point-to-plane distance of those correspondences.
    pub rmse: f64,
}

/// Refines `init` (source to target) by point-to-plane ICP.
pub fn point_to_plane(source: &[[f32; 3]], target: &[[f32; 3]], init: &Rigid, opts: &IcpOptions) -> IcpResult {
    let index = NeighbourIndex::new(target);
    let normals = estimate_normals(target, &index, opts.normal_k);
    let mut t = *init;
    let mut last = (0.0, 0.0);
    for &dist in &opts.distances {
        let d2 = dist * dist;
        for _ in 0..opts.max_iterations {
            let mut a = Matrix6::<f64>::zeros();
            let mut b = Vector6::<f64>::zeros();
            let (mut n_pairs, mut sq) = (0usize, 0.0);
            for s in source {
                let sp = t.apply(*s);
                let Some((j, dd)) = index.nearest(&sp) else { continue };
                if dd > d2 {
                    continue;
                }
                let sv = Vector3::from(sp.map(|c| c as f64));
                let tv = Vector3::from(target[j].map(|c| c as f64));
                let n = normals[j];
                let r = (sv - tv).dot(&n);
                let c = sv.cross(&n);
                let jrow = Vector6::new(c.x, c.y, c.z, n.x, n.y, n.z);
                a += jrow * jrow.transpose();
                b -= jrow * r;
                n_pairs += 1;
                sq += r * r;
            }
            if n_pairs < 6 {
                break;
            }
            last = (n_pairs as f64 / source.len().max(1) as f64, (sq / n_pairs as f64).sqrt());
            let Some(x) = a.cholesky().map(|ch| ch.solve(&b)) else { break };
            let w = Vector3::new(x[0], x[1], x[2]);
            let angle = w.norm();
            let rot = if angle > 1e-12 { axis_angle([w.x, w.y, w.z], angle) } else { nalgebra::Rotation3::identity() };
            t = rigid(rot, Vector3::new(x[3], x[4], x[5])) * t;
            if angle < 1e-6 && x.fixed_rows::<3>(3).norm() < 1e-6 {
                break;
            }
        }
    }
    IcpResult { transform: t, fitness: last.0, rmse: last.1 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::se3::isotropic_errors;

    #[test]
    fn recovers_a_small_offset_on_a_corner() {
        // Three orthogonal planes: a well-constrained point-to-plane problem.
        let pts = crate::geometry::cloud::room_corner(30, 0.03).points;
        let gt = rigid(axis_angle([0.2, 1.0, -0.4], 3f64.to_radians()), Vector3::new(0.03, -0.02, 0.04));
        let target: Vec<[f32; 3]> = gt.apply_all(&pts);
        let r = point_to_plane(&pts, &target, &Rigid::identity(), &IcpOptions::default());
        let (rre, rte) = isotropic_errors(&r.transform, &gt);
        assert!(rre < 0.05 && rte < 0.002, "rre {rre} rte {rte}");
        assert!(r.fitness > 0.9);
    }
}
