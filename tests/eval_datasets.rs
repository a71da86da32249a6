//! `imlove eval` over sequence datasets built on the fly: BundleFusion's layout and sequence
//! split, the image-position option and the overlap sweep, scored with the identity method
//! (no model needed) against hand-checkable ground truth.

mod common;

use std::path::Path;

use common::*;
use imlove::eval::records::read_records;

/// A synthetic sequence rewritten into BundleFusion's layout (info.txt instead of
/// camera-intrinsics.txt).
fn bundlefusion_sequence(src: &Path, dst: &Path) {
    std::fs::create_dir_all(dst).unwrap();
    for e in std::fs::read_dir(src).unwrap() {
        let e = e.unwrap();
        let n = e.file_name().to_string_lossy().into_owned();
        if n.starts_with("frame-") {
            std::os::unix::fs::symlink(e.path(), dst.join(&n)).unwrap();
        }
    }
    let k = imlove::data::synthetic::intrinsics(160, 120);
    let m = format!("{} 0 {} 0 0 {} {} 0 0 0 1 0 0 0 0 1", k.fx, k.cx, k.fy, k.cy);
    std::fs::write(
        dst.join("info.txt"),
        format!(
            "m_versionNumber = 4\nm_colorWidth = 160\nm_colorHeight = 120\nm_depthWidth = 160\nm_depthHeight = 120\n\
             m_depthShift = 1000\nm_calibrationColorIntrinsic = {m}\nm_calibrationDepthIntrinsic = {m}\nm_frames.size = 41\n"
        ),
    )
    .unwrap();
}

#[test]
fn bundlefusion_split_and_identity_scores() {
    let dir = tempfile::tempdir().unwrap();
    // The orbit: identity's error is then the known turn between P and Q (the default
    // hand-held walk pauses and turns, so its rotation over a gap is not known in advance).
    small_synth_with(&dir.path().join("synth"), 5, &["--path", "orbit"]);
    let root = dir.path().join("bf");
    for s in ["apt0", "apt1", "apt2", "copyroom", "office0", "office1", "office2"] {
        bundlefusion_sequence(&dir.path().join("synth"), &root.join(s));
    }
    let out = dir.path().join("out");
    let o = imlove(&[
        "-q",
        "eval",
        "--dataset",
        "bundlefusion",
        "--root",
        root.to_str().unwrap(),
        "--split",
        "test",
        "--gap",
        "20",
        "--stride",
        "10",
        "--method",
        "identity",
        "--output",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let recs = read_records(&out.join("pairs.jsonl")).unwrap();
    // Sorted by name, the test split is sequences 5 and 6: office1 and office2; 3 triplets each.
    let seqs: std::collections::BTreeSet<&str> = recs.iter().map(|r| r.name.split('/').next().unwrap()).collect();
    assert_eq!(seqs.into_iter().collect::<Vec<_>>(), vec!["office1", "office2"]);
    assert_eq!(recs.len(), 6);
    // The synthetic camera turns 1 degree per frame: identity is 20 degrees off over a gap of 20.
    for r in &recs {
        let e = r.errors.unwrap();
        assert!((e.rre_deg - 20.0).abs() < 1.5, "{}: {}", r.name, e.rre_deg);
        assert!(r.overlap.unwrap() > 0.2);
    }
}

#[test]
fn image_position_and_overlap_sweep_options() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    small_synth(&seq, 6);
    let out = dir.path().join("o1");
    let base =
        ["-q", "eval", "--dataset", "7scenes", "--root", seq.to_str().unwrap(), "--gap", "20", "--stride", "10", "--method", "identity"];
    let mut a = base.to_vec();
    a.extend(["--image-offset", "7", "--output", out.to_str().unwrap()]);
    assert!(imlove(&a).status.success());
    for r in read_records(&out.join("pairs.jsonl")).unwrap() {
        let f: Vec<usize> = r.name.rsplit('/').next().unwrap().split('_').map(|x| x.parse().unwrap()).collect();
        assert!(f[0] < f[1] && f[1] < f[2], "{}", r.name);
        assert_eq!(f[1], f[0] + 7, "{}", r.name);
    }
    let out = dir.path().join("o2");
    let mut a = base.to_vec();
    a.extend(["--overlap-target", "0.3", "--output", out.to_str().unwrap()]);
    assert!(imlove(&a).status.success());
    for r in read_records(&out.join("pairs.jsonl")).unwrap() {
        let o = r.overlap.unwrap();
        assert!((0.15..0.32).contains(&o), "{}: overlap {o} for a target of 0.3", r.name);
    }
}

#[test]
fn two_workers_record_what_one_records() {
    // The shipped model on a small synthetic sequence: --jobs 2 must give each pair the same
    // estimate as one pair at a time (each worker has its own model; records may come in
    // another order).
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    small_synth(&seq, 7);
    let run = |jobs: &str, out: &str| {
        let out = dir.path().join(out);
        let o = imlove(&[
            "-q",
            "eval",
            "--dataset",
            "7scenes",
            "--root",
            seq.to_str().unwrap(),
            "--gap",
            "20",
            "--stride",
            "10",
            "--jobs",
            jobs,
            "--threads",
            "1",
            "--output",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let mut r = read_records(&out.join("pairs.jsonl")).unwrap();
        r.sort_by(|a, b| a.name.cmp(&b.name));
        r.into_iter().map(|r| (r.name, r.transform.expect("registered"))).collect::<Vec<_>>()
    };
    let (one, two) = (run("1", "j1"), run("2", "j2"));
    assert!(one.len() >= 2, "{} pairs", one.len());
    assert_eq!(one, two);
}

#[test]
fn moved_clouds_keep_their_overlap_and_move_the_ground_truth() {
    // `--move SEED`: P moved by a random rigid motion, the ground truth following it. The
    // identity estimate's error then changes (the pairs of this sequence turn 20 degrees), the
    // overlap does not, and the same seed moves the same way.
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    small_synth(&seq, 6);
    let run = |extra: &[&str], out: &str| {
        let out = dir.path().join(out);
        let mut a = vec!["-q", "eval", "--dataset", "7scenes", "--root", seq.to_str().unwrap(), "--gap", "20", "--stride", "10"];
        a.extend_from_slice(&["--method", "identity", "--output", out.to_str().unwrap()]);
        a.extend_from_slice(extra);
        let o = imlove(&a);
        assert!(o.status.success(), "{}", stderr(&o));
        read_records(&out.join("pairs.jsonl")).unwrap()
    };
    let (still, moved, again) = (run(&[], "still"), run(&["--move", "4"], "moved"), run(&["--move", "4"], "again"));
    assert_eq!(still.len(), moved.len());
    for ((s, m), a) in still.iter().zip(&moved).zip(&again) {
        assert_eq!(s.overlap, m.overlap, "{}", s.name);
        let (es, em) = (s.errors.unwrap(), m.errors.unwrap());
        assert!((es.rre_deg - em.rre_deg).abs() > 1.0 || (es.rte_m - em.rte_m).abs() > 0.05, "{}: the move changed nothing", s.name);
        assert_eq!(m.errors.unwrap().rre_deg, a.errors.unwrap().rre_deg);
    }
}
