//! imlove: register low-overlap point cloud pairs with the help of a misaligned image
//! (ImLoveNet, Chen et al., SIGGRAPH 2022).
//!
//! Data flows one way: `io` reads the inputs, `pipeline` turns them into an estimate, and the
//! `imlove` binary's command line (`src/cli`, not part of the library) writes the outputs. The
//! modules, top layer first (docs/architecture.md draws them):
//!
//! - `eval`: datasets, metrics, per-pair records, a run over a dataset from a resolved plan,
//!   summaries
//! - `pipeline`: the estimate for a pair, the one place where candidates are made and one is
//!   chosen; the picture of a result
//! - `network`: the paper's network at inference, one file per stage
//! - `photo`: where the photo was taken (its pose in each cloud from keypoint matches)
//! - `registration`: classical registration (correspondences, checkers, robust kernel, RANSAC,
//!   feature matches, FPFH registration)
//! - `model`: ONNX Runtime, the model manifest and contract, the graphs' sessions, the default
//!   model
//! - `data`: RGB-D frames to clouds, frustum/overlap labels, the triplet protocol and format,
//!   synthetic scenes
//! - `render`: pictures (viewpoint, splatter, font)
//! - `io`: PLY, images, .npy, 4x4 matrices, RGB-D sequence readers
//! - `geometry`: the shared math (clouds, SE(3), camera, sampling, neighbours, normals, Kabsch,
//!   ICP, FPFH features)
//! - `error`: the library's error type (one line each)
//! - `rng`: the small deterministic generator every seeded choice uses
//! - `cpu` (private): hot loops compiled for AVX2 where the CPU has it, to the same bits

mod cpu;
pub mod data;
pub mod error;
pub mod eval;
pub mod geometry;
pub mod io;
pub mod model;
pub mod network;
pub mod photo;
pub mod pipeline;
pub mod registration;
pub mod render;
pub mod rng;

pub use error::{Error, Result};
