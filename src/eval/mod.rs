//! Evaluation: the OMNet metrics and registration recall, per-pair records (JSONL, resumable),
//! summaries (overall and by overlap bin), the pair sources `imlove eval` reads, and the run
//! of a method over them.
//!
//! - `datasets`: the pairs (folders of pairs or triplets, RGB-D sequences) and the image ablation
//! - `metrics`: per-pair errors, the OMNet metrics, registration recall, overlap-mask counts
//! - `records`: per-pair records (JSONL, resumable) and their summaries
//! - `run`: an evaluation plan and its workers registering the pairs
//! - `summary`: a run's table and `summary.json`, and the comparison of runs

pub mod datasets;
pub mod metrics;
pub mod records;
pub mod run;
pub mod summary;
