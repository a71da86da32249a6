//! `imlove eval`: register every pair of a dataset with a method, record each pair as it
//! finishes (JSONL), and summarise; or `--compare` several record folders in one table.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context};
use serde_json::json;

use super::flags::{parse_range, resolve_intrinsics, DatasetArg, EstimatorArg, ImageArg, ModelArgs, PipelineArgs, RefineArg, SplitArg};
use super::log::Log;
use imlove::data::triplets::Protocol;
use imlove::eval::datasets::{reduce_overlap, sample_overlap_labels, Dataset, DatasetKind, ImagePosition, ImageSource};
use imlove::eval::metrics::{pair_errors, MaskCounts, Recall};
use imlove::eval::records::{
    done_names, overlap_mask_totals, read_records, recall_by_overlap_table, summarise_by_overlap, summarise_records, table, PairRecord,
    RecordFile,
};
use imlove::geometry::se3::RigidExt;
use imlove::geometry::Rigid;
use imlove::model::Graphs;
use imlove::pipeline::{register_pair, PipelineOptions};

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// The network (the model of --model).
    Imlove,
    /// T = identity: the floor every method must beat.
    Identity,
    /// Estimates made elsewhere (e.g. scripts/peers_open3d.py): --estimates FILE.jsonl with
    /// one {"name", "T", "seconds"} a line.
    Estimates,
}

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The pairs to evaluate.
    #[arg(long, value_enum, required_unless_present = "compare")]
    pub dataset: Option<DatasetArg>,
    /// Dataset folder.
    #[arg(long, required_unless_present = "compare")]
    pub root: Option<PathBuf>,
    /// BundleFusion split (sequences sorted by name: 0-3 train, 4 val, 5-6 test).
    #[arg(long, value_enum)]
    pub split: Option<SplitArg>,
    /// Sequences: frame range FIRST..LAST all triplet frames lie in.
    #[arg(long, value_parser = parse_range)]
    pub frames: Option<(usize, usize)>,
    /// Sequences: frames between P and Q.
    #[arg(long, default_value_t = 100)]
    pub gap: usize,
    /// Sequences: frames between consecutive triplets.
    #[arg(long, default_value_t = 10)]
    pub stride: usize,
    /// Sequences: frames from P to the image (default gap/2), or `random` (a random frame strictly
    /// between P and Q).
    #[arg(long)]
    pub image_offset: Option<String>,
    /// Sequences: intrinsics (TUM), as for make-triplets.
    #[arg(long)]
    pub intrinsics: Option<String>,
    /// Overlap sweep: remove random overlap points until P and Q have this overlap ratio.
    #[arg(long)]
    pub overlap_target: Option<f64>,
    #[arg(long, value_enum, default_value_t = Method::Imlove)]
    pub method: Method,
    /// The image each pair is registered with (the image ablation).
    #[arg(long, value_enum, default_value_t = ImageArg::Own)]
    pub image: ImageArg,
    /// Name of the method in records and tables (default: the method and model).
    #[arg(long)]
    pub label: Option<String>,
    /// With --method estimates: the JSONL file of estimates.
    #[arg(long)]
    pub estimates: Option<PathBuf>,
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub pipeline: PipelineArgs,
    /// Folder for pairs.jsonl and summary.json (without it, records go to stdout).
    #[arg(long)]
    pub output: Option<PathBuf>,
    /// Skip pairs already recorded in --output.
    #[arg(long)]
    pub resume: bool,
    /// Pairs registered at once, each worker with its own copy of the model (with 2 cores,
    /// `--jobs 2 --threads 1` keeps both busy); the methods without a model take one at a time.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=64))]
    pub jobs: u32,
    /// Evaluate at most this many pairs.
    #[arg(long)]
    pub limit: Option<usize>,
    /// Write a picture of each pair the model registers (PNG, named after the pair) into this folder.
    #[arg(long)]
    pub render_dir: Option<PathBuf>,
    /// Registration recall thresholds.
    #[arg(long, default_value_t = 15.0)]
    pub rre: f64,
    #[arg(long, default_value_t = 0.3)]
    pub rte: f64,
    /// Compare record folders (each with pairs.jsonl) in one table instead of evaluating.
    #[arg(long, num_args = 1..)]
    pub compare: Vec<PathBuf>,
}

pub fn run(a: Args, log: &Log) -> anyhow::Result<()> {
    let recall = Recall { rre_deg: a.rre, rte_m: a.rte };
    if !a.compare.is_empty() {
        return compare(&a, &recall);
    }
    let (kind, root): (DatasetKind, PathBuf) = (a.dataset.unwrap().into(), a.root.clone().unwrap());
    let dataset = open_dataset(&a, kind, &root)?;
    let method = MethodRun::new(&a)?;
    if let Some(dir) = &a.render_dir {
        std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create the folder", dir.display()))?;
    }
    let label = a.label.clone().unwrap_or_else(|| default_label(&a, method.graphs.as_ref()));
    let (mut file, mut records) = match &a.output {
        Some(dir) => {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            let (f, done) = RecordFile::open(&dir.join("pairs.jsonl"), a.resume)?;
            (Some(f), done)
        }
        None => (None, Vec::new()),
    };
    if a.resume && a.output.is_none() {
        bail!("--resume needs --output (the folder whose pairs.jsonl lists the pairs done)");
    }
    let done = done_names(&records);
    let todo: Vec<usize> = (0..dataset.len()).filter(|&i| !done.contains(dataset.name(i))).take(a.limit.unwrap_or(usize::MAX)).collect();
    log.info(format!("{label}: {} pairs ({} already done) from {}", todo.len(), done.len(), root.display()));
    let bar = log.progress(todo.len() as u64, "pairs");
    let overlap_from = match &method.graphs {
        Some(g) if g.has_aligned_overlap() => "after registration",
        _ => "stage 2",
    };
    let mut record = |rec: PairRecord| -> anyhow::Result<()> {
        if let Some(e) = &rec.error {
            bar.suspend(|| log.info(format!("{}: failed: {e}", rec.name)));
        }
        match file.as_mut() {
            Some(f) => f.push(&rec)?,
            None => println!("{}", serde_json::to_string(&rec)?),
        }
        records.push(rec);
        bar.inc(1);
        Ok(())
    };
    run_pairs(&a, method, &dataset, &todo, &label, &mut record)?;
    bar.finish_and_clear();
    summarise(&a, &label, kind, &root, &records, &recall, overlap_from)
}

/// Registers the pairs `todo` and hands each record to `record` as it is made, by `--jobs`
/// workers (one for the methods without a model), each with its own copy of the model (ONNX
/// sessions are not shared), taking the next pair as they finish one; with more than one
/// worker, records arrive in the order the pairs finish.
fn run_pairs(
    a: &Args,
    first: MethodRun,
    dataset: &Dataset,
    todo: &[usize],
    label: &str,
    record: &mut dyn FnMut(PairRecord) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let jobs = if a.method == Method::Imlove { (a.jobs as usize).clamp(1, todo.len().max(1)) } else { 1 };
    let mut methods = vec![first];
    for _ in 1..jobs {
        methods.push(MethodRun::new(a)?);
    }
    let next = std::sync::atomic::AtomicUsize::new(0);
    let (tx, rx) = std::sync::mpsc::channel::<PairRecord>();
    std::thread::scope(|s| {
        for mut method in methods {
            let (tx, next) = (tx.clone(), &next);
            s.spawn(move || loop {
                let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(&i) = todo.get(k) else { break };
                if tx.send(method.pair(dataset, i, label)).is_err() {
                    break;
                }
            });
        }
        drop(tx);
        // On a failed write the receiver is dropped and the workers stop after their pair.
        rx.iter().try_for_each(&mut *record)
    })
}

/// The pairs of `--dataset` under the protocol of the flags.
fn open_dataset(a: &Args, kind: DatasetKind, root: &Path) -> anyhow::Result<Dataset> {
    let image_position = match a.image_offset.as_deref() {
        None => ImagePosition::Offset(a.gap / 2),
        Some("random") => ImagePosition::Random,
        Some(s) => ImagePosition::Offset(s.parse().with_context(|| format!("--image-offset '{s}' is not a number or 'random'"))?),
    };
    let protocol = Protocol {
        gap: a.gap,
        stride: a.stride,
        image_offset: match image_position {
            ImagePosition::Offset(o) => o,
            ImagePosition::Random => a.gap / 2,
        },
        first: a.frames.map(|r| r.0),
        last: a.frames.map(|r| r.1),
        ..Protocol::default()
    };
    protocol.validate().map_err(|e| anyhow::anyhow!("invalid protocol: {e}"))?;
    let intrinsics = a.intrinsics.as_deref().map(resolve_intrinsics).transpose()?;
    Ok(Dataset::open(kind, root, &protocol, image_position, a.split.map(Into::into), intrinsics)?)
}

/// The method and model, e.g. `imlove-kitchen-soft+icp`, `identity`, or the estimates' file stem.
fn default_label(a: &Args, graphs: Option<&Graphs>) -> String {
    match (graphs, a.method) {
        (Some(g), _) => format!(
            "{}{}{}",
            g.manifest.model,
            if a.pipeline.estimator == EstimatorArg::Soft { "-soft" } else { "" },
            if a.pipeline.refine == RefineArg::Icp { "+icp" } else { "" }
        ),
        (None, Method::Estimates) => {
            a.estimates.as_ref().and_then(|f| f.file_stem()).map_or("estimates".into(), |s| s.to_string_lossy().into_owned())
        }
        _ => "identity".into(),
    }
}

/// What each pair is estimated with.
struct MethodRun {
    graphs: Option<Graphs>,
    estimates: Option<HashMap<String, (Rigid, f64)>>,
    options: PipelineOptions,
    overlap_target: Option<f64>,
    image: ImageSource,
    /// `--render-dir`: one picture per registered pair.
    render_dir: Option<PathBuf>,
}

/// A pair's estimate and what the network says about it (estimated overlap, confidence).
struct PairOutcome {
    estimate: Rigid,
    gt: Rigid,
    network: Option<(f64, f64)>,
}

impl MethodRun {
    /// The method of the flags, its model loaded (with `--threads` ONNX Runtime threads).
    fn new(a: &Args) -> anyhow::Result<MethodRun> {
        Ok(MethodRun {
            graphs: match a.method {
                Method::Imlove => Some(a.model.load()?),
                _ => None,
            },
            estimates: match (a.method, &a.estimates) {
                (Method::Estimates, Some(f)) => Some(read_estimates(f)?),
                (Method::Estimates, None) => bail!("--method estimates needs --estimates FILE.jsonl"),
                _ => None,
            },
            options: PipelineOptions::from(&a.pipeline),
            overlap_target: a.overlap_target,
            image: a.image.into(),
            render_dir: a.render_dir.clone(),
        })
    }

    /// The record of pair `i`: its estimate and errors, or why it failed.
    fn pair(&mut self, dataset: &Dataset, i: usize, label: &str) -> PairRecord {
        let name = dataset.name(i).to_string();
        let t0 = Instant::now();
        let mut rec = PairRecord {
            name: name.clone(),
            method: label.to_string(),
            transform: None,
            errors: None,
            error: None,
            seconds: 0.0,
            overlap: None,
            estimated_overlap: None,
            confidence: None,
            overlap_masks: None,
        };
        let mut extra_seconds = None;
        let outcome = self.estimate(dataset, i, &mut rec, &mut extra_seconds);
        rec.seconds = extra_seconds.unwrap_or_else(|| t0.elapsed().as_secs_f64());
        match outcome {
            Ok(PairOutcome { estimate, gt, network }) => {
                rec.transform = Some(estimate.to_rows());
                rec.errors = Some(pair_errors(&estimate, &gt));
                if let Some((o, c)) = network {
                    rec.estimated_overlap = Some(o);
                    rec.confidence = Some(c);
                }
            }
            Err(e) => rec.error = Some(imlove::error::one_line(format!("{e:#}"))),
        }
        rec
    }

    fn estimate(&mut self, dataset: &Dataset, i: usize, rec: &mut PairRecord, seconds: &mut Option<f64>) -> anyhow::Result<PairOutcome> {
        let mut pair = dataset.load(i)?;
        if let Some(target) = self.overlap_target {
            reduce_overlap(&mut pair, target, i as u64).map_err(|e| anyhow::anyhow!("{e}"))?;
        }
        rec.overlap = Some(pair.overlap);
        let (estimate, network) = match self.graphs.as_mut() {
            Some(g) => {
                if let Some(other) = dataset.image(i, self.image)? {
                    pair.image = other;
                }
                let r = register_pair(g, &pair.p, &pair.q, Some(&pair.image), &self.options)?;
                let ov = r.estimated_overlap().0;
                let (lp, lq) = sample_overlap_labels(&pair, &r.p_points, &r.q_points);
                let (pp, pq) = r.overlap_probs();
                let threshold = g.manifest.inference.stage2.threshold;
                let mut counts = MaskCounts::of(pp, threshold, &lp);
                counts.add(&MaskCounts::of(pq, threshold, &lq));
                rec.overlap_masks = Some(counts);
                if let Some(dir) = &self.render_dir {
                    let img = super::picture::picture_of(&r, &pair.p, &pair.q, Some((&rec.name, &pair.gt)));
                    super::picture::save_picture(&super::picture::picture_path(dir, &rec.name), &img)?;
                }
                (r.transform, Some((ov, r.confidence)))
            }
            None => match &self.estimates {
                Some(est) => {
                    let (t, secs) = est.get(&rec.name).ok_or_else(|| anyhow::anyhow!("no estimate for this pair"))?;
                    *seconds = Some(*secs);
                    (*t, None)
                }
                None => (Rigid::identity(), None),
            },
        };
        Ok(PairOutcome { estimate, gt: pair.gt, network })
    }
}

/// The table (stdout with `--output`, else stderr) and `summary.json`.
fn summarise(
    a: &Args,
    label: &str,
    kind: DatasetKind,
    root: &Path,
    records: &[PairRecord],
    recall: &Recall,
    overlap_from: &str,
) -> anyhow::Result<()> {
    let summary = summarise_records(records, recall);
    let bins = summarise_by_overlap(records, recall);
    let mut rows = vec![(label.to_string(), summary.clone())];
    for ((lo, hi), s) in &bins {
        rows.push((format!("  overlap {:.0}-{:.0}%", lo * 100.0, hi.min(1.0) * 100.0), s.clone()));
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
    match &a.output {
        Some(dir) => {
            print!("{text}");
            let j = json!({
                "method": label,
                "dataset": format!("{kind:?}"),
                "root": root.display().to_string(),
                "recall_thresholds": recall,
                "summary": summary,
                "overlap_masks": masks.map(|m| {
                    let (precision, recall, label_rate) = m.rates();
                    json!({"counts": m, "precision": precision, "recall": recall, "label_rate": label_rate, "from": overlap_from})
                }),
                "by_overlap": bins.iter().map(|((lo, hi), s)| json!({"overlap": [lo, hi], "summary": s})).collect::<Vec<_>>(),
            });
            imlove::io::write_atomic(&dir.join("summary.json"), serde_json::to_string_pretty(&j)?.as_bytes())?;
        }
        None => eprint!("{text}"),
    }
    Ok(())
}

fn compare(a: &Args, recall: &Recall) -> anyhow::Result<()> {
    let mut rows = Vec::new();
    let mut all = Vec::new();
    for dir in &a.compare {
        let path = if dir.is_dir() { dir.join("pairs.jsonl") } else { dir.clone() };
        let recs = read_records(&path)?;
        let label = recs.first().map_or_else(|| dir.display().to_string(), |r| r.method.clone());
        rows.push((label.clone(), summarise_records(&recs, recall)));
        all.push((label, recs));
    }
    // Only pairs every method has, so that rows compare like with like.
    let common: std::collections::HashSet<String> =
        all.iter().map(|(_, r)| done_names(r)).reduce(|x, y| x.intersection(&y).cloned().collect()).unwrap_or_default();
    // Runs over different pairs (e.g. the image-position study, whose pair names carry the image
    // frame) share none: then each row keeps its own pairs.
    let rows_common: Vec<(String, imlove::eval::metrics::Summary)> = if common.is_empty() {
        eprintln!("(no pair is in every run: each row uses its own pairs)");
        rows.clone()
    } else {
        all.iter()
            .map(|(l, r)| {
                let sel: Vec<PairRecord> = r.iter().filter(|x| common.contains(&x.name)).cloned().collect();
                (l.clone(), summarise_records(&sel, recall))
            })
            .collect()
    };
    print!("{}", table(&rows_common));
    if rows.iter().zip(&rows_common).any(|(x, y)| x.1.pairs != y.1.pairs) {
        eprintln!("(rows use the {} pairs all methods share)", common.len());
    }
    let shared: Vec<(String, Vec<PairRecord>)> = all
        .iter()
        .map(|(l, r)| (l.clone(), r.iter().filter(|x| common.is_empty() || common.contains(&x.name)).cloned().collect()))
        .collect();
    print!("{}", recall_by_overlap_table(&shared, recall));
    if let Some(dir) = &a.output {
        std::fs::create_dir_all(dir)?;
        let j: Vec<_> = rows_common.iter().map(|(l, s)| json!({"method": l, "summary": s})).collect();
        imlove::io::write_atomic(&dir.join("compare.json"), serde_json::to_string_pretty(&j)?.as_bytes())?;
    }
    Ok(())
}

/// Reads `{"name", "T", "seconds"}` lines.
fn read_estimates(path: &Path) -> anyhow::Result<HashMap<String, (Rigid, f64)>> {
    #[derive(serde::Deserialize)]
    struct Line {
        name: String,
        #[serde(rename = "T")]
        t: [[f64; 4]; 4],
        #[serde(default)]
        seconds: f64,
    }
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut out = HashMap::new();
    for (i, l) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let e: Line = serde_json::from_str(l).with_context(|| format!("{}: line {}", path.display(), i + 1))?;
        let m = nalgebra::Matrix4::from_row_slice(&e.t.concat());
        let t =
            imlove::geometry::se3::rigid_from_matrix(&m, 1e-3).map_err(|d| anyhow::anyhow!("{}: line {}: {d}", path.display(), i + 1))?;
        out.insert(e.name, (t, e.seconds));
    }
    Ok(out)
}
