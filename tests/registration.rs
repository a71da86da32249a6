//! The shipped model registers real held-out redkitchen triplets (frames 850-898, gap 100: none
//! of them was used for training or checkpoint selection), and predicts their overlap after
//! registration.

mod common;

use common::*;

/// Registration recall and per-pair records of `imlove eval` on 13 test triplets.
fn eval_test_triplets(extra: &[&str]) -> (f64, serde_json::Value, Vec<imlove::eval::records::PairRecord>) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let root = redkitchen();
    let mut args = vec![
        "-q",
        "eval",
        "--dataset",
        "7scenes",
        "--root",
        root.to_str().unwrap(),
        "--frames",
        "850..999",
        "--gap",
        "100",
        "--stride",
        "4",
        "--output",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = imlove(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let rr = summary["summary"]["registration_recall"].as_f64().expect("recall in summary.json");
    (rr, summary, imlove::eval::records::read_records(&out.join("pairs.jsonl")).unwrap())
}

#[test]
fn real_data_shipped_model_registers_held_out_triplets() {
    let (rr, summary, recs) = eval_test_triplets(&[]);
    assert_eq!(recs.len(), 13);
    assert!(recs.iter().all(|r| r.error.is_none()), "every pair gives a transform");
    // 10 of 13 on a 2-core CPU on 2026-12-14; the bound leaves two pairs for ONNX Runtime's
    // CPU-dependent kernels, which can move a borderline pair. The identity gets none (the pairs
    // are 35-42 degrees apart).
    assert!(rr >= 0.6, "registration recall {rr}");
    // The after-registration overlap head, well above a head blind to everything (whose precision
    // is the label rate): the default model imlove-kitchen-i6 66.4% there against a label rate of
    // 40.8% (2026-12-15, when it registered 13 of 13; imlove-kitchen-rgb 63.2%, imlove-kitchen
    // 74.5%). Jointly trained, the head had sat at 41.8%.
    let masks = &summary["overlap_masks"];
    let (precision, label_rate) = (masks["precision"].as_f64().unwrap(), masks["label_rate"].as_f64().unwrap());
    assert!(precision > label_rate + 0.2, "overlap precision {precision}, label rate {label_rate}");
    let (rr_identity, _, _) = eval_test_triplets(&["--method", "identity"]);
    assert_eq!(rr_identity, 0.0);
}
