//! Inference: from two clouds and an image to T, one file per stage of the paper (and of
//! Open3D's registration pipeline for the robust estimate).
//!
//! - `prepare`: voxel averaging, farthest point sampling to N, the image tensor
//! - `indices`: the point encoder's inputs (PointNet++ index tensors, normals, colours)
//! - `point_colors`: the colour input of models with point colours
//! - `encode`: encoding and fusion with the image
//! - `selection`: the probability and selection rule both stages share
//! - `frustum`: stage 1, the points in the image's frustum
//! - `overlap`: stage 2, the points in the P-Q overlap
//! - `soft_correspondences`: soft correspondences and weighted Kabsch, iterated, for one direction
//! - `direction`: the choice between P→Q and Q→P
//! - `matches`: the pooled mutual descriptor matches (whole clouds, stage-1 points, further samples)
//! - `correspondences`: the `Correspondences` and `RegistrationResult` every estimator shares
//! - `checkers`: edge length and maximum rotation
//! - `robust_kernel`: the Geman-McClure-like kernel and reweighted Kabsch
//! - `ransac`: RANSAC criteria, sampling and loop
//! - `nearest`: nearest feature rows both ways (exhaustive, vector lanes), for both match kinds
//! - `feature_matches`: mutual nearest neighbours in FPFH space
//! - `dense`: network outputs carried to every point of a denser cloud (PointNet++'s interpolation)
//! - `checked_ransac`: Open3D's RANSAC over feature matches (edge-length and distance checkers)
//! - `fpfh_registration`: FPFH on the voxelised clouds, their matches, and RANSAC over them
//! - `aligned`: the overlap after registration
//! - `register`: the network's registration, stage by stage
//! - `estimate`: the final estimate for a pair (candidates, the choice, ICP), used by the CLI
//! - `timings`: seconds per stage

pub mod aligned;
pub mod checked_ransac;
pub mod checkers;
pub mod correspondences;
pub mod dense;
pub mod direction;
pub mod encode;
pub mod estimate;
pub mod feature_matches;
pub mod fpfh_registration;
pub mod frustum;
pub mod indices;
pub mod matches;
pub mod nearest;
pub mod overlap;
pub mod point_colors;
pub mod prepare;
pub mod ransac;
pub mod register;
pub mod robust_kernel;
pub mod selection;
pub mod soft_correspondences;
pub mod timings;

pub use estimate::{register_pair, PairResult, PipelineOptions};
pub use register::{register, Registration};
