//! The nearest point within a fixed radius, on a uniform grid of cubes with that side: a query
//! looks in the 27 cubes around its own, so one that has no point near it (most of a low-overlap
//! pair's points under any candidate) costs a few array reads instead of a tree descent.
//!
//! The answer is the nearest point by [`dist_sq`] with the squared distance at most the radius
//! squared, ties to the lower index: what [`NeighbourIndex::nearest`] gives whenever that point
//! lies within the radius.
//!
//! [`NeighbourIndex::nearest`]: crate::geometry::neighbours::NeighbourIndex::nearest

use crate::geometry::neighbours::NeighbourIndex;
use crate::geometry::sampling::{bounding_box, dist_sq};

/// The nearest point within a radius: on a [`RadiusGrid`] where one fits the points, else by
/// their k-d tree.
pub enum NearestWithin<'a> {
    Grid(RadiusGrid<'a>),
    Tree { index: NeighbourIndex<'a>, radius_sq: f32 },
}

impl<'a> NearestWithin<'a> {
    pub fn new(points: &'a [[f32; 3]], radius: f32) -> NearestWithin<'a> {
        match RadiusGrid::new(points, radius) {
            Some(grid) => NearestWithin::Grid(grid),
            None => NearestWithin::Tree { index: NeighbourIndex::new(points), radius_sq: radius * radius },
        }
    }

    /// The nearest point to `q` with its squared distance, where that is at most the radius
    /// squared.
    pub fn nearest(&self, q: &[f32; 3]) -> Option<(usize, f32)> {
        match self {
            NearestWithin::Grid(g) => g.nearest_within(q),
            NearestWithin::Tree { index, radius_sq } => index.nearest(q).filter(|&(_, d)| d <= *radius_sq),
        }
    }
}

/// Above this many cubes per point (a cloud spread far wider than its points fill) the grid is
/// not built ([`RadiusGrid::new`]; [`NearestWithin`] then keeps the tree).
const MAX_CELLS_PER_POINT: usize = 64;

/// Points sorted into the cubes of a grid over their bounding box.
pub struct RadiusGrid<'a> {
    points: &'a [[f32; 3]],
    radius_sq: f32,
    inv_side: f32,
    origin: [f32; 3],
    dims: [usize; 3],
    /// Per cube (x fastest), where its points start in `order`; one more entry at the end.
    starts: Vec<u32>,
    /// Point indices, cube by cube, ascending within each cube.
    order: Vec<u32>,
}

impl<'a> RadiusGrid<'a> {
    /// Indexes the finite `points` for queries within `radius` (> 0). `None` where the grid
    /// would hold more than [`MAX_CELLS_PER_POINT`] cubes per point (a few far outliers
    /// stretching the box): the caller keeps its tree.
    pub fn new(points: &'a [[f32; 3]], radius: f32) -> Option<RadiusGrid<'a>> {
        if points.is_empty() || radius.is_nan() || radius <= 0.0 || points.len() >= u32::MAX as usize {
            return None;
        }
        let (lo, hi) = bounding_box(points);
        // A side a little longer than the radius, so that rounding cannot put a point within the
        // radius two cubes away.
        let inv_side = 1.0 / (radius * (1.0 + 1e-4));
        let mut dims = [0usize; 3];
        for k in 0..3 {
            let span = ((hi[k] - lo[k]) * inv_side).floor();
            if !span.is_finite() {
                return None;
            }
            dims[k] = span as usize + 1;
        }
        let cells = dims.iter().try_fold(1usize, |a, &d| a.checked_mul(d))?;
        if cells > MAX_CELLS_PER_POINT.saturating_mul(points.len()).max(1024) {
            return None;
        }
        let mut grid = RadiusGrid { points, radius_sq: radius * radius, inv_side, origin: lo, dims, starts: Vec::new(), order: Vec::new() };
        let cell_of: Vec<u32> = points.iter().map(|p| grid.cell(&grid.coords(p).expect("a point lies in its own box")) as u32).collect();
        let mut starts = vec![0u32; cells + 1];
        for &c in &cell_of {
            starts[c as usize + 1] += 1;
        }
        for c in 0..cells {
            starts[c + 1] += starts[c];
        }
        let mut next = starts.clone();
        let mut order = vec![0u32; points.len()];
        for (i, &c) in cell_of.iter().enumerate() {
            order[next[c as usize] as usize] = i as u32;
            next[c as usize] += 1;
        }
        (grid.starts, grid.order) = (starts, order);
        Some(grid)
    }

    /// The cube coordinates of `q`, which may lie one cube outside the box on each side; `None`
    /// further out (nothing there is within the radius of a point).
    fn coords(&self, q: &[f32; 3]) -> Option<[isize; 3]> {
        let mut c = [0isize; 3];
        for k in 0..3 {
            let x = ((q[k] - self.origin[k]) * self.inv_side).floor();
            if !(x >= -1.0 && x <= self.dims[k] as f32) {
                return None;
            }
            c[k] = x as isize;
        }
        Some(c)
    }

    fn cell(&self, c: &[isize; 3]) -> usize {
        (c[0] as usize) + self.dims[0] * ((c[1] as usize) + self.dims[1] * (c[2] as usize))
    }

    /// The nearest point to `q` within the radius: (index, squared distance), ties to the lower
    /// index; `None` when no point is that near.
    pub fn nearest_within(&self, q: &[f32; 3]) -> Option<(usize, f32)> {
        let c = self.coords(q)?;
        // The cubes next to c's (and c's own) that lie in the grid, per axis.
        let (lo, hi) = ([0, 1, 2].map(|k| (c[k] - 1).max(0)), [0, 1, 2].map(|k| (c[k] + 1).min(self.dims[k] as isize - 1)));
        let mut best: Option<(usize, f32)> = None;
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                // The cubes lo[0]..=hi[0] of a row are consecutive in `order`.
                let row = self.cell(&[0, y, z]);
                let (a, b) = (self.starts[row + lo[0] as usize] as usize, self.starts[row + hi[0] as usize + 1] as usize);
                for &i in &self.order[a..b] {
                    let d = dist_sq(q, &self.points[i as usize]);
                    let nearer = match best {
                        None => d <= self.radius_sq,
                        Some((j, bd)) => d < bd || (d == bd && (i as usize) < j),
                    };
                    if nearer {
                        best = Some((i as usize, d));
                    }
                }
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// The nearest within `radius` by a plain scan (ties to the lower index).
    fn scan(points: &[[f32; 3]], q: &[f32; 3], radius: f32) -> Option<(usize, f32)> {
        let mut best: Option<(usize, f32)> = None;
        for (i, p) in points.iter().enumerate() {
            let d = dist_sq(q, p);
            if d <= radius * radius && best.is_none_or(|(_, b)| d < b) {
                best = Some((i, d));
            }
        }
        best
    }

    #[test]
    fn finds_what_a_scan_finds_within_the_radius_and_the_tree_finds_there() {
        let mut rng = Rng::new(11);
        // A noisy surface (two walls), and queries near it, on it, far off and outside the box.
        let pts: Vec<[f32; 3]> = (0..3000)
            .map(|i| {
                let (u, v) = (rng.range(0.0, 2.0) as f32, rng.range(0.0, 1.5) as f32);
                let e = rng.range(-0.01, 0.01) as f32;
                if i % 2 == 0 {
                    [u, v, 3.0 + e]
                } else {
                    [e, v, 1.0 + u]
                }
            })
            .collect();
        let tree = NeighbourIndex::new(&pts);
        for radius in [0.075f32, 0.3] {
            let grid = RadiusGrid::new(&pts, radius).expect("a compact cloud");
            for k in 0..2000 {
                let q = if k % 4 == 0 { pts[k] } else { [0, 1, 2].map(|_| rng.range(-0.5, 3.5) as f32) };
                let found = grid.nearest_within(&q);
                assert_eq!(found, scan(&pts, &q, radius), "query {q:?}");
                let (j, d) = tree.nearest(&q).unwrap();
                assert_eq!(found.is_some(), d <= radius * radius);
                if let Some((i, e)) = found {
                    assert_eq!((i, e), (j, d));
                }
            }
        }
    }

    #[test]
    fn ties_go_to_the_lower_index_and_edges_of_the_box_are_searched() {
        // A grid of points 0.1 apart: a query at the centre of four is equally near all four.
        let pts: Vec<[f32; 3]> = (0..25).map(|i| [(i % 5) as f32 * 0.125, (i / 5) as f32 * 0.125, 0.0]).collect();
        let grid = RadiusGrid::new(&pts, 0.125).unwrap();
        let q = [0.0625, 0.0625, 0.0];
        assert_eq!(grid.nearest_within(&q), scan(&pts, &q, 0.125));
        assert_eq!(grid.nearest_within(&q).unwrap().0, 0);
        // Just outside the box, within the radius of a corner; and beyond it.
        assert_eq!(grid.nearest_within(&[-0.1, 0.0, 0.0]).map(|x| x.0), Some(0));
        assert_eq!(grid.nearest_within(&[0.5, 0.5, 0.12]).map(|x| x.0), Some(24));
        assert_eq!(grid.nearest_within(&[-0.2, 0.0, 0.0]), None);
        assert_eq!(grid.nearest_within(&[f32::NAN, 0.0, 0.0]), None);
    }

    #[test]
    fn a_box_far_wider_than_its_points_is_not_gridded() {
        let pts = vec![[0.0f32; 3], [1000.0, 1000.0, 1000.0]];
        assert!(RadiusGrid::new(&pts, 0.05).is_none());
        assert!(RadiusGrid::new(&[], 0.05).is_none());
        assert!(RadiusGrid::new(&pts, 0.0).is_none());
        // The tree then answers, within the radius only.
        let near = NearestWithin::new(&pts, 0.05);
        assert!(matches!(near, NearestWithin::Tree { .. }));
        assert_eq!(near.nearest(&[0.01, 0.0, 0.0]), Some((0, 0.01 * 0.01)));
        assert_eq!(near.nearest(&[0.1, 0.0, 0.0]), None);
    }
}
