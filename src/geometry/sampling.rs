//! Point sampling: voxel-grid averaging and farthest point sampling (FPS).
//!
//! FPS follows the rule shared with the Python package (`imlove.indices`): start at index 0,
//! keep each point's smallest squared f32 distance to the chosen set, pick the largest next,
//! ties to the lowest index.

use std::collections::HashMap;

use crate::geometry::cloud::PointCloud;

/// Averages the points (and colours) falling in each cube of side `voxel`. Voxels appear in the
/// order of their first point, so the result is deterministic. `voxel <= 0` returns a copy.
pub fn voxel_downsample(cloud: &PointCloud, voxel: f32) -> PointCloud {
    if voxel <= 0.0 || cloud.is_empty() {
        return cloud.clone();
    }
    let inv = 1.0 / voxel as f64;
    let mut slot: HashMap<(i64, i64, i64), usize> = HashMap::with_capacity(cloud.len() / 4 + 1);
    let mut sums: Vec<([f64; 3], [u32; 3], u32)> = Vec::new();
    for (i, p) in cloud.points.iter().enumerate() {
        let key = ((p[0] as f64 * inv).floor() as i64, (p[1] as f64 * inv).floor() as i64, (p[2] as f64 * inv).floor() as i64);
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
pub fn farthest_point_sampling_from(points: &[[f32; 3]], m: usize, start: usize) -> Vec<usize> {
    let n = points.len();
    if m >= n {
        return (0..n).collect();
    }
    let mut chosen = Vec::with_capacity(m);
    if m == 0 {
        return chosen;
    }
    // Coordinates in three arrays and the scan in lanes of LANES points, each lane keeping its
    // own farthest point (the first of equals), so the loop vectorises; the lanes' winners are
    // then compared (ties: the lower index), which picks what one sequential scan would.
    let axis = |k: usize| points.iter().map(|p| p[k]).collect::<Vec<f32>>();
    let (xs, ys, zs) = (axis(0), axis(1), axis(2));
    let mut best = vec![f32::INFINITY; n];
    let mut current = start % n;
    let whole = n - n % LANES;
    for _ in 0..m {
        chosen.push(current);
        let c = points[current];
        let mut lane_d = [-1.0f32; LANES];
        let mut lane_i = [0u32; LANES];
        let lanes = xs.chunks_exact(LANES).zip(ys.chunks_exact(LANES)).zip(zs.chunks_exact(LANES)).zip(best.chunks_exact_mut(LANES));
        for (chunk, (((x, y), z), bs)) in lanes.enumerate() {
            let base = (chunk * LANES) as u32;
            for l in 0..LANES {
                let (dx, dy, dz) = (x[l] - c[0], y[l] - c[1], z[l] - c[2]);
                let d = dx * dx + dy * dy + dz * dz;
                let b = if d < bs[l] { d } else { bs[l] };
                bs[l] = b;
                let further = b > lane_d[l];
                lane_d[l] = if further { b } else { lane_d[l] };
                lane_i[l] = if further { base + l as u32 } else { lane_i[l] };
            }
        }
        let (mut next, mut next_d) = (0usize, -1.0f32);
        for l in 0..LANES {
            let (d, i) = (lane_d[l], lane_i[l] as usize);
            if d > next_d || (d == next_d && i < next) {
                (next, next_d) = (i, d);
            }
        }
        for (i, b) in best.iter_mut().enumerate().skip(whole) {
            *b = b.min(dist_sq(&points[i], &c));
            if *b > next_d {
                (next, next_d) = (i, *b);
            }
        }
        current = next;
    }
    chosen
}

/// Points per lane group of [`farthest_point_sampling_from`]'s scan.
const LANES: usize = 16;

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
    fn lane_scan_picks_what_the_sequential_scan_picks() {
        let mut rng = crate::rng::Rng::new(7);
        // Random points, and a grid full of equal distances (ties decide every pick).
        let random: Vec<[f32; 3]> = (0..1003).map(|_| [0, 1, 2].map(|_| rng.range(-1.0, 1.0) as f32)).collect();
        let grid: Vec<[f32; 3]> = (0..21 * 21).map(|i| [(i % 21) as f32 * 0.1, (i / 21) as f32 * 0.1, 0.0]).collect();
        for (pts, m, start) in [(&random, 200, 0), (&random, 1002, 5), (&grid, 100, 3), (&grid, 440, 0)] {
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
