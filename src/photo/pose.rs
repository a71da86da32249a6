//! The photo's pose in a cloud from 2D-3D matches: P3P (`lambda-twist`) inside ARRSAC (`arrsac`)
//! for one field of view (the focal length follows from it and the photo's width; principal
//! point at the centre), inliers counted by reprojection error in pixels.

use arrsac::Arrsac;
use cv_core::nalgebra::{Unit, Vector3 as CvVector3, Vector4 as CvVector4};
use cv_core::sample_consensus::Consensus;
use cv_core::{FeatureWorldMatch, WorldPoint, WorldToCamera};
use lambda_twist::LambdaTwist;
use nalgebra::{Matrix3, Matrix6, Rotation3, Translation3, UnitQuaternion, Vector3, Vector6};
use rand_xoshiro::rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::geometry::Rigid;

/// A photo pixel and the cloud point matched to it.
#[derive(Clone, Copy, Debug)]
pub struct PixelMatch {
    pub pixel: [f32; 2],
    pub point: [f64; 3],
}

/// The photo's pose in a cloud: the camera's frame from the cloud's, and how many matches it
/// explains.
#[derive(Clone, Copy, Debug)]
pub struct CameraPose {
    pub camera_from_cloud: Rigid,
    pub inliers: usize,
}

/// ARRSAC's initial P3P hypotheses (its default, 256, misses poses with 10% inliers).
const HYPOTHESES: usize = 2048;

/// A match is an inlier when it reprojects within this many pixels (at the photo's size).
pub const REPROJECTION_PX: f64 = 8.0;

/// The photo's focal length (pixels) for a horizontal field of view of `fov_deg` over `width`.
pub fn focal_for(fov_deg: f64, width: usize) -> f64 {
    (width as f64 / 2.0) / (fov_deg.to_radians() / 2.0).tan()
}

/// The pose that explains the most of `matches` with the photo's focal length `focal` and its
/// centre at (`cx`, `cy`); `None` with fewer than 4 matches or no pose.
pub fn camera_pose(matches: &[PixelMatch], focal: f64, cx: f64, cy: f64, seed: u64) -> Option<CameraPose> {
    if matches.len() < 4 {
        return None;
    }
    let data: Vec<FeatureWorldMatch<Unit<CvVector3<f64>>>> = matches
        .iter()
        .map(|m| {
            let b = CvVector3::new((f64::from(m.pixel[0]) - cx) / focal, (f64::from(m.pixel[1]) - cy) / focal, 1.0);
            FeatureWorldMatch(Unit::new_normalize(b), WorldPoint(CvVector4::new(m.point[0], m.point[1], m.point[2], 1.0)))
        })
        .collect();
    // ARRSAC's residual is 1 - cos of the angle between the bearing and the reprojected point.
    let threshold = 1.0 - (REPROJECTION_PX / focal).atan().cos();
    let mut arrsac = Arrsac::new(threshold, Xoshiro256PlusPlus::seed_from_u64(seed)).initialization_hypotheses(HYPOTHESES);
    let WorldToCamera(iso) = arrsac.model(&LambdaTwist::new(), data.iter().cloned())?;
    let m = iso.rotation.matrix();
    let r = Matrix3::new(m[(0, 0)], m[(0, 1)], m[(0, 2)], m[(1, 0)], m[(1, 1)], m[(1, 2)], m[(2, 0)], m[(2, 1)], m[(2, 2)]);
    let t = iso.translation.vector;
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    let camera_from_cloud = Rigid::from_parts(Translation3::new(t[0], t[1], t[2]), rotation);
    Some(CameraPose { camera_from_cloud, inliers: inliers(&camera_from_cloud, matches, focal, cx, cy) })
}

/// The Gauss-Newton steps [`polished`] takes at most.
const POLISH_STEPS: usize = 10;

/// `pose` moved to the least-squares reprojection error of the matches it explains (Gauss-Newton
/// on all its inliers, which are chosen again after each step; a minimal P3P sample fits three
/// of them exactly and the rest only roughly); kept where it explains fewer.
pub fn polished(pose: &CameraPose, matches: &[PixelMatch], focal: f64, cx: f64, cy: f64) -> CameraPose {
    let mut t = pose.camera_from_cloud;
    for _ in 0..POLISH_STEPS {
        let (mut a, mut b, mut n) = (Matrix6::<f64>::zeros(), Vector6::<f64>::zeros(), 0);
        for m in matches {
            if reprojection_error(&t, m, focal, cx, cy) >= REPROJECTION_PX {
                continue;
            }
            let c = t * nalgebra::Point3::from(Vector3::from(m.point));
            let (x, y, z) = (c.x, c.y, c.z);
            let r = [focal * x / z + cx - f64::from(m.pixel[0]), focal * y / z + cy - f64::from(m.pixel[1])];
            // d(pixel)/d(camera point), and d(camera point)/d(small turn w, shift v) = [-[c]x | I].
            let du = Vector3::new(focal / z, 0.0, -focal * x / (z * z));
            let dv = Vector3::new(0.0, focal / z, -focal * y / (z * z));
            for (d, r) in [(du, r[0]), (dv, r[1])] {
                let turn = c.coords.cross(&d);
                let row = Vector6::new(turn.x, turn.y, turn.z, d.x, d.y, d.z);
                a += row * row.transpose();
                b -= row * r;
            }
            n += 1;
        }
        if n < 6 {
            break;
        }
        let Some(x) = a.cholesky().map(|ch| ch.solve(&b)) else { break };
        let w = Vector3::new(x[0], x[1], x[2]);
        let turn = Rotation3::from_scaled_axis(w);
        let step = Rigid::from_parts(Translation3::new(x[3], x[4], x[5]), UnitQuaternion::from_rotation_matrix(&turn));
        t = step * t;
        if w.norm() < 1e-7 && x.fixed_rows::<3>(3).norm() < 1e-6 {
            break;
        }
    }
    let inliers = inliers(&t, matches, focal, cx, cy);
    if inliers >= pose.inliers {
        CameraPose { camera_from_cloud: t, inliers }
    } else {
        *pose
    }
}

/// How many of `matches` `pose` reprojects within [`REPROJECTION_PX`].
pub fn inliers(pose: &Rigid, matches: &[PixelMatch], focal: f64, cx: f64, cy: f64) -> usize {
    matches.iter().filter(|m| reprojection_error(pose, m, focal, cx, cy) < REPROJECTION_PX).count()
}

/// The distance (pixels) between `m`'s pixel and its point projected by `pose`; infinite behind
/// the camera.
pub fn reprojection_error(pose: &Rigid, m: &PixelMatch, focal: f64, cx: f64, cy: f64) -> f64 {
    let c = pose * nalgebra::Point3::from(Vector3::from(m.point));
    if c.z <= 1e-6 {
        return f64::INFINITY;
    }
    let (u, v) = (focal * c.x / c.z + cx, focal * c.y / c.z + cy);
    (u - f64::from(m.pixel[0])).hypot(v - f64::from(m.pixel[1]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// `n` random points of a 3 x 2 x 2.5 m box that a 640 x 480 camera at `camera` (cloud →
    /// camera, focal `focal`, centred) sees, each matched with its pixel, off by up to `noise`
    /// pixels along each axis.
    fn seen_by(camera: &Rigid, focal: f64, n: usize, noise: f64, rng: &mut Rng) -> Vec<PixelMatch> {
        let (cx, cy) = (320.0, 240.0);
        let mut matches = Vec::new();
        while matches.len() < n {
            let p = [rng.range(-1.5, 1.5), rng.range(-1.0, 1.0), rng.range(1.5, 4.0)];
            let c = camera * nalgebra::Point3::new(p[0], p[1], p[2]);
            let (mut u, mut v) = (focal * c.x / c.z + cx, focal * c.y / c.z + cy);
            if noise > 0.0 {
                (u, v) = (u + rng.range(-noise, noise), v + rng.range(-noise, noise));
            }
            if c.z > 0.5 && (0.0..640.0).contains(&u) && (0.0..480.0).contains(&v) {
                matches.push(PixelMatch { pixel: [u as f32, v as f32], point: p });
            }
        }
        matches
    }

    #[test]
    fn a_known_camera_pose_is_recovered_among_outliers() {
        // 40 points seen by a camera turned 20 degrees and moved; 60 random wrong matches.
        let truth = Rigid::from_parts(Translation3::new(0.3, -0.1, 0.5), UnitQuaternion::from_euler_angles(0.1, 0.35, -0.05));
        let (focal, cx, cy) = (focal_for(60.0, 640), 320.0, 240.0);
        let mut rng = Rng::new(7);
        let mut matches = seen_by(&truth, focal, 40, 0.0, &mut rng);
        for _ in 0..60 {
            let p = [rng.range(-1.5, 1.5), rng.range(-1.0, 1.0), rng.range(1.5, 4.0)];
            matches.push(PixelMatch { pixel: [rng.range(0.0, 640.0) as f32, rng.range(0.0, 480.0) as f32], point: p });
        }
        let pose = camera_pose(&matches, focal, cx, cy, 1).expect("a pose");
        assert!(pose.inliers >= 38, "{} inliers", pose.inliers);
        let d = truth.inverse() * pose.camera_from_cloud;
        assert!(d.rotation.angle().to_degrees() < 1.0 && d.translation.vector.norm() < 0.02, "off by {d}");
    }

    #[test]
    fn a_pose_from_noisy_pixels_is_polished_on_all_its_inliers() {
        // 60 points seen with 2 pixels of noise; the minimal sample fits three of them exactly,
        // the polish the least squares of all.
        let truth = Rigid::from_parts(Translation3::new(-0.2, 0.1, 0.3), UnitQuaternion::from_euler_angles(-0.05, 0.2, 0.1));
        let (focal, cx, cy) = (focal_for(60.0, 640), 320.0, 240.0);
        let matches = seen_by(&truth, focal, 60, 2.0, &mut Rng::new(11));
        let off = |pose: &CameraPose| {
            let d = truth.inverse() * pose.camera_from_cloud;
            (d.rotation.angle().to_degrees(), d.translation.vector.norm())
        };
        // A start half a degree and 2 cm off, as a minimal sample may give.
        let start = Rigid::from_parts(Translation3::new(0.02, 0.0, 0.0), UnitQuaternion::from_euler_angles(0.0, 0.0087, 0.0)) * truth;
        let rough = CameraPose { camera_from_cloud: start, inliers: inliers(&start, &matches, focal, cx, cy) };
        let fine = polished(&rough, &matches, focal, cx, cy);
        let ((r0, t0), (r1, t1)) = (off(&rough), off(&fine));
        assert!(
            fine.inliers == 60 && r1 < 0.2 && t1 < 0.01,
            "{} inliers, {r1:.3} deg, {t1:.4} m (from {r0:.2} deg, {t0:.3} m)",
            fine.inliers
        );
    }
}
