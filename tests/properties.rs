//! Property tests of weighted Kabsch and the SE(3) helpers.

use imlove::geometry::kabsch::weighted_kabsch;
use imlove::geometry::se3::{axis_angle, euler_xyz_deg, isotropic_errors, rigid, rigid_from_matrix, RigidExt};
use nalgebra::{Point3, Vector3};
use proptest::prelude::*;

fn transform() -> impl Strategy<Value = imlove::geometry::Rigid> {
    (prop::array::uniform3(-1.0f64..1.0), 0.0f64..3.1, prop::array::uniform3(-5.0f64..5.0)).prop_filter_map(
        "axis must not vanish",
        |(axis, angle, t)| {
            let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
            (n > 1e-3).then(|| rigid(axis_angle(axis, angle), Vector3::new(t[0], t[1], t[2])))
        },
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn kabsch_recovers_any_transform(t in transform(),
                                     pts in prop::collection::vec(prop::array::uniform3(-3.0f64..3.0), 4..60),
                                     seed in 0u64..1000) {
        // Needs a spread-out set: skip nearly collinear draws.
        let c = pts.iter().fold([0.0; 3], |a, p| [a[0] + p[0], a[1] + p[1], a[2] + p[2]]).map(|v| v / pts.len() as f64);
        let spread = pts.iter().map(|p| (p[0]-c[0]).powi(2) + (p[1]-c[1]).powi(2) + (p[2]-c[2]).powi(2)).sum::<f64>() / pts.len() as f64;
        prop_assume!(spread > 0.5);
        let m = nalgebra::DMatrix::from_fn(pts.len(), 3, |i, j| pts[i][j] - c[j]);
        let sv = m.svd(false, false).singular_values;
        prop_assume!(sv[2] / sv[0] > 0.05);
        let dst: Vec<[f64; 3]> = pts.iter().map(|p| (t * Point3::from(*p)).coords.into()).collect();
        let w: Vec<f64> = (0..pts.len()).map(|i| 0.1 + ((i as u64 * 2654435761 + seed) % 97) as f64 / 97.0).collect();
        let est = weighted_kabsch(&pts, &dst, &w).unwrap();
        let (rre, rte) = isotropic_errors(&est, &t);
        prop_assert!(rre < 1e-6 && rte < 1e-6, "rre {} rte {}", rre, rte);
        prop_assert!((est.rotation.to_rotation_matrix().matrix().determinant() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn matrices_inverses_and_euler_round_trip(a in transform(), b in transform()) {
        let back = rigid_from_matrix(&a.to_matrix4(), 1e-9).unwrap();
        prop_assert!((back.to_matrix4() - a.to_matrix4()).abs().max() < 1e-12);
        let id = a * a.inverse();
        prop_assert!((id.to_matrix4() - nalgebra::Matrix4::identity()).abs().max() < 1e-9);
        let (rre, rte) = isotropic_errors(&(a * b), &(a * b));
        prop_assert!(rre < 1e-6 && rte < 1e-12);
        // Euler xyz (extrinsic): R = Rz(c) Ry(b) Rx(a).
        let r = a.rotation.to_rotation_matrix();
        let e = euler_xyz_deg(&r);
        let re = axis_angle([0.0, 0.0, 1.0], e[2].to_radians()) * axis_angle([0.0, 1.0, 0.0], e[1].to_radians()) * axis_angle([1.0, 0.0, 0.0], e[0].to_radians());
        prop_assert!((re.matrix() - r.matrix()).abs().max() < 1e-9);
        // Points move and come back.
        let p = [0.3f32, -1.2, 2.5];
        let q = a.inverse().apply(a.apply(p));
        prop_assert!((q[0] - p[0]).abs() < 1e-4 && (q[1] - p[1]).abs() < 1e-4 && (q[2] - p[2]).abs() < 1e-4);
    }
}
