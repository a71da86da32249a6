//! The first pass (`--first-pass-gate`): the network's own sample is matched and verified first.
//! A pair verified at least the gate stops there, without the further samples and the photo
//! pose; a pair that goes on gets exactly what it gets without the first pass.

mod common;

use common::*;
use imlove::geometry::se3::isotropic_errors;
use imlove::io::matrix::read_rigid;

fn register_json(first_pass_gate: &str) -> serde_json::Value {
    register_example_json(&["--first-pass-gate", first_pass_gate])
}

/// The report without what the first pass itself adds (its outcome, the timings).
fn results(mut json: serde_json::Value) -> serde_json::Value {
    let m = json.as_object_mut().unwrap();
    m.remove("first_pass");
    m.remove("timings_s");
    json
}

#[test]
fn a_sure_first_pass_stops_the_pair_and_one_that_goes_on_changes_nothing() {
    let gt = read_rigid(&example().join("gt.txt"), 1e-4).unwrap();
    let off = register_json("1");
    assert!(off["first_pass"].is_null(), "gate 1: no first pass");
    // Gate 0: every first pass stops, before the further samples and the photo pose.
    let stopped = register_json("0");
    assert_eq!(stopped["first_pass"]["stopped"], true, "{}", stopped["first_pass"]);
    assert_eq!(stopped["timings_s"]["further_samples"].as_f64(), Some(0.0));
    let why = stopped["photo_pose"]["why"].as_str().unwrap();
    assert!(why.starts_with("not needed: the first pass was verified at"), "{why}");
    let (rre, rte) = isotropic_errors(&rigid_of(&stopped["T"]), &gt);
    assert!(rre < 5.0 && rte < 0.3, "the first pass's estimate: RRE {rre} deg, RTE {rte} m");
    // Its confidence is that of fewer matches than the whole pipeline's.
    let first = stopped["confidence"].as_f64().unwrap();
    assert_ne!(first, off["confidence"].as_f64().unwrap(), "the first pass matched the further samples too");
    // A gate above that confidence: the pair goes on, to exactly the result without a first pass.
    let goes_on = register_json(&format!("{}", (first + 1.0) / 2.0));
    assert_eq!(goes_on["first_pass"]["stopped"], false, "{}", goes_on["first_pass"]);
    assert_eq!(results(goes_on), results(off));
}
