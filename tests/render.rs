//! The picture of a registration (`register --render`): the two-panel PNG, and that its "after"
//! panel brings P onto Q on a pair with a known transform.

mod common;

use std::path::Path;

use common::*;
use imlove::geometry::Rigid;
use imlove::render::{coverage, image_size, render_pair, PairScene, RenderOptions};

fn example_scene_points() -> (Vec<[f32; 3]>, Vec<[f32; 3]>, Rigid) {
    let read = |n: &str| imlove::io::ply::read_ply(&example().join(n)).unwrap();
    let sample = |n: &str| imlove::network::prepare::sample_cloud(&read(n), 0.025, 4096).points;
    let gt = imlove::io::matrix::read_rigid(&example().join("gt.txt"), 1e-4).unwrap();
    (sample("P.ply"), sample("Q.ply"), gt)
}

#[test]
fn after_panel_brings_the_example_pair_together_under_its_ground_truth() {
    let (p, q, gt) = example_scene_points();
    let opts = RenderOptions::default();
    let scene = |transform| PairScene { p: &p, q: &q, transform, overlap_p: &[], overlap_q: &[], legend: vec![] };
    let [before, after] = coverage(&scene(gt), &opts);
    let (b, a) = (before.coinciding(0.1), after.coinciding(0.1));
    assert!(a as f64 > 1.5 * b as f64, "after {a} vs before {b} coinciding pixels");
    // The check can fail: T = identity leaves "after" as "before".
    let [before, after] = coverage(&scene(Rigid::identity()), &opts);
    assert!(after.coinciding(0.1) <= before.coinciding(0.1));
    if let Some(dir) = std::env::var_os("IMLOVE_RENDER_SAMPLE") {
        let img = render_pair(&PairScene { legend: vec!["ground truth T".into()], ..scene(gt) }, &opts);
        img.save(Path::new(&dir).join("example-gt.png")).unwrap();
    }
}

#[test]
fn register_render_writes_the_two_panel_png() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("result.png");
    let ex = |n: &str| example().join(n).to_str().unwrap().to_string();
    let o = imlove(&["register", &ex("P.ply"), &ex("Q.ply"), &ex("I.png"), "--render", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let img = image::open(&out).unwrap().into_rgb8();
    assert_eq!(img.dimensions(), image_size(&RenderOptions::default(), 1));
    assert_eq!(img.dimensions(), (1328, 596));
    // Blue (P) and yellow (Q) points are drawn in both panels.
    for half in [0..664u32, 664..1328] {
        let count = |f: &dyn Fn([u8; 3]) -> bool| img.enumerate_pixels().filter(|(x, _, p)| half.contains(x) && f(p.0)).count();
        assert!(count(&|c| c[2] > 120 && c[0] < 100) > 500, "blue in {half:?}");
        assert!(count(&|c| c[0] > 120 && c[1] > 100 && c[2] < 80) > 500, "yellow in {half:?}");
    }
    if let Some(keep) = std::env::var_os("IMLOVE_RENDER_SAMPLE") {
        std::fs::copy(&out, Path::new(&keep).join("example-register.png")).unwrap();
    }
    // An unwritable destination is a one-line error naming it.
    let o = imlove(&["register", &ex("P.ply"), &ex("Q.ply"), &ex("I.png"), "--render", "/nonexistent/dir/r.png"]);
    assert_one_line_error(&o, "/nonexistent/dir");
}

#[test]
fn eval_render_dir_writes_one_png_per_registered_pair() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("pairs");
    example_pairs(&root, &["kitchen-1", "kitchen-2", "broken"], "broken");
    let pictures = dir.path().join("pictures");
    let o = imlove(&[
        "-q",
        "eval",
        "--dataset",
        "pairs",
        "--root",
        root.to_str().unwrap(),
        "--render-dir",
        pictures.to_str().unwrap(),
        "--match-samples",
        "1",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut names: Vec<String> =
        std::fs::read_dir(&pictures).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    assert_eq!(names, ["kitchen-1.png", "kitchen-2.png"]);
    let img = image::open(pictures.join("kitchen-1.png")).unwrap();
    assert_eq!((img.width(), img.height()), image_size(&RenderOptions::default(), 2));
}
