//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The real data folder (`../shared/data` beside the repo, or `IMLOVE_SHARED_DATA`). Tests that
/// use it are named `real_data_*` and fail with this message when it is absent.
pub fn shared_data() -> PathBuf {
    let p = std::env::var_os("IMLOVE_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data"));
    assert!(
        p.join("7scenes-redkitchen").is_dir(),
        "real-data test needs the shared data at {} (set IMLOVE_SHARED_DATA; see README 'Data')",
        p.display()
    );
    p
}

pub fn redkitchen() -> PathBuf {
    shared_data().join("7scenes-redkitchen")
}

pub fn tum_desk() -> PathBuf {
    shared_data().join("tum-fr1-desk-9")
}

/// TUM fr1_rpy, its first 350 associated frames (`rgbd_assoc.txt`, no rgb.txt / depth.txt).
pub fn tum_rpy() -> PathBuf {
    shared_data().join("tum-fr1-rpy-0-349")
}

/// The Redwood/Open3D living room (211 frames, `trajectory.log`).
pub fn livingroom() -> PathBuf {
    shared_data().join("livingroom1-micro")
}

/// The shipped example pair (`examples/synthetic-room`).
pub fn example() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/synthetic-room")
}

/// A `pairs` dataset under `root`: one folder per name, each a copy of the example pair, with
/// the P.ply of `broken` made unreadable.
pub fn example_pairs(root: &Path, names: &[&str], broken: &str) {
    for name in names {
        let d = root.join(name);
        std::fs::create_dir_all(&d).unwrap();
        for f in ["P.ply", "Q.ply", "I.png", "gt.txt"] {
            std::fs::copy(example().join(f), d.join(f)).unwrap();
        }
    }
    std::fs::write(root.join(broken).join("P.ply"), b"broken").unwrap();
}

/// Runs the `imlove` binary built for these tests.
pub fn imlove(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_imlove")).args(args).output().expect("run imlove")
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Asserts a failed run: non-zero exit and a single `error:` line on stderr mentioning `needle`.
pub fn assert_one_line_error(o: &Output, needle: &str) {
    let err = stderr(o);
    assert!(!o.status.success(), "expected failure, stderr: {err}");
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(lines.len(), 1, "expected one error line, got: {err}");
    assert!(lines[0].contains(needle), "error line should mention '{needle}': {}", lines[0]);
    assert!(!err.contains("panicked"), "panic: {err}");
}

/// A small synthetic sequence rendered into `dir` (41 frames, 160x120, the hand-held walk).
pub fn small_synth(dir: &Path, seed: u64) {
    small_synth_with(dir, seed, &[]);
}

/// `small_synth` with extra `synth` arguments (e.g. `--path orbit`: a steady 1 degree per frame).
pub fn small_synth_with(dir: &Path, seed: u64, extra: &[&str]) {
    let seed = seed.to_string();
    let mut args = vec![
        "-q",
        "synth",
        "--out",
        dir.to_str().unwrap(),
        "--seed",
        &seed,
        "--frames",
        "41",
        "--width",
        "160",
        "--height",
        "120",
        "--deg-per-frame",
        "1.0",
    ];
    args.extend_from_slice(extra);
    let o = imlove(&args);
    assert!(o.status.success(), "synth failed: {}", stderr(&o));
}

/// A JSON 4 x 4 array of rows as a rigid transform.
pub fn rigid_of(rows: &serde_json::Value) -> imlove::geometry::Rigid {
    use imlove::geometry::se3::rigid_from_matrix;
    use imlove::io::matrix::parse_matrix4;
    let text: String = rows
        .as_array()
        .unwrap()
        .iter()
        .map(|r| format!("{}\n", r.as_array().unwrap().iter().map(|x| x.to_string()).collect::<Vec<_>>().join(" ")))
        .collect();
    rigid_from_matrix(&parse_matrix4(&text).unwrap(), 1e-4).unwrap()
}

/// `imlove register --json` of the shipped example with `flags`, its report.
pub fn register_example_json(flags: &[&str]) -> serde_json::Value {
    let e = example();
    let (p, q, img) = (e.join("P.ply"), e.join("Q.ply"), e.join("I.png"));
    let mut args = vec!["register", p.to_str().unwrap(), q.to_str().unwrap(), img.to_str().unwrap(), "--json"];
    args.extend_from_slice(flags);
    let o = imlove(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_slice(&o.stdout).unwrap()
}
