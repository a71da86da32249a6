//! FPFH parity with Open3D, and the FPFH + RANSAC registration on a procedural scene.
//!
//! The fixture (tests/fixtures/fpfh, made by scripts/fpfh_fixture.py with Open3D 0.20) holds a
//! voxelised procedural scene, Open3D's normals and Open3D's `compute_fpfh_feature` with
//! `KDTreeSearchParamHybrid(0.25, 100)`. The Rust FPFH gets the same points and normals.
//!
//! Bound: the mean absolute difference per bin must stay under 1e-4 (each block sums to 200).
//! Both sides compute in f64 with the same formulas, neighbour rule and summation order, so
//! the only differences are the fixture's f32 storage of Open3D's histograms (≤ 100 · 2⁻²⁴
//! ≈ 6e-6 per bin) and, rarely, a neighbour exactly tied at the max_nn-th place or a pair
//! feature within an ulp of a bin edge. One such flip moves 2 · 100/k between two bins of one
//! point, about 1e-3 of the mean over 1687 points x 33 bins; the bound allows none, and the
//! worst single bin is reported.

use std::path::Path;

use imlove::geometry::fpfh::{compute_fpfh, FPFH_BINS};
use imlove::geometry::hybrid::HybridSearch;
use imlove::io::npy;

fn fixture(name: &str) -> (Vec<f64>, Vec<usize>) {
    npy::read::<f64>(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/fpfh").join(name)).unwrap()
}

fn triples(flat: &[f64]) -> Vec<[f64; 3]> {
    flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
}

#[test]
fn fpfh_matches_open3d_on_the_fixture() {
    let (p, ps) = fixture("points.npy");
    let (n, ns) = fixture("normals.npy");
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/fpfh/fpfh.npy");
    let (want, ws) = npy::read::<f32>(&path).unwrap();
    assert_eq!((ps[1], ns[1], ws[1]), (3, 3, FPFH_BINS));
    assert!(ps[0] > 1000 && ps[0] == ns[0] && ps[0] == ws[0]);
    let got = compute_fpfh(&triples(&p), &triples(&n), &HybridSearch { radius: 0.25, max_nn: 100 }).unwrap();
    let mut sum = 0.0f64;
    let mut worst = (0.0f64, 0, 0);
    for (i, h) in got.iter().enumerate() {
        for j in 0..FPFH_BINS {
            let d = (h[j] as f64 - want[i * FPFH_BINS + j] as f64).abs();
            sum += d;
            if d > worst.0 {
                worst = (d, i, j);
            }
        }
    }
    let mad = sum / (got.len() * FPFH_BINS) as f64;
    eprintln!("FPFH vs Open3D: mean |diff| per bin {mad:.3e}, worst {:.3e} (point {}, bin {})", worst.0, worst.1, worst.2);
    assert!(mad < 1e-4, "mean absolute difference per bin {mad:.3e} (worst {:.3e} at point {} bin {})", worst.0, worst.1, worst.2);
}

mod registration {
    use imlove::geometry::cloud::PointCloud;
    use imlove::geometry::se3::{axis_angle, isotropic_errors, rigid, RigidExt};
    use imlove::registration::fpfh::{register_fpfh, FpfhOptions, FpfhRansac};
    use imlove::rng::Rng;
    use nalgebra::Vector3;

    /// n points on origin + [0,1] u + [0,1] v with 3 mm noise.
    fn rect(rng: &mut Rng, o: [f64; 3], u: [f64; 3], v: [f64; 3], n: usize, out: &mut Vec<[f32; 3]>) {
        for _ in 0..n {
            let (a, b) = (rng.range(0.0, 1.0), rng.range(0.0, 1.0));
            out.push(std::array::from_fn(|k| (o[k] + a * u[k] + b * v[k] + rng.range(-0.003, 0.003)) as f32));
        }
    }

    /// n points on a ball with 3 mm noise.
    fn ball(rng: &mut Rng, c: [f64; 3], r: f64, n: usize, out: &mut Vec<[f32; 3]>) {
        let mut k = 0;
        while k < n {
            let d = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
            let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            if l > 0.1 && l <= 1.0 {
                out.push(std::array::from_fn(|i| (c[i] + (r + rng.range(-0.003, 0.003)) * d[i] / l) as f32));
                k += 1;
            }
        }
    }

    /// A room corner seen from a sensor at the origin looking along +z: floor (y = 1), back
    /// and side walls, and a fixed layout of boxes and balls on the floor; the points are
    /// sampled anew for each `seed`.
    fn room(seed: u64) -> Vec<[f32; 3]> {
        let mut rng = Rng::new(seed);
        let mut pts = Vec::new();
        rect(&mut rng, [-1.5, 1.0, 1.5], [3.0, 0.0, 0.0], [0.0, 0.0, 2.5], 15000, &mut pts);
        rect(&mut rng, [-1.5, -1.0, 4.0], [3.0, 0.0, 0.0], [0.0, 2.0, 0.0], 12000, &mut pts);
        rect(&mut rng, [-1.5, -1.0, 1.5], [0.0, 2.0, 0.0], [0.0, 0.0, 2.5], 10000, &mut pts);
        let mut layout = Rng::new(99);
        for _ in 0..8 {
            // A box standing on the floor: its top, front and two sides (the sensor's view).
            let (w, h, d) = (layout.range(0.15, 0.5), layout.range(0.1, 0.6), layout.range(0.15, 0.5));
            let (x, z) = (layout.range(-1.4, 1.4 - w), layout.range(1.8, 3.9 - d));
            let y = 1.0 - h;
            let n = |a: f64, b: f64| (a * b * 4000.0) as usize;
            rect(&mut rng, [x, y, z], [w, 0.0, 0.0], [0.0, 0.0, d], n(w, d), &mut pts);
            rect(&mut rng, [x, y, z], [w, 0.0, 0.0], [0.0, h, 0.0], n(w, h), &mut pts);
            rect(&mut rng, [x, y, z], [0.0, h, 0.0], [0.0, 0.0, d], n(h, d), &mut pts);
            rect(&mut rng, [x + w, y, z], [0.0, h, 0.0], [0.0, 0.0, d], n(h, d), &mut pts);
        }
        for _ in 0..4 {
            let r = layout.range(0.1, 0.3);
            let c = [layout.range(-1.2, 1.2), 1.0 - r, layout.range(2.0, 3.6)];
            ball(&mut rng, c, r, (r * r * 40000.0) as usize, &mut pts);
        }
        pts
    }

    #[test]
    fn a_known_transform_is_recovered_by_each_ransac() {
        let gt = rigid(axis_angle([0.2, 1.0, 0.1], 25f64.to_radians()), Vector3::new(0.3, -0.1, 0.2));
        // P sees the left part, Q the right part (about half of each is shared), in Q's frame.
        let p = PointCloud::new(room(1).into_iter().filter(|p| p[0] < 0.6).collect());
        let q_scene: Vec<[f32; 3]> = room(2).into_iter().filter(|p| p[0] > -0.6).collect();
        let q = PointCloud::new(gt.apply_all(&q_scene));
        // Open3D's RANSAC returns a 3-point estimate, unrefined: a few degrees off at 3 mm noise.
        for (ransac, max_rre, max_rte) in
            [(FpfhRansac::Compatible, 2.0, 0.05), (FpfhRansac::Open3dLike, 6.0, 0.25), (FpfhRansac::Open3dLikeRefit, 2.0, 0.05)]
        {
            let r = register_fpfh(&p, &q, &FpfhOptions::default(), ransac, 0).unwrap().expect("an estimate");
            let (rre, rte) = isotropic_errors(&r.transform, &gt);
            eprintln!(
                "{ransac:?}: {} matches, inliers {:.1}%, RRE {rre:.2} deg, RTE {rte:.3} m",
                r.matches.len(),
                100.0 * r.inlier_fraction
            );
            assert!(rre < max_rre && rte < max_rte, "{ransac:?}: RRE {rre} RTE {rte}");
            assert!(r.inlier_fraction > 0.05 && r.matches.len() > 100);
        }
    }

    #[test]
    fn empty_or_tiny_clouds_give_no_estimate() {
        let opts = FpfhOptions::default();
        let empty = PointCloud::default();
        let room = PointCloud::new(room(3));
        for ransac in [FpfhRansac::Compatible, FpfhRansac::Open3dLike, FpfhRansac::Open3dLikeRefit] {
            assert!(register_fpfh(&empty, &room, &opts, ransac, 0).unwrap().is_none());
            assert!(register_fpfh(&room, &empty, &opts, ransac, 0).unwrap().is_none());
            let two = PointCloud::new(vec![[0.0, 0.0, 1.0], [f32::NAN, 0.0, 1.0], [0.5, 0.0, 1.0]]);
            assert!(register_fpfh(&two, &two, &opts, ransac, 0).unwrap().is_none());
        }
    }
}

/// Timing of the 33-D mutual matching on one real pair voxelised at 5 cm (its agreement with a
/// plain scan is `nearest`'s unit test): `IMLOVE_FPFH_PAIR=<triplet folder> cargo test --release
/// --test fpfh -- --ignored --nocapture`.
#[test]
#[ignore]
fn time_feature_matching() {
    use imlove::io::ply::read_ply;
    use imlove::registration::fpfh::{fpfh_cloud, fpfh_matches, FpfhOptions};
    use std::time::Instant;
    let Some(dir) = std::env::var_os("IMLOVE_FPFH_PAIR") else { return eprintln!("set IMLOVE_FPFH_PAIR") };
    let dir = Path::new(&dir);
    let opts = FpfhOptions::default();
    let t = Instant::now();
    let p = fpfh_cloud(&read_ply(&dir.join("P.ply")).unwrap(), &opts).unwrap();
    let q = fpfh_cloud(&read_ply(&dir.join("Q.ply")).unwrap(), &opts).unwrap();
    eprintln!("features: {} + {} points in {:.3} s", p.points.len(), q.points.len(), t.elapsed().as_secs_f64());
    let t = Instant::now();
    let m = fpfh_matches(&p, &q);
    eprintln!("mutual matches (both directions): {} in {:.3} s", m.len(), t.elapsed().as_secs_f64());
}
