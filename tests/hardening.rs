//! Bad and awkward input through the CLI: every case gives a result or a one-line error with a
//! non-zero exit, never a panic; big clouds stay within bounded memory; eval survives bad pairs
//! and resumes without losing or repeating pairs.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::*;

fn ex(name: &str) -> String {
    example().join(name).to_str().unwrap().to_string()
}

fn register(p: &str, q: &str, img: &str, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["register", p, q, img];
    args.extend_from_slice(extra);
    imlove(&args)
}

fn ply_header(n: usize, format: &str) -> Vec<u8> {
    format!("ply\nformat {format} 1.0\nelement vertex {n}\nproperty float x\nproperty float y\nproperty float z\nend_header\n").into_bytes()
}

fn binary_ply(points: &[[f32; 3]]) -> Vec<u8> {
    let mut b = ply_header(points.len(), "binary_little_endian");
    for p in points {
        for c in p {
            b.extend_from_slice(&c.to_le_bytes());
        }
    }
    b
}

#[test]
fn bad_point_clouds_give_one_line_errors() {
    let dir = tempfile::tempdir().unwrap();
    let w = |name: &str, bytes: Vec<u8>| {
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        p.to_str().unwrap().to_string()
    };
    let cases = vec![
        (w("empty.ply", vec![]), "empty.ply"),
        (w("notply.ply", b"solid cube\nfacet normal 0 0 1\n".to_vec()), "header"),
        (w("zero.ply", ply_header(0, "ascii")), "0 usable points"),
        (w("one.ply", [ply_header(1, "ascii"), b"1 2 3\n".to_vec()].concat()), "1 usable points"),
        (w("noxyz.ply", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float a\nend_header\n1\n".to_vec()), "no 'x'"),
        (w("trunc.ply", [ply_header(100, "binary_little_endian"), vec![0u8; 50]].concat()), "truncated"),
        (w("short.ply", [ply_header(2, "ascii"), b"1 2 3\n4 5\n".to_vec()].concat()), "malformed"),
        (w("allnan.ply", binary_ply(&vec![[f32::NAN, 0.0, 0.0]; 100])), "0 usable points"),
        (w("same.ply", binary_ply(&vec![[1.0, 2.0, 3.0]; 100])), "identical"),
        (dir.path().join("missing.ply").to_str().unwrap().to_string(), "missing.ply"),
    ];
    for (path, needle) in cases {
        let o = register(&path, &ex("Q.ply"), &ex("I.png"), &[]);
        assert_one_line_error(&o, needle);
        assert!(stderr(&o).contains(Path::new(&path).file_name().unwrap().to_str().unwrap()), "{}", stderr(&o));
    }
}

#[test]
fn nan_points_are_dropped_and_counted_and_extreme_values_work() {
    let dir = tempfile::tempdir().unwrap();
    let p = imlove::io::ply::read_ply(&example().join("P.ply")).unwrap();
    let mut pts = p.points.clone();
    for k in 0..37 {
        pts[k * 11] = [f32::NAN, f32::INFINITY, 0.0];
    }
    let path = dir.path().join("nanmix.ply");
    std::fs::write(&path, binary_ply(&pts)).unwrap();
    let o = register(path.to_str().unwrap(), &ex("Q.ply"), &ex("I.png"), &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains(&format!("dropped 37 of {} points", pts.len())), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    assert_eq!(out.lines().count(), 4, "{out}");
    assert!(out.split_whitespace().all(|v| v.parse::<f64>().is_ok_and(f64::is_finite)), "{out}");
    // Coordinates near f32's limits: no panic, a finite answer or a clean error.
    let far: Vec<[f32; 3]> = p.points.iter().map(|q| [q[0] * 1e30, q[1] * 1e30, q[2] * 1e30]).collect();
    let path = dir.path().join("far.ply");
    std::fs::write(&path, binary_ply(&far)).unwrap();
    let o = register(path.to_str().unwrap(), &ex("Q.ply"), &ex("I.png"), &[]);
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    if o.status.success() {
        let out = String::from_utf8_lossy(&o.stdout).to_string();
        assert!(out.split_whitespace().all(|v| v.parse::<f64>().is_ok_and(f64::is_finite)), "{out}");
    }
}

#[test]
fn clouds_of_a_few_dozen_points_register() {
    // 40 points: the encoder's coarsest levels hold fewer points than its 3-nearest interpolation
    // takes (the graph once refused them: "invalid dimensions for input: interp3").
    let dir = tempfile::tempdir().unwrap();
    let p = imlove::io::ply::read_ply(&example().join("P.ply")).unwrap();
    let few: Vec<[f32; 3]> = p.points.iter().step_by(p.points.len() / 40).take(40).copied().collect();
    let path = dir.path().join("few.ply");
    std::fs::write(&path, binary_ply(&few)).unwrap();
    let o = register(path.to_str().unwrap(), &ex("Q.ply"), &ex("I.png"), &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(out.split_whitespace().all(|v| v.parse::<f64>().is_ok_and(f64::is_finite)), "{out}");
}

#[test]
fn images_of_every_kind_or_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    let rgb = image::open(example().join("I.png")).unwrap();
    rgb.to_luma8().save(d("grey.png")).unwrap();
    rgb.to_rgba8().save(d("rgba.png")).unwrap();
    rgb.to_rgb16().save(d("deep.png")).unwrap();
    image::RgbImage::from_pixel(1, 1, image::Rgb([90, 90, 90])).save(d("tiny.png")).unwrap();
    image::RgbImage::from_pixel(31, 200, image::Rgb([90, 90, 90])).save(d("narrow.png")).unwrap();
    image::RgbImage::from_pixel(32, 32, image::Rgb([90, 90, 90])).save(d("small.png")).unwrap();
    for ok in ["grey.png", "rgba.png", "deep.png", "small.png"] {
        let o = register(&ex("P.ply"), &ex("Q.ply"), &d(ok), &[]);
        assert!(o.status.success(), "{ok}: {}", stderr(&o));
    }
    std::fs::write(d("text.png"), b"this is not an image").unwrap();
    let bytes = std::fs::read(example().join("I.png")).unwrap();
    std::fs::write(d("cut.png"), &bytes[..bytes.len() / 3]).unwrap();
    // A PNG header claiming 100000 x 100000 pixels: refused, not allocated.
    let mut huge = b"\x89PNG\r\n\x1a\n\x00\x00\x00\x0dIHDR".to_vec();
    huge.extend_from_slice(&100_000u32.to_be_bytes());
    huge.extend_from_slice(&100_000u32.to_be_bytes());
    huge.extend_from_slice(&[8, 2, 0, 0, 0, 0, 0, 0, 0]);
    std::fs::write(d("huge.png"), &huge).unwrap();
    for (bad, needle) in [("text.png", "text.png"), ("cut.png", "cut.png"), ("huge.png", "huge.png"), ("none.png", "none.png")] {
        let o = register(&ex("P.ply"), &ex("Q.ply"), &d(bad), &[]);
        assert_one_line_error(&o, needle);
    }
    // Images under 32 pixels on a side are refused (they used to be upscaled), naming the minimum.
    for (bad, size) in [("tiny.png", "1x1"), ("narrow.png", "31x200")] {
        let o = register(&ex("P.ply"), &ex("Q.ply"), &d(bad), &[]);
        assert_one_line_error(&o, &format!("{bad}: bad image: {size} pixels, at least 32 on each side"));
    }
}

#[test]
fn clouds_too_small_after_voxelising_are_refused_and_small_ones_work() {
    let dir = tempfile::tempdir().unwrap();
    // 500 points in a 5 cm cube: 500 read, but only 8 voxels of 2.5 cm.
    let mut s = 7u64;
    let mut r = || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((s >> 40) as f32 / (1u64 << 24) as f32) * 0.049
    };
    let clump: Vec<[f32; 3]> = (0..500).map(|_| [1.0 + r(), 0.5 + r(), 2.0 + r()]).collect();
    let path = dir.path().join("clump.ply");
    std::fs::write(&path, binary_ply(&clump)).unwrap();
    let o = register(path.to_str().unwrap(), &ex("Q.ply"), &ex("I.png"), &[]);
    assert_one_line_error(&o, "clump.ply: bad point cloud: 8 points after voxel averaging at 0.025 m (of 500 read), at least 32");
    // Without voxel averaging the same cloud has enough points.
    let o = register(path.to_str().unwrap(), &ex("Q.ply"), &ex("I.png"), &["--voxel", "0"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // A cloud of fewer points than the model's N (but above the minimum) is used whole.
    let p = imlove::io::ply::read_ply(&example().join("P.ply")).unwrap();
    let few: Vec<[f32; 3]> = p.points.iter().step_by(p.len() / 300).copied().collect();
    assert!(few.len() < 1024, "{}", few.len());
    let path = dir.path().join("few.ply");
    std::fs::write(&path, binary_ply(&few)).unwrap();
    let o = register(path.to_str().unwrap(), &ex("Q.ply"), &ex("I.png"), &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(String::from_utf8_lossy(&o.stdout).lines().count(), 4);
}

fn copy_model(to: &Path) -> PathBuf {
    let src = imlove::model::default_model_dir();
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(&src).unwrap() {
        let e = e.unwrap();
        if e.path().is_file() {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
    to.to_path_buf()
}

#[test]
fn model_and_runtime_problems_say_what_to_do() {
    let dir = tempfile::tempdir().unwrap();
    let run = |m: &Path, env: Option<(&str, &str)>| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_imlove"));
        c.args(["register", &ex("P.ply"), &ex("Q.ply"), &ex("I.png"), "--model", m.to_str().unwrap()]);
        if let Some((k, v)) = env {
            c.env(k, v);
        }
        c.output().unwrap()
    };
    assert_one_line_error(&run(&dir.path().join("nowhere"), None), "does not exist");
    let m = copy_model(&dir.path().join("m1"));
    std::fs::remove_file(m.join("overlap.onnx")).unwrap();
    assert_one_line_error(&run(&m, None), "overlap.onnx");
    let m = copy_model(&dir.path().join("m2"));
    std::fs::write(m.join("fusion.onnx"), b"garbage").unwrap();
    assert_one_line_error(&run(&m, None), "checksum");
    let m = copy_model(&dir.path().join("m3"));
    let text = std::fs::read_to_string(m.join("manifest.json")).unwrap().replacen("\"version\": 2", "\"version\": 99", 1);
    std::fs::write(m.join("manifest.json"), text).unwrap();
    assert_one_line_error(&run(&m, None), "version 99");
    // A tensor renamed in the manifest's listing, and a graph whose own tensors are not the
    // contract's (the overlap graph's file replaced by the fusion graph): load errors naming them.
    let m = copy_model(&dir.path().join("m5"));
    let text = std::fs::read_to_string(m.join("manifest.json")).unwrap().replacen("\"desc_q\"", "\"descriptors_q\"", 1);
    std::fs::write(m.join("manifest.json"), text).unwrap();
    assert_one_line_error(&run(&m, None), "no output 'desc_q'");
    let m = copy_model(&dir.path().join("m6"));
    let mut manifest: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(m.join("manifest.json")).unwrap()).unwrap();
    let fusion = manifest["graphs"]["fusion"].clone();
    manifest["graphs"]["overlap"]["file"] = fusion["file"].clone();
    manifest["graphs"]["overlap"]["sha256"] = fusion["sha256"].clone();
    std::fs::write(m.join("manifest.json"), serde_json::to_string(&manifest).unwrap()).unwrap();
    assert_one_line_error(&run(&m, None), "no input 'fused_p'");
    // A manifest whose point_colors contradicts its point encoder's inputs (either way round).
    let m = copy_model(&dir.path().join("m7"));
    let mut manifest: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(m.join("manifest.json")).unwrap()).unwrap();
    let takes = manifest["points"]["point_colors"].as_bool().unwrap_or(false);
    manifest["points"]["point_colors"] = (!takes).into();
    std::fs::write(m.join("manifest.json"), serde_json::to_string(&manifest).unwrap()).unwrap();
    let why = if takes {
        "point_colors is false but the point encoder takes colours"
    } else {
        "point_colors is true but the point encoder does not take colours"
    };
    assert_one_line_error(&run(&m, None), why);
    let good = copy_model(&dir.path().join("m4"));
    assert_one_line_error(&run(&good, Some(("ORT_DYLIB_PATH", "/nonexistent/libonnxruntime.so"))), "ORT_DYLIB_PATH");
    let fake = dir.path().join("libonnxruntime.so");
    std::fs::write(&fake, b"not a library").unwrap();
    assert_one_line_error(&run(&good, Some(("ORT_DYLIB_PATH", fake.to_str().unwrap()))), "could not be loaded");
}

/// Peak resident memory of a child, polled from /proc while it runs (kB).
fn run_measuring_rss(args: &[&str]) -> (std::process::Output, u64) {
    let child = Command::new(env!("CARGO_BIN_EXE_imlove"))
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let status = format!("/proc/{}/status", child.id());
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let s2 = stop.clone();
    let poll = std::thread::spawn(move || {
        let mut peak = 0u64;
        while !s2.load(std::sync::atomic::Ordering::Relaxed) {
            if let Ok(t) = std::fs::read_to_string(&status) {
                if let Some(l) = t.lines().find(|l| l.starts_with("VmHWM:")) {
                    peak = peak.max(l.split_whitespace().nth(1).unwrap().parse().unwrap_or(0));
                }
            }
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        peak
    });
    let out = child.wait_with_output().unwrap();
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    (out, poll.join().unwrap())
}

#[test]
fn two_million_points_register_within_a_gigabyte() {
    let dir = tempfile::tempdir().unwrap();
    // A scanned corner: three walls of 4 m, 2.1 million points.
    let p = imlove::io::ply::read_ply(&example().join("P.ply")).unwrap();
    let mut pts = Vec::with_capacity(2_100_000);
    let mut s = 1u64;
    let mut r = || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 40) as f32 / (1u64 << 24) as f32
    };
    while pts.len() < 2_100_000 {
        let (a, b) = (r() * 4.0, r() * 4.0);
        pts.push([a, b, 3.0]);
        pts.push([a, 0.0, 3.0 - b * 0.5]);
        pts.push([0.0, a, 3.0 - b * 0.5]);
    }
    pts.extend_from_slice(&p.points);
    let path = dir.path().join("big.ply");
    std::fs::write(&path, binary_ply(&pts)).unwrap();
    let (o, peak_kb) = run_measuring_rss(&["register", path.to_str().unwrap(), &ex("Q.ply"), &ex("I.png")]);
    assert!(o.status.success(), "{}", stderr(&o));
    eprintln!("peak RSS {peak_kb} kB for {} points", pts.len());
    assert!(peak_kb > 0 && peak_kb < 1_000_000, "peak RSS {peak_kb} kB");
}

#[test]
fn eval_records_bad_pairs_and_resumes_without_repeats() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("pairs");
    example_pairs(&root, &["a", "b", "c"], "b");
    let out = dir.path().join("out");
    let args = |extra: &[&str]| {
        let mut v = vec!["-q", "eval", "--dataset", "pairs", "--root", root.to_str().unwrap(), "--output", out.to_str().unwrap()];
        v.extend_from_slice(extra);
        v.into_iter().map(String::from).collect::<Vec<_>>()
    };
    let run = |a: Vec<String>| Command::new(env!("CARGO_BIN_EXE_imlove")).args(&a).output().unwrap();
    let o = run(args(&["--limit", "2"]));
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(args(&["--resume"]));
    assert!(o.status.success(), "{}", stderr(&o));
    let recs = imlove::eval::records::read_records(&out.join("pairs.jsonl")).unwrap();
    let names: Vec<&str> = recs.iter().map(|r| r.name.as_str()).collect();
    assert_eq!(names, vec!["a", "b", "c"]);
    assert!(recs[1].error.as_deref().unwrap().contains("P.ply"), "{:?}", recs[1].error);
    assert!(recs[0].errors.is_some() && recs[2].errors.is_some());
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["summary"]["failures"], 1);
    assert_eq!(summary["summary"]["pairs"], 3);
}
