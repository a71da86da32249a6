//! Correspondences from features, as Open3D's `CorrespondencesFromFeatures` /
//! `registration_ransac_based_on_feature_matching` make them: each source point's nearest
//! target feature (Euclidean, a kiddo k-d tree in the 33-D FPFH space), kept when the target's
//! nearest source feature is that point again (mutual nearest neighbours).

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;

use crate::geometry::fpfh::{Histogram, FPFH_BINS};

/// With fewer mutual matches than this, Open3D falls back to the one-way matches (3 x ransac_n).
pub const MIN_MUTUAL: usize = 9;

/// For each feature of `from`, the index of its nearest feature in `to` (empty when `to` is).
pub fn nearest_features(from: &[Histogram], to: &[Histogram]) -> Vec<usize> {
    if to.is_empty() {
        return Vec::new();
    }
    let Ok(tree) = ImmutableKdTree::<f32, FPFH_BINS>::new_from_slice(to) else { return Vec::new() };
    from.par_iter().map(|f| tree.query(f).nearest_one::<SquaredEuclidean<f32>>().execute().item as usize).collect()
}

/// The nearest feature by exhaustive search (ties: the lower index); the reference the tree is
/// tested against.
pub fn nearest_features_brute_force(from: &[Histogram], to: &[Histogram]) -> Vec<usize> {
    if to.is_empty() {
        return Vec::new();
    }
    from.par_iter()
        .map(|f| {
            let d2 = |g: &Histogram| f.iter().zip(g).map(|(a, b)| (a - b) * (a - b)).sum::<f32>();
            let mut best = (0, f32::INFINITY);
            for (j, g) in to.iter().enumerate() {
                let d = d2(g);
                if d < best.1 {
                    best = (j, d);
                }
            }
            best.0
        })
        .collect()
}

/// Index pairs (i in `src`, j in `dst`) of mutual nearest neighbours in feature space, in the
/// order of i; when fewer than [`MIN_MUTUAL`] are mutual, every source point's nearest
/// neighbour instead (Open3D's fallback). Empty when either side is.
pub fn mutual_matches(src: &[Histogram], dst: &[Histogram]) -> Vec<(usize, usize)> {
    if src.is_empty() || dst.is_empty() {
        return Vec::new();
    }
    let forward = nearest_features(src, dst);
    let backward = nearest_features(dst, src);
    let mutual: Vec<(usize, usize)> = forward.iter().enumerate().filter(|&(i, &j)| backward[j] == i).map(|(i, &j)| (i, j)).collect();
    if mutual.len() >= MIN_MUTUAL {
        mutual
    } else {
        forward.into_iter().enumerate().collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn random_features(n: usize, seed: u64) -> Vec<Histogram> {
        let mut rng = Rng::new(seed);
        (0..n).map(|_| std::array::from_fn(|_| rng.range(0.0, 100.0) as f32)).collect()
    }

    #[test]
    fn the_tree_agrees_with_brute_force() {
        let (a, b) = (random_features(300, 1), random_features(400, 2));
        assert_eq!(nearest_features(&a, &b), nearest_features_brute_force(&a, &b));
    }

    #[test]
    fn mutual_matches_recover_a_permutation() {
        let a = random_features(50, 3);
        // b is a shuffled, slightly perturbed copy of a: every point matches its twin both ways.
        let perm: Vec<usize> = (0..50).map(|i| (i * 17) % 50).collect();
        let b: Vec<Histogram> = perm.iter().map(|&i| a[i].map(|x| x + 0.01)).collect();
        let m = mutual_matches(&a, &b);
        assert_eq!(m.len(), 50);
        for (i, j) in m {
            assert_eq!(perm[j], i);
        }
        assert!(mutual_matches(&a, &[]).is_empty());
        assert!(mutual_matches(&[], &b).is_empty());
    }
}
