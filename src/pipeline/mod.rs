//! Inference: from two clouds and an image to T. Input preparation, the PointNet++ index
//! tensors, the two-stage selection (frustum, then overlap), soft correspondences, and the
//! iterative, two-direction registration loop over the model's graphs, the robust estimate, and
//! the overlap after registration.

pub mod aligned;
pub mod checked_ransac;
pub mod correspondence;
pub mod feature_matches;
pub mod fpfh_registration;
pub mod indices;
pub mod prepare;
pub mod register;
pub mod robust;
pub mod stages;

pub use register::{register, Registration};
