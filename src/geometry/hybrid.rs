//! Open3D's hybrid neighbour search (`KDTreeSearchParamHybrid(radius, max_nn)`): the `max_nn`
//! nearest points, of which those strictly closer than `radius` are kept, nearest first. In f64,
//! as Open3D searches, so that a point on the radius falls on the same side as there.

use std::num::NonZero;

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;

/// The search rule: at most `max_nn` nearest neighbours, each at distance `< radius`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HybridSearch {
    /// Metres.
    pub radius: f64,
    pub max_nn: usize,
}

impl HybridSearch {
    /// Whether every neighbour under `self` is among those under `wider` (a radius and a count
    /// no larger), so that [`narrowed`] reads them off a search under `wider`.
    pub fn within(&self, wider: &HybridSearch) -> bool {
        self.radius <= wider.radius && self.max_nn <= wider.max_nn
    }
}

/// One neighbour found by [`HybridIndex::search`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Neighbour {
    pub index: usize,
    /// Squared distance to the query (f64).
    pub distance2: f64,
}

/// A k-d tree over a fixed set of f64 points, answering hybrid searches.
pub struct HybridIndex<'a> {
    points: &'a [[f64; 3]],
    tree: Option<ImmutableKdTree<f64, 3>>,
}

impl<'a> HybridIndex<'a> {
    /// Indexes `points` (which must be finite). An empty set gives an index that finds nothing.
    pub fn new(points: &'a [[f64; 3]]) -> Self {
        let tree = if points.is_empty() { None } else { ImmutableKdTree::new_from_slice(points).ok() };
        HybridIndex { points, tree }
    }

    /// The neighbours of `q` under `rule`, ascending squared distance (ties: lower index first).
    /// When `q` is an indexed point it comes first, at distance 0, as in Open3D.
    pub fn search(&self, q: &[f64; 3], rule: &HybridSearch) -> Vec<Neighbour> {
        let Some(tree) = self.tree.as_ref() else { return Vec::new() };
        let k = rule.max_nn.min(self.points.len());
        if k == 0 || rule.radius.is_nan() || rule.radius <= 0.0 {
            return Vec::new();
        }
        // A few more than k so that ties at the k-th distance resolve by index.
        let Some(ask) = NonZero::new((k + 4).min(self.points.len())) else { return Vec::new() };
        // Bounded by the radius, so that sparse regions stop the descent early; points on the
        // radius are found (inclusive bound) and dropped below, as before the bound.
        let r2 = rule.radius * rule.radius;
        let found = tree.query(q).nearest_n::<SquaredEuclidean<f64>>(ask).within(r2).execute();
        let mut out: Vec<Neighbour> =
            found.iter().map(|r| Neighbour { index: r.item as usize, distance2: dist2(q, &self.points[r.item as usize]) }).collect();
        out.sort_by(|a, b| a.distance2.total_cmp(&b.distance2).then(a.index.cmp(&b.index)));
        out.truncate(k);
        out.retain(|n| n.distance2 < r2);
        out
    }

    /// [`search`](Self::search) from every indexed point, in parallel.
    pub fn search_all(&self, rule: &HybridSearch) -> Vec<Vec<Neighbour>> {
        self.points.par_iter().map(|p| self.search(p, rule)).collect()
    }
}

/// The neighbours under `rule` among `wider`, the neighbours a search found under a rule that
/// `rule` is [`within`](HybridSearch::within): its first `max_nn`, strictly inside the radius.
pub fn narrowed<'n>(wider: &'n [Neighbour], rule: &HybridSearch) -> impl Iterator<Item = &'n Neighbour> {
    let r2 = rule.radius * rule.radius;
    wider.iter().take(rule.max_nn).filter(move |n| n.distance2 < r2)
}

/// Squared Euclidean distance in f64, summed in x, y, z order.
#[inline]
pub fn dist2(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let (dx, dy, dz) = (a[0] - b[0], a[1] - b[1], a[2] - b[2]);
    dx * dx + dy * dy + dz * dz
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_at_most_max_nn_strictly_inside_the_radius() {
        let pts: Vec<[f64; 3]> = (0..10).map(|i| [i as f64, 0.0, 0.0]).collect();
        let idx = HybridIndex::new(&pts);
        let rule = HybridSearch { radius: 3.0, max_nn: 100 };
        let got: Vec<usize> = idx.search(&pts[0], &rule).iter().map(|n| n.index).collect();
        // Point 3 lies on the radius: not strictly inside.
        assert_eq!(got, vec![0, 1, 2]);
        let rule = HybridSearch { radius: 10.0, max_nn: 4 };
        let got: Vec<usize> = idx.search(&pts[5], &rule).iter().map(|n| n.index).collect();
        assert_eq!(got, vec![5, 4, 6, 3], "max_nn nearest, ties to the lower index");
    }

    #[test]
    fn a_narrower_rule_is_read_off_a_wider_search() {
        let mut rng = crate::rng::Rng::new(5);
        let pts: Vec<[f64; 3]> = (0..2000).map(|_| [rng.range(0.0, 1.0), rng.range(0.0, 1.0), rng.range(0.0, 0.1)]).collect();
        let (wide, narrow) = (HybridSearch { radius: 0.25, max_nn: 100 }, HybridSearch { radius: 0.1, max_nn: 30 });
        assert!(narrow.within(&wide) && !wide.within(&narrow));
        let index = HybridIndex::new(&pts);
        let mut capped = 0;
        for (q, found) in pts.iter().zip(index.search_all(&wide)) {
            let read: Vec<Neighbour> = narrowed(&found, &narrow).copied().collect();
            assert_eq!(read, index.search(q, &narrow));
            capped += usize::from(read.len() == narrow.max_nn);
        }
        assert!(capped > 100, "the narrow rule's count binds often ({capped} points), not only its radius");
    }

    #[test]
    fn empty_input_and_bad_rules_find_nothing() {
        let empty: Vec<[f64; 3]> = Vec::new();
        assert!(HybridIndex::new(&empty).search(&[0.0; 3], &HybridSearch { radius: 1.0, max_nn: 5 }).is_empty());
        let pts = vec![[0.0; 3], [0.1, 0.0, 0.0]];
        let idx = HybridIndex::new(&pts);
        assert!(idx.search(&pts[0], &HybridSearch { radius: 0.0, max_nn: 5 }).is_empty());
        assert!(idx.search(&pts[0], &HybridSearch { radius: f64::NAN, max_nn: 5 }).is_empty());
        assert!(idx.search(&pts[0], &HybridSearch { radius: 1.0, max_nn: 0 }).is_empty());
    }
}
