//! Nearest-neighbour queries on 3D points, backed by a kiddo k-d tree.
//!
//! k-nearest results follow the rule shared with the Python package (`imlove.indices`):
//! ascending squared f32 distance, ties to the lower index, the query itself included when it
//! belongs to the indexed set.

use std::num::NonZero;

use kiddo::{ImmutableKdTree, SquaredEuclidean};

use crate::geometry::sampling::dist_sq;

/// A k-d tree over a fixed set of points.
pub struct NeighbourIndex<'a> {
    points: &'a [[f32; 3]],
    tree: Option<ImmutableKdTree<f32, 3>>,
}

impl<'a> NeighbourIndex<'a> {
    /// Indexes `points` (which must be finite). An empty set gives an index that finds nothing.
    pub fn new(points: &'a [[f32; 3]]) -> Self {
        let tree = if points.is_empty() { None } else { ImmutableKdTree::new_from_slice(points).ok() };
        NeighbourIndex { points, tree }
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The nearest indexed point to `q`: (index, squared distance).
    pub fn nearest(&self, q: &[f32; 3]) -> Option<(usize, f32)> {
        let tree = self.tree.as_ref()?;
        let r = tree.query(q).nearest_one::<SquaredEuclidean<f32>>().execute();
        let i = r.item as usize;
        Some((i, dist_sq(q, &self.points[i])))
    }

    /// Whether some indexed point lies within `radius` of `q`.
    pub fn has_within(&self, q: &[f32; 3], radius: f32) -> bool {
        matches!(self.nearest(q), Some((_, d)) if d <= radius * radius)
    }

    /// The `k` nearest indexed points to `q` (fewer when the set is smaller), by the shared rule.
    pub fn knn(&self, q: &[f32; 3], k: usize) -> Vec<usize> {
        let Some(tree) = self.tree.as_ref() else { return Vec::new() };
        let k = k.min(self.points.len());
        let Some(kk) = NonZero::new(k) else { return Vec::new() };
        // Ask for a few more than k so that ties at the k-th distance resolve by index.
        let extra = NonZero::new((k + 4).min(self.points.len())).unwrap_or(kk);
        let found = tree.query(q).nearest_n::<SquaredEuclidean<f32>>(extra).execute();
        let mut cand: Vec<(f32, usize)> = found.iter().map(|r| (dist_sq(q, &self.points[r.item as usize]), r.item as usize)).collect();
        cand.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        if cand.len() > k && cand[k - 1].0 == cand[cand.len() - 1].0 {
            // The tie at the k-th distance may go on past what the tree returned: take every
            // point within that distance so that the lowest indices win.
            let r = cand[k - 1].0;
            let all = tree.query(q).within::<SquaredEuclidean<f32>>(r.next_up()).execute();
            cand = all.iter().map(|x| (dist_sq(q, &self.points[x.item as usize]), x.item as usize)).collect();
            cand.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        }
        cand.truncate(k);
        cand.into_iter().map(|(_, i)| i).collect()
    }
}

/// The median distance from a point of `points` to its nearest other point, over every
/// ⌈n / `sample`⌉-th point (about `sample` of them); `None` for fewer than two points.
pub fn median_spacing(points: &[[f32; 3]], sample: usize) -> Option<f64> {
    let index = NeighbourIndex::new(points);
    let step = points.len().div_ceil(sample.max(1)).max(1);
    let mut d: Vec<f64> =
        points.iter().step_by(step).filter_map(|p| index.knn(p, 2).get(1).map(|&j| dist_sq(p, &points[j]).sqrt() as f64)).collect();
    let k = d.len() / 2;
    (!d.is_empty()).then(|| *d.select_nth_unstable_by(k, f64::total_cmp).1)
}

/// Brute-force k nearest neighbours by the shared rule; the reference the tree is tested against.
pub fn knn_brute_force(points: &[[f32; 3]], q: &[f32; 3], k: usize) -> Vec<usize> {
    let mut cand: Vec<(f32, usize)> = points.iter().enumerate().map(|(i, p)| (dist_sq(q, p), i)).collect();
    cand.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    cand.truncate(k);
    cand.into_iter().map(|(_, i)| i).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg_points(n: usize, seed: u64) -> Vec<[f32; 3]> {
        let mut s = seed;
        let mut next = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 33) as f32) / (1u64 << 31) as f32
        };
        (0..n).map(|_| [next(), next(), next()]).collect()
    }

    #[test]
    fn knn_agrees_with_brute_force() {
        let pts = lcg_points(2000, 7);
        let idx = NeighbourIndex::new(&pts);
        for q in lcg_points(50, 99) {
            assert_eq!(idx.knn(&q, 16), knn_brute_force(&pts, &q, 16));
        }
        let (i, d) = idx.nearest(&pts[123]).unwrap();
        assert_eq!((i, d), (123, 0.0));
    }

    #[test]
    fn knn_ties_go_to_the_lower_index() {
        // A grid has many equal distances.
        let mut pts = Vec::new();
        for x in 0..6 {
            for y in 0..6 {
                pts.push([x as f32, y as f32, 0.0]);
            }
        }
        let idx = NeighbourIndex::new(&pts);
        for q in &pts {
            assert_eq!(idx.knn(q, 5), knn_brute_force(&pts, q, 5));
        }
    }

    #[test]
    fn empty_and_identical_sets_do_not_panic() {
        let empty: Vec<[f32; 3]> = Vec::new();
        let idx = NeighbourIndex::new(&empty);
        assert!(idx.nearest(&[0.0; 3]).is_none());
        assert!(idx.knn(&[0.0; 3], 3).is_empty());
        let same = vec![[1.0f32; 3]; 500];
        let idx = NeighbourIndex::new(&same);
        assert_eq!(idx.knn(&[1.0; 3], 3), vec![0, 1, 2]);
    }
}
