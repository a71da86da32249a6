//! Where a single-view cloud was seen from. A depth camera sees every point of its cloud inside
//! its field of view and none behind another, and it writes the cloud in its own frame (at the
//! origin, looking along +z). A cloud that was moved since (fused, exported, or turned by the
//! user) has lost that frame, and with it the side its surface normals face. [`sensor_pose`]
//! finds it again: the position that sees the most of the points and whose view of them fills a
//! rectangle best ([`ViewScore`]), the nearest such to the cloud, looking along the mean direction
//! of its points, then sharpened at its frustum edges (`crate::geometry::frustum_edges`), from it
//! and from further starts and their mirrors through the cloud's centroid, keeping the sharpened
//! pose whose outline lies most on its edge planes (`edge_support`). A scene
//! that looks alike from both sides (a wall, a desk) can put it behind the cloud; the pipeline
//! therefore also registers as given and keeps the more confident estimate
//! (`crate::pipeline::sensor_frame`).

use nalgebra::{Matrix2, Rotation3, SymmetricEigen, Vector3};
use rayon::prelude::*;

use crate::geometry::frustum_edges::{edge_support, refine_at_frustum_edges};
use crate::geometry::neighbours::median_spacing;
use crate::geometry::se3::{rigid, Rigid};

/// The widest angle (degrees) between a depth camera's axis and a point it sees: its diagonal
/// half field of view, with room to spare (Kinect-type sensors: about 35).
const HALF_FIELD_OF_VIEW_DEG: f64 = 50.0;

/// A direction bin is this many times the cloud's point spacing wide at the points' mean depth:
/// a surface facing the sensor puts several points in each, so that one surface behind another
/// meets it in the same bins.
const BIN_SPACINGS: f64 = 2.0;

/// A point is hidden when its bin holds a point nearer than it by more than this (metres) plus
/// [`HIDDEN_RELATIVE`] of its depth: a surface behind another, not the same surface seen aslant.
const HIDDEN_MARGIN: f64 = 0.15;
const HIDDEN_RELATIVE: f64 = 0.05;

/// The cloud is taken as in its sensor's frame when at least this fraction of its points is seen
/// from the origin looking along +z.
pub const SEEN_FROM_ORIGIN: f64 = 0.9;

/// The most points the search scores each position with (an even subsample of the cloud).
const SEARCH_POINTS: usize = 12000;

/// The points the cloud's spacing is measured on, and the spacing (metres) taken when it has too
/// few points to measure.
const SPACING_SAMPLE: usize = 500;
const DEFAULT_SPACING: f64 = 0.05;

/// The distances (metres) from the cloud's centroid at which positions are tried, along
/// [`SEARCH_DIRECTIONS`] directions, before the local refinement.
const SEARCH_DISTANCES: [f64; 6] = [0.75, 1.25, 1.75, 2.5, 3.5, 5.0];
const SEARCH_DIRECTIONS: usize = 200;

/// A position's score loses this per metre from the centroid, so that of the positions that see
/// as much (backing away along the view sees the same points) the nearest is kept.
const DISTANCE_PENALTY: f64 = 0.002;

/// The sensor sharpened at the frustum edges may see at most this fraction of the points less
/// than the one searched for.
const SHARPENED_SEEN_LOSS: f64 = 0.05;

/// The frustum edges are also tried from this many further positions of the search (the best in
/// distinct directions, at least [`STARTS_APART_DEG`] apart seen from the centroid) and from
/// their and the searched position's mirrors through the centroid (`with_mirrors`), each also
/// moved nearer the cloud along its view by [`NEARER_M`]: from behind its sensor a view sees all
/// it sees, so the search often ends 0.5-2 m behind it and 10-20 degrees off, too far for the
/// edges to fix.
const FURTHER_STARTS: usize = 6;
const STARTS_APART_DEG: f64 = 15.0;
const NEARER_M: [f64; 4] = [0.0, 0.5, 1.0, 1.5];

/// A cloud's sensor: where it was seen from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorPose {
    /// The sensor's frame in the cloud's (sensor → cloud): the sensor at its translation,
    /// looking along its +z, +y down as a depth camera writes.
    pub pose: Rigid,
    /// The fraction of the cloud's points seen from it.
    pub seen: f64,
    /// Whether it was searched for (the cloud was not seen from the origin), else the identity.
    pub estimated: bool,
}

/// The sensor of a single-view cloud: the identity when at least [`SEEN_FROM_ORIGIN`] of the points
/// are seen from the origin looking along +z (the cloud is in its sensor's frame), else the
/// position of the best [`ViewScore::total`] (the nearest of equals) looking along the mean
/// direction of its points: 200 directions at 6 distances from the centroid, then steps along the
/// axes; that pose and ([`FURTHER_STARTS`] and their and its mirrors) × [`NEARER_M`] further
/// ones then sharpened where the cloud's frustum edges meet ([`refine_at_frustum_edges`]), and
/// of those the edges fix the one with the most outline on its edge planes ([`edge_support`]; of
/// equals the searched one's) kept.
/// For a cloud that is no single view (a fused fragment) it is the position that sees the most of
/// it; its `seen` says how much.
pub fn sensor_pose(points: &[[f32; 3]]) -> SensorPose {
    let stride = points.len().div_ceil(SEARCH_POINTS).max(1);
    let sample: Vec<[f32; 3]> = points.iter().step_by(stride).copied().collect();
    if sample.is_empty() {
        return SensorPose { pose: Rigid::identity(), seen: 0.0, estimated: false };
    }
    let pts: Vec<Vector3<f64>> = sample.iter().map(|p| Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64)).collect();
    let spacing = median_spacing(&sample, SPACING_SAMPLE).unwrap_or(DEFAULT_SPACING);
    let at_origin = view_score(&pts, spacing, &Vector3::zeros(), &Vector3::z()).seen;
    if at_origin >= SEEN_FROM_ORIGIN {
        return SensorPose { pose: Rigid::identity(), seen: at_origin, estimated: false };
    }
    let centroid = pts.iter().sum::<Vector3<f64>>() / pts.len() as f64;
    let score = |c: &Vector3<f64>| {
        let axis = mean_direction(&pts, c);
        view_score(&pts, spacing, c, &axis).total() - DISTANCE_PENALTY * (c - centroid).norm()
    };
    let starts: Vec<Vector3<f64>> =
        fibonacci_sphere(SEARCH_DIRECTIONS).into_iter().flat_map(|u| SEARCH_DISTANCES.map(|r| centroid + u * r)).collect();
    let scored: Vec<f64> = starts.par_iter().map(score).collect();
    let best = (0..starts.len()).fold(0, |b, i| if scored[i] > scored[b] { i } else { b });
    let (mut c, mut s) = (starts[best], scored[best]);
    // Local refinement: steps along the axes, halved when none improves.
    let mut step = 0.4;
    while step > 0.02 {
        let moves: Vec<Vector3<f64>> = (0..3).flat_map(|k| [1.0, -1.0].map(|sign| c + Vector3::ith(k, sign * step))).collect();
        let scores: Vec<f64> = moves.par_iter().map(score).collect();
        match (0..moves.len()).filter(|&i| scores[i] > s).max_by(|&a, &b| scores[a].total_cmp(&scores[b])) {
            Some(i) => (c, s) = (moves[i], scores[i]),
            None => step /= 2.0,
        }
    }
    let axis = mean_direction(&pts, &c);
    let rough =
        SensorPose { pose: rigid(view_rotation(&pts, &c, &axis), c), seen: view_score(&pts, spacing, &c, &axis).seen, estimated: true };
    // The searched pose and further starts, each sharpened at the frustum edges; of those the
    // edges fix, the one whose outline lies most on its edge planes.
    let further: Vec<Vector3<f64>> = with_mirrors(further_starts(&starts, &scored, &centroid), &c, &centroid)
        .into_iter()
        .flat_map(|s| {
            let axis = mean_direction(&pts, &s);
            NEARER_M.map(|t| s + axis * t)
        })
        .collect();
    let sharp: Vec<SensorPose> = further
        .par_iter()
        .filter_map(|c| {
            let start = rigid(view_rotation(&pts, c, &mean_direction(&pts, c)), *c);
            sharpened(&pts, spacing, SensorPose { pose: start, ..rough })
        })
        .chain(sharpened(&pts, spacing, rough))
        .collect();
    sharp.iter().max_by_key(|s| edge_support(&pts, &s.pose)).copied().unwrap_or(rough)
}

/// The further starts the frustum edges are tried from: the best [`FURTHER_STARTS`] positions of
/// the search, each at least [`STARTS_APART_DEG`] from the others seen from the centroid.
fn further_starts(starts: &[Vector3<f64>], scored: &[f64], centroid: &Vector3<f64>) -> Vec<Vector3<f64>> {
    let mut order: Vec<usize> = (0..starts.len()).collect();
    order.sort_by(|&a, &b| scored[b].total_cmp(&scored[a]));
    let apart = STARTS_APART_DEG.to_radians().cos();
    let mut picked: Vec<(Vector3<f64>, Vector3<f64>)> = Vec::new();
    for i in order {
        let direction = (starts[i] - centroid).normalize();
        if picked.iter().all(|(_, d)| d.dot(&direction) < apart) {
            picked.push((starts[i], direction));
        }
        if picked.len() == FURTHER_STARTS {
            break;
        }
    }
    picked.into_iter().map(|(s, _)| s).collect()
}

/// `starts` and, after them, the searched position `searched` and each start mirrored through the
/// `centroid`: a height field is one from both sides, so the search can end on the far side of
/// the cloud (150-170 degrees off, 4 m from its sensor), where no start of the near side is
/// among its best.
fn with_mirrors(starts: Vec<Vector3<f64>>, searched: &Vector3<f64>, centroid: &Vector3<f64>) -> Vec<Vector3<f64>> {
    let mirrored: Vec<Vector3<f64>> = std::iter::once(searched).chain(&starts).map(|s| 2.0 * centroid - s).collect();
    starts.into_iter().chain(mirrored).collect()
}

/// `rough` sharpened at the cloud's frustum edges ([`refine_at_frustum_edges`]), unless the
/// edges do not fix it or it sees more than [`SHARPENED_SEEN_LOSS`] less of the cloud than the
/// searched pose.
fn sharpened(pts: &[Vector3<f64>], spacing: f64, rough: SensorPose) -> Option<SensorPose> {
    let pose = refine_at_frustum_edges(pts, &rough.pose)?;
    let axis = pose.rotation * Vector3::z();
    let seen = view_score(pts, spacing, &pose.translation.vector, &axis).seen;
    (seen >= rough.seen - SHARPENED_SEEN_LOSS).then_some(SensorPose { pose, seen, ..rough })
}

/// How `pts` look from a position: the fraction of them seen, and how fully their image fills its
/// bounding box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewScore {
    /// The fraction within the field of view and not hidden behind a nearer point in the same
    /// direction bin.
    pub seen: f64,
    /// The fraction of the [`FILL_BINS`]² cells of the image's box (along its principal axes,
    /// between the 1st and 99th percentiles) that hold a point. A depth image fills its
    /// rectangle; the same cloud seen from behind (a height field is a height field from both
    /// sides) shows the shadows behind its objects as holes, and its outline is no rectangle.
    pub fill: f64,
}

impl ViewScore {
    /// The score a position is chosen by.
    pub fn total(&self) -> f64 {
        self.seen + self.fill
    }
}

/// The cells across the image's box for [`ViewScore::fill`].
pub const FILL_BINS: usize = 12;

/// How `pts` (about `spacing` apart) look from `c` looking along the unit `axis`.
pub fn view_score(pts: &[Vector3<f64>], spacing: f64, c: &Vector3<f64>, axis: &Vector3<f64>) -> ViewScore {
    let (e1, e2) = perpendiculars(axis);
    let cos_max = HALF_FIELD_OF_VIEW_DEG.to_radians().cos();
    // Each point in view: its image at unit depth (x/z, y/z) and its distance from c.
    let view: Vec<(f64, f64, f64)> = pts
        .iter()
        .filter_map(|p| {
            let v = p - c;
            let (depth, z) = (v.norm(), v.dot(axis));
            (z > depth * cos_max).then(|| (v.dot(&e1) / z, v.dot(&e2) / z, depth))
        })
        .collect();
    if view.is_empty() {
        return ViewScore { seen: 0.0, fill: 0.0 };
    }
    let mean_depth = view.iter().map(|v| v.2).sum::<f64>() / view.len() as f64;
    let bin = BIN_SPACINGS * spacing / mean_depth.max(1e-6);
    let half = (HALF_FIELD_OF_VIEW_DEG.to_radians().tan() / bin).ceil();
    let side = 2 * half as usize + 1;
    let index = |u: f64, w: f64| ((w / bin + half) as usize).min(side - 1) * side + ((u / bin + half) as usize).min(side - 1);
    let mut nearest = vec![f64::INFINITY; side * side];
    for &(u, w, d) in &view {
        let b = index(u, w);
        nearest[b] = nearest[b].min(d);
    }
    let seen: Vec<(f64, f64)> = view
        .iter()
        .filter(|&&(u, w, d)| d <= nearest[index(u, w)] + HIDDEN_MARGIN + HIDDEN_RELATIVE * d)
        .map(|&(u, w, _)| (u, w))
        .collect();
    ViewScore { seen: seen.len() as f64 / pts.len() as f64, fill: image_fill(&seen) }
}

/// The fraction of the [`FILL_BINS`]² cells of the box of `image` (along its principal axes,
/// from the 1st to the 99th percentile) that hold a point.
fn image_fill(image: &[(f64, f64)]) -> f64 {
    if image.len() < 3 {
        return 0.0;
    }
    let ((mu, mw), major) = principal_axis(image);
    let mut along: Vec<(f64, f64)> = image
        .iter()
        .map(|&(u, w)| {
            let (du, dw) = (u - mu, w - mw);
            (du * major.0 + dw * major.1, -du * major.1 + dw * major.0)
        })
        .collect();
    let percentile = |values: &mut Vec<f64>, q: f64| {
        let k = ((values.len() - 1) as f64 * q).round() as usize;
        *values.select_nth_unstable_by(k, f64::total_cmp).1
    };
    let (mut a, mut b): (Vec<f64>, Vec<f64>) = along.iter().copied().unzip();
    let (a0, a1, b0, b1) = (percentile(&mut a, 0.01), percentile(&mut a, 0.99), percentile(&mut b, 0.01), percentile(&mut b, 0.99));
    if a1 <= a0 || b1 <= b0 {
        return 0.0;
    }
    let mut occupied = [false; FILL_BINS * FILL_BINS];
    let cells = FILL_BINS as f64;
    for (x, y) in along.drain(..) {
        let (i, j) = ((x - a0) / (a1 - a0) * cells, (y - b0) / (b1 - b0) * cells);
        if (0.0..cells).contains(&i) && (0.0..cells).contains(&j) {
            occupied[j as usize * FILL_BINS + i as usize] = true;
        }
    }
    occupied.iter().filter(|&&o| o).count() as f64 / (FILL_BINS * FILL_BINS) as f64
}

/// The mean of the 2-D points `image` and their unit major axis about it.
fn principal_axis(image: &[(f64, f64)]) -> ((f64, f64), (f64, f64)) {
    let n = image.len().max(1) as f64;
    let (mu, mw) = (image.iter().map(|i| i.0).sum::<f64>() / n, image.iter().map(|i| i.1).sum::<f64>() / n);
    let cov = image.iter().fold(Matrix2::zeros(), |acc, &(u, w)| {
        let d = nalgebra::Vector2::new(u - mu, w - mw);
        acc + d * d.transpose()
    });
    let eig = SymmetricEigen::new(cov);
    let k = if eig.eigenvalues[0] >= eig.eigenvalues[1] { 0 } else { 1 };
    ((mu, mw), (eig.eigenvectors[(0, k)], eig.eigenvectors[(1, k)]))
}

/// The unit mean of the directions from `c` to `pts`.
fn mean_direction(pts: &[Vector3<f64>], c: &Vector3<f64>) -> Vector3<f64> {
    let sum: Vector3<f64> = pts.iter().map(|p| (p - c).normalize()).sum();
    sum.try_normalize(1e-12).unwrap_or_else(Vector3::z)
}

/// Two unit vectors perpendicular to the unit `axis` and to each other.
fn perpendiculars(axis: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let helper = if axis.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let e1 = axis.cross(&helper).normalize();
    (e1, axis.cross(&e1))
}

/// The sensor's rotation (columns: its x, y, z in the cloud's frame) looking along `axis` from `c`,
/// its x along the wider spread of the points' image (a depth image is wider than tall), turned
/// so that the image's third moment along x is positive (a deterministic choice of the two; which
/// way up the view is matters neither to the network nor to the FPFH, and the photo's keypoints
/// are matched whichever way it is turned).
fn view_rotation(pts: &[Vector3<f64>], c: &Vector3<f64>, axis: &Vector3<f64>) -> Rotation3<f64> {
    let (e1, e2) = perpendiculars(axis);
    let image: Vec<(f64, f64)> = pts
        .iter()
        .filter_map(|p| {
            let v = p - c;
            let z = v.dot(axis);
            (z > 1e-6).then(|| (v.dot(&e1) / z, v.dot(&e2) / z))
        })
        .collect();
    let ((mu, mw), major) = principal_axis(&image);
    let mut x = (e1 * major.0 + e2 * major.1).normalize();
    let skew: f64 = image.iter().map(|&(u, w)| ((u - mu) * major.0 + (w - mw) * major.1).powi(3)).sum();
    if skew < 0.0 {
        x = -x;
    }
    Rotation3::from_basis_unchecked(&[x, axis.cross(&x), *axis])
}

/// About `n` unit directions spread evenly over the sphere.
fn fibonacci_sphere(n: usize) -> Vec<Vector3<f64>> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let a = golden * i as f64;
            Vector3::new(r * a.cos(), r * a.sin(), z)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::neighbours::NeighbourIndex;
    use crate::geometry::normals::estimate_normals;
    use crate::geometry::se3::{random_rigid, RigidExt};
    use crate::rng::Rng;

    /// A box room 4 x 3 x 5 m seen from a sensor at its origin looking along +z: the points where
    /// rays within a 30 x 23 degree half field of view first meet a wall, floor or ceiling.
    fn depth_view() -> Vec<[f32; 3]> {
        let (half_x, half_y, far) = (2.0f64, 1.5f64, 4.0f64);
        let mut pts = Vec::new();
        for i in 0..80 {
            for j in 0..60 {
                let d = Vector3::new((i as f64 / 79.0 - 0.5) * 1.15, (j as f64 / 59.0 - 0.5) * 0.85, 1.0);
                // The nearest of the planes x = ±half_x (offset), y = ±half_y, z = far.
                let mut t = far / d.z;
                for (k, bound) in [(0, half_x - 0.3), (0, -half_x - 0.3), (1, half_y), (1, -half_y)] {
                    let s = bound / d[k];
                    if s > 0.0 {
                        t = t.min(s);
                    }
                }
                let p = d * t;
                pts.push([p.x as f32, p.y as f32, p.z as f32]);
            }
        }
        pts
    }

    #[test]
    fn a_moved_view_finds_its_sensor_to_centimetres() {
        let view = depth_view();
        for seed in 0..8 {
            let m = random_rigid(&mut Rng::new(100 + seed), 2.0);
            let s = sensor_pose(&m.apply_all(&view));
            let axis = (s.pose.rotation * Vector3::z()).angle(&(m.rotation * Vector3::z())).to_degrees();
            let place = (s.pose.translation.vector - m.translation.vector).norm();
            assert!(axis < 2.0 && place < 0.1, "seed {seed}: axis {axis:.1} deg, {place:.2} m off");
        }
    }

    #[test]
    fn the_starts_are_mirrored_through_the_centroid() {
        let centroid = Vector3::new(1.0, 2.0, 3.0);
        let (a, b) = (Vector3::new(1.0, 2.0, 0.0), Vector3::new(4.0, 2.0, 3.0));
        let tried = with_mirrors(vec![a], &b, &centroid);
        // The start first, then the searched position's mirror and the start's.
        assert_eq!(tried, vec![a, Vector3::new(-2.0, 2.0, 3.0), Vector3::new(1.0, 2.0, 6.0)]);
    }

    #[test]
    fn a_cloud_in_its_sensor_frame_keeps_it() {
        let s = sensor_pose(&depth_view());
        assert!(!s.estimated && s.seen > 0.99, "{s:?}");
    }

    #[test]
    fn a_moved_view_finds_its_sensor_again() {
        let view = depth_view();
        for seed in 0..4 {
            let m = random_rigid(&mut Rng::new(seed), 2.0);
            let moved = m.apply_all(&view);
            let s = sensor_pose(&moved);
            assert!(s.estimated && s.seen > 0.97, "seed {seed}: {s:?}");
            // Normals turned towards the sensor found face as those turned towards the true one
            // (m's translation), and it looks the same way (within 30 degrees).
            let (found, truth) = (s.pose.translation.vector, m.translation.vector);
            let normals = estimate_normals(&moved, &NeighbourIndex::new(&moved), 10);
            let agree = moved
                .iter()
                .zip(&normals)
                .filter(|(p, n)| {
                    let p = Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64);
                    (n.dot(&(found - p)) > 0.0) == (n.dot(&(truth - p)) > 0.0)
                })
                .count();
            assert!(agree as f64 > 0.98 * moved.len() as f64, "seed {seed}: {agree} of {} normals agree; {s:?}", moved.len());
            let (axis, true_axis) = (s.pose.rotation * Vector3::z(), m.rotation * Vector3::z());
            assert!(axis.dot(&true_axis) > 30f64.to_radians().cos(), "seed {seed}: axis {axis:?} vs {true_axis:?}");
        }
    }
}
