//! What an evaluation run reports: its table (overall and by overlap bin, with the overlap
//! masks' precision and recall) and `summary.json`; and the comparison of several runs' records
//! in one table, on the pairs they share.

use std::collections::HashSet;
use std::path::PathBuf;

use serde_json::{json, Value};

use crate::eval::metrics::{Recall, Summary};
use crate::eval::records::{
    confidence_auroc, done_names, overlap_mask_totals, read_records, recall_by_table, summarise_by, summarise_records, table, Binning,
    PairRecord, ThresholdCounts,
};
use crate::pipeline::verification::LIKELY_WRONG_BELOW;

/// A run's report: the table shown and the `summary.json` written.
pub struct RunSummary {
    pub text: String,
    pub json: Value,
}

/// The report of `records`, made by `label` on `dataset` (its kind) at `root`; `overlap_from`
/// says which head the overlap masks come from.
pub fn summarise_run(label: &str, dataset: &str, root: &str, records: &[PairRecord], recall: &Recall, overlap_from: &str) -> RunSummary {
    let summary = summarise_records(records, recall);
    let bins = summarise_by(records, recall, Binning::Overlap);
    let views = summarise_by(records, recall, Binning::PhotoView);
    let mut rows = vec![(label.to_string(), summary.clone())];
    for (by, binned) in [(Binning::Overlap, &bins), (Binning::PhotoView, &views)] {
        rows.extend(binned.iter().map(|(bin, s)| (format!("  {}", by.row_name(*bin)), s.clone())));
    }
    let mut text = table(&rows);
    let masks = overlap_mask_totals(records);
    if let Some(m) = &masks {
        let (precision, recall, rate) = m.rates();
        text += &format!(
            "predicted overlap of the network points ({overlap_from}): precision {:.1}%, recall {:.1}% (label rate {:.1}%)\n",
            precision * 100.0,
            recall * 100.0,
            rate * 100.0
        );
    }
    let auroc = confidence_auroc(records, recall);
    if let Some((a, pos, neg)) = auroc {
        text += &format!("confidence AUROC (registered {pos} against not {neg}): {a:.3}\n");
    }
    let warning = ThresholdCounts::of(records, recall, LIKELY_WRONG_BELOW);
    if let Some(w) = &warning {
        text += &format!("{}\n", w.describe());
    }
    let json = json!({
        "method": label,
        "dataset": dataset,
        "root": root,
        "recall_thresholds": recall,
        "summary": summary,
        "overlap_masks": masks.map(|m| {
            let (precision, recall, label_rate) = m.rates();
            json!({"counts": m, "precision": precision, "recall": recall, "label_rate": label_rate, "from": overlap_from})
        }),
        "confidence_auroc": auroc.map(|(a, pos, neg)| json!({"auroc": a, "registered": pos, "not_registered": neg})),
        "confidence_threshold": warning,
        "by_overlap": bins.iter().map(|((lo, hi), s)| json!({"overlap": [lo, hi], "summary": s})).collect::<Vec<_>>(),
        "by_photo_view": views.iter().map(|((lo, hi), s)| json!({"photo_sees": [lo, hi], "summary": s})).collect::<Vec<_>>(),
    });
    RunSummary { text, json }
}

/// Several runs side by side.
pub struct Comparison {
    /// The summary table and the recall-by-overlap table.
    pub text: String,
    /// Remarks on which pairs the rows use.
    pub notes: Vec<String>,
    /// `compare.json`: each row's method and summary.
    pub json: Value,
}

/// Compares the record folders (each with `pairs.jsonl`, or the file itself) on the pairs every
/// run has, so that rows compare like with like; runs that share no pair (e.g. the image-position
/// study, whose pair names carry the image frame) each keep their own.
pub fn compare_runs(dirs: &[PathBuf], recall: &Recall) -> crate::Result<Comparison> {
    let mut rows = Vec::new();
    let mut all = Vec::new();
    for dir in dirs {
        let path = if dir.is_dir() { dir.join("pairs.jsonl") } else { dir.clone() };
        let recs = read_records(&path)?;
        let label = recs.first().map_or_else(|| dir.display().to_string(), |r| r.method.clone());
        rows.push((label.clone(), summarise_records(&recs, recall)));
        all.push((label, recs));
    }
    let common: HashSet<String> =
        all.iter().map(|(_, r)| done_names(r)).reduce(|x, y| x.intersection(&y).cloned().collect()).unwrap_or_default();
    let mut notes = Vec::new();
    let rows_common: Vec<(String, Summary)> = if common.is_empty() {
        notes.push("(no pair is in every run: each row uses its own pairs)".to_string());
        rows.clone()
    } else {
        all.iter()
            .map(|(l, r)| {
                let sel: Vec<PairRecord> = r.iter().filter(|x| common.contains(&x.name)).cloned().collect();
                (l.clone(), summarise_records(&sel, recall))
            })
            .collect()
    };
    let mut text = table(&rows_common);
    if rows.iter().zip(&rows_common).any(|(x, y)| x.1.pairs != y.1.pairs) {
        notes.push(format!("(rows use the {} pairs all methods share)", common.len()));
    }
    let shared: Vec<(String, Vec<PairRecord>)> = all
        .iter()
        .map(|(l, r)| (l.clone(), r.iter().filter(|x| common.is_empty() || common.contains(&x.name)).cloned().collect()))
        .collect();
    text += &recall_by_table(&shared, recall, Binning::Overlap);
    text += &recall_by_table(&shared, recall, Binning::PhotoView);
    for (label, recs) in &shared {
        if let Some((a, pos, neg)) = confidence_auroc(recs, recall) {
            text += &format!("{label}: confidence AUROC {a:.3} ({pos} registered, {neg} not)\n");
        }
        if let Some(w) = ThresholdCounts::of(recs, recall, LIKELY_WRONG_BELOW) {
            text += &format!("{label}: {}\n", w.describe());
        }
    }
    let json = Value::Array(rows_common.iter().map(|(l, s)| json!({"method": l, "summary": s})).collect());
    Ok(Comparison { text, notes, json })
}
