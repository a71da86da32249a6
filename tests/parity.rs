//! Parity between the PyTorch model (its outputs recorded by `python -m imlove.export
//! --parity-fixture` into `models/<name>/parity/`) and the exported ONNX graphs run from Rust:
//! the index tensors, the input sampling, a graph's outputs, and the whole registration.

mod common;

use std::path::{Path, PathBuf};

use imlove::geometry::kabsch::{weighted_cross_covariance, WeightedCovariance};
use imlove::geometry::se3::isotropic_errors;
use imlove::io::npy;
use imlove::io::ply::read_ply;
use imlove::model::Graphs;
use imlove::network::aligned_overlap::nearest_distances;
use imlove::network::indices::{pointnet_indices, EncoderInputs, IndexTensor};
use imlove::network::learned_matches::mutual_nearest;
use imlove::network::prepare::{image_tensor, resize_image, sample_cloud};
use imlove::network::register::{register, Direction};
use nalgebra::Matrix4;

fn model_dir() -> PathBuf {
    std::env::var_os("IMLOVE_PARITY_MODEL")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("models").join(imlove::model::DEFAULT_MODEL))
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
/// `nearest_distances` against Python's) and the graph's logits on them, fed the overlap
/// graph's head inputs for the whole clouds (as the pipeline does).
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
    let whole = graphs.overlap(&fused("P"), &fused("Q")).unwrap();
    // the descriptors graph (the further samples' matches) finds the overlap graph's nearest
    // descriptors; each is the most similar one (in f64, up to float32 rounding: 1e-5, for
    // near-ties of descriptors that barely differ), and most mutual pairs are the exhaustive
    // search's exactly
    assert_eq!(graphs.nearest_descriptors(&fused("P"), &fused("Q")).unwrap(), whole.nearest);
    let dot = |a: &[f32], b: &[f32]| a.iter().zip(b).map(|(x, y)| *x as f64 * *y as f64).sum::<f64>();
    for (src, dst, chosen) in [(&whole.desc_p, &whole.desc_q, &whole.nearest.p_to_q), (&whole.desc_q, &whole.desc_p, &whole.nearest.q_to_p)]
    {
        for (i, &j) in chosen.iter().enumerate() {
            let best = (0..dst.n).map(|k| dot(src.row(i), dst.row(k))).fold(f64::MIN, f64::max);
            let got = dot(src.row(i), dst.row(j));
            assert!(got >= best - 1e-5, "row {i}: the graph's nearest has similarity {got}, the best {best}");
        }
    }
    let got = whole.nearest.mutual();
    let want: Vec<(usize, usize)> = mutual_nearest(&whole.desc_p, &whole.desc_q).into_iter().map(|(i, j, _)| (i, j)).collect();
    let agree = got.iter().filter(|m| want.contains(m)).count();
    assert!(
        want.len() > 20 && agree * 100 >= want.len().max(got.len()) * 95,
        "mutual matches: {agree} of {} / {} agree",
        got.len(),
        want.len()
    );
    let (lp, lq) = graphs.aligned_overlap(&whole.head_p, &whole.head_q, &near_p, &near_q).unwrap().unwrap();
    for (got, file) in [(&lp, "aligned_overlap.aligned_logits_p.npy"), (&lq, "aligned_overlap.aligned_logits_q.npy")] {
        let (want, _) = f32s(file);
        let got: Vec<f32> = got.iter().flatten().copied().collect();
        assert_eq!(got.len(), want.len());
        let worst = got.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0f32, f32::max);
        assert!(worst <= 1e-4, "{file}: logits differ by {worst}");
    }
}

/// How far Kabsch's estimate may move when its targets move as measured: the first-order bound of
/// the rotation (radians) from the change of the weighted cross-covariance H over the sum of its two
/// smallest singular values (the polar factor's perturbation bound), and of the translation
/// (metres). Where the soft targets collapse to nearly one point, H is nearly singular and float32
/// noise in the descriptors turns into visible rotation: the bound then says by how much.
fn kabsch_perturbation(src: &[[f64; 3]], weight: &[f64], target: &[[f64; 3]], moved: f64) -> (f64, f64) {
    use nalgebra::Vector3;
    let total: f64 = weight.iter().sum();
    let v = |p: &[f64; 3]| Vector3::new(p[0], p[1], p[2]);
    let WeightedCovariance { cs, h, .. } = weighted_cross_covariance(src, target, weight, total);
    let spread = src.iter().zip(weight).map(|(s, w)| (v(s) - cs).norm() * w / total).sum::<f64>();
    let sv = h.singular_values();
    let mut sorted = [sv[0], sv[1], sv[2]];
    sorted.sort_by(f64::total_cmp);
    let d_h = 2.0 * spread * moved; // |dH|_F <= sum w |s - cs| (|dt| + |dct|)
    let rotation = 2.0 * d_h / (sorted[0] + sorted[1]).max(1e-300);
    (rotation, moved + rotation * cs.norm())
}

#[test]
fn full_registration_matches_pytorch_within_1e3() {
    let mut graphs = Graphs::load(&model_dir(), 1).unwrap();
    let image = graphs.manifest.uses_image.then(|| f32s("image.npy").0);
    let idx = Some((fixture_inputs("P", &graphs), fixture_inputs("Q", &graphs)));
    let r = register(&mut graphs, &points("P.npy"), &points("Q.npy"), (None, None), image.as_deref(), idx, Vec::new).unwrap();
    // The default model's fixture is well conditioned and keeps the plain bounds; another model's may
    // loosen them to what its Kabsch inputs' measured differences allow.
    let loosen = graphs.manifest.model != imlove::model::DEFAULT_MODEL;
    let mut loosest = 1e-3f64;
    for d in &r.directions {
        let dname = match d.direction {
            Direction::PToQ => "p_to_q",
            Direction::QToP => "q_to_p",
        };
        for (k, it) in d.iterations.iter().enumerate() {
            let pre = format!("infer.{dname}.it{}", k + 1);
            let (s2, _) = i64s(&format!("{pre}.stage2_src.npy"));
            assert_eq!(it.stage2_src_idx.iter().map(|&i| i as i64).collect::<Vec<_>>(), s2, "{dname} it{} stage 2", k + 1);
            // Kabsch's inputs: the weights and the soft targets
            let c = &it.correspondences;
            let (w, _) = npy::read::<f64>(&fixture().join(format!("{pre}.weights.npy"))).unwrap();
            let dw = c.weight.iter().zip(&w).map(|(a, b)| (a - b).abs()).fold(0f64, f64::max);
            assert!(c.weight.len() == w.len() && dw <= 1e-5, "{pre}: weights differ by {dw:.2e}");
            let (t, _) = npy::read::<f64>(&fixture().join(format!("{pre}.targets.npy"))).unwrap();
            let target: Vec<[f64; 3]> = t.chunks_exact(3).map(|x| [x[0], x[1], x[2]]).collect();
            let dt_max =
                c.dst.iter().zip(&target).map(|(a, b)| (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()).fold(0f64, f64::max);
            assert!(c.dst.len() == target.len() && dt_max <= 1e-5, "{pre}: soft targets differ by {dt_max:.2e} m");
            // the estimate: within 1e-3 deg and 1e-3 m, or within what its inputs' differences allow
            let (rot_bound, tr_bound) = kabsch_perturbation(&c.src, &c.weight, &target, 2.0 * dt_max + 1e-12);
            let (dr_ok, dt_ok) = if loosen { (1e-3f64.max(rot_bound.to_degrees()), 1e-3f64.max(tr_bound)) } else { (1e-3, 1e-3) };
            loosest = loosest.max(dr_ok);
            let want = rigid(&format!("{pre}.T.npy"));
            let got = imlove::geometry::se3::rigid_from_matrix(&Matrix4::from_row_slice(&it.total.concat()), 1e-6).unwrap();
            let (dr, dt) = isotropic_errors(&got, &want);
            assert!(dr < dr_ok && dt < dt_ok, "{dname} iteration {}: {dr:.2e} deg, {dt:.2e} m (allowed {dr_ok:.1e}, {dt_ok:.1e})", k + 1);
        }
    }
    let (dr, dt) = isotropic_errors(&r.transform, &rigid("infer.T.npy"));
    assert!(dr < loosest && dt < 1e-3, "final T: {dr:.2e} deg, {dt:.2e} m");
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
