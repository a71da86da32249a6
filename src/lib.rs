//! imlove: register low-overlap point cloud pairs with the help of a misaligned image
//! (ImLoveNet, Chen et al., SIGGRAPH 2022).
//!
//! Data flows one way: `io` reads files, `geometry` holds the shared math, `data` builds
//! training/evaluation triplets, and the CLI (`cli`) wires them together.

pub mod cli;
pub mod data;
pub mod error;
pub mod eval;
pub mod geometry;
pub mod io;
pub mod model;
pub mod pipeline;
pub mod render;
pub mod rng;

pub use error::{Error, Result};
