//! Benchmarks of the native stages (not tests): `cargo bench --bench stages`. Inputs are a
//! procedural room corner sized like one real depth frame (about 60k points; `sizes_of_the_room`
//! prints its voxel counts), so the numbers track a real pair's: voxelising, farthest point
//! sampling (1024 of the 2.5 cm voxel cloud), k-nearest neighbours, weighted Kabsch, RANSAC over 1500
//! matches with 5% inliers, point-to-plane ICP, FPFH features and matching on 5 cm voxels, and the
//! verifier's overlap measure of a candidate, and the soft correspondences' targets.

use divan::{black_box, Bencher};
use imlove::geometry::cloud::PointCloud;
use imlove::geometry::icp::{point_to_plane, IcpOptions};
use imlove::geometry::kabsch::weighted_kabsch;
use imlove::geometry::neighbours::NeighbourIndex;
use imlove::geometry::sampling::{farthest_point_sampling, voxel_downsample, GridShift};
use imlove::geometry::se3::{axis_angle, rigid, transform_point, Rigid};
use imlove::pipeline::verification::OverlapCheck;
use imlove::registration::checkers::EdgeLength;
use imlove::registration::correspondences::Correspondences;
use imlove::registration::fpfh::{fpfh_cloud, fpfh_matches, FpfhOptions};
use imlove::registration::ransac::{ransac, Ransac, RansacCriteria, Sampling};
use imlove::rng::Rng;
use nalgebra::Vector3;

fn main() {
    divan::main();
}

/// A room corner as one depth frame sees it, sized like a real 1 cm frame (about 60k points,
/// 15k at 2.5 cm, 4.5k at 5 cm): floor and back wall of 2.5 x 1.5 m, a side wall, boxes and
/// balls, 1.2 cm spacing with 2 mm noise.
fn room(seed: u64) -> PointCloud {
    let mut rng = Rng::new(seed);
    let mut pts = Vec::new();
    let step = 0.012f32;
    let mut plane = |o: [f32; 3], u: [f32; 3], v: [f32; 3], lu: f32, lv: f32, rng: &mut Rng| {
        for i in 0..(lu / step) as usize {
            for j in 0..(lv / step) as usize {
                let (a, b) = (i as f32 * step, j as f32 * step);
                pts.push([0, 1, 2].map(|k| o[k] + a * u[k] + b * v[k] + rng.range(-0.002, 0.002) as f32));
            }
        }
    };
    plane([-1.25, 1.2, 1.5], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], 2.5, 1.5, &mut rng); // floor
    plane([-1.25, -0.3, 3.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 2.5, 1.5, &mut rng); // back wall
    plane([-1.25, -0.3, 2.2], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0], 0.8, 1.5, &mut rng); // side wall
    for (x, z, h) in [(-0.9f32, 2.5f32, 0.5f32), (0.2, 2.0, 0.3), (0.7, 2.6, 0.7)] {
        plane([x, 1.2 - h, z], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 0.3, h, &mut rng); // front face
        plane([x, 1.2 - h, z], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], 0.3, 0.3, &mut rng);
        // top
    }
    for (c, r) in [([-0.3f32, 1.0f32, 2.4f32], 0.2f32), ([0.9, 1.05, 1.9], 0.15)] {
        let n = (std::f32::consts::PI * 2.0 * r * r / (step * step)) as usize;
        for _ in 0..n {
            // The camera-facing half of a ball.
            let (u, v) = (rng.range(-1.0, 1.0) as f32, rng.range(0.0, std::f32::consts::TAU as f64) as f32);
            let s = (1.0 - u * u).sqrt();
            let d = [s * v.cos(), u, -(s * v.sin()).abs()];
            pts.push([0, 1, 2].map(|k| c[k] + r * d[k]));
        }
    }
    // Seen by a camera pitched down a little, so no surface lies along the voxel grid.
    let tilt = rigid(axis_angle([1.0, 0.0, 0.3], 0.2), Vector3::zeros());
    PointCloud::new(pts.iter().map(|p| transform_point(&tilt, &p.map(|c| c as f64)).map(|c| c as f32)).collect())
}

fn motion() -> Rigid {
    rigid(axis_angle([0.1, 1.0, 0.05], 0.35), Vector3::new(0.4, -0.05, 0.2))
}

/// `n` matches on the room's points of which every `1 / inlier_every`-th is `motion()` of its
/// source, the others a random point of the room.
fn matches(n: usize, inlier_every: usize) -> Correspondences {
    let cloud = voxel_downsample(&room(1), 0.05);
    let mut rng = Rng::new(2);
    let t = motion();
    let pick = |rng: &mut Rng| cloud.points[rng.index(cloud.len())].map(|c| c as f64);
    let (mut src, mut dst) = (Vec::new(), Vec::new());
    for i in 0..n {
        let s = pick(&mut rng);
        dst.push(if i % inlier_every == 0 { transform_point(&t, &s) } else { pick(&mut rng) });
        src.push(s);
    }
    Correspondences::new(src, dst, vec![1.0; n])
}

#[divan::bench]
fn voxel_downsample_2_5cm(b: Bencher) {
    let cloud = room(1);
    b.bench(|| voxel_downsample(black_box(&cloud), 0.025));
}

#[divan::bench]
fn farthest_point_sampling_1024(b: Bencher) {
    let cloud = voxel_downsample(&room(1), 0.025);
    b.bench(|| farthest_point_sampling(black_box(&cloud.points), 1024));
}

#[divan::bench]
fn knn_16_of_1024_queries(b: Bencher) {
    let cloud = voxel_downsample(&room(1), 0.025);
    let queries: Vec<[f32; 3]> = cloud.points.iter().step_by(cloud.len() / 1024).copied().collect();
    b.bench(|| {
        let index = NeighbourIndex::new(&cloud.points);
        queries.iter().map(|q| index.knn(q, 16).len()).sum::<usize>()
    });
}

#[divan::bench]
fn weighted_kabsch_1000(b: Bencher) {
    let c = matches(1000, 1);
    b.bench(|| weighted_kabsch(black_box(&c.src), &c.dst, &c.weight));
}

#[divan::bench(sample_count = 20)]
fn ransac_edge_length_10k_on_1500(b: Bencher) {
    let c = matches(1500, 20);
    let r = Ransac {
        sampling: Sampling::EdgeLength(EdgeLength { tolerance: 0.1 }),
        ..Ransac::new(RansacCriteria { max_iterations: 10_000, ..RansacCriteria::default() }, 0.1)
    };
    b.bench(|| ransac(black_box(&c), &r));
}

#[divan::bench(sample_count = 10)]
fn icp_point_to_plane_2_5cm(b: Bencher) {
    let cloud = voxel_downsample(&room(1), 0.025);
    let t = motion();
    let moved: Vec<[f32; 3]> = cloud.points.iter().map(|p| transform_point(&t, &p.map(|c| c as f64)).map(|c| c as f32)).collect();
    let near = rigid(axis_angle([0.1, 1.0, 0.05], 0.33), Vector3::new(0.38, -0.04, 0.21));
    b.bench(|| point_to_plane(black_box(&cloud.points), &moved, &near, &IcpOptions::default()));
}

#[divan::bench(sample_count = 10)]
fn fpfh_features_5cm(b: Bencher) {
    let cloud = room(1);
    b.bench(|| fpfh_cloud(black_box(&cloud), &FpfhOptions::default()).map(|c| c.features.len()));
}

#[divan::bench(sample_count = 10)]
fn fpfh_mutual_matches_5cm(b: Bencher) {
    let opts = FpfhOptions::default();
    let (p, q) = (fpfh_cloud(&room(1), &opts).unwrap(), fpfh_cloud(&room(3), &opts).unwrap());
    b.bench(|| fpfh_matches(black_box(&p), &q).len());
}

#[divan::bench(sample_count = 20)]
fn overlap_of_a_candidate_5cm(b: Bencher) {
    // The verifier's overlap measure of one candidate (both ways, on 5 cm voxels), as it judges a
    // pair's candidates: Q is the room moved, so about half of P lies near it under the motion.
    let (p, t) = (room(1), motion());
    let q = PointCloud::new(
        room(3).points.iter().filter(|x| x[0] > 0.0).map(|x| transform_point(&t, &x.map(|c| c as f64)).map(|c| c as f32)).collect(),
    );
    let check = OverlapCheck::new(&p, &q, GridShift::NONE);
    let clouds = check.indexed();
    let wrong = rigid(axis_angle([0.0, 1.0, 0.0], 0.8), Vector3::new(0.5, 0.0, -0.3));
    let mut k = 0u64;
    b.bench_local(|| {
        // A new transform each time (the measure remembers the ones it has seen).
        k += 1;
        let nudge = rigid(axis_angle([0.0, 0.0, 1.0], k as f64 * 1e-9), Vector3::zeros());
        (clouds.overlap(&(nudge * t)), clouds.overlap(&(nudge * wrong)))
    });
}

#[divan::bench(sample_count = 20)]
fn soft_targets_400_of_400(b: Bencher) {
    // One direction's soft targets: 400 stage-2 source points against 400 target points, the
    // 128-value descriptors random (the work does not depend on their values).
    let mut rng = Rng::new(5);
    let mut desc =
        |n: usize| imlove::model::graphs::Features { data: (0..n * 128).map(|_| rng.range(-0.1, 0.1) as f32).collect(), n, c: 128 };
    let (src, tgt) = (desc(400), desc(400));
    let pts: Vec<[f64; 3]> = (0..400).map(|i| [i as f64, 0.5, 2.0]).collect();
    b.bench(|| imlove::network::soft_correspondences::soft_targets(black_box(&src), &tgt, &pts, 0.07));
}

#[divan::bench]
fn unit_evidence_of_the_room(b: Bencher) {
    // What `--units auto` adds to a pair, once per cloud.
    let cloud = room(1);
    b.bench(|| imlove::geometry::units::UnitEvidence::of(black_box(&cloud)));
}

#[divan::bench]
fn sizes_of_the_room(b: Bencher) {
    // Not a timing: prints the input sizes once, so the numbers above can be read against them.
    let cloud = room(1);
    eprintln!(
        "room: {} points, {} at 2.5 cm, {} at 5 cm",
        cloud.len(),
        voxel_downsample(&cloud, 0.025).len(),
        voxel_downsample(&cloud, 0.05).len()
    );
    b.bench(|| ());
}
