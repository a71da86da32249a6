//! Per-pair records, one JSON object a line, flushed as each pair finishes so that an
//! interrupted run loses nothing and `--resume` can skip what is done; and summaries of a
//! record file, overall and by ground-truth overlap bin.

use std::collections::HashSet;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::eval::metrics::{auroc, summarise, MaskCounts, PairErrors, Recall, Summary};
use crate::photo::PhotoSummary;
use crate::pipeline::estimate::CandidateSource;
use crate::pipeline::verification::Evidence;

/// One evaluated pair.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PairRecord {
    pub name: String,
    pub method: String,
    /// The estimate (T·P ≈ Q), or `None` when the method failed on this pair.
    pub transform: Option<[[f64; 4]; 4]>,
    pub errors: Option<PairErrors>,
    /// Why the method failed.
    pub error: Option<String>,
    pub seconds: f64,
    /// Ground-truth overlap ratio (PREDATOR's, of P) when known.
    pub overlap: Option<f64>,
    /// How much of the pair its own photo sees: the smaller of the shares of P's and of Q's
    /// points that the ground truth puts in the photo's frustum (triplets, which carry those
    /// labels; also with another pair's image, so that such rows bin the same pairs alike).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub photo_sees: Option<f64>,
    pub estimated_overlap: Option<f64>,
    pub confidence: Option<f64>,
    /// Whether the confidence is calibrated (the verifier's probability).
    #[serde(default)]
    pub calibrated: bool,
    /// The predicted overlap of the network points of P and Q against their labels.
    #[serde(default)]
    pub overlap_masks: Option<MaskCounts>,
    /// The robust estimator's candidates, each with its errors and evidence (what selection rules
    /// and the confidence are chosen on).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub candidates: Option<Vec<CandidateRecord>>,
    /// With the photo-pose candidate asked for: what it rests on, or why there is none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub photo: Option<PhotoRecord>,
    /// Where a cloud's sensor was found (it was not in its sensor's frame): which, and which
    /// frames the kept estimate was made in.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensors: Option<SensorRecord>,
    /// Where the first draw was unsure (`--redraw-gate`): the next draw's confidence, and
    /// whether it was kept.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub redraw: Option<(f64, bool)>,
    /// Where the first pass ran (`--first-pass-gate`): whether it stopped the pair.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub first_pass_stopped: Option<bool>,
}

/// The sensor frames of a pair whose P or Q was not in its sensor's frame.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SensorRecord {
    /// Whether P's and Q's sensors were found (else taken at the origin).
    pub found: [bool; 2],
    /// Whether the kept estimate was made in the found frames (else as given).
    pub registered_in_found: bool,
    /// With the verified selection: the confidences in the found frames and as given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub confidences: Option<[f64; 2]>,
    /// Where the found frames were also tried with a sensor turned by a half turn: that
    /// estimate's confidence, and whether it was kept.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub half_turn: Option<(f64, bool)>,
    /// With P moved by `--move` and its sensor found: how far the found sensor's view axis turns
    /// from the true one (degrees), how far it lies from the true sensor (metres) and the angle
    /// of the whole rotation between them (degrees).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_view_error: Option<[f64; 3]>,
}

/// The photo-pose candidate of a pair: its summary, or why there is none.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PhotoRecord {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub found: Option<PhotoSummary>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub skipped: Option<String>,
}

/// One candidate of a pair: where it came from, its errors against the ground truth, whether it
/// was kept, and the evidence about it.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CandidateRecord {
    pub source: CandidateSource,
    pub transform: [[f64; 4]; 4],
    pub errors: PairErrors,
    pub kept: bool,
    pub evidence: Evidence,
}

/// A JSONL record file opened for appending.
pub struct RecordFile {
    path: PathBuf,
    file: File,
}

impl RecordFile {
    /// Opens `path`. With `resume`, keeps the complete records already there (a torn last line
    /// from an interrupted run is dropped) and returns them; otherwise starts empty.
    pub fn open(path: &Path, resume: bool) -> Result<(RecordFile, Vec<PairRecord>)> {
        let mut done = Vec::new();
        if resume && path.is_file() {
            let f = File::open(path).map_err(|e| Error::io(path, e))?;
            for line in BufReader::new(f).lines() {
                let line = line.map_err(|e| Error::io(path, e))?;
                if let Ok(r) = serde_json::from_str::<PairRecord>(&line) {
                    done.push(r);
                }
            }
            // Rewrite without any torn line, so appends start on a fresh line.
            let text: String = done.iter().map(|r| serde_json::to_string(r).expect("serialises") + "\n").collect();
            crate::io::write_atomic(path, text.as_bytes())?;
        } else {
            std::fs::write(path, b"").map_err(|e| Error::io(path, e))?;
        }
        let file = OpenOptions::new().append(true).open(path).map_err(|e| Error::io(path, e))?;
        Ok((RecordFile { path: path.to_path_buf(), file }, done))
    }

    /// Appends one record and flushes it to disk.
    pub fn push(&mut self, r: &PairRecord) -> Result<()> {
        let line = serde_json::to_string(r).expect("serialises") + "\n";
        self.file.write_all(line.as_bytes()).and_then(|_| self.file.sync_data()).map_err(|e| Error::io(&self.path, e))
    }
}

/// Reads every record of a JSONL file.
pub fn read_records(path: &Path) -> Result<Vec<PairRecord>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .enumerate()
        .map(|(i, l)| {
            serde_json::from_str(l).map_err(|e| Error::Invalid(format!("{}: line {}: not a pair record ({e})", path.display(), i + 1)))
        })
        .collect()
}

pub fn done_names(records: &[PairRecord]) -> HashSet<String> {
    records.iter().map(|r| r.name.clone()).collect()
}

/// Summary of records (failures included as unregistered pairs).
pub fn summarise_records(records: &[PairRecord], recall: &Recall) -> Summary {
    let errors: Vec<PairErrors> = records.iter().filter_map(|r| r.errors).collect();
    let failures = records.len() - errors.len();
    let secs: Vec<f64> = records.iter().map(|r| r.seconds).collect();
    summarise(&errors, failures, &secs, recall)
}

/// The predicted-overlap counts of all records that have them, summed (`None` when none has).
pub fn overlap_mask_totals(records: &[PairRecord]) -> Option<MaskCounts> {
    let mut total: Option<MaskCounts> = None;
    for c in records.iter().filter_map(|r| r.overlap_masks.as_ref()) {
        total.get_or_insert_with(MaskCounts::default).add(c);
    }
    total
}

/// Overlap bins used in reports: [lo, hi) in ratio.
pub const OVERLAP_BINS: [(f64, f64); 5] = [(0.0, 0.2), (0.2, 0.3), (0.3, 0.4), (0.4, 0.6), (0.6, 1.01)];

/// Bins of how much of the pair the photo sees ([`PairRecord::photo_sees`]): [lo, hi) in ratio.
/// Under 5% of a cloud in its frustum, the photo can hardly tell its pose in that cloud.
pub const PHOTO_VIEW_BINS: [(f64, f64); 4] = [(0.0, 0.05), (0.05, 0.1), (0.1, 0.2), (0.2, 1.01)];

/// What the records are binned by.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Binning {
    /// The ground-truth overlap ratio, in [`OVERLAP_BINS`].
    Overlap,
    /// How much of the pair the photo sees, in [`PHOTO_VIEW_BINS`].
    PhotoView,
}

impl Binning {
    fn bins(self) -> &'static [(f64, f64)] {
        match self {
            Binning::Overlap => &OVERLAP_BINS,
            Binning::PhotoView => &PHOTO_VIEW_BINS,
        }
    }

    fn value(self, r: &PairRecord) -> Option<f64> {
        match self {
            Binning::Overlap => r.overlap,
            Binning::PhotoView => r.photo_sees,
        }
    }

    fn title(self) -> &'static str {
        match self {
            Binning::Overlap => "RR% by overlap (pairs)",
            Binning::PhotoView => "RR% by photo's view (pairs)",
        }
    }

    /// The name of bin [lo, hi) in a run's table: `overlap 20-30%`, `photo sees 0-5%`.
    pub fn row_name(self, (lo, hi): (f64, f64)) -> String {
        let what = match self {
            Binning::Overlap => "overlap",
            Binning::PhotoView => "photo sees",
        };
        format!("{what} {}", bin_range(lo, hi))
    }
}

/// Bin [lo, hi) as percentages, `20-30%` (the top bin's 101% shown as 100%).
fn bin_range(lo: f64, hi: f64) -> String {
    format!("{:.0}-{:.0}%", lo * 100.0, hi.min(1.0) * 100.0)
}

/// Summaries by bin of `by` (bins with no pair are left out).
pub fn summarise_by(records: &[PairRecord], recall: &Recall, by: Binning) -> Vec<((f64, f64), Summary)> {
    by.bins()
        .iter()
        .filter_map(|&(lo, hi)| {
            let sel: Vec<PairRecord> = records.iter().filter(|r| by.value(r).is_some_and(|o| o >= lo && o < hi)).cloned().collect();
            (!sel.is_empty()).then(|| ((lo, hi), summarise_records(&sel, recall)))
        })
        .collect()
}

/// A plain-text table of registration recall per bin of `by`: one row per named record set,
/// each cell `RR% (pairs)`, `-` for a bin without pairs. Empty when no record has a value.
pub fn recall_by_table(rows: &[(String, Vec<PairRecord>)], recall: &Recall, by: Binning) -> String {
    if !rows.iter().flat_map(|(_, r)| r).any(|r| by.value(r).is_some()) {
        return String::new();
    }
    let mut s = format!("{:<28}", by.title());
    for (lo, hi) in by.bins() {
        s += &format!(" {:>12}", bin_range(*lo, *hi));
    }
    s += "\n";
    for (name, recs) in rows {
        s += &format!("{name:<28}");
        let bins = summarise_by(recs, recall, by);
        for bin in by.bins() {
            let cell = bins
                .iter()
                .find(|(b, _)| b == bin)
                .map_or("-".to_string(), |(_, m)| format!("{:.1} ({})", m.registration_recall * 100.0, m.pairs));
            s += &format!(" {cell:>12}");
        }
        s += "\n";
    }
    s
}

/// A plain-text table of named summaries.
pub fn table(rows: &[(String, Summary)]) -> String {
    let mut s = format!(
        "{:<28} {:>5} {:>5} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>6} {:>8}\n",
        "method", "pairs", "fail", "RMSE(R)", "MAE(R)", "RMSE(t)", "MAE(t)", "MIE(R)", "MIE(t)", "medRRE", "medRTE", "RR%", "s/pair"
    );
    for (name, m) in rows {
        s += &format!(
            "{:<28} {:>5} {:>5} {:>8.2} {:>8.2} {:>8.3} {:>8.3} {:>8.2} {:>8.3} {:>8.2} {:>8.3} {:>6.1} {:>8.3}\n",
            name,
            m.pairs,
            m.failures,
            m.rmse_rot_deg,
            m.mae_rot_deg,
            m.rmse_trans_m,
            m.mae_trans_m,
            m.mie_rot_deg,
            m.mie_trans_m,
            m.median_rre_deg,
            m.median_rte_m,
            100.0 * m.registration_recall,
            m.seconds_per_pair
        );
    }
    s
}

/// How well the records' confidence separates the registered pairs from the others: its AUROC
/// and the counts of each; `None` unless some pairs of each kind have a confidence.
pub fn confidence_auroc(records: &[PairRecord], recall: &Recall) -> Option<(f64, usize, usize)> {
    let (mut pos, mut neg) = (Vec::new(), Vec::new());
    for r in records {
        if let (Some(c), Some(e)) = (r.confidence, r.errors.as_ref()) {
            if recall.success(e) {
                pos.push(c)
            } else {
                neg.push(c)
            }
        }
    }
    auroc(&pos, &neg).map(|a| (a, pos.len(), neg.len()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(name: &str) -> PairRecord {
        PairRecord {
            name: name.into(),
            method: "m".into(),
            transform: None,
            errors: None,
            error: Some("x".into()),
            seconds: 1.0,
            overlap: Some(0.25),
            photo_sees: None,
            estimated_overlap: None,
            confidence: None,
            calibrated: false,
            overlap_masks: None,
            candidates: None,
            photo: None,
            sensors: None,
            redraw: None,
            first_pass_stopped: None,
        }
    }

    #[test]
    fn threshold_counts_split_trusted_from_warned() {
        let recall = Recall::default();
        let with = |name: &str, conf: f64, rre: f64| {
            let mut r = rec(name);
            r.confidence = Some(conf);
            r.calibrated = true;
            r.errors = Some(PairErrors { euler_deg: [0.0; 3], translation: [0.0; 3], rre_deg: rre, rte_m: 0.05 });
            r
        };
        // Registered at 0.9 and 0.3, failed at 0.6 and 0.1; threshold 0.5.
        let mut uncalibrated = with("f", 0.9, 40.0);
        uncalibrated.calibrated = false;
        let recs = [with("a", 0.9, 2.0), with("b", 0.3, 2.0), with("c", 0.6, 40.0), with("d", 0.1, 40.0), rec("e"), uncalibrated];
        let c = ThresholdCounts::of(&recs, &recall, 0.5).expect("counts");
        assert_eq!((c.registered, c.registered_trusted, c.not_registered, c.not_registered_warned), (2, 1, 2, 1));
        assert!(c.describe().contains("1 of 2 registered pairs trusted (50.0%)"));
    }

    #[test]
    fn pairs_are_binned_by_how_much_the_photo_sees() {
        let recall = Recall::default();
        let seen = |name: &str, sees: Option<f64>, rre: f64| {
            let mut r = rec(name);
            r.photo_sees = sees;
            r.errors = Some(PairErrors { euler_deg: [0.0; 3], translation: [0.0; 3], rre_deg: rre, rte_m: 0.05 });
            r
        };
        // Two pairs whose photo sees under 5% of a cloud (one registered), one at 7% (registered),
        // one at 50% (not), one without frustum labels.
        let recs = vec![
            seen("a", Some(0.02), 2.0),
            seen("b", Some(0.049), 40.0),
            seen("c", Some(0.07), 2.0),
            seen("d", Some(0.5), 40.0),
            seen("e", None, 2.0),
        ];
        let bins = summarise_by(&recs, &recall, Binning::PhotoView);
        let cells: Vec<((f64, f64), usize, f64)> = bins.iter().map(|(b, s)| (*b, s.pairs, s.registration_recall)).collect();
        assert_eq!(cells, vec![((0.0, 0.05), 2, 0.5), ((0.05, 0.1), 1, 1.0), ((0.2, 1.01), 1, 0.0)]);
        let text = recall_by_table(&[("m".into(), recs.clone())], &recall, Binning::PhotoView);
        assert!(text.starts_with("RR% by photo's view (pairs)"), "{text}");
        assert!(text.contains("50.0 (2)") && text.contains("100.0 (1)") && text.contains("0.0 (1)"), "{text}");
        // Records without the labels (plain pairs) give no such table.
        let plain: Vec<PairRecord> = recs.into_iter().map(|r| PairRecord { photo_sees: None, ..r }).collect();
        assert!(recall_by_table(&[("m".into(), plain)], &recall, Binning::PhotoView).is_empty());
    }

    #[test]
    fn resume_keeps_complete_records_and_drops_a_torn_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("pairs.jsonl");
        let (mut f, done) = RecordFile::open(&path, false).unwrap();
        assert!(done.is_empty());
        f.push(&rec("a")).unwrap();
        f.push(&rec("b")).unwrap();
        drop(f);
        // An interrupted write leaves half a line.
        let mut text = std::fs::read_to_string(&path).unwrap();
        text.push_str("{\"name\": \"c\", \"meth");
        std::fs::write(&path, text).unwrap();
        let (mut f, done) = RecordFile::open(&path, true).unwrap();
        assert_eq!(done.iter().map(|r| r.name.as_str()).collect::<Vec<_>>(), vec!["a", "b"]);
        f.push(&rec("c")).unwrap();
        let all = read_records(&path).unwrap();
        assert_eq!(all.iter().map(|r| r.name.as_str()).collect::<Vec<_>>(), vec!["a", "b", "c"]);
    }
}

/// How the records' confidence does as a warning at `threshold` (an estimate below it is called
/// likely wrong).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ThresholdCounts {
    pub threshold: f64,
    /// Registered pairs, and those of them at or above the threshold (trusted).
    pub registered: usize,
    pub registered_trusted: usize,
    /// Pairs not registered, and those of them below the threshold (warned of).
    pub not_registered: usize,
    pub not_registered_warned: usize,
}

impl ThresholdCounts {
    /// Counts the records with a calibrated confidence.
    pub fn of(records: &[PairRecord], recall: &Recall, threshold: f64) -> Option<ThresholdCounts> {
        let mut c = ThresholdCounts { threshold, registered: 0, registered_trusted: 0, not_registered: 0, not_registered_warned: 0 };
        for r in records.iter().filter(|r| r.calibrated) {
            let (Some(conf), Some(e)) = (r.confidence, r.errors.as_ref()) else { continue };
            if recall.success(e) {
                c.registered += 1;
                c.registered_trusted += usize::from(conf >= threshold);
            } else {
                c.not_registered += 1;
                c.not_registered_warned += usize::from(conf < threshold);
            }
        }
        (c.registered + c.not_registered > 0).then_some(c)
    }

    /// One line: the share of registered pairs trusted (the recall at the threshold) and of
    /// failures warned of.
    pub fn describe(&self) -> String {
        let pct = |a: usize, b: usize| if b == 0 { "-".to_string() } else { format!("{:.1}%", 100.0 * a as f64 / b as f64) };
        format!(
            "at confidence {}: {} of {} registered pairs trusted ({}), {} of {} failures warned of ({})",
            self.threshold,
            self.registered_trusted,
            self.registered,
            pct(self.registered_trusted, self.registered),
            self.not_registered_warned,
            self.not_registered,
            pct(self.not_registered_warned, self.not_registered)
        )
    }
}
