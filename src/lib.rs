//! imlove: register low-overlap point cloud pairs with the help of a misaligned image
//! (ImLoveNet, Chen et al., SIGGRAPH 2022).
//!
//! Data flows one way: `io` reads the inputs, `pipeline` turns them into an estimate, and `cli`
//! writes the outputs. The modules, top layer first:
//!
//! - `cli`: clap and the subcommands (parse arguments, read inputs, print, write outputs)
//! - `eval`: metrics, per-pair records and summaries, the datasets evaluated on
//! - `data`: RGB-D frames to clouds, frustum/overlap labels, the triplet protocol and format,
//!   synthetic scenes
//! - `pipeline`: inference, one file per stage: from two clouds and an image to T
//! - `model`: ONNX Runtime, the model manifest and contract, the graphs' sessions
//! - `io`: PLY, images, .npy, 4x4 matrices, RGB-D sequence readers
//! - `geometry`: the shared math (clouds, SE(3), camera, sampling, neighbours, normals, Kabsch, ICP)
//! - `error`: the library's error type (one line each)
//! - `rng`: the small deterministic generator every seeded choice uses

pub mod data;
pub mod error;
pub mod eval;
pub mod geometry;
pub mod io;
pub mod model;
pub mod network;
pub mod pipeline;
pub mod registration;
pub mod render;
pub mod rng;

pub use error::{Error, Result};
