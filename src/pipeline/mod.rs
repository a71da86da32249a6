//! The estimate for a pair: the one place where candidates are made and one is chosen. It
//! composes the network (`crate::network`: prepared inputs, the network's registration and
//! matches) with classical registration (`crate::registration`: FPFH matches, RANSAC, ICP), and
//! nothing below it imports it. `register` and `eval` both call [`register_pair`].
//!
//! - `estimate`: the pipeline's options, the candidates, the choice among them, ICP, and the
//!   overlap after registration
//! - `inputs`: the checks a pair's clouds pass first (usable points, voxel averaging)
//! - `photo_path`: the photo-pose candidate, beside the network or only when the estimate is unsure
//! - `picture`: the picture of a pair's estimate, as a PNG
//! - `report`: the report of a pair's estimate (`register --json`, the Python package)
//! - `sensor_frame`: each cloud in its sensor's frame (found where it was moved), T given back
//! - `verification`: the evidence about a candidate, apart from the matches that proposed it
//! - `units`: the clouds' length unit (detected or given), metres inside, T in the clouds' unit

pub mod estimate;
pub mod inputs;
pub mod photo_path;
pub mod picture;
pub mod report;
pub mod sensor_frame;
pub mod units;
pub mod verification;

pub use estimate::{register_pair, PairResult, PipelineOptions};
