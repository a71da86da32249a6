//! Parity between the PyTorch model (its outputs recorded by `python -m imlove.export
//! --parity-fixture` into `models/<name>/parity/`) and the exported ONNX graphs run from Rust:
//! the index tensors, the input sampling, a graph's outputs, and the whole registration.

mod common;

use std::path::{Path, PathBuf};

use imlove::geometry::se3::isotropic_errors;
use imlove::io::npy;
use imlove::io::ply::read_ply;
use imlove::model::Graphs;
use imlove::pipeline::aligned::nearest_distances;
use imlove::pipeline::indices::{pointnet_indices, EncoderInputs, IndexTensor};
use imlove::pipeline::prepare::{image_tensor, resize_image, sample_cloud};
use imlove::pipeline::register::{register, Direction};
use nalgebra::Matrix4;

fn model_dir() -> PathBuf {
    std::env::var_os("IMLOVE_PARITY_MODEL")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("models").join(imlove::cli::flags::DEFAULT_MODEL))
}

fn fixture() -> PathBuf {
    let d = model_dir().join("parity");
    assert!(d.join("fixture.json").is_file(), "no parity fixture at {} (scripts/parity_fixture.sh makes it)", d.display());
    d
}

fn f32s(name: &str) -> (Vec<f32>, Vec<usize>) {
    npy::read::<f32>(&fixture().join(name)).unwrap()
}

fn i64s(name: &str) -> (Vec<i64>, Vec<usize>) {
    npy::read::<i64>(&fixture().join(name)).unwrap()
}

fn points(name: &str) -> Vec<[f32; 3]> {
    f32s(name).0.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
}

fn rigid(name: &str) -> imlove::geometry::Rigid {
    let (d, _) = npy::read::<f64>(&fixture().join(name)).unwrap();
    imlove::geometry::se3::rigid_from_matrix(&Matrix4::from_row_slice(&d), 1e-6).unwrap()
}

/// The encoder inputs Python used: its index tensors and, for a model with normals or point
/// colours, its normals or colour features.
fn fixture_inputs(cloud: &str, graphs: &Graphs) -> EncoderInputs {
    let indices = fixture_indices(cloud, &graphs.manifest.index_names());
    let normals = (graphs.manifest.points.normal_k > 0).then(|| points(&format!("{cloud}_normals.npy")));
    let colors = graphs.manifest.points.point_colors.then(|| {
        let (d, _) = f32s(&format!("{cloud}_colors.npy"));
        d.chunks_exact(4).map(|c| [c[0], c[1], c[2], c[3]]).collect()
    });
    EncoderInputs { indices, normals, colors }
}

fn fixture_indices(cloud: &str, names: &[String]) -> Vec<IndexTensor> {
    names
        .iter()
        .map(|n| {
            let (d, s) = i64s(&format!("{cloud}_{n}.npy"));
            (n.clone(), s, d)
        })
        .collect()
}

#[test]
fn index_tensors_and_sampling_match_python() {
    let graphs = Graphs::load(&model_dir(), 1).unwrap();
    let names = graphs.manifest.index_names();
    for c in ["P", "Q"] {
        let ours = pointnet_indices(&points(&format!("{c}.npy")), &graphs.manifest.points);
        let theirs = fixture_indices(c, &names);
        for (a, b) in ours.iter().zip(&theirs) {
            assert_eq!(a.0, b.0);
            assert_eq!(a.1, b.1, "{c} {} shape", a.0);
            let diff = a.2.iter().zip(&b.2).filter(|(x, y)| x != y).count();
            assert_eq!(diff, 0, "{c} {}: {diff} indices differ", a.0);
        }
        // Normals (point-pair-feature models): the same PCA and orientation rule as Python's.
        if graphs.manifest.points.normal_k > 0 {
            let pts = points(&format!("{c}.npy"));
            let ours = EncoderInputs::new(&pts, None, &graphs.manifest.points).normals.unwrap();
            let theirs = points(&format!("{c}_normals.npy"));
            assert_eq!(ours.len(), theirs.len());
            let worst =
                ours.iter().zip(&theirs).map(|(a, b)| (0..3).map(|i| (a[i] - b[i]).abs()).fold(0f32, f32::max)).fold(0f32, f32::max);
            assert!(worst < 1e-4, "{c} normals differ by up to {worst}");
        }
        // Input sampling from the triplet's file: FPS to N, same order.
        let cloud = read_ply(&fixture().join(format!("{c}.ply"))).unwrap();
        let s = sample_cloud(&cloud, 0.0, graphs.manifest.points.num_points);
        let (want, _) = i64s(&format!("{c}_sample_idx.npy"));
        assert_eq!(s.indices.iter().map(|&i| i as i64).collect::<Vec<_>>(), want, "{c} sampling");
    }
}

#[test]
fn image_resize_is_close_to_pil() {
    let graphs = Graphs::load(&model_dir(), 1).unwrap();
    let Some(spec) = graphs.manifest.image.clone() else { return };
    let img = imlove::io::image::read_rgb(&fixture().join("I.png")).unwrap();
    let ours = resize_image(&img, &spec);
    let (theirs, shape) = npy::read::<u8>(&fixture().join("image_u8.npy")).unwrap();
    assert_eq!(shape, vec![spec.height as usize, spec.width as usize, 3]);
    let diffs: Vec<i32> = ours.as_raw().iter().zip(&theirs).map(|(a, b)| (*a as i32 - *b as i32).abs()).collect();
    let mean = diffs.iter().sum::<i32>() as f64 / diffs.len() as f64;
    assert!(mean < 1.0, "mean |difference| {mean} grey levels");
    // The normalisation of the same 8-bit image is exact.
    let u8img = image::RgbImage::from_raw(spec.width, spec.height, theirs).unwrap();
    let t = image_tensor(&u8img, &spec);
    let (want, _) = f32s("image.npy");
    let worst = t.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0f32, f32::max);
    assert!(worst < 1e-5, "normalisation differs by {worst}");
}

#[test]
fn graph_outputs_match_pytorch_within_1e4() {
    let mut graphs = Graphs::load(&model_dir(), 1).unwrap();
    let image = graphs.manifest.uses_image.then(|| f32s("image.npy").0);
    let img = image.as_ref().map(|x| graphs.image_features(x).unwrap().unwrap());
    for c in ["P", "Q"] {
        let f = graphs.encode(&points(&format!("{c}.npy")), &fixture_inputs(c, &graphs)).unwrap();
        let (_, logits) = graphs.fuse(&f, img.as_ref()).unwrap();
        let (want, _) = f32s(&format!("fusion.frustum_logits_{c}.npy"));
        let got: Vec<f32> = logits.iter().flatten().copied().collect();
        let worst = got.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0f32, f32::max);
        assert!(worst <= 1e-4, "{c} frustum logits differ by {worst}");
    }
}

/// The after-registration overlap head: the distances under the fixture's estimate (Rust's
/// `nearest_distances` against Python's) and the graph's logits on them.
#[test]
fn aligned_overlap_matches_pytorch_within_1e4() {
    let mut graphs = Graphs::load(&model_dir(), 1).unwrap();
    assert!(graphs.has_aligned_overlap(), "the shipped model should have the after-registration overlap head");
    let (near_p, near_q) = nearest_distances(&points("P.npy"), &points("Q.npy"), &rigid("infer.T.npy"));
    for (got, file) in [(&near_p, "aligned_overlap.near_p.npy"), (&near_q, "aligned_overlap.near_q.npy")] {
        let (want, _) = f32s(file);
        let worst = got.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0f32, f32::max);
        assert!(worst <= 1e-5, "{file}: distances differ by {worst}");
    }
    let fused = |c: &str| {
        let (data, shape) = f32s(&format!("fusion.fused_{c}.npy"));
        imlove::model::graphs::Features { data, n: shape[1], c: shape[2] }
    };
    let (lp, lq) = graphs.aligned_overlap(&fused("P"), &fused("Q"), &near_p, &near_q).unwrap().unwrap();
    for (got, file) in [(&lp, "aligned_overlap.aligned_logits_p.npy"), (&lq, "aligned_overlap.aligned_logits_q.npy")] {
        let (want, _) = f32s(file);
        let got: Vec<f32> = got.iter().flatten().copied().collect();
        assert_eq!(got.len(), want.len());
        let worst = got.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0f32, f32::max);
        assert!(worst <= 1e-4, "{file}: logits differ by {worst}");
    }
}

#[test]
fn full_registration_matches_pytorch_within_1e3() {
    let mut graphs = Graphs::load(&model_dir(), 1).unwrap();
    let image = graphs.manifest.uses_image.then(|| f32s("image.npy").0);
    let idx = Some((fixture_inputs("P", &graphs), fixture_inputs("Q", &graphs)));
    let r = register(&mut graphs, &points("P.npy"), &points("Q.npy"), (None, None), image.as_deref(), idx, Vec::new).unwrap();
    for d in &r.directions {
        let dname = match d.direction {
            Direction::PToQ => "p_to_q",
            Direction::QToP => "q_to_p",
        };
        for (k, it) in d.iterations.iter().enumerate() {
            let want = rigid(&format!("infer.{dname}.it{}.T.npy", k + 1));
            let got = imlove::geometry::se3::rigid_from_matrix(&Matrix4::from_row_slice(&it.total.concat()), 1e-6).unwrap();
            let (dr, dt) = isotropic_errors(&got, &want);
            assert!(dr < 1e-3 && dt < 1e-3, "{dname} iteration {}: {dr:.2e} deg, {dt:.2e} m", k + 1);
            let (s2, _) = i64s(&format!("infer.{dname}.it{}.stage2_src.npy", k + 1));
            assert_eq!(it.stage2_src_idx.iter().map(|&i| i as i64).collect::<Vec<_>>(), s2, "{dname} it{} stage 2", k + 1);
        }
    }
    let (dr, dt) = isotropic_errors(&r.transform, &rigid("infer.T.npy"));
    assert!(dr < 1e-3 && dt < 1e-3, "final T: {dr:.2e} deg, {dt:.2e} m");
}

/// The shipped model's point input is rotation invariant: registering P rotated about the sensor
/// (its normals rotated with it, indices kept, as `EncoderInputs::rotated` gives them) and Q yields
/// the same alignment, T' · R = T, through the ONNX graphs. The paper's "xyz" input fails this.
#[test]
fn rotated_source_gives_the_same_alignment() {
    let mut graphs = Graphs::load(&model_dir(), 1).unwrap();
    assert_eq!(graphs.manifest.points.point_input, "ppf", "the shipped model should take point-pair features");
    let image = graphs.manifest.uses_image.then(|| f32s("image.npy").0);
    let (p, q) = (points("P.npy"), points("Q.npy"));
    let spec = graphs.manifest.points.clone();
    let base = register(&mut graphs, &p, &q, (None, None), image.as_deref(), None, Vec::new).unwrap();
    let r = imlove::geometry::se3::axis_angle([0.3, -1.0, 0.5], 50f64.to_radians());
    let rot = imlove::geometry::se3::rigid(r, nalgebra::Vector3::zeros());
    let p_rot: Vec<[f32; 3]> = p
        .iter()
        .map(|x| {
            let m = rot * nalgebra::Point3::new(x[0] as f64, x[1] as f64, x[2] as f64);
            [m.x as f32, m.y as f32, m.z as f32]
        })
        .collect();
    let inputs = (EncoderInputs::new(&p, None, &spec).rotated(&r), EncoderInputs::new(&q, None, &spec));
    let moved = register(&mut graphs, &p_rot, &q, (None, None), image.as_deref(), Some(inputs), Vec::new).unwrap();
    let (dr, dt) = isotropic_errors(&(moved.transform * rot), &base.transform);
    assert!(dr < 1e-2 && dt < 1e-3, "T' R vs T: {dr:.2e} deg, {dt:.2e} m");
    // and the rotation is not absorbed trivially: the two estimates differ by about 50 degrees
    let (d_raw, _) = isotropic_errors(&moved.transform, &base.transform);
    assert!((d_raw - 50.0).abs() < 1.0, "{d_raw}");
}
