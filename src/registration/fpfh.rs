//! The classical back-end: FPFH + RANSAC with Open3D's usual settings, no network. Both clouds
//! are voxelised (5 cm), given hybrid PCA normals facing their sensor (2 voxels, 30
//! neighbours) and FPFH features (5 voxels, 100 neighbours); the features are matched by mutual
//! nearest neighbours, and RANSAC estimates T (T·P ≈ Q) from those matches, either the
//! project's length-consistent sampler ([`crate::registration::ransac::ransac`] with [`Sampling::EdgeLength`]) or Open3D's checked one
//! ([`checked_ransac`]). The matches are plain point pairs, ready to pool with learned ones.

use crate::geometry::cloud::PointCloud;
use crate::geometry::fpfh::{check_search, fpfh_over, FpfhError, Histogram};
use crate::geometry::hybrid::{narrowed, HybridIndex, HybridSearch};
use crate::geometry::normals::{hybrid_sensor_facing_normals, sensor_facing_normals_over};
use crate::geometry::sampling::{voxel_downsample_shifted, GridShift};
use crate::geometry::Rigid;
use crate::registration::checkers::EdgeLength;
use crate::registration::correspondences::Correspondences;
use crate::registration::feature_matches::mutual_matches;
use crate::registration::ransac::{ransac, Ransac, RansacCriteria, Refinement, Sampling};

/// Preprocessing and matching settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FpfhOptions {
    /// Voxel side (metres); 0 keeps every point.
    pub voxel: f32,
    /// Where the voxel grid lies.
    pub grid: GridShift,
    pub normal_search: HybridSearch,
    pub feature_search: HybridSearch,
}

impl FpfhOptions {
    /// Open3D's pipeline for `voxel` (on the grid at the origin): normals over 2 voxels / 30, FPFH
    /// over 5 voxels / 100.
    pub fn for_voxel(voxel: f32) -> Self {
        let v = voxel as f64;
        FpfhOptions {
            voxel,
            grid: GridShift::NONE,
            normal_search: HybridSearch { radius: 2.0 * v, max_nn: 30 },
            feature_search: HybridSearch { radius: 5.0 * v, max_nn: 100 },
        }
    }

    /// The inlier distance that goes with these settings: 1.5 voxels, as in Open3D's pipeline.
    pub fn inlier_distance(&self) -> f64 {
        1.5 * self.voxel as f64
    }
}

impl Default for FpfhOptions {
    fn default() -> Self {
        FpfhOptions::for_voxel(0.05)
    }
}

/// Which RANSAC runs on the matches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FpfhRansac {
    /// [`crate::registration::ransac::ransac`] with [`Sampling::EdgeLength`]: samples among length-consistent matches, then reweighted Kabsch.
    Compatible,
    /// [`checked_ransac`]: Open3D's uniform samples, edge-length and distance checkers.
    Open3dLike,
    /// The same, then one Kabsch fit on the inliers.
    Open3dLikeRefit,
}

/// A cloud ready for matching: its voxel points (f64) and their features.
#[derive(Debug, Clone, Default)]
pub struct FpfhCloud {
    pub points: Vec<[f64; 3]>,
    pub features: Vec<Histogram>,
}

/// The estimate of [`register_fpfh`].
#[derive(Debug, Clone, PartialEq)]
pub struct FpfhRegistration {
    /// T with T·P ≈ Q.
    pub transform: Rigid,
    /// Fraction of the matches within the inlier distance under `transform`.
    pub inlier_fraction: f64,
    /// The feature matches (P's points, Q's points), each of weight 1.
    pub matches: Correspondences,
}

/// Voxelises `cloud` and computes its sensor-facing normals and FPFH features. Non-finite
/// points are dropped; an empty cloud gives an empty result.
pub fn fpfh_cloud(cloud: &PointCloud, opts: &FpfhOptions) -> Result<FpfhCloud, FpfhError> {
    let mut finite = PointCloud::new(cloud.points.clone());
    finite.retain_finite();
    let down = voxel_downsample_shifted(&finite, opts.voxel, opts.grid);
    let points: Vec<[f64; 3]> = down.points.iter().map(|p| p.map(|c| c as f64)).collect();
    check_search(&opts.feature_search)?;
    let neighbours = HybridIndex::new(&points).search_all(&opts.feature_search);
    // The normals' neighbours are the first of the features' where their rule is the narrower
    // (Open3D's pipeline: 2 voxels / 30 within 5 voxels / 100), else a search of their own.
    let normals = if opts.normal_search.within(&opts.feature_search) {
        sensor_facing_normals_over(&down.points, |i| narrowed(&neighbours[i], &opts.normal_search).map(|n| n.index).collect())
    } else {
        hybrid_sensor_facing_normals(&down.points, &opts.normal_search)
    };
    let features = fpfh_over(&points, &normals, &neighbours)?;
    Ok(FpfhCloud { points, features })
}

/// Mutual nearest-neighbour matches between the features of `p` and `q`, as correspondences of
/// weight 1 (P's points to Q's).
pub fn fpfh_matches(p: &FpfhCloud, q: &FpfhCloud) -> Correspondences {
    let pairs = mutual_matches(&p.features, &q.features);
    Correspondences::new(
        pairs.iter().map(|&(i, _)| p.points[i]).collect(),
        pairs.iter().map(|&(_, j)| q.points[j]).collect(),
        vec![1.0; pairs.len()],
    )
}

/// Open3D's FPFH pipeline's `RANSACConvergenceCriteria(100000, 0.999)`.
fn open3d_criteria(seed: u64) -> RansacCriteria {
    RansacCriteria { max_iterations: 100_000, confidence: 0.999, seed }
}

/// RANSAC over `matches` with the chosen sampler and the inlier distance of `opts`; `None` with
/// fewer than three matches or no hypothesis.
pub fn ransac_on_matches(matches: &Correspondences, opts: &FpfhOptions, kind: FpfhRansac, seed: u64) -> Option<(Rigid, f64)> {
    let distance = opts.inlier_distance();
    let r = match kind {
        FpfhRansac::Compatible => {
            // 10 000 hypotheses (the pipeline's default is 1000, for a few hundred matches).
            let criteria = RansacCriteria { max_iterations: 10_000, confidence: 1.0, seed };
            Ransac { sampling: Sampling::EdgeLength(EdgeLength { tolerance: distance }), ..Ransac::new(criteria, distance) }
        }
        FpfhRansac::Open3dLike => Ransac::open3d(open3d_criteria(seed), distance),
        FpfhRansac::Open3dLikeRefit => Ransac { refinement: Refinement::InlierRefit, ..Ransac::open3d(open3d_criteria(seed), distance) },
    };
    let t = ransac(matches, &r)?.transform;
    Some((t, matches.inlier_fraction(&t, distance)))
}

/// FPFH + RANSAC on two clouds (each in its sensor's frame): T with T·P ≈ Q, the inlier
/// fraction on the matches and the matches; `Ok(None)` when there are too few matches.
pub fn register_fpfh(
    p: &PointCloud,
    q: &PointCloud,
    opts: &FpfhOptions,
    ransac: FpfhRansac,
    seed: u64,
) -> Result<Option<FpfhRegistration>, FpfhError> {
    let matches = fpfh_matches(&fpfh_cloud(p, opts)?, &fpfh_cloud(q, opts)?);
    Ok(ransac_on_matches(&matches, opts, ransac, seed).map(|(transform, inlier_fraction)| FpfhRegistration {
        transform,
        inlier_fraction,
        matches,
    }))
}
