//! A single view's frustum edges. A depth camera writes the points of its image's left column on
//! one plane through its centre, and so for the right column, the top row and the bottom one. A
//! single-view cloud's outline therefore lies on four planes that meet at its sensor, and the
//! planes tell the sensor's position to a few centimetres and its axes to a degree: the left and
//! right planes meet along its y axis, the top and bottom along its x axis, and its view axis
//! bisects each pair. [`refine_at_frustum_edges`] sharpens a rough sensor pose (as the search of
//! [`sensor_pose`](super::viewpoint::sensor_pose) finds it, 5-20 degrees and 0.1-2 m off) with
//! them: the outline seen from the rough pose, a plane fitted to each side of it, the pose where
//! the planes meet, again from there until it settles.

use nalgebra::{Matrix3, Rotation3, Vector3};

use crate::geometry::se3::{rigid, Rigid};
use crate::rng::Rng;

/// Each side of the outline is taken as the outermost point in each of this many bins along it.
const OUTLINE_BINS: usize = 32;

/// A point lies on an edge plane within this distance (metres): a voxel's mean is up to half a
/// voxel (2.5 cm) inside the frustum.
const PLANE_TOLERANCE: f64 = 0.02;

/// An edge plane must hold at least this fraction of its side's outline points (a side with
/// holes in its depth, or cut at the far limit, holds fewer and is left out). A Kinect's
/// registered depth leaves ragged bands at its left and right edges, whose outermost points lie
/// on the edge plane in only 10-13 of the 32 bins on some TUM clouds.
const MIN_ON_PLANE: f64 = 0.35;

/// A plane fitted to a side loses this many of its points on it for each outline point beyond it
/// (outside the frustum it would bound): a plane through a ragged side's inner points leaves the
/// side's outermost points outside, while the frustum holds every point.
const OUTSIDE_WEIGHT: f64 = 3.0;

/// A step needs planes on at least this many sides; with two they must be opposite (left and
/// right, or top and bottom), which fix the axes and the position but along one line.
const MIN_SIDES: usize = 2;

/// An edge plane's points must spread at least this far (RMS, metres) off their line: a side
/// that meets a single flat surface gives a line, which lies in many planes.
const MIN_SPREAD: f64 = 0.03;

/// An edge plane may tilt this far (degrees) from the axis it should contain, and pass this far
/// (metres) from the position, of the pose each step starts from.
const MAX_TILT_DEG: f64 = 30.0;
const MAX_MISS: f64 = 1.0;

/// The pose settles when a step moves it less than this (metres, degrees); a last step larger
/// than [`UNSETTLED_M`] or [`UNSETTLED_DEG`] leaves the rough pose as it was.
const SETTLED_M: f64 = 0.01;
const SETTLED_DEG: f64 = 0.5;
const UNSETTLED_M: f64 = 0.05;
const UNSETTLED_DEG: f64 = 3.0;
const MAX_STEPS: usize = 6;

/// The refined pose may differ from the rough one by at most this much (degrees, metres): the
/// rough search is seldom further off, so a larger change is a wrong set of planes.
const MAX_TURN_DEG: f64 = 30.0;
const MAX_SHIFT_M: f64 = 1.0;

/// The seed of the side planes' RANSAC draws (one for every refinement and support count, so a
/// pose's are the same each time).
const PLANE_SEED: u64 = 0x5eed_ed9e;

/// RANSAC draws per side, and the weight that keeps a direction no plane fixes at the rough
/// position.
const PLANE_DRAWS: usize = 200;
const STAY: f64 = 1e-4;

/// A plane n·x + d = 0 with unit normal n.
#[derive(Debug, Clone, Copy)]
struct Plane {
    normal: Vector3<f64>,
    offset: f64,
}

impl Plane {
    /// The distance of `x` from the plane.
    fn distance(&self, x: &Vector3<f64>) -> f64 {
        (self.normal.dot(x) + self.offset).abs()
    }
}

/// `rough` (sensor → cloud: the sensor at its translation looking along its +z) sharpened to
/// the pose where the frustum edges of `points` meet; `None` where the edges do not fix it (fewer
/// than [`MIN_SIDES`] sides on planes, or two that are not opposite), it does not settle, or it
/// moves further than the rough search errs. The search tries it from several starts and keeps
/// the pose with the most [`edge_support`] (`crate::geometry::viewpoint::sensor_pose`).
pub fn refine_at_frustum_edges(points: &[Vector3<f64>], rough: &Rigid) -> Option<Rigid> {
    let start = (rough.rotation.to_rotation_matrix(), rough.translation.vector);
    let (mut r, mut c) = start;
    let mut rng = Rng::new(PLANE_SEED);
    let mut last = None;
    for _ in 0..MAX_STEPS {
        let Some((rn, cn)) = edge_step(points, &r, &c, &mut rng) else { break };
        let moved = ((cn - c).norm(), (rn.inverse() * r).angle().to_degrees());
        (r, c) = (rn, cn);
        last = Some(moved);
        if moved.0 < SETTLED_M && moved.1 < SETTLED_DEG {
            break;
        }
    }
    let (shift, turn) = last?;
    if shift > UNSETTLED_M || turn > UNSETTLED_DEG {
        return None;
    }
    let far = (start.0.inverse() * r).angle().to_degrees() > MAX_TURN_DEG || (c - start.1).norm() > MAX_SHIFT_M;
    (!far).then(|| rigid(r, c))
}

/// The plane on each side of the outline seen from (`r`, `c`) (left, right, top, bottom), with
/// the outline points on it, where it leans no further than [`MAX_TILT_DEG`] from the axis it
/// should contain and passes within [`MAX_MISS`] of `c`.
fn side_planes(points: &[Vector3<f64>], r: &Rotation3<f64>, c: &Vector3<f64>, rng: &mut Rng) -> Option<[Option<(Plane, usize)>; 4]> {
    let [x, y] = [0, 1].map(|k| r.matrix().column(k).into_owned());
    // Left, right, top, bottom: the axis each side's normal points along (inwards), and the one
    // its plane contains.
    let sides = [(x, y), (-x, y), (y, x), (-y, x)];
    let outline = outline(points, r, c)?;
    let mut planes = [None; 4];
    for (k, (&(inward, contained), side)) in sides.iter().zip(&outline).enumerate() {
        let Some((mut p, on)) = fit_plane(side, &inward, rng) else { continue };
        if p.normal.dot(&inward) < 0.0 {
            p = Plane { normal: -p.normal, offset: -p.offset };
        }
        let tilt_ok = p.normal.dot(&contained).abs() <= MAX_TILT_DEG.to_radians().sin();
        if tilt_ok && p.distance(c) <= MAX_MISS {
            planes[k] = Some((p, on));
        }
    }
    Some(planes)
}

/// How many of the outline points seen from `pose` (sensor → cloud) lie on its sides' planes: a
/// sensor at its frustum's apex puts most of its outline on them.
pub fn edge_support(points: &[Vector3<f64>], pose: &Rigid) -> usize {
    let r = pose.rotation.to_rotation_matrix();
    let planes = side_planes(points, &r, &pose.translation.vector, &mut Rng::new(PLANE_SEED)).unwrap_or([None; 4]);
    planes.iter().flatten().map(|p| p.1).sum()
}

/// One step: the outline seen from (`r`, `c`), a plane on each of its sides, and the pose where
/// they meet.
fn edge_step(points: &[Vector3<f64>], r: &Rotation3<f64>, c: &Vector3<f64>, rng: &mut Rng) -> Option<(Rotation3<f64>, Vector3<f64>)> {
    let [x, y] = [0, 1].map(|k| r.matrix().column(k).into_owned());
    let planes: Vec<Option<Plane>> = side_planes(points, r, c, rng)?.iter().map(|p| p.map(|p| p.0)).collect();
    let (left, right, top, bottom) = (planes[0], planes[1], planes[2], planes[3]);
    let found: Vec<Plane> = planes.iter().flatten().copied().collect();
    if found.len() < MIN_SIDES {
        return None;
    }
    // The position nearest to every plane (and, along a direction none fixes, the rough one).
    let (mut a, mut b) = (Matrix3::identity() * STAY, c * STAY);
    for p in &found {
        a += p.normal * p.normal.transpose();
        b -= p.normal * p.offset;
    }
    let centre = a.try_inverse()? * b;
    // The axes: y where the left and right planes meet, x where the top and bottom do, the view
    // axis bisecting each pair.
    let meet = |p: Option<Plane>, q: Option<Plane>, near: &Vector3<f64>| {
        let (p, q) = (p?, q?);
        let line = p.normal.cross(&q.normal).try_normalize(1e-9)?;
        let bisector = (p.normal + q.normal).try_normalize(1e-9)?;
        Some((if line.dot(near) < 0.0 { -line } else { line }, bisector))
    };
    let (along_y, along_x) = (meet(left, right, &y), meet(top, bottom, &x));
    let view = along_y.iter().chain(&along_x).map(|m| m.1).sum::<Vector3<f64>>();
    let rotation = match (along_y, along_x) {
        (Some((ny, _)), _) => {
            let nz = (view - ny * ny.dot(&view)).try_normalize(1e-9)?;
            let nx = ny.cross(&nz);
            Rotation3::from_basis_unchecked(&[nx, ny, nz])
        }
        (None, Some((nx, _))) => {
            let nz = (view - nx * nx.dot(&view)).try_normalize(1e-9)?;
            Rotation3::from_basis_unchecked(&[nx, nz.cross(&nx), nz])
        }
        (None, None) => return None,
    };
    Some((rotation, centre))
}

/// The outline of `points` seen from (`r`, `c`): its left, right, top and bottom sides, each the
/// outermost point in each of [`OUTLINE_BINS`] bins along it (between the 1st and 99th
/// percentiles of the image).
fn outline(points: &[Vector3<f64>], r: &Rotation3<f64>, c: &Vector3<f64>) -> Option<[Vec<Vector3<f64>>; 4]> {
    let inverse = r.inverse();
    let seen: Vec<(f64, f64, &Vector3<f64>)> = points
        .iter()
        .filter_map(|p| {
            let q = inverse * (p - c);
            (q.z > 0.05).then(|| (q.x / q.z, q.y / q.z, p))
        })
        .collect();
    if seen.len() < 4 * OUTLINE_BINS {
        return None;
    }
    let percentiles = |values: Vec<f64>| {
        let mut v = values;
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
        (at(0.01), at(0.99))
    };
    let u_range = percentiles(seen.iter().map(|s| s.0).collect());
    let v_range = percentiles(seen.iter().map(|s| s.1).collect());
    // Per side: the coordinate binned along it, its range, and which image coordinate is maximised.
    let side = |along_u: bool, sign: f64| {
        let (lo, hi) = if along_u { u_range } else { v_range };
        let mut best: Vec<Option<(f64, Vector3<f64>)>> = vec![None; OUTLINE_BINS];
        for &(u, v, p) in &seen {
            let (bin_at, out) = if along_u { (u, sign * v) } else { (v, sign * u) };
            let k = ((bin_at - lo) / (hi - lo).max(1e-9) * OUTLINE_BINS as f64).floor();
            if !(0.0..OUTLINE_BINS as f64).contains(&k) {
                continue;
            }
            let slot = &mut best[k as usize];
            if slot.is_none_or(|(o, _)| out > o) {
                *slot = Some((out, *p));
            }
        }
        best.into_iter().flatten().map(|(_, p)| p).collect::<Vec<_>>()
    };
    Some([side(false, -1.0), side(false, 1.0), side(true, -1.0), side(true, 1.0)])
}

/// The plane through the most of a side's outline `points` within [`PLANE_TOLERANCE`], less
/// [`OUTSIDE_WEIGHT`] for each point beyond it (away from `inward`) (RANSAC over triples, then
/// least squares on its inliers), with the number of points on it; `None` when it holds under
/// [`MIN_ON_PLANE`] of the outline's bins or its points lie about a line.
fn fit_plane(points: &[Vector3<f64>], inward: &Vector3<f64>, rng: &mut Rng) -> Option<(Plane, usize)> {
    if points.len() < 8 {
        return None;
    }
    let on = |p: &Plane| points.iter().filter(|x| p.distance(x) < PLANE_TOLERANCE).count();
    let beyond = |p: &Plane| points.iter().filter(|x| p.normal.dot(x) + p.offset < -PLANE_TOLERANCE).count();
    let mut best: Option<(f64, usize, Plane)> = None;
    for _ in 0..PLANE_DRAWS {
        let [a, b, c] = [0; 3].map(|_| points[rng.index(points.len())]);
        let Some(mut normal) = (b - a).cross(&(c - a)).try_normalize(1e-9) else { continue };
        if normal.dot(inward) < 0.0 {
            normal = -normal;
        }
        let plane = Plane { normal, offset: -normal.dot(&a) };
        let n = on(&plane);
        let score = n as f64 - OUTSIDE_WEIGHT * beyond(&plane) as f64;
        if best.is_none_or(|(m, _, _)| score > m) {
            best = Some((score, n, plane));
        }
    }
    let (_, n, plane) = best?;
    if (n as f64) < MIN_ON_PLANE * OUTLINE_BINS as f64 {
        return None;
    }
    let inliers: Vec<Vector3<f64>> = points.iter().filter(|x| plane.distance(x) < PLANE_TOLERANCE).copied().collect();
    let mean = inliers.iter().sum::<Vector3<f64>>() / inliers.len() as f64;
    let scatter = inliers.iter().fold(Matrix3::zeros(), |acc, p| acc + (p - mean) * (p - mean).transpose());
    let eig = scatter.symmetric_eigen();
    let mut order = [0, 1, 2];
    order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    // The middle spread: how far the points lie off their line.
    if (eig.eigenvalues[order[1]].max(0.0) / inliers.len() as f64).sqrt() < MIN_SPREAD {
        return None;
    }
    let normal = eig.eigenvectors.column(order[0]).into_owned();
    Some((Plane { normal, offset: -normal.dot(&mean) }, inliers.len()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::se3::axis_angle;
    use nalgebra::Translation3;

    /// A depth view of a box room with a table, seen from the origin along +z with a 58 x 45
    /// degree field of view: each ray of an 80 x 60 grid meets the nearest surface.
    fn depth_view() -> Vec<Vector3<f64>> {
        let (tx, ty) = (29f64.to_radians().tan(), 22.5f64.to_radians().tan());
        let mut pts = Vec::new();
        for i in 0..80 {
            for j in 0..60 {
                let d = Vector3::new((i as f64 / 79.0 * 2.0 - 1.0) * tx, (j as f64 / 59.0 * 2.0 - 1.0) * ty, 1.0);
                let mut t = 4.0 / d.z;
                for (k, bound) in [(0, 1.7), (0, -2.3), (1, 1.4), (1, -1.6)] {
                    let s = bound / d[k];
                    if s > 0.0 {
                        t = t.min(s);
                    }
                }
                // A table top at y = 0.6 between z = 1.5 and 2.5.
                let s = 0.6 / d.y;
                if d.y > 0.0 && (1.5..2.5).contains(&(d.z * s)) {
                    t = t.min(s);
                }
                pts.push(d * t);
            }
        }
        pts
    }

    #[test]
    fn a_rough_sensor_pose_is_sharpened_at_the_frustum_edges() {
        let view = depth_view();
        let mut rng = Rng::new(3);
        for trial in 0..6 {
            let axis = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
            let turn = axis_angle(axis, rng.range(5.0, 15.0).to_radians());
            let shift = Vector3::new(rng.range(-0.3, 0.3), rng.range(-0.3, 0.3), rng.range(-0.3, 0.3));
            let rough = Rigid::from_parts(Translation3::from(shift), turn.into());
            let sharp = refine_at_frustum_edges(&view, &rough).unwrap_or_else(|| panic!("trial {trial}: not refined from {rough}"));
            let (angle, offset) = (sharp.rotation.angle().to_degrees(), sharp.translation.vector.norm());
            assert!(angle < 1.0 && offset < 0.03, "trial {trial}: {angle:.2} deg, {offset:.3} m off (from {rough})");
        }
    }

    #[test]
    fn a_view_whose_left_and_right_edges_are_ragged_is_turned_by_its_top_and_bottom() {
        // As a Kinect's registered depth: on three rows in four the first and last 1-6 columns
        // hold no depth, so few of the left and right sides' outline bins lie on their planes.
        // Where only two opposite sides give a plane they still fix the sensor's axes; the
        // position keeps the rough one's along the line they leave free.
        let mut rng = Rng::new(5);
        let ragged: Vec<Vector3<f64>> = depth_view()
            .into_iter()
            .enumerate()
            .filter(|(k, _)| {
                let (i, j) = (k / 60, k % 60);
                let cut = if j % 4 == 0 { 0 } else { 1 + (j * 7 + 3) % 6 };
                i >= cut && i < 80 - cut
            })
            .map(|(_, p)| p)
            .collect();
        // Of ten rough poses 5-15 degrees and up to 0.3 m off, three are sharpened (the rest are
        // left as they were: a step that does not settle keeps the rough pose). With three sides
        // needed, at half their bins each, as before 2026-12-24, none is.
        let mut sharpened = 0;
        for trial in 0..10 {
            let axis = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
            let turn = axis_angle(axis, rng.range(5.0, 15.0).to_radians());
            let shift = Vector3::new(rng.range(-0.3, 0.3), rng.range(-0.3, 0.3), rng.range(-0.3, 0.3));
            let rough = Rigid::from_parts(Translation3::from(shift), turn.into());
            let Some(sharp) = refine_at_frustum_edges(&ragged, &rough) else { continue };
            let angle = sharp.rotation.angle().to_degrees();
            assert!(angle < 1.5, "trial {trial}: axes {angle:.2} deg off (from {rough})");
            assert!(sharp.translation.vector.norm() < shift.norm() + 0.05, "trial {trial}: moved away from the sensor (from {rough})");
            sharpened += 1;
        }
        assert!(sharpened >= 3, "{sharpened} of 10 sharpened");
    }

    #[test]
    fn the_sensor_has_more_outline_on_its_edge_planes_than_poses_turned_and_behind_it() {
        let view = depth_view();
        let mut support = vec![edge_support(&view, &Rigid::identity())];
        for (deg, back) in [(10.0, 0.5), (20.0, 1.0), (30.0, 1.0), (45.0, 1.5)] {
            let behind = Rigid::from_parts(Translation3::new(0.1, 0.0, -back), axis_angle([0.0, 1.0, 0.0], f64::to_radians(deg)).into());
            support.push(edge_support(&view, &behind));
        }
        // Most of the 4 x 32 outline bins at the sensor, fewer the further off.
        assert!(support[0] >= 90 && support.windows(2).all(|w| w[1] < w[0]) && support[3] * 4 < support[0] * 3, "{support:?}");
    }

    #[test]
    fn a_cloud_without_frustum_edges_keeps_its_rough_pose() {
        // Points scattered in a ball: no side of its outline lies on a plane.
        let mut rng = Rng::new(9);
        let ball: Vec<Vector3<f64>> = (0..3000)
            .map(|_| Vector3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(2.0, 4.0)))
            .filter(|p| (p - Vector3::new(0.0, 0.0, 3.0)).norm() < 1.0)
            .collect();
        assert!(refine_at_frustum_edges(&ball, &Rigid::identity()).is_none());
    }
}
