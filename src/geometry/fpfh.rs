//! Fast Point Feature Histograms (Rusu et al., ICRA 2009), computed as Open3D's
//! `pipelines.registration.compute_fpfh_feature(cloud, KDTreeSearchParamHybrid(radius, max_nn))`
//! computes them, so that features, thresholds and results compare one to one:
//!
//! 1. Neighbours by the hybrid rule ([`HybridSearch`]); the first one (the point itself) is
//!    skipped, and a point with no other neighbour keeps an all-zero histogram.
//! 2. SPFH: for each neighbour, the pair feature (α, φ, θ) of [`pair_features`] votes
//!    `100 / neighbours` into three 11-bin histograms (α over [−π, π], φ and θ over [−1, 1]).
//! 3. FPFH: the neighbours' SPFHs weighted by 1 / squared distance, each 11-bin block scaled to
//!    sum 100, plus the point's own SPFH (so each block of a point with neighbours sums to 200).
//!
//! Everything is f64, as in Open3D; the result is stored as f32.

use std::f64::consts::PI;

use rayon::prelude::*;

use crate::geometry::hybrid::{HybridIndex, HybridSearch, Neighbour};

/// Bins per feature: 11 for each of α, φ, θ.
pub const FPFH_BINS: usize = 33;
/// Bins per angle.
const BINS_PER_ANGLE: usize = 11;

/// One point's 33-bin histogram.
pub type Histogram = [f32; FPFH_BINS];

/// Why features could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FpfhError {
    #[error("{points} points but {normals} normals")]
    Mismatch { points: usize, normals: usize },
    #[error("point or normal {0} is not finite")]
    NonFinite(usize),
    #[error("search radius {radius} must be positive and max_nn {max_nn} at least 1")]
    BadSearch { radius: f64, max_nn: usize },
}

/// The FPFH of every point of `points`, with unit `normals` (one per point). An empty cloud
/// gives no features.
pub fn compute_fpfh(points: &[[f64; 3]], normals: &[[f64; 3]], search: &HybridSearch) -> Result<Vec<Histogram>, FpfhError> {
    if points.len() != normals.len() {
        return Err(FpfhError::Mismatch { points: points.len(), normals: normals.len() });
    }
    if !(search.radius > 0.0 && search.radius.is_finite()) || search.max_nn == 0 {
        return Err(FpfhError::BadSearch { radius: search.radius, max_nn: search.max_nn });
    }
    if let Some(i) = (0..points.len()).find(|&i| !points[i].iter().chain(&normals[i]).all(|c| c.is_finite())) {
        return Err(FpfhError::NonFinite(i));
    }
    let index = HybridIndex::new(points);
    let neighbours: Vec<Vec<Neighbour>> = points.par_iter().map(|p| index.search(p, search)).collect();
    let spfh: Vec<[f64; FPFH_BINS]> = (0..points.len()).into_par_iter().map(|i| spfh_of(i, &neighbours[i], points, normals)).collect();
    Ok((0..points.len()).into_par_iter().map(|i| fpfh_of(i, &neighbours[i], &spfh)).collect())
}

/// The pair feature of (p1, n1) and (p2, n2) in Open3D's order: `[θ, α, φ, |p2 − p1|]`.
/// The frame's source is the point whose normal makes the smaller angle with the line joining
/// them (otherwise the roles swap, the line d is reversed and φ is taken from the other normal,
/// negated). With u = n_s, v = d × u / |d × u|, w = u × v: φ = u · d / |d|, α = v · n_t,
/// θ = atan2(w · n_t, u · n_t). Coincident points, or a normal along the line, give all zeros.
pub fn pair_features(p1: &[f64; 3], n1: &[f64; 3], p2: &[f64; 3], n2: &[f64; 3]) -> [f64; 4] {
    let mut d = sub(p2, p1);
    let len = norm(&d);
    if len == 0.0 {
        return [0.0; 4];
    }
    let (angle1, angle2) = (dot(n1, &d) / len, dot(n2, &d) / len);
    // Open3D compares acos|angle1| > acos|angle2|; acos falls strictly, so the comparison of the
    // absolute values is the same one (but for angles both within about 1e-16 of a right angle).
    let (u, nt, phi) = if angle1.abs() < angle2.abs() {
        d = [-d[0], -d[1], -d[2]];
        (n2, n1, -angle2)
    } else {
        (n1, n2, angle1)
    };
    let v = cross(&d, u);
    let v_norm = norm(&v);
    if v_norm == 0.0 {
        return [0.0; 4];
    }
    let v = [v[0] / v_norm, v[1] / v_norm, v[2] / v_norm];
    let w = cross(u, &v);
    [dot(&w, nt).atan2(dot(u, nt)), dot(&v, nt), phi, len]
}

/// The bin of `x` among 11 equal bins of [lo, hi], clamped to the end bins: Open3D's
/// floor(11 · (x + π) / 2π) and floor(11 · (x + 1) · 0.5), with the same rounding. (Below 0 the
/// clamp gives bin 0 either way, so truncation serves for floor; NaN goes to bin 0 as well.)
fn bin(x: f64, lo: f64, hi: f64) -> usize {
    let b = BINS_PER_ANGLE as f64 * (x - lo) / (hi - lo);
    (b.max(0.0) as usize).min(BINS_PER_ANGLE - 1)
}

/// The simplified point feature histogram of point `i` over its neighbours (itself first).
fn spfh_of(i: usize, neighbours: &[Neighbour], points: &[[f64; 3]], normals: &[[f64; 3]]) -> [f64; FPFH_BINS] {
    let mut h = [0.0; FPFH_BINS];
    if neighbours.len() <= 1 {
        return h;
    }
    let incr = 100.0 / (neighbours.len() - 1) as f64;
    for n in &neighbours[1..] {
        let f = pair_features(&points[i], &normals[i], &points[n.index], &normals[n.index]);
        h[bin(f[0], -PI, PI)] += incr;
        h[BINS_PER_ANGLE + bin(f[1], -1.0, 1.0)] += incr;
        h[2 * BINS_PER_ANGLE + bin(f[2], -1.0, 1.0)] += incr;
    }
    h
}

/// The FPFH of point `i`: its neighbours' SPFHs weighted by 1 / squared distance (neighbours at
/// distance 0 skipped), each 11-bin block normalised to sum 100, plus its own SPFH. (Open3D
/// divides each bin by the squared distance and sums the blocks as it goes; one reciprocal per
/// neighbour and the block sums at the end differ from that by rounding only, and vectorise.)
fn fpfh_of(i: usize, neighbours: &[Neighbour], spfh: &[[f64; FPFH_BINS]]) -> Histogram {
    let mut out = [0f32; FPFH_BINS];
    if neighbours.len() <= 1 {
        return out;
    }
    let mut acc = [0f64; FPFH_BINS];
    for n in &neighbours[1..] {
        if n.distance2 == 0.0 {
            continue;
        }
        let weight = 1.0 / n.distance2;
        for (a, &h) in acc.iter_mut().zip(&spfh[n.index]) {
            *a += h * weight;
        }
    }
    let scale: [f64; 3] = std::array::from_fn(|b| {
        let s: f64 = acc[b * BINS_PER_ANGLE..(b + 1) * BINS_PER_ANGLE].iter().sum();
        if s != 0.0 {
            100.0 / s
        } else {
            0.0
        }
    });
    for j in 0..FPFH_BINS {
        out[j] = (acc[j] * scale[j / BINS_PER_ANGLE] + spfh[i][j]) as f32;
    }
    out
}

fn sub(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn norm(a: &[f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// A noisy unit sphere with outward normals.
    fn sphere(n: usize, seed: u64) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
        let mut rng = Rng::new(seed);
        let mut pts = Vec::new();
        let mut nrm = Vec::new();
        while pts.len() < n {
            let v = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
            let l = norm(&v);
            if l > 0.1 && l <= 1.0 {
                let u = v.map(|c| c / l);
                pts.push(u.map(|c| c * (1.0 + rng.range(-0.01, 0.01))));
                nrm.push(u);
            }
        }
        (pts, nrm)
    }

    #[test]
    fn blocks_sum_to_200_and_isolated_points_are_zero() {
        let (mut pts, mut nrm) = sphere(800, 3);
        pts.push([10.0, 0.0, 0.0]);
        nrm.push([1.0, 0.0, 0.0]);
        let f = compute_fpfh(&pts, &nrm, &HybridSearch { radius: 0.4, max_nn: 50 }).unwrap();
        for h in &f[..800] {
            for b in 0..3 {
                let s: f32 = h[b * 11..(b + 1) * 11].iter().sum();
                assert!((s - 200.0).abs() < 1e-3, "block {b} sums to {s}");
            }
        }
        assert!(f[800].iter().all(|&x| x == 0.0), "a point without neighbours has no histogram");
    }

    #[test]
    fn pair_features_of_a_plane_and_a_swap() {
        // Two points on the plane z = 0 with the same normal: φ = 0, α = 0, θ = 0.
        let f = pair_features(&[0.0; 3], &[0.0, 0.0, 1.0], &[1.0, 0.0, 0.0], &[0.0, 0.0, 1.0]);
        assert!(f[0].abs() < 1e-12 && f[1].abs() < 1e-12 && f[2].abs() < 1e-12 && (f[3] - 1.0).abs() < 1e-12);
        // Coincident points and a normal along the line give zeros.
        assert_eq!(pair_features(&[1.0; 3], &[0.0, 0.0, 1.0], &[1.0; 3], &[0.0, 1.0, 0.0]), [0.0; 4]);
        assert_eq!(pair_features(&[0.0; 3], &[1.0, 0.0, 0.0], &[1.0, 0.0, 0.0], &[1.0, 0.0, 0.0]), [0.0; 4]);
    }

    #[test]
    fn rotated_and_translated_clouds_give_the_same_features() {
        use crate::geometry::se3::{axis_angle, rigid};
        use nalgebra::{Point3, Vector3};
        let (pts, nrm) = sphere(600, 8);
        let t = rigid(axis_angle([0.3, -1.0, 0.5], 1.1), Vector3::new(2.0, -1.0, 0.5));
        let pts2: Vec<[f64; 3]> = pts.iter().map(|p| (t * Point3::from(*p)).coords.into()).collect();
        let nrm2: Vec<[f64; 3]> = nrm.iter().map(|n| (t.rotation * Vector3::from(*n)).into()).collect();
        let search = HybridSearch { radius: 0.35, max_nn: 40 };
        let (a, b) = (compute_fpfh(&pts, &nrm, &search).unwrap(), compute_fpfh(&pts2, &nrm2, &search).unwrap());
        let mad: f64 = a.iter().zip(&b).flat_map(|(x, y)| x.iter().zip(y).map(|(p, q)| (p - q).abs() as f64)).sum::<f64>()
            / (a.len() * FPFH_BINS) as f64;
        // Only points at a bin edge or on the radius may move, by rounding.
        assert!(mad < 1e-2, "mean absolute difference {mad}");
    }

    #[test]
    fn bad_input_is_an_error_and_empty_is_empty() {
        let s = HybridSearch { radius: 0.1, max_nn: 10 };
        assert!(compute_fpfh(&[], &[], &s).unwrap().is_empty());
        assert_eq!(compute_fpfh(&[[0.0; 3]], &[], &s), Err(FpfhError::Mismatch { points: 1, normals: 0 }));
        assert_eq!(compute_fpfh(&[[f64::NAN, 0.0, 0.0]], &[[0.0; 3]], &s), Err(FpfhError::NonFinite(0)));
        assert!(compute_fpfh(&[[0.0; 3]], &[[0.0; 3]], &HybridSearch { radius: -1.0, max_nn: 10 }).is_err());
        assert!(compute_fpfh(&[[0.0; 3]], &[[0.0; 3]], &HybridSearch { radius: 1.0, max_nn: 0 }).is_err());
    }
}
