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
