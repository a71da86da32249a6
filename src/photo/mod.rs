//! Where the photo was taken: the photo's pose in each cloud from 2D-3D matches, and the
//! candidate T the two poses compose to (it needs no overlap between P and Q, only that the photo
//! shows part of each).
//!
//! - `render`: a cloud's colours seen from its sensor or from a camera pose, with the point under
//!   each pixel
//! - `keypoints`: AKAZE keypoints with upright and oriented descriptors (the `akaze` crate, its
//!   orientation mended in `third_party/akaze`), matched by ratio test in either, or near their
//!   places
//! - `pose`: the photo's pose in a cloud by P3P (`lambda-twist`) in ARRSAC (`arrsac`), over a range
//!   of fields of view (the photo's focal length is unknown; principal point at its centre),
//!   polished by Gauss-Newton on its inliers
//! - `candidate`: each cloud's view matched with the photo (a found sensor's view also with the
//!   photo turned by a half turn and turned the photo's way up by the keypoints' orientations),
//!   both poses at the field of view that suits both, the best solved again from
//!   each cloud rendered from the photo's first pose in it, composed into T (and the poses at the
//!   other fields of view, composed too, for the pipeline's further candidates)

pub mod candidate;
pub mod keypoints;
pub mod pose;
pub mod render;

pub use candidate::{photo_candidate, PhotoCandidate, PhotoSkip, PhotoSummary, ViewUp};
