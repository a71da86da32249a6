//! The verified selection's confidence: `register` trusts the shipped example's estimate and
//! warns, in one line on stderr and in `--json`, when P is registered to a cloud of noise; the
//! photo pose is computed only where the estimate without it is unsure.

mod common;

use common::*;
use imlove::geometry::PointCloud;
use imlove::io::ply::write_ply;
use imlove::rng::Rng;

fn register_json(q: &std::path::Path, extra: &[&str]) -> (serde_json::Value, String) {
    let e = example();
    let (p, img) = (e.join("P.ply"), e.join("I.png"));
    let mut args = vec!["register", p.to_str().unwrap(), q.to_str().unwrap(), img.to_str().unwrap(), "--json"];
    args.extend_from_slice(extra);
    let o = imlove(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    (serde_json::from_slice(&o.stdout).unwrap(), stderr(&o))
}

/// `dir/noise.ply`: 20 000 points of uniform noise in a 3 m box in front of the sensor, without
/// colours (no true alignment with anything).
fn noise_cloud(dir: &std::path::Path, seed: u64) -> std::path::PathBuf {
    let mut rng = Rng::new(seed);
    let pts = (0..20_000).map(|_| [0.0, 0.0, 3.0].map(|centre| (centre + rng.range(-1.5, 1.5)) as f32)).collect();
    let noise = dir.join("noise.ply");
    write_ply(&noise, &PointCloud::new(pts)).unwrap();
    noise
}

#[test]
fn a_likely_wrong_estimate_is_flagged_and_a_right_one_is_not() {
    let (right, log) = register_json(&example().join("Q.ply"), &[]);
    assert_eq!(right["likely_wrong"], false, "{right}");
    assert_eq!(right["confidence_calibrated"], true);
    assert!(right["confidence"].as_f64().unwrap() > 0.9);
    assert!(!log.contains("warning"), "{log}");
    // Exactly one candidate is kept, and the confidence is the verifier's for it.
    let kept: Vec<_> = right["candidates"].as_array().unwrap().iter().filter(|c| c["kept"] == true).collect();
    assert_eq!(kept.len(), 1);

    let dir = tempfile::tempdir().unwrap();
    let noise = noise_cloud(dir.path(), 1);
    let (wrong, log) = register_json(&noise, &[]);
    assert_eq!(wrong["likely_wrong"], true, "{wrong}");
    assert!(wrong["confidence"].as_f64().unwrap() < 0.5);
    let warnings: Vec<&str> = log.lines().filter(|l| l.starts_with("warning:")).collect();
    assert_eq!(warnings.len(), 1, "{log}");
    assert!(warnings[0].contains("likely wrong") && warnings[0].contains("noise.ply"), "{log}");
    // The pooled rule's score is no probability: no verdict.
    let (pooled, log) = register_json(&noise, &["--selection", "pooled"]);
    assert!(pooled["likely_wrong"].is_null() && pooled["confidence_calibrated"] == false);
    assert!(!log.contains("warning"), "{log}");
}

#[test]
fn the_photo_pose_is_computed_only_where_the_estimate_is_unsure() {
    // The shipped example is registered beyond the gate: its photo pose is not needed.
    let (sure, log) = register_json(&example().join("Q.ply"), &[]);
    let why = sure["photo_pose"]["why"].as_str().unwrap_or_default();
    assert!(sure["photo_pose"]["found"] == false && why.starts_with("not needed"), "{}", sure["photo_pose"]);
    assert!(log.contains("photo pose: not needed"), "{log}");
    assert!(sure["candidates"].as_array().unwrap().iter().all(|c| c["source"] != "photo-pose"));
    // With the gate at 1 it is always computed, and its candidate joins the others.
    let (always, _) = register_json(&example().join("Q.ply"), &["--photo-gate", "1"]);
    assert_eq!(always["photo_pose"]["found"], true, "{}", always["photo_pose"]);
    assert!(always["candidates"].as_array().unwrap().iter().any(|c| c["source"] == "photo-pose"));
    // An unsure estimate (Q: grey noise) computes it, and says why there is none.
    let dir = tempfile::tempdir().unwrap();
    let (unsure, _) = register_json(&noise_cloud(dir.path(), 2), &[]);
    assert_eq!(unsure["photo_pose"]["why"], "Q has no colours", "{}", unsure["photo_pose"]);
}
