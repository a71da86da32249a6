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
//! Everything is f64, as in Open3D; the result is stored as f32. θ's bin is found without its
//! arctangent where that cannot change it ([`ThetaBins`]).

use std::f64::consts::PI;

use rayon::prelude::*;

use crate::cpu::avx2_where_present;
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
    check_inputs(points, normals)?;
    check_search(search)?;
    let neighbours = HybridIndex::new(points).search_all(search);
    fpfh_over(points, normals, &neighbours)
}

/// One normal per point, all finite.
fn check_inputs(points: &[[f64; 3]], normals: &[[f64; 3]]) -> Result<(), FpfhError> {
    if points.len() != normals.len() {
        return Err(FpfhError::Mismatch { points: points.len(), normals: normals.len() });
    }
    if let Some(i) = (0..points.len()).find(|&i| !points[i].iter().chain(&normals[i]).all(|c| c.is_finite())) {
        return Err(FpfhError::NonFinite(i));
    }
    Ok(())
}

/// The search rule's own error: a radius that is not positive, or `max_nn` 0.
pub fn check_search(search: &HybridSearch) -> Result<(), FpfhError> {
    if !(search.radius > 0.0 && search.radius.is_finite()) || search.max_nn == 0 {
        return Err(FpfhError::BadSearch { radius: search.radius, max_nn: search.max_nn });
    }
    Ok(())
}

/// [`compute_fpfh`] over each point's hybrid `neighbours` already found (one list per point,
/// itself first), as a caller that searched for them once for its normals too has them.
pub fn fpfh_over(points: &[[f64; 3]], normals: &[[f64; 3]], neighbours: &[Vec<Neighbour>]) -> Result<Vec<Histogram>, FpfhError> {
    check_inputs(points, normals)?;
    assert_eq!(neighbours.len(), points.len(), "one neighbour list per point");
    let theta = ThetaBins::new();
    let spfh: Vec<[f64; FPFH_BINS]> =
        (0..points.len()).into_par_iter().map(|i| spfh_wide(i, &neighbours[i], points, normals, &theta)).collect();
    Ok((0..points.len()).into_par_iter().map(|i| fpfh_wide(i, &neighbours[i], &spfh)).collect())
}

avx2_where_present! {
    /// [`spfh_of`], wide where the CPU allows (the same bits).
    fn spfh_wide(i: usize, neighbours: &[Neighbour], points: &[[f64; 3]], normals: &[[f64; 3]], theta: &ThetaBins) -> [f64; FPFH_BINS] {
        spfh_of(i, neighbours, points, normals, theta)
    }
}

avx2_where_present! {
    /// [`fpfh_of`], wide where the CPU allows (the same bits).
    fn fpfh_wide(i: usize, neighbours: &[Neighbour], spfh: &[[f64; FPFH_BINS]]) -> Histogram {
        fpfh_of(i, neighbours, spfh)
    }
}

/// The pair feature of (p1, n1) and (p2, n2) in Open3D's order: `[θ, α, φ, |p2 − p1|]`.
/// The frame's source is the point whose normal makes the smaller angle with the line joining
/// them (otherwise the roles swap, the line d is reversed and φ is taken from the other normal,
/// negated). With u = n_s, v = d × u / |d × u|, w = u × v: φ = u · d / |d|, α = v · n_t,
/// θ = atan2(w · n_t, u · n_t). Coincident points, or a normal along the line, give all zeros.
pub fn pair_features(p1: &[f64; 3], n1: &[f64; 3], p2: &[f64; 3], n2: &[f64; 3]) -> [f64; 4] {
    match pair_frame(p1, n1, p2, n2) {
        Some(([y, x], alpha, phi, len)) => [y.atan2(x), alpha, phi, len],
        None => [0.0; 4],
    }
}

/// [`pair_features`] before its arctangent: `([w · n_t, u · n_t], α, φ, |p2 − p1|)`; `None`
/// where it gives all zeros.
#[inline(always)]
fn pair_frame(p1: &[f64; 3], n1: &[f64; 3], p2: &[f64; 3], n2: &[f64; 3]) -> Option<([f64; 2], f64, f64, f64)> {
    let mut d = sub(p2, p1);
    let len = norm(&d);
    if len == 0.0 {
        return None;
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
        return None;
    }
    let v = [v[0] / v_norm, v[1] / v_norm, v[2] / v_norm];
    let w = cross(u, &v);
    Some(([dot(&w, nt), dot(u, nt)], dot(&v, nt), phi, len))
}

/// θ's bin without its arctangent. θ = atan2(y, x) lies above or below each of the ten edges
/// between the bins (−π + 2πk/11) as (x, y) lies on one side or the other of the edge's
/// direction, which one cross product tells; so the edges on θ's half of the circle count its
/// bin. Where (x, y) lies within about 1e-9 rad of an edge, on the x axis, or is not finite, the
/// arctangent decides, so the bin is always the one [`bin`] gives θ: 1e-9 rad is millions of
/// times the arctangent's and the bin formula's rounding.
struct ThetaBins {
    /// (cos, sin) of the edges, k = 1..=10.
    edges: [[f64; 2]; BINS_PER_ANGLE - 1],
}

impl ThetaBins {
    /// Directions this close to an edge (the sine of the angle to it, over |x| + |y|) take the
    /// arctangent.
    const MARGIN: f64 = 1e-9;

    fn new() -> ThetaBins {
        ThetaBins {
            edges: std::array::from_fn(|k| {
                let edge = -PI + (k + 1) as f64 * (2.0 * PI / BINS_PER_ANGLE as f64);
                [edge.cos(), edge.sin()]
            }),
        }
    }

    /// `bin(y.atan2(x), −π, π)`.
    #[inline(always)]
    fn bin(&self, y: f64, x: f64) -> usize {
        let scale = x.abs() + y.abs();
        if y != 0.0 && scale.is_finite() {
            // Above the x axis θ is in bins 5..=10 (edges 6..=10), below in bins 0..=5 (edges 1..=5).
            let (edges, mut b) = if y > 0.0 { (&self.edges[5..], 5) } else { (&self.edges[..5], 0) };
            let mut sure = true;
            for [c, s] in edges {
                // |(x, y)| sin(θ − edge).
                let side = c * y - s * x;
                sure &= side.abs() > Self::MARGIN * scale;
                b += usize::from(side > 0.0);
            }
            if sure {
                return b;
            }
        }
        bin(y.atan2(x), -PI, PI)
    }
}

/// The bin of `x` among 11 equal bins of [lo, hi], clamped to the end bins: Open3D's
/// floor(11 · (x + π) / 2π) and floor(11 · (x + 1) · 0.5), with the same rounding. (Below 0 the
/// clamp gives bin 0 either way, so truncation serves for floor; NaN goes to bin 0 as well.)
fn bin(x: f64, lo: f64, hi: f64) -> usize {
    let b = BINS_PER_ANGLE as f64 * (x - lo) / (hi - lo);
    (b.max(0.0) as usize).min(BINS_PER_ANGLE - 1)
}

/// The simplified point feature histogram of point `i` over its neighbours (itself first).
#[inline(always)]
fn spfh_of(i: usize, neighbours: &[Neighbour], points: &[[f64; 3]], normals: &[[f64; 3]], theta: &ThetaBins) -> [f64; FPFH_BINS] {
    let mut h = [0.0; FPFH_BINS];
    if neighbours.len() <= 1 {
        return h;
    }
    let incr = 100.0 / (neighbours.len() - 1) as f64;
    for n in &neighbours[1..] {
        let bins = match pair_frame(&points[i], &normals[i], &points[n.index], &normals[n.index]) {
            Some(([y, x], alpha, phi, _)) => [theta.bin(y, x), bin(alpha, -1.0, 1.0), bin(phi, -1.0, 1.0)],
            None => [bin(0.0, -PI, PI), bin(0.0, -1.0, 1.0), bin(0.0, -1.0, 1.0)],
        };
        for (block, b) in bins.into_iter().enumerate() {
            h[block * BINS_PER_ANGLE + b] += incr;
        }
    }
    h
}

/// The FPFH of point `i`: its neighbours' SPFHs weighted by 1 / squared distance (neighbours at
/// distance 0 skipped), each 11-bin block normalised to sum 100, plus its own SPFH. (Open3D
/// divides each bin by the squared distance and sums the blocks as it goes; one reciprocal per
/// neighbour and the block sums at the end differ from that by rounding only, and vectorise.)
#[inline(always)]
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
    fn theta_bins_are_the_arctangents_bins() {
        let theta = ThetaBins::new();
        let same = |y: f64, x: f64| assert_eq!(theta.bin(y, x), bin(y.atan2(x), -PI, PI), "(x, y) = ({x:e}, {y:e})");
        let mut rng = Rng::new(21);
        for _ in 0..100_000 {
            same(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
        }
        // On, and a hair either side of, every bin edge (where the arctangent decides), a little
        // further (where the edges' sides do), at several lengths; the axes, and what is not finite.
        for k in 0..=BINS_PER_ANGLE {
            let edge = -PI + k as f64 * (2.0 * PI / BINS_PER_ANGLE as f64);
            for off in [0.0, 1e-16, -1e-16, 1e-12, -1e-12, 1e-9, -1e-9, 2e-9, -2e-9, 1e-7, -1e-7] {
                for r in [1e-3, 1.0, 7.0] {
                    same(r * (edge + off).sin(), r * (edge + off).cos());
                }
            }
        }
        for (y, x) in
            [(0.0, 1.0), (-0.0, 1.0), (0.0, -1.0), (-0.0, -1.0), (1.0, 0.0), (-1.0, 0.0), (0.0, 0.0), (1e-300, -1.0), (-1e-300, -1.0)]
        {
            same(y, x);
        }
        for (y, x) in [(f64::NAN, 1.0), (1.0, f64::NAN), (f64::INFINITY, 1.0), (1.0, f64::NEG_INFINITY)] {
            same(y, x);
        }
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
