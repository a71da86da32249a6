//! Dense outputs: a per-point value of the network's points (e.g. a stage-1 x stage-2 overlap
//! score) carried to every point of a denser cloud by PointNet++'s feature-propagation rule, the
//! inverse-squared-distance weighted mean of the 3 nearest network points.

use crate::geometry::neighbours::NeighbourIndex;
use crate::geometry::sampling::dist_sq64;

/// Neighbours the interpolation averages over (PointNet++'s `interp_k`).
pub const INTERP_K: usize = 3;

/// For each of `queries`: Σ w_j v_j / Σ w_j over its [`INTERP_K`] nearest `points`, with
/// w_j = 1 / (d_j² + 1e-8) (the point encoder's rule). A query on a network point gets that
/// point's value (up to 1e-8 relative). Empty `points` give zeros.
pub fn interpolate(points: &[[f32; 3]], values: &[f64], queries: &[[f64; 3]]) -> Vec<f64> {
    assert_eq!(points.len(), values.len(), "one value per network point");
    if points.is_empty() {
        return vec![0.0; queries.len()];
    }
    let index = NeighbourIndex::new(points);
    let k = INTERP_K.min(points.len());
    queries
        .iter()
        .map(|q| {
            let q32 = q.map(|c| c as f32);
            let (mut num, mut den) = (0.0, 0.0);
            for j in index.knn(&q32, k) {
                let w = 1.0 / (dist_sq64(q, &points[j].map(|c| c as f64)) + 1e-8);
                num += w * values[j];
                den += w;
            }
            num / den
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_network_point_keeps_its_value_and_between_points_values_blend() {
        let pts = [[0.0f32, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0], [5.0, 5.0, 5.0]];
        let vals = [0.9, 0.1, 0.5, 0.0];
        let on: Vec<[f64; 3]> = pts.iter().map(|p| p.map(|c| c as f64)).collect();
        for (got, want) in interpolate(&pts, &vals, &on).iter().zip(vals) {
            assert!((got - want).abs() < 1e-6, "{got} {want}");
        }
        // Half-way between the first two (the third is farther): a weighted mean of the three,
        // nearer the first two's average than either end, and the far point has no say.
        let mid = interpolate(&pts, &vals, &[[0.5, 0.0, 1.0]])[0];
        let (w1, w3) = (1.0 / 0.25, 1.0 / 1.25);
        let want = (w1 * 0.9 + w1 * 0.1 + w3 * 0.5) / (2.0 * w1 + w3);
        assert!((mid - want).abs() < 1e-6, "{mid} {want}");
    }
}
