//! Correspondences from features, as Open3D's `CorrespondencesFromFeatures` /
//! `registration_ransac_based_on_feature_matching` make them: each source point's nearest
//! target feature (Euclidean in the 33-D FPFH space), kept when the target's nearest source
//! feature is that point again (mutual nearest neighbours). Both directions come from one
//! exhaustive pass ([`nearest_both_ways`]): on a real pair of 5 cm clouds (4596 and 3850 points)
//! 0.036 s for both directions, where a kiddo k-d tree, which in 33-D visits most of its leaves,
//! took 0.077 s for each (`tests/fpfh.rs` `time_feature_matching`, before and after the change).

use crate::geometry::fpfh::{Histogram, FPFH_BINS};
use crate::registration::nearest::{nearest_both_ways, Metric};

/// With fewer mutual matches than this, Open3D falls back to the one-way matches (3 x ransac_n).
pub const MIN_MUTUAL: usize = 9;

/// Index pairs (i in `src`, j in `dst`) of mutual nearest neighbours in feature space, in the
/// order of i; when fewer than [`MIN_MUTUAL`] are mutual, every source point's nearest
/// neighbour instead (Open3D's fallback). Empty when either side is.
pub fn mutual_matches(src: &[Histogram], dst: &[Histogram]) -> Vec<(usize, usize)> {
    let found = nearest_both_ways(src.as_flattened(), dst.as_flattened(), FPFH_BINS, Metric::SquaredDistance);
    let mutual: Vec<(usize, usize)> = found.mutual().map(|(i, j, _)| (i, j)).collect();
    if mutual.len() >= MIN_MUTUAL {
        mutual
    } else {
        found.forward.into_iter().map(|(j, _)| j).enumerate().collect()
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
