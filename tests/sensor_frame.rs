//! A cloud that is not in its sensor's frame (moved by a large rigid motion, as fused or exported
//! clouds are) is registered from the sensor found for it: the shipped example with P turned by
//! 130 degrees and moved, against Q as it is, gives the true T in the moved frame, and the output
//! says where P's sensor was found and which frames the kept estimate was made in; a found
//! sensor is also tried turned by a half turn, and the output says so.

mod common;

use common::*;
use imlove::geometry::se3::{axis_angle, isotropic_errors, rigid, RigidExt};
use imlove::io::matrix::read_rigid;
use imlove::io::ply::{read_ply, write_ply};
use nalgebra::Vector3;

#[test]
fn a_moved_cloud_is_registered_from_the_sensor_found_for_it() {
    let e = example();
    let p = read_ply(&e.join("P.ply")).unwrap();
    let gt = read_rigid(&e.join("gt.txt"), 1e-4).unwrap();
    // P moved: turned 130 degrees about a tilted axis and shifted 2 m; its sensor now sits at m's
    // translation, looking along m's +z. The true T from the moved P to Q is gt · m⁻¹.
    let m = rigid(axis_angle([0.3, 1.0, -0.4], 130f64.to_radians()), Vector3::new(1.5, -0.8, 2.0));
    let dir = tempfile::tempdir().unwrap();
    let moved = dir.path().join("P_moved.ply");
    write_ply(&moved, &imlove::geometry::PointCloud { points: m.apply_all(&p.points), colors: p.colors.clone() }).unwrap();
    let (q, img) = (e.join("Q.ply"), e.join("I.png"));
    let o = imlove(&["register", moved.to_str().unwrap(), q.to_str().unwrap(), img.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(json["sensors"]["p"]["found"], true, "{}", json["sensors"]);
    assert_eq!(json["sensors"]["q"]["found"], false, "Q is in its sensor's frame: {}", json["sensors"]);
    assert!(stderr(&o).contains("P is not in its sensor's frame"), "{}", stderr(&o));
    // Both frames were tried: the found one is kept here, and both confidences are reported.
    assert_eq!(json["sensors"]["registered_in"], "found", "{}", json["sensors"]);
    assert!(json["sensors"]["confidence_found"].as_f64().unwrap() > json["sensors"]["confidence_given"].as_f64().unwrap());
    // Its pose is given as a rigid 4 x 4 matrix in the cloud's unit.
    let pose = imlove::io::matrix::parse_matrix4(&rows_text(&json["sensors"]["p"]["pose"])).unwrap();
    imlove::geometry::se3::rigid_from_matrix(&pose, 1e-6).unwrap();
    // And T is the true one in the moved frame.
    let t = imlove::geometry::se3::rigid_from_matrix(&imlove::io::matrix::parse_matrix4(&rows_text(&json["T"])).unwrap(), 1e-4).unwrap();
    let (rre, rte) = isotropic_errors(&t, &(gt * m.inverse()));
    assert!(rre < 5.0 && rte < 0.3, "RRE {rre} deg, RTE {rte} m");
}

#[test]
fn a_found_sensor_is_also_tried_turned_by_a_half_turn_and_the_more_confident_kept() {
    let e = example();
    let p = read_ply(&e.join("P.ply")).unwrap();
    let gt = read_rigid(&e.join("gt.txt"), 1e-4).unwrap();
    let m = rigid(axis_angle([-0.5, 0.2, 1.0], 100f64.to_radians()), Vector3::new(-1.0, 0.5, 1.5));
    let dir = tempfile::tempdir().unwrap();
    let moved = dir.path().join("P_moved.ply");
    write_ply(&moved, &imlove::geometry::PointCloud { points: m.apply_all(&p.points), colors: p.colors.clone() }).unwrap();
    let (q, img) = (e.join("Q.ply"), e.join("I.png"));
    let run = |gate: &str| {
        let o =
            imlove(&["register", moved.to_str().unwrap(), q.to_str().unwrap(), img.to_str().unwrap(), "--json", "--half-turn-gate", gate]);
        assert!(o.status.success(), "{}", stderr(&o));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    // Always tried (gate 1): reported, and the found frames' confidence is the higher of the two.
    let json = run("1");
    let s = &json["sensors"];
    let turned = s["half_turn"]["confidence"].as_f64().unwrap_or_else(|| panic!("no half turn: {s}"));
    let found = s["confidence_found"].as_f64().unwrap();
    assert!(found >= turned, "{s}");
    if s["half_turn"]["kept"].as_bool().unwrap() {
        assert_eq!(found, turned, "{s}");
    }
    let t = imlove::geometry::se3::rigid_from_matrix(&imlove::io::matrix::parse_matrix4(&rows_text(&json["T"])).unwrap(), 1e-4).unwrap();
    let (rre, rte) = isotropic_errors(&t, &(gt * m.inverse()));
    assert!(rre < 5.0 && rte < 0.3, "RRE {rre} deg, RTE {rte} m");
    // Never tried (gate 0).
    assert!(run("0")["sensors"]["half_turn"].is_null());
}

/// A JSON 4 x 4 array of rows as the text of a matrix file.
fn rows_text(rows: &serde_json::Value) -> String {
    rows.as_array()
        .unwrap()
        .iter()
        .map(|r| r.as_array().unwrap().iter().map(|v| v.as_f64().unwrap().to_string()).collect::<Vec<_>>().join(" "))
        .collect::<Vec<_>>()
        .join("\n")
}
