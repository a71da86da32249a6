//! The exported network: locating and loading ONNX Runtime, reading and checking a model's
//! manifest against the model contract (every graph's tensor names), the point encoder's inputs,
//! and running the graphs (image encoder, point encoder, fusion, overlap, after-registration
//! overlap), and which model is the default.

pub mod contract;
pub mod default;
pub mod graphs;
pub mod inputs;
pub mod manifest;
pub mod runtime;

pub use default::{default_model_dir, DEFAULT_MODEL};
pub use graphs::Graphs;
pub use manifest::Manifest;

/// What can go wrong with the model or the runtime; each says what to do.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("ONNX Runtime not found: {0}")]
    RuntimeMissing(String),
    /// A runtime failure reported earlier in this process (the message is already complete).
    #[error("{0}")]
    Runtime(String),
    #[error("ONNX Runtime at {path} could not be loaded: {detail}")]
    RuntimeLoad { path: String, detail: String },
    #[error("model folder {0} does not exist (pass --model DIR, or run scripts/setup.sh in the repo)")]
    ModelMissing(String),
    #[error("{path}: {detail}")]
    Manifest { path: String, detail: String },
    #[error("graph {path}: {detail}")]
    Graph { path: String, detail: String },
    #[error("running graph {graph}: {detail}")]
    Run { graph: String, detail: String },
}
