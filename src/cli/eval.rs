//! `imlove eval`: the flags resolved into an evaluation plan (`imlove::eval::run`), each pair's
//! record written as it finishes (JSONL) under a progress bar, and the summary printed and
//! written; or `--compare` several record folders in one table.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};

use super::flags::{parse_range, resolve_intrinsics, DatasetArg, EstimatorArg, ImageArg, ModelArgs, PipelineArgs, RefineArg, SplitArg};
use super::log::Log;
use imlove::data::triplets::Protocol;
use imlove::eval::datasets::{Dataset, DatasetKind};
use imlove::eval::metrics::Recall;
use imlove::eval::records::{done_names, PairRecord, RecordFile};
use imlove::eval::run::{run_pairs, EvalPlan, Method, MethodRun};
use imlove::eval::summary::{compare_runs, summarise_run};
use imlove::model::Graphs;
use imlove::pipeline::PipelineOptions;

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum MethodArg {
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
    /// Sequences: frames from P to the image (default gap/2).
    #[arg(long)]
    pub image_offset: Option<usize>,
    /// Sequences: intrinsics (TUM), as for make-triplets.
    #[arg(long)]
    pub intrinsics: Option<String>,
    /// Overlap sweep: remove random overlap points until P and Q have this overlap ratio.
    #[arg(long)]
    pub overlap_target: Option<f64>,
    /// Move each P by a random rigid motion (any rotation, up to 1 m on each axis; seeded by this
    /// and the pair), the ground truth following it: clouds that are not in their sensor's frame.
    #[arg(long = "move", value_name = "SEED")]
    pub move_seed: Option<u64>,
    /// Cut P and Q to the points the ground truth puts in the image's frustum before registering:
    /// the ceiling of knowing where the photo looks (triplets with labels, and sequences).
    #[arg(long)]
    pub oracle_frustum: bool,
    /// Register the clouds without their colours, as from a scanner that writes none (the
    /// model's colour input is then zero, and the photo pose is skipped).
    #[arg(long)]
    pub no_colours: bool,
    #[arg(long, value_enum, default_value_t = MethodArg::Imlove)]
    pub method: MethodArg,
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
        let c = compare_runs(&a.compare, &recall)?;
        print!("{}", c.text);
        for n in &c.notes {
            eprintln!("{n}");
        }
        if let Some(dir) = &a.output {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            imlove::io::write_atomic(&dir.join("compare.json"), serde_json::to_string_pretty(&c.json)?.as_bytes())?;
        }
        return Ok(());
    }
    let (kind, root): (DatasetKind, PathBuf) = (a.dataset.unwrap().into(), a.root.clone().unwrap());
    let dataset = open_dataset(&a, kind, &root)?;
    let plan = plan(&a)?;
    let method = MethodRun::new(&plan)?;
    if let Some(dir) = &a.render_dir {
        std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create the folder", dir.display()))?;
    }
    let label = a.label.clone().unwrap_or_else(|| default_label(&a, method.graphs()));
    if a.resume && a.output.is_none() {
        bail!("--resume needs --output (the folder whose pairs.jsonl lists the pairs done)");
    }
    let (mut file, mut records) = match &a.output {
        Some(dir) => {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            let (f, done) = RecordFile::open(&dir.join("pairs.jsonl"), a.resume)?;
            (Some(f), done)
        }
        None => (None, Vec::new()),
    };
    let done = done_names(&records);
    let todo: Vec<usize> = (0..dataset.len()).filter(|&i| !done.contains(dataset.name(i))).take(a.limit.unwrap_or(usize::MAX)).collect();
    log.info(format!("{label}: {} pairs ({} already done) from {}", todo.len(), done.len(), root.display()));
    let bar = log.progress(todo.len() as u64, "pairs");
    let overlap_from = match method.graphs() {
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
    run_pairs(&plan, method, &dataset, &todo, &label, &mut record)?;
    bar.finish_and_clear();
    let report = summarise_run(&label, &format!("{kind:?}"), &root.display().to_string(), &records, &recall, overlap_from);
    match &a.output {
        Some(dir) => {
            print!("{}", report.text);
            imlove::io::write_atomic(&dir.join("summary.json"), serde_json::to_string_pretty(&report.json)?.as_bytes())?;
        }
        None => eprint!("{}", report.text),
    }
    Ok(())
}

/// The evaluation the flags ask for.
fn plan(a: &Args) -> anyhow::Result<EvalPlan> {
    let method = match (a.method, &a.estimates) {
        (MethodArg::Imlove, _) => Method::Imlove { model: a.model.dir(), threads: a.model.threads },
        (MethodArg::Identity, _) => Method::Identity,
        (MethodArg::Estimates, Some(f)) => Method::Estimates(f.clone()),
        (MethodArg::Estimates, None) => bail!("--method estimates needs --estimates FILE.jsonl"),
    };
    Ok(EvalPlan {
        method,
        options: PipelineOptions::from(&a.pipeline),
        image: a.image.into(),
        overlap_target: a.overlap_target,
        render_dir: a.render_dir.clone(),
        jobs: a.jobs as usize,
        units: a.pipeline.units.into(),
        move_seed: a.move_seed,
        oracle_frustum: a.oracle_frustum,
        drop_colours: a.no_colours,
    })
}

/// The pairs of `--dataset` under the protocol of the flags.
fn open_dataset(a: &Args, kind: DatasetKind, root: &Path) -> anyhow::Result<Dataset> {
    let protocol = Protocol {
        gap: a.gap,
        stride: a.stride,
        image_offset: a.image_offset.unwrap_or(a.gap / 2),
        first: a.frames.map(|r| r.0),
        last: a.frames.map(|r| r.1),
        ..Protocol::default()
    };
    protocol.validate().map_err(|e| anyhow::anyhow!("invalid protocol: {e}"))?;
    let intrinsics = a.intrinsics.as_deref().map(resolve_intrinsics).transpose()?;
    Ok(Dataset::open(kind, root, &protocol, a.split.map(Into::into), intrinsics)?)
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
        (None, MethodArg::Estimates) => {
            a.estimates.as_ref().and_then(|f| f.file_stem()).map_or("estimates".into(), |s| s.to_string_lossy().into_owned())
        }
        _ => "identity".into(),
    }
}
