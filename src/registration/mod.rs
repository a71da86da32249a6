//! Classical registration, in the shape of Open3D's `pipelines/registration`: one concept per
//! file, no network. The network's stages (`crate::network`) produce correspondences; these
//! pieces turn any correspondences into a transform, and the estimate (`crate::pipeline`)
//! composes both.
//!
//! - `correspondences`: the `Correspondences` and `RegistrationResult` every estimator shares
//! - `checkers`: edge length (length-consistent and Open3D's ratio) and maximum rotation
//! - `robust_kernel`: the Geman-McClure-like kernel and reweighted Kabsch
//! - `ransac`: the one RANSAC (criteria, pluggable sampling and refinement, the loop)
//! - `nearest`: nearest feature rows both ways (exhaustive, vector lanes), for both match kinds
//! - `feature_matches`: mutual nearest neighbours in feature space
//! - `fpfh`: FPFH on the voxelised clouds, their matches, and RANSAC over them
//! - `dense`: values carried from a sparse set of points to every point of a denser cloud
//!   (PointNet++'s inverse-distance interpolation)

pub mod checkers;
pub mod correspondences;
pub mod dense;
pub mod feature_matches;
pub mod fpfh;
pub mod nearest;
pub mod ransac;
pub mod robust_kernel;
