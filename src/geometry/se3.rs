//! Rigid transforms (SE(3)): validation of 4x4 matrices, composition, application to points,
//! and the rotation/translation error measures used in evaluation.

use nalgebra::{Isometry3, Matrix3, Matrix4, Quaternion, Rotation3, Translation3, UnitQuaternion, Vector3};

/// A rigid transform (rotation + translation), double precision.
pub type Rigid = Isometry3<f64>;

/// Extension methods on [`Rigid`] used across the crate.
pub trait RigidExt {
    fn apply(&self, p: [f32; 3]) -> [f32; 3];
    fn apply_all(&self, pts: &[[f32; 3]]) -> Vec<[f32; 3]>;
    fn to_matrix4(&self) -> Matrix4<f64>;
    fn to_rows(&self) -> [[f64; 4]; 4];
}

impl RigidExt for Rigid {
    fn apply(&self, p: [f32; 3]) -> [f32; 3] {
        let r = self.rotation.to_rotation_matrix();
        let m = r.matrix();
        let t = &self.translation.vector;
        let (x, y, z) = (p[0] as f64, p[1] as f64, p[2] as f64);
        [
            (m[(0, 0)] * x + m[(0, 1)] * y + m[(0, 2)] * z + t[0]) as f32,
            (m[(1, 0)] * x + m[(1, 1)] * y + m[(1, 2)] * z + t[1]) as f32,
            (m[(2, 0)] * x + m[(2, 1)] * y + m[(2, 2)] * z + t[2]) as f32,
        ]
    }

    fn apply_all(&self, pts: &[[f32; 3]]) -> Vec<[f32; 3]> {
        pts.iter().map(|&p| self.apply(p)).collect()
    }

    fn to_matrix4(&self) -> Matrix4<f64> {
        self.to_homogeneous()
    }

    fn to_rows(&self) -> [[f64; 4]; 4] {
        let m = self.to_homogeneous();
        let mut rows = [[0.0; 4]; 4];
        for (i, row) in rows.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = m[(i, j)];
            }
        }
        rows
    }
}

/// `t · p` for a point in f64 (through the isometry's quaternion, like every f64 path).
pub fn transform_point(t: &Rigid, p: &[f64; 3]) -> [f64; 3] {
    (t * nalgebra::Point3::from(*p)).coords.into()
}

/// Builds a rigid transform from rotation and translation parts.
pub fn rigid(rotation: Rotation3<f64>, translation: Vector3<f64>) -> Rigid {
    Isometry3::from_parts(Translation3::from(translation), UnitQuaternion::from_rotation_matrix(&rotation))
}

/// Checks that `m` is a finite rigid 4x4 matrix (orthonormal rotation with `tol` on
/// `RᵀR - I`, determinant +1, last row 0 0 0 1) and returns it as a [`Rigid`], with the
/// rotation projected to the nearest proper rotation (poses from SLAM are a little off).
pub fn rigid_from_matrix(m: &Matrix4<f64>, tol: f64) -> std::result::Result<Rigid, String> {
    if m.iter().any(|v| !v.is_finite()) {
        return Err("matrix has a NaN or infinite entry".into());
    }
    let last = [m[(3, 0)], m[(3, 1)], m[(3, 2)], m[(3, 3)]];
    if last[0].abs() > tol || last[1].abs() > tol || last[2].abs() > tol || (last[3] - 1.0).abs() > tol {
        return Err(format!("last row is {:?}, expected 0 0 0 1", last));
    }
    let r: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
    let err = (r.transpose() * r - Matrix3::identity()).abs().max();
    if err > tol {
        return Err(format!("rotation part is not orthonormal (max |RᵀR - I| = {err:.3e})"));
    }
    if r.determinant() <= 0.0 {
        return Err("rotation part has determinant <= 0 (a reflection)".into());
    }
    let rot = nearest_rotation(&r);
    let t = Vector3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]);
    Ok(rigid(rot, t))
}

/// The proper rotation nearest to `m` in the Frobenius norm (via SVD, reflection-safe).
pub fn nearest_rotation(m: &Matrix3<f64>) -> Rotation3<f64> {
    let svd = m.svd(true, true);
    let (u, v_t) = (svd.u.unwrap(), svd.v_t.unwrap());
    let d = (u * v_t).determinant().signum();
    let fix = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d));
    Rotation3::from_matrix_unchecked(u * fix * v_t)
}

/// A rigid transform from a translation and a (not necessarily unit) quaternion, as in TUM's
/// `tx ty tz qx qy qz qw`.
pub fn from_translation_quaternion(t: [f64; 3], q_xyzw: [f64; 4]) -> std::result::Result<Rigid, String> {
    if t.iter().chain(q_xyzw.iter()).any(|v| !v.is_finite()) {
        return Err("pose has a NaN or infinite value".into());
    }
    let q = Quaternion::new(q_xyzw[3], q_xyzw[0], q_xyzw[1], q_xyzw[2]);
    let n = q.norm();
    if (n - 1.0).abs() > 0.05 {
        return Err(format!("quaternion norm {n:.4} is not 1"));
    }
    Ok(Isometry3::from_parts(Translation3::new(t[0], t[1], t[2]), UnitQuaternion::from_quaternion(q)))
}

/// Rotation angle of `r` in degrees (the isotropic rotation error when `r = R_gtᵀ R`).
pub fn rotation_angle_deg(r: &UnitQuaternion<f64>) -> f64 {
    r.angle().to_degrees()
}

/// The angle (degrees) by which `r` turns +z (a sensor's view axis); any turn about it is free.
pub fn view_axis_angle_deg(r: &UnitQuaternion<f64>) -> f64 {
    (r * Vector3::z()).z.clamp(-1.0, 1.0).acos().to_degrees()
}

/// Isotropic errors of an estimate against ground truth: rotation angle of `inv(gt)·est` in
/// degrees and translation distance `|t_est - t_gt|` in the estimate's units.
pub fn isotropic_errors(est: &Rigid, gt: &Rigid) -> (f64, f64) {
    let rel = gt.rotation.inverse() * est.rotation;
    let rre = rotation_angle_deg(&rel);
    let rte = (est.translation.vector - gt.translation.vector).norm();
    (rre, rte)
}

/// Euler angles (degrees) in the extrinsic `xyz` convention (scipy's `'xyz'`):
/// R = Rz(c) · Ry(b) · Rx(a), returned as [a, b, c].
pub fn euler_xyz_deg(r: &Rotation3<f64>) -> [f64; 3] {
    let (roll, pitch, yaw) = r.euler_angles();
    [roll.to_degrees(), pitch.to_degrees(), yaw.to_degrees()]
}

/// A rotation of `angle_rad` about `axis` (normalised here).
pub fn axis_angle(axis: [f64; 3], angle_rad: f64) -> Rotation3<f64> {
    let a = Vector3::new(axis[0], axis[1], axis[2]);
    Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(a), angle_rad)
}

/// A random rigid motion: a rotation uniform over SO(3) (Shoemake's quaternion) and a
/// translation uniform in the cube of half-side `max_translation`.
pub fn random_rigid(rng: &mut crate::rng::Rng, max_translation: f64) -> Rigid {
    let (u1, u2, u3) = (rng.range(0.0, 1.0), rng.range(0.0, std::f64::consts::TAU), rng.range(0.0, std::f64::consts::TAU));
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    let q = Quaternion::new(b * u3.cos(), a * u2.sin(), a * u2.cos(), b * u3.sin());
    let t = [0, 1, 2].map(|_| rng.range(-max_translation, max_translation));
    Isometry3::from_parts(Translation3::new(t[0], t[1], t[2]), UnitQuaternion::from_quaternion(q))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_non_rigid_and_nan() {
        let mut m = Matrix4::identity();
        m[(0, 0)] = 2.0;
        assert!(rigid_from_matrix(&m, 1e-2).unwrap_err().contains("orthonormal"));
        let mut m = Matrix4::identity();
        m[(1, 3)] = f64::NAN;
        assert!(rigid_from_matrix(&m, 1e-2).unwrap_err().contains("NaN"));
        let mut m = Matrix4::identity();
        m[(2, 2)] = -1.0;
        assert!(rigid_from_matrix(&m, 1e-2).unwrap_err().contains("determinant"));
        let mut m = Matrix4::identity();
        m[(3, 0)] = 0.5;
        assert!(rigid_from_matrix(&m, 1e-2).unwrap_err().contains("last row"));
    }

    #[test]
    fn round_trips_a_rigid_matrix() {
        let t = rigid(axis_angle([1.0, 2.0, 3.0], 0.7), Vector3::new(0.1, -2.0, 3.5));
        let back = rigid_from_matrix(&t.to_matrix4(), 1e-6).unwrap();
        assert!((back.to_matrix4() - t.to_matrix4()).abs().max() < 1e-12);
        let p = t.apply([1.0, 2.0, 3.0]);
        let q = t.inverse().apply(p);
        assert!((q[0] - 1.0).abs() < 1e-5 && (q[1] - 2.0).abs() < 1e-5 && (q[2] - 3.0).abs() < 1e-5);
    }

    #[test]
    fn euler_xyz_matches_hand_composition() {
        // R = Rz(30°) Ry(20°) Rx(10°) must give back [10, 20, 30] (scipy 'xyz').
        let r = axis_angle([0.0, 0.0, 1.0], 30f64.to_radians())
            * axis_angle([0.0, 1.0, 0.0], 20f64.to_radians())
            * axis_angle([1.0, 0.0, 0.0], 10f64.to_radians());
        let e = euler_xyz_deg(&r);
        assert!((e[0] - 10.0).abs() < 1e-9 && (e[1] - 20.0).abs() < 1e-9 && (e[2] - 30.0).abs() < 1e-9, "{e:?}");
    }

    #[test]
    fn isotropic_errors_of_a_known_offset() {
        let gt = rigid(axis_angle([0.0, 0.0, 1.0], 0.3), Vector3::new(1.0, 0.0, 0.0));
        let est = rigid(axis_angle([0.0, 0.0, 1.0], 0.3 + 5f64.to_radians()), Vector3::new(1.0, 0.3, 0.4));
        let (rre, rte) = isotropic_errors(&est, &gt);
        assert!((rre - 5.0).abs() < 1e-9);
        assert!((rte - 0.5).abs() < 1e-12);
    }

    #[test]
    fn random_rigid_rotations_are_uniform_over_so3() {
        // The angle of a uniform rotation has mean pi/2 + 2/pi (about 126.5 degrees).
        let mut rng = crate::rng::Rng::new(5);
        let n = 20_000;
        let mut mean = 0.0;
        for _ in 0..n {
            let t = random_rigid(&mut rng, 0.5);
            assert!(t.translation.vector.iter().all(|c| c.abs() <= 0.5));
            mean += t.rotation.angle() / n as f64;
        }
        let expected = std::f64::consts::FRAC_PI_2 + 2.0 / std::f64::consts::PI;
        assert!((mean - expected).abs() < 0.02, "mean angle {mean} rad, expected {expected}");
    }
}
