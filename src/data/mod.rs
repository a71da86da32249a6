//! Training and evaluation data: RGB-D frames to clouds, the paper's (P, I, Q) triplet
//! protocol with frustum/overlap labels, the on-disk triplet format, and synthetic scenes.

pub mod labels;
pub mod rgbd;
pub mod synthetic;
pub mod triplets;
