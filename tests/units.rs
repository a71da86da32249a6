//! Clouds in another unit: the shipped example written in millimetres is registered to the same
//! T (its translation in millimetres), the unit is detected and reported, and P and Q in
//! different units is a one-line error.

mod common;

use common::*;
use imlove::geometry::units::scaled;
use imlove::io::ply::{read_ply, write_ply};

/// `register --json` on the example's P and Q (each scaled by its factor) and its image.
fn register_json(dir: &std::path::Path, p_factor: f64, q_factor: f64, extra: &[&str]) -> std::process::Output {
    let ex = example();
    let (p, q) = (dir.join("P.ply"), dir.join("Q.ply"));
    write_ply(&p, &scaled(&read_ply(&ex.join("P.ply")).unwrap(), p_factor)).unwrap();
    write_ply(&q, &scaled(&read_ply(&ex.join("Q.ply")).unwrap(), q_factor)).unwrap();
    let image = ex.join("I.png");
    let mut args = vec!["-q", "register", p.to_str().unwrap(), q.to_str().unwrap(), image.to_str().unwrap(), "--json"];
    args.extend_from_slice(extra);
    imlove(&args)
}

fn transform(o: &std::process::Output) -> (serde_json::Value, [[f64; 4]; 4]) {
    assert!(o.status.success(), "{}", stderr(o));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let t: [[f64; 4]; 4] = serde_json::from_value(j["T"].clone()).unwrap();
    (j, t)
}

#[test]
fn millimetres_give_the_same_transform_in_millimetres() {
    let dir = tempfile::tempdir().unwrap();
    let (jm, tm) = transform(&register_json(dir.path(), 1.0, 1.0, &[]));
    let (jmm, tmm) = transform(&register_json(dir.path(), 1000.0, 1000.0, &[]));
    assert_eq!(jm["units"]["unit"], "m");
    assert_eq!(jmm["units"]["unit"], "mm");
    assert_eq!(jmm["units"]["detected"], true);
    // Scaling by 1000 and back is not exact in f32, so a few voxels and samples differ: the same T
    // within a degree and 2 cm (the example's error against its ground truth is 2.2 deg, 9.6 cm).
    let rigid = |t: &[[f64; 4]; 4], unit: f64| {
        let m = nalgebra::Matrix4::from_fn(|i, k| if k == 3 && i < 3 { t[i][k] * unit } else { t[i][k] });
        imlove::geometry::se3::rigid_from_matrix(&m, 1e-3).unwrap()
    };
    let (rre, rte) = imlove::geometry::se3::isotropic_errors(&rigid(&tmm, 1e-3), &rigid(&tm, 1.0));
    assert!(rre < 1.0 && rte < 0.02, "mm and m estimates differ by {rre} deg, {rte} m");
    // Given instead of detected, the same.
    let (jgiven, tgiven) = transform(&register_json(dir.path(), 1000.0, 1000.0, &["--units", "mm"]));
    assert_eq!(jgiven["units"]["detected"], false);
    assert_eq!(tgiven, tmm);
}

#[test]
fn p_and_q_in_different_units_is_one_line_error() {
    let dir = tempfile::tempdir().unwrap();
    let o = register_json(dir.path(), 1000.0, 1.0, &[]);
    assert_one_line_error(&o, "P looks like mm");
}
