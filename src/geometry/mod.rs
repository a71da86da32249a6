//! Shared geometry: point clouds, rigid transforms, the pinhole camera, sampling, neighbours,
//! normals and length units.
//! One implementation of each piece of math, used by data building, the pipeline and evaluation.

pub mod camera;
pub mod cloud;
pub mod fpfh;
pub mod frustum_edges;
pub mod hybrid;
pub mod icp;
pub mod kabsch;
pub mod neighbours;
pub mod normals;
pub mod radius_grid;
pub mod sampling;
pub mod se3;
pub mod units;
pub mod viewpoint;

pub use camera::Intrinsics;
pub use cloud::PointCloud;
pub use se3::Rigid;
