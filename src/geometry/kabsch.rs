//! Weighted Kabsch: the rigid transform minimising Σ wᵢ |R sᵢ + t − tᵢ|², reflection-safe, in
//! f64. The same formula as the Python package's `kabsch_np` (and the training's SVD layer).

use nalgebra::{Matrix3, Rotation3, Vector3};

use crate::geometry::se3::{rigid, Rigid};

/// Why a transform could not be estimated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KabschError {
    #[error("need at least 3 correspondences, got {0}")]
    TooFew(usize),
    #[error("correspondence weights sum to {0}, not a positive number")]
    NoWeight(f64),
    #[error("source and target lengths differ ({0} vs {1})")]
    Mismatch(usize, usize),
    #[error("non-finite input")]
    NonFinite,
}

/// The weighted centroids of the sources and targets and their cross-covariance
/// H = Σ w (s − c_s)(t − c_t)ᵀ, the weights normalised by `total` (their sum).
pub struct WeightedCovariance {
    pub cs: Vector3<f64>,
    pub ct: Vector3<f64>,
    pub h: Matrix3<f64>,
}

/// [`WeightedCovariance`] of matched `src` and `dst` with weights `w` summing to `total`.
pub fn weighted_cross_covariance(src: &[[f64; 3]], dst: &[[f64; 3]], w: &[f64], total: f64) -> WeightedCovariance {
    let v = |p: &[f64; 3]| Vector3::new(p[0], p[1], p[2]);
    let mut cs = Vector3::zeros();
    let mut ct = Vector3::zeros();
    for i in 0..src.len() {
        let wi = w[i] / total;
        cs += v(&src[i]) * wi;
        ct += v(&dst[i]) * wi;
    }
    let mut h = Matrix3::zeros();
    for i in 0..src.len() {
        let wi = w[i] / total;
        h += (v(&src[i]) - cs) * wi * (v(&dst[i]) - ct).transpose();
    }
    WeightedCovariance { cs, ct, h }
}

/// R, t minimising the weighted squared distances. Weights are normalised to sum 1;
/// H = Σ w (s − c_s)(t − c_t)ᵀ = U S Vᵀ; R = V diag(1, 1, d) Uᵀ with d = sign det(V Uᵀ).
pub fn weighted_kabsch(src: &[[f64; 3]], dst: &[[f64; 3]], w: &[f64]) -> Result<Rigid, KabschError> {
    if src.len() != dst.len() || src.len() != w.len() {
        return Err(KabschError::Mismatch(src.len(), dst.len()));
    }
    if src.len() < 3 {
        return Err(KabschError::TooFew(src.len()));
    }
    let total: f64 = w.iter().sum();
    if total <= 1e-12 || !total.is_finite() {
        return Err(KabschError::NoWeight(total));
    }
    let WeightedCovariance { cs, ct, h } = weighted_cross_covariance(src, dst, w, total);
    if h.iter().any(|x| !x.is_finite()) {
        return Err(KabschError::NonFinite);
    }
    let svd = h.svd(true, true);
    let (u, v_t) = (svd.u.expect("u"), svd.v_t.expect("v_t"));
    let vm = v_t.transpose();
    let d = if (vm * u.transpose()).determinant() < 0.0 { -1.0 } else { 1.0 };
    let r = vm * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    let rot = Rotation3::from_matrix_unchecked(r);
    let t = ct - rot * cs;
    Ok(rigid(rot, t))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::se3::{axis_angle, isotropic_errors};

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64) / (1u64 << 53) as f64
    }

    fn apply(t: &Rigid, p: &[f64; 3]) -> [f64; 3] {
        let q = t * nalgebra::Point3::new(p[0], p[1], p[2]);
        [q.x, q.y, q.z]
    }

    #[test]
    fn recovers_a_known_transform_with_noise_weights_and_outliers() {
        let mut s = 42u64;
        let gt = rigid(axis_angle([0.3, -1.0, 0.5], 0.9), Vector3::new(0.4, -1.2, 2.0));
        let src: Vec<[f64; 3]> = (0..200).map(|_| [lcg(&mut s) * 4.0 - 2.0, lcg(&mut s) * 4.0 - 2.0, lcg(&mut s) * 4.0]).collect();
        let mut dst: Vec<[f64; 3]> = src.iter().map(|p| apply(&gt, p)).collect();
        let mut w = vec![1.0; 200];
        for (i, d) in dst.iter_mut().enumerate() {
            for c in d.iter_mut() {
                *c += (lcg(&mut s) - 0.5) * 0.004; // ±2 mm noise
            }
            if i % 10 == 0 {
                // Outliers, down-weighted as the network's overlap probability would.
                *d = [lcg(&mut s) * 10.0, lcg(&mut s) * 10.0, lcg(&mut s) * 10.0];
                w[i] = 1e-4;
            }
        }
        let est = weighted_kabsch(&src, &dst, &w).unwrap();
        let (rre, rte) = isotropic_errors(&est, &gt);
        assert!(rre < 0.1 && rte < 0.01, "rre {rre} rte {rte}");
        // Unweighted, the outliers pull it off: the weights matter.
        let bad = weighted_kabsch(&src, &dst, &vec![1.0; 200]).unwrap();
        assert!(isotropic_errors(&bad, &gt).1 > 0.05);
    }

    #[test]
    fn never_returns_a_reflection() {
        // Target is the mirror image of the source: the best proper rotation, det +1.
        let src = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 1.0, 1.0]];
        let dst: Vec<[f64; 3]> = src.iter().map(|p| [-p[0], p[1], p[2]]).collect();
        let est = weighted_kabsch(&src, &dst, &[1.0; 4]).unwrap();
        assert!((est.rotation.to_rotation_matrix().matrix().determinant() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn degenerate_inputs_are_errors() {
        assert_eq!(weighted_kabsch(&[[0.0; 3]; 2], &[[0.0; 3]; 2], &[1.0; 2]), Err(KabschError::TooFew(2)));
        assert!(matches!(weighted_kabsch(&[[0.0; 3]; 3], &[[0.0; 3]; 3], &[0.0; 3]), Err(KabschError::NoWeight(_))));
        assert!(matches!(weighted_kabsch(&[[f64::NAN; 3]; 3], &[[0.0; 3]; 3], &[1.0; 3]), Err(KabschError::NonFinite)));
    }
}
