//! Point sampling: voxel-grid averaging and farthest point sampling (FPS).
//!
//! FPS follows the rule shared with the Python package (`imlove.indices`): start at index 0,
//! keep each point's smallest squared f32 distance to the chosen set, pick the largest next,
//! ties to the lowest index.

use rustc_hash::FxHashMap;

use crate::cpu::avx2_where_present;
use crate::geometry::cloud::PointCloud;

/// Where a voxel grid's cubes lie: their corners at (k − shift) sides along x, y and z for every
/// integer k. Which points share a cube depends on it, and with them every result computed on
/// the averages.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct GridShift(pub [f64; 3]);

impl GridShift {
    /// The grid with a corner at the origin.
    pub const NONE: GridShift = GridShift([0.0; 3]);
}

/// Averages the points (and colours) falling in each cube of side `voxel`, on the grid with a
/// corner at the origin. Voxels appear in the order of their first point, so the result is
/// deterministic. `voxel <= 0` returns a copy.
pub fn voxel_downsample(cloud: &PointCloud, voxel: f32) -> PointCloud {
    voxel_downsample_shifted(cloud, voxel, GridShift::NONE)
}

/// [`voxel_downsample`] on the grid shifted by `shift`.
pub fn voxel_downsample_shifted(cloud: &PointCloud, voxel: f32, shift: GridShift) -> PointCloud {
    if voxel <= 0.0 || cloud.is_empty() {
        return cloud.clone();
    }
    let inv = 1.0 / voxel as f64;
    let off = shift.0;
    // The map only finds each voxel's slot (the slots are in first-point order), so a fast hash
    // serves: the keys are voxel coordinates, not an adversary's.
    let mut slot: FxHashMap<(i64, i64, i64), usize> = FxHashMap::with_capacity_and_hasher(cloud.len() / 4 + 1, Default::default());
    let mut sums: Vec<([f64; 3], [u32; 3], u32)> = Vec::new();
    for (i, p) in cloud.points.iter().enumerate() {
        let key = (
            (p[0] as f64 * inv + off[0]).floor() as i64,
            (p[1] as f64 * inv + off[1]).floor() as i64,
            (p[2] as f64 * inv + off[2]).floor() as i64,
        );
        let s = *slot.entry(key).or_insert_with(|| {
            sums.push(([0.0; 3], [0; 3], 0));
            sums.len() - 1
        });
        let e = &mut sums[s];
        for (sum, &x) in e.0.iter_mut().zip(p) {
            *sum += x as f64;
        }
        if let Some(c) = &cloud.colors {
            for (sum, &x) in e.1.iter_mut().zip(&c[i]) {
                *sum += x as u32;
            }
        }
        e.2 += 1;
    }
    let points = sums
        .iter()
        .map(|(s, _, n)| {
            let n = *n as f64;
            [(s[0] / n) as f32, (s[1] / n) as f32, (s[2] / n) as f32]
        })
        .collect();
    let colors =
        cloud.colors.as_ref().map(|_| sums.iter().map(|(_, c, n)| [(c[0] / n) as u8, (c[1] / n) as u8, (c[2] / n) as u8]).collect());
    PointCloud { points, colors }
}

/// Squared Euclidean distance in f32, summed in x, y, z order (the shared rule).
#[inline]
pub fn dist_sq(a: &[f32; 3], b: &[f32; 3]) -> f32 {
    let dx = a[0] - b[0];
    let dy = a[1] - b[1];
    let dz = a[2] - b[2];
    dx * dx + dy * dy + dz * dz
}

/// Squared Euclidean distance in f64, summed in x, y, z order: the one distance the pipeline's
/// residuals, inlier tests and edge lengths use.
#[inline]
pub fn dist_sq64(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
}

/// Indices of `m` points chosen by farthest point sampling from point 0 (all indices, in order,
/// when `m >= points.len()`).
pub fn farthest_point_sampling(points: &[[f32; 3]], m: usize) -> Vec<usize> {
    farthest_point_sampling_from(points, m, 0)
}

/// Farthest point sampling from point `start` (taken modulo the cloud size); ties go to the
/// lowest index.
///
/// The picks are exactly those of the plain scan (each point keeps its smallest squared distance
/// to the chosen points, the largest is next), found faster: the points are cut into blocks of
/// neighbours (along a Z-order curve), and a block whose bounding box is farther from the new
/// point than every distance it holds is skipped, since none of its distances can shrink. Late
/// picks touch only the blocks around them.
pub fn farthest_point_sampling_from(points: &[[f32; 3]], m: usize, start: usize) -> Vec<usize> {
    let n = points.len();
    if m >= n {
        return (0..n).collect();
    }
    let mut chosen = Vec::with_capacity(m);
    if m == 0 {
        return chosen;
    }
    let mut blocks = FpsBlocks::new(points);
    let mut current = start % n;
    for _ in 0..m {
        chosen.push(current);
        current = blocks.add(&points[current]);
    }
    chosen
}

/// Points per block of [`FpsBlocks`].
const BLOCK: usize = 64;

/// The state of farthest point sampling in blocks: the points in Z-order with their original
/// indices, each point's smallest squared distance to the chosen set, and per block its bounding
/// box and its farthest point (the largest distance, the lowest original index among equals).
struct FpsBlocks {
    pts: Vec<[f32; 3]>,
    index: Vec<u32>,
    best: Vec<f32>,
    boxes: Vec<([f32; 3], [f32; 3])>,
    far: Vec<(f32, u32)>,
}

impl FpsBlocks {
    fn new(points: &[[f32; 3]]) -> FpsBlocks {
        let mut order: Vec<u32> = (0..points.len() as u32).collect();
        let key = z_order_keys(points);
        order.sort_by_key(|&i| (key[i as usize], i));
        let pts: Vec<[f32; 3]> = order.iter().map(|&i| points[i as usize]).collect();
        let boxes = pts.chunks(BLOCK).map(bounding_box).collect();
        let far = order.chunks(BLOCK).map(|c| (f32::INFINITY, *c.iter().min().expect("blocks are not empty"))).collect();
        FpsBlocks { best: vec![f32::INFINITY; pts.len()], pts, index: order, boxes, far }
    }

    /// Adds the point `c` to the chosen set; returns the (original) index of the farthest point.
    fn add(&mut self, c: &[f32; 3]) -> usize {
        add_to_blocks(self, c)
    }
}

avx2_where_present! {
    /// [`FpsBlocks::add`] on its parts (wide where the CPU allows, the same picks).
    fn add_to_blocks(s: &mut FpsBlocks, c: &[f32; 3]) -> usize {
        let mut next = (-1.0f32, u32::MAX);
        for (b, (lo, hi)) in s.boxes.iter().enumerate() {
            // The nearest the box can be to c (a lower bound of every distance in it, kept below
            // the computed distances with a margin for rounding); no distance there can shrink
            // when even that is larger than the block's largest.
            let gap = [0, 1, 2].map(|k| (lo[k] - c[k]).max(c[k] - hi[k]).max(0.0));
            let near = gap[0] * gap[0] + gap[1] * gap[1] + gap[2] * gap[2];
            if near <= s.far[b].0 * (1.0 + 1e-5) {
                let (start, end) = (b * BLOCK, ((b + 1) * BLOCK).min(s.pts.len()));
                let mut block_far = (-1.0f32, u32::MAX);
                for k in start..end {
                    let d = s.best[k].min(dist_sq(&s.pts[k], c));
                    s.best[k] = d;
                    block_far = farther(block_far, (d, s.index[k]));
                }
                s.far[b] = block_far;
            }
            next = farther(next, s.far[b]);
        }
        next.1 as usize
    }
}

/// The farther of two (squared distance, index) candidates; equals go to the lower index.
fn farther(a: (f32, u32), b: (f32, u32)) -> (f32, u32) {
    if b.0 > a.0 || (b.0 == a.0 && b.1 < a.1) {
        b
    } else {
        a
    }
}

/// The smallest and largest coordinate on each axis.
pub(crate) fn bounding_box(points: &[[f32; 3]]) -> ([f32; 3], [f32; 3]) {
    let lo = [0, 1, 2].map(|k| points.iter().map(|p| p[k]).fold(f32::INFINITY, f32::min));
    let hi = [0, 1, 2].map(|k| points.iter().map(|p| p[k]).fold(f32::NEG_INFINITY, f32::max));
    (lo, hi)
}

/// Z-order (Morton) keys of the points on a 1024-cell grid per axis over their bounding box.
fn z_order_keys(points: &[[f32; 3]]) -> Vec<u32> {
    let (lo, hi) = bounding_box(points);
    let cell = |p: &[f32; 3], k: usize| {
        let span = (hi[k] - lo[k]).max(f32::MIN_POSITIVE);
        (((p[k] - lo[k]) / span * 1023.0) as u32).min(1023)
    };
    let spread = |mut x: u32| {
        // the 10 bits of x, two zero bits between each
        x = (x | (x << 16)) & 0x030000FF;
        x = (x | (x << 8)) & 0x0300F00F;
        x = (x | (x << 4)) & 0x030C30C3;
        (x | (x << 2)) & 0x09249249
    };
    points.iter().map(|p| spread(cell(p, 0)) | (spread(cell(p, 1)) << 1) | (spread(cell(p, 2)) << 2)).collect()
}

/// The plain sequential scan that [`farthest_point_sampling_from`] must agree with (tests).
#[cfg(test)]
fn farthest_point_sampling_sequential(points: &[[f32; 3]], m: usize, start: usize) -> Vec<usize> {
    let n = points.len();
    let mut chosen = Vec::with_capacity(m);
    let mut best = vec![f32::INFINITY; n];
    let mut current = start % n;
    for _ in 0..m.min(n) {
        chosen.push(current);
        let c = points[current];
        let (mut next, mut next_d) = (0usize, -1.0f32);
        for (i, (p, b)) in points.iter().zip(best.iter_mut()).enumerate() {
            *b = b.min(dist_sq(p, &c));
            if *b > next_d {
                (next, next_d) = (i, *b);
            }
        }
        current = next;
    }
    chosen
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_scan_picks_what_the_sequential_scan_picks() {
        let mut rng = crate::rng::Rng::new(7);
        // Random points, a grid full of equal distances (ties decide every pick), a room-like
        // surface of 20k points (two walls and a floor, as a depth frame sees them) with repeats.
        let random: Vec<[f32; 3]> = (0..1003).map(|_| [0, 1, 2].map(|_| rng.range(-1.0, 1.0) as f32)).collect();
        let grid: Vec<[f32; 3]> = (0..21 * 21).map(|i| [(i % 21) as f32 * 0.1, (i / 21) as f32 * 0.1, 0.0]).collect();
        let mut room: Vec<[f32; 3]> = (0..20_000)
            .map(|i| {
                let (u, v) = (rng.range(0.0, 3.0) as f32, rng.range(0.0, 2.5) as f32);
                match i % 3 {
                    0 => [u, v, 4.0],
                    1 => [0.0, v, 1.0 + u],
                    _ => [u, 2.5, 1.0 + v],
                }
            })
            .collect();
        room.extend_from_within(..500);
        for (pts, m, start) in
            [(&random, 200, 0), (&random, 1002, 5), (&grid, 100, 3), (&grid, 440, 0), (&room, 1024, 0), (&room, 1024, 7777)]
        {
            assert_eq!(farthest_point_sampling_from(pts, m, start), farthest_point_sampling_sequential(pts, m, start));
        }
    }

    #[test]
    fn voxel_grid_averages_points_and_colours() {
        let cloud = PointCloud::with_colors(
            vec![[0.01, 0.01, 0.01], [0.03, 0.03, 0.03], [1.0, 1.0, 1.0]],
            vec![[0, 0, 0], [100, 200, 50], [9, 9, 9]],
        );
        let v = voxel_downsample(&cloud, 0.1);
        assert_eq!(v.len(), 2);
        assert!((v.points[0][0] - 0.02).abs() < 1e-6);
        assert_eq!(v.colors.unwrap()[0], [50, 100, 25]);
    }

    #[test]
    fn a_shifted_grid_joins_points_the_grid_at_the_origin_keeps_apart() {
        // 0.08 and 0.12 lie on either side of the plane x = 0.1; shifted by half a side, the cube
        // [0.05, 0.15) holds both. y and z shifted by a quarter keep them in one cube.
        let cloud = PointCloud::new(vec![[0.08, 0.01, 0.01], [0.12, 0.01, 0.01]]);
        assert_eq!(voxel_downsample(&cloud, 0.1).len(), 2);
        let shifted = voxel_downsample_shifted(&cloud, 0.1, GridShift([0.5, 0.25, 0.25]));
        assert_eq!(shifted.len(), 1);
        assert!((shifted.points[0][0] - 0.1).abs() < 1e-6);
        assert_eq!(voxel_downsample_shifted(&cloud, 0.1, GridShift::NONE).points, voxel_downsample(&cloud, 0.1).points);
    }

    #[test]
    fn fps_matches_a_brute_force_reference() {
        // Points on a line with a tie: from 0, the farthest is 4 (x=4); then both 1 and 3 ... 2 is
        // farthest from {0,4}; then ties between 1 and 3 go to the lower index.
        let pts: Vec<[f32; 3]> = (0..5).map(|i| [i as f32, 0.0, 0.0]).collect();
        assert_eq!(farthest_point_sampling(&pts, 4), vec![0, 4, 2, 1]);
        assert_eq!(farthest_point_sampling(&pts, 9), vec![0, 1, 2, 3, 4]);
        // Identical points: all distances 0, ties to the lowest index after the start.
        let same = vec![[1.0f32, 1.0, 1.0]; 4];
        assert_eq!(farthest_point_sampling(&same, 3), vec![0, 0, 0]);
    }

    #[test]
    fn fps_from_another_start_point() {
        let pts: Vec<[f32; 3]> = (0..5).map(|i| [i as f32, 0.0, 0.0]).collect();
        // From 2, points 0 and 4 are equally far: the lower index first; then 1 and 3 tie too.
        assert_eq!(farthest_point_sampling_from(&pts, 4, 2), vec![2, 0, 4, 1]);
        assert_eq!(farthest_point_sampling_from(&pts, 3, 7), vec![2, 0, 4], "start taken modulo the size");
        assert_eq!(farthest_point_sampling_from(&pts, 3, 0), farthest_point_sampling(&pts, 3));
    }
}
