//! The PointNet++ index tensors the point encoder takes, computed natively with the rules the
//! Python package shares (`imlove.indices`): per level l, `fps{l}` (FPS of level l-1),
//! `group{l}` (k nearest of level l-1 around each level-l point) and `interp{l}` (3 nearest
//! level-l points of each level l-1 point); for point-pair-feature models, the sensor-facing
//! normals too; for models with point colours, the colour features. Together: what the point
//! encoder takes besides the points.

use crate::geometry::neighbours::NeighbourIndex;
use crate::geometry::normals::sensor_facing_normals;
use crate::geometry::sampling::farthest_point_sampling;
use crate::model::contract::point_encoder;
pub use crate::model::inputs::{EncoderInputs, IndexTensor};
use crate::model::manifest::PointSpec;
use crate::network::point_colors::{color_features, PointColors};

impl EncoderInputs {
    /// Computes them for `points` (with their 8-bit `colors`, one per point, or `None` for a
    /// cloud without colours) by the manifest's rules.
    pub fn new(points: &[[f32; 3]], colors: PointColors, spec: &PointSpec) -> EncoderInputs {
        let normals = (spec.normal_k > 0).then(|| sensor_facing_normals(points, spec.normal_k));
        let colors = spec.point_colors.then(|| color_features(colors, points.len()));
        EncoderInputs { indices: pointnet_indices(points, spec), normals, colors }
    }
}

/// The `k` nearest of `sources` to each of `queries`. With fewer than `k` sources (a tiny cloud's
/// coarse levels) all of them, the last (farthest) repeated up to `k` columns: the graphs take `k`.
fn knn_tensor(name: String, queries: &[[f32; 3]], sources: &[[f32; 3]], k: usize) -> IndexTensor {
    let index = NeighbourIndex::new(sources);
    let found = k.min(sources.len());
    if found == 0 {
        return (name, vec![queries.len(), 0], Vec::new());
    }
    let mut data = Vec::with_capacity(queries.len() * k);
    for q in queries {
        let near = index.knn(q, found);
        let last = near[found - 1] as i64;
        data.extend(near.into_iter().map(|i| i as i64));
        data.extend(std::iter::repeat_n(last, k - found));
    }
    (name, vec![queries.len(), k], data)
}

/// All index tensors of one cloud, in the point encoder's input order (fps1, group1, ...,
/// interp1, ...). Indices depend only on distances, so a rigidly moved cloud keeps them.
pub fn pointnet_indices(points: &[[f32; 3]], spec: &PointSpec) -> Vec<IndexTensor> {
    let mut levels: Vec<Vec<[f32; 3]>> = vec![points.to_vec()];
    let mut sampling = Vec::new();
    let mut m = points.len();
    for (l, (&ratio, &k)) in spec.level_ratios.iter().zip(&spec.knn).enumerate() {
        m = m.div_ceil(ratio.max(1)).max(1);
        let prev = &levels[l];
        let fps = farthest_point_sampling(prev, m);
        let cur: Vec<[f32; 3]> = fps.iter().map(|&i| prev[i]).collect();
        sampling.push((point_encoder::fps(l + 1), vec![fps.len()], fps.iter().map(|&i| i as i64).collect()));
        sampling.push(knn_tensor(point_encoder::group(l + 1), &cur, prev, k));
        levels.push(cur);
    }
    for l in 1..levels.len() {
        sampling.push(knn_tensor(point_encoder::interp(l), &levels[l - 1], &levels[l], spec.interp_k));
    }
    sampling
}
