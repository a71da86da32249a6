//! `imlove make-triplets`: the paper's (P, I, Q) protocol over an RGB-D sequence.

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{bail, Context};
use rayon::prelude::*;

use super::flags::{parse_overlap_range, parse_range, resolve_intrinsics, LayoutArg, TripletImageArg};
use super::log::Log;
use imlove::data::triplets::{build, plan, with_random_images, DatasetManifest, Protocol, Skipped, TripletFrames, FORMAT, FORMAT_VERSION};
use imlove::io::sequence::{OpenOptions, Sequence};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Sequence folder (7-Scenes / 3DMatch / BundleFusion per-frame layout, TUM, Redwood/Open3D, or
    /// synth output).
    #[arg(long)]
    pub root: PathBuf,
    /// Output dataset folder (one sub-folder per triplet and a manifest.json).
    #[arg(long)]
    pub out: PathBuf,
    /// Layout of the sequence (default: detected).
    #[arg(long, value_enum)]
    pub layout: Option<LayoutArg>,
    /// Frames between P and Q; a comma-separated list (e.g. 80,100,120) makes triplets at each gap.
    #[arg(long, default_value = "100", value_delimiter = ',', num_args = 1..)]
    pub gap: Vec<usize>,
    /// Frames between consecutive triplets.
    #[arg(long, default_value_t = 10)]
    pub stride: usize,
    /// Frames from P to the image I (default: gap / 2).
    #[arg(long)]
    pub image_offset: Option<usize>,
    /// The image I of each triplet: its `own` (between P and Q, at --image-offset), or a
    /// `random-frame` of the --frames range (the paper's I6; frustum labels and P_I follow that
    /// frame), for training a frustum head that must read the image.
    #[arg(long, value_enum, default_value_t = TripletImageArg::Own)]
    pub image: TripletImageArg,
    /// Seed of `--image random-frame`.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Keep only triplets whose overlap ratio (the smaller of P's and Q's) lies in MIN..MAX,
    /// e.g. 0.15..0.40; the others are counted, not written.
    #[arg(long, value_parser = parse_overlap_range)]
    pub overlap: Option<(f64, f64)>,
    /// Inclusive frame range, e.g. 250..749; P, I and Q all lie inside it.
    #[arg(long, value_parser = parse_range)]
    pub frames: Option<(usize, usize)>,
    /// Voxel size in metres for the stored clouds.
    #[arg(long, default_value_t = 0.025)]
    pub voxel: f32,
    #[arg(long, default_value_t = 0.1)]
    pub min_depth: f32,
    #[arg(long, default_value_t = 4.0)]
    pub max_depth: f32,
    /// Overlap radius in metres (PREDATOR's overlap ratio uses 0.05).
    #[arg(long, default_value_t = 0.05)]
    pub overlap_radius: f32,
    /// How far behind I's depth a point may be and still count as seen (metres).
    #[arg(long, default_value_t = 0.1)]
    pub depth_tolerance: f32,
    /// Intrinsics fx,fy,cx,cy,width,height, a file holding them, or tum-fr1|tum-fr2|tum-fr3.
    #[arg(long)]
    pub intrinsics: Option<String>,
    /// Raw depth units per metre (default: 1000, TUM 5000, BundleFusion's m_depthShift).
    #[arg(long)]
    pub depth_scale: Option<f32>,
    /// Skip triplets whose frames are missing or bad, and list them at the end.
    #[arg(long)]
    pub skip_bad: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
}

pub fn run(a: Args, log: &Log) -> anyhow::Result<()> {
    let started = Instant::now();
    let intrinsics = a.intrinsics.as_deref().map(resolve_intrinsics).transpose()?;
    let opts = OpenOptions { layout: a.layout.map(Into::into), intrinsics, depth_scale: a.depth_scale };
    let seq = Sequence::open(&a.root, &opts)?;
    let protocols = protocols(&a)?;
    let protocol = protocols[0].clone();
    let planned: Vec<(usize, TripletFrames)> =
        protocols.iter().enumerate().flat_map(|(k, p)| plan(&seq, p).into_iter().map(move |f| (k, f))).collect();
    let planned = image_frames(&a, &seq, planned)?;
    if planned.is_empty() {
        bail!(
            "{}: no triplet fits: frames {}..{} with gap {:?}",
            a.root.display(),
            protocol.first.unwrap_or(seq.frames[0].id),
            protocol.last.unwrap_or(seq.frames[seq.frames.len() - 1].id),
            a.gap
        );
    }
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    log.info(format!("{} triplets from {} ({:?} layout) into {}", planned.len(), a.root.display(), seq.layout, a.out.display()));
    let pool = rayon::ThreadPoolBuilder::new().num_threads(a.jobs.unwrap_or(0)).build()?;
    let bar = log.progress(planned.len() as u64, "triplets");
    let skipped = Mutex::new(Vec::new());
    let outside = AtomicUsize::new(0);
    let results: Vec<Option<String>> = pool.install(|| {
        planned
            .par_iter()
            .map(|&(k, f)| {
                let r = build(&seq, &protocols[k], f).and_then(|t| {
                    let o = t.meta().overlap;
                    let kept = a.overlap.is_none_or(|(lo, hi)| (lo..=hi).contains(&o.p.min(o.q)));
                    if kept {
                        t.write(&a.out)?;
                    }
                    Ok(kept)
                });
                bar.inc(1);
                match r {
                    Ok(true) => Ok(Some(f.name())),
                    Ok(false) => {
                        outside.fetch_add(1, Ordering::Relaxed);
                        Ok(None)
                    }
                    Err(e) if a.skip_bad => {
                        skipped.lock().unwrap().push(Skipped { name: f.name(), reason: e.to_string() });
                        Ok(None)
                    }
                    Err(e) => Err(e),
                }
            })
            .collect::<imlove::Result<Vec<_>>>()
    })?;
    bar.finish_and_clear();
    let mut skipped = skipped.into_inner().unwrap();
    skipped.sort_by(|x, y| x.name.cmp(&y.name));
    let mut triplets: Vec<String> = results.into_iter().flatten().collect();
    triplets.sort();
    let outside = outside.into_inner();
    if triplets.is_empty() && outside > 0 {
        bail!("{}: none of the {outside} triplets has an overlap ratio in {:?}", a.root.display(), a.overlap.unwrap_or_default());
    }
    if triplets.is_empty() {
        bail!("{}: every triplet failed; first: {}", a.root.display(), skipped.first().map_or("", |s| s.reason.as_str()));
    }
    let manifest = DatasetManifest {
        format: FORMAT.into(),
        version: FORMAT_VERSION,
        created_by: format!("imlove {}", env!("CARGO_PKG_VERSION")),
        source: a.root.display().to_string(),
        layout: seq.layout,
        protocol,
        gaps: a.gap.clone(),
        overlap_range: a.overlap,
        image_frame: match a.image {
            TripletImageArg::Own => "between",
            TripletImageArg::RandomFrame => "random",
        }
        .to_string(),
        color_intrinsics: seq.color_intrinsics,
        depth_intrinsics: seq.depth_intrinsics,
        triplets,
        skipped: skipped.clone(),
    };
    manifest.write(&a.out)?;
    if outside > 0 {
        log.info(format!("left out {outside} triplets with an overlap ratio outside {:?}", a.overlap.unwrap_or_default()));
    }
    log.info(format!("wrote {} triplets in {:.1} s to {}", manifest.triplets.len(), started.elapsed().as_secs_f64(), a.out.display()));
    if !skipped.is_empty() {
        log.info(format!("skipped {} triplets:", skipped.len()));
        for s in &skipped {
            log.info(format!("  {}: {}", s.name, s.reason));
        }
    }
    Ok(())
}

/// The planned triplets with their images where `--image` says: as planned (between P and
/// Q), or each from a random frame of the `--frames` range.
fn image_frames(a: &Args, seq: &Sequence, planned: Vec<(usize, TripletFrames)>) -> anyhow::Result<Vec<(usize, TripletFrames)>> {
    if a.image == TripletImageArg::Own {
        return Ok(planned);
    }
    let (first, last) = a.frames.unwrap_or((0, usize::MAX));
    let candidates: Vec<usize> = seq.frames.iter().map(|f| f.id).filter(|id| (first..=last).contains(id)).collect();
    if candidates.len() < 3 {
        bail!("--image random-frame: {} has only {} frames in range", a.root.display(), candidates.len());
    }
    let (ks, frames): (Vec<usize>, Vec<TripletFrames>) = planned.into_iter().unzip();
    Ok(ks.into_iter().zip(with_random_images(frames, &candidates, a.seed)).collect())
}

/// One protocol per `--gap`, with the other flags' values.
fn protocols(a: &Args) -> anyhow::Result<Vec<Protocol>> {
    if a.gap.is_empty() || a.gap.contains(&0) {
        bail!("--gap: every gap must be at least 1 frame");
    }
    if a.image_offset.is_some() && a.gap.len() > 1 {
        bail!("--image-offset: give one --gap with it (the offset is counted from P)");
    }
    let protocols: Vec<Protocol> = a
        .gap
        .iter()
        .map(|&gap| Protocol {
            gap,
            stride: a.stride,
            image_offset: a.image_offset.unwrap_or(gap / 2),
            first: a.frames.map(|r| r.0),
            last: a.frames.map(|r| r.1),
            min_depth: a.min_depth,
            max_depth: a.max_depth,
            voxel_size: a.voxel,
            overlap_radius: a.overlap_radius,
            frustum_depth_tolerance: a.depth_tolerance,
        })
        .collect();
    for p in &protocols {
        p.validate().map_err(|e| anyhow::anyhow!("invalid protocol: {e}"))?;
    }
    Ok(protocols)
}
