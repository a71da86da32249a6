//! Evaluation: the OMNet metrics and registration recall, per-pair records (JSONL, resumable),
//! summaries (overall and by overlap bin), and the pair sources `imlove eval` reads.

pub mod datasets;
pub mod metrics;
pub mod records;
