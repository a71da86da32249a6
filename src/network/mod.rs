//! The paper's network at inference, one file per stage: from two clouds and an image to the
//! network's T, per-point frustum and overlap probabilities, and its descriptor matches. The
//! graphs themselves run in `crate::model`; the estimators these stages feed are in
//! `crate::registration`.
//!
//! - `prepare`: voxel averaging, farthest point sampling to N, the image tensor
//! - `indices`: the point encoder's inputs (PointNet++ index tensors, normals, colours)
//! - `point_colors`: the colour input of models with point colours
//! - `encode`: the triple features: point and image encoding, fusion with the image (Eq. 1)
//! - `selection`: the probability and selection rule both stages share
//! - `frustum`: stage 1, the points in the image's view frustum
//! - `overlap`: stage 2, the points in the P-Q overlap
//! - `soft_correspondences`: soft correspondences and weighted Kabsch, iterated, for one direction
//! - `direction`: the choice between P→Q and Q→P
//! - `learned_matches`: the pooled mutual descriptor matches (whole clouds, stage-1 points,
//!   further samples)
//! - `aligned_overlap`: the overlap predicted again after registration
//! - `register`: the network's registration, stage by stage
//! - `timings`: seconds per stage

pub mod aligned_overlap;
pub mod direction;
pub mod encode;
pub mod frustum;
pub mod indices;
pub mod learned_matches;
pub mod overlap;
pub mod point_colors;
pub mod prepare;
pub mod register;
pub mod selection;
pub mod soft_correspondences;
pub mod timings;

pub use register::{register, Registration};
