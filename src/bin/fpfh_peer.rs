//! The native FPFH + RANSAC peer, the Rust twin of scripts/peers_open3d.py: on a folder of
//! triplets (or pairs, each `<name>/{P.ply,Q.ply}`), writes one estimate per line,
//! `{"name", "T", "seconds"}`, which `imlove eval --method estimates --estimates FILE` scores:
//! the length-consistent RANSAC over the FPFH matches, the pipeline's classical half alone.
//!
//!   fpfh_peer --root DIR --out OUT      -> OUT/fpfh_compatible.jsonl
//!
//! Each line's seconds count the features and the RANSAC.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use clap::Parser;
use imlove::geometry::se3::RigidExt;
use imlove::io::ply::read_ply;
use imlove::registration::fpfh::{fpfh_cloud, fpfh_matches, ransac_on_matches, FpfhOptions, FpfhRansac};

#[derive(Parser, Debug)]
struct Args {
    /// Folder of triplets (with manifest.json) or of pairs (each with gt.txt).
    #[arg(long)]
    root: PathBuf,
    /// Output folder for the JSONL files.
    #[arg(long)]
    out: PathBuf,
    /// Voxel side (metres).
    #[arg(long, default_value_t = 0.05)]
    voxel: f32,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[arg(long)]
    limit: Option<usize>,
}

/// The pair names, as peers_open3d.py lists them: the manifest's triplets, else every folder
/// with a gt.txt, sorted.
fn pair_names(root: &Path) -> anyhow::Result<Vec<String>> {
    let manifest = root.join("manifest.json");
    if manifest.is_file() {
        let m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&manifest)?)?;
        let names = m["triplets"].as_array().context("manifest.json has no triplets list")?;
        return Ok(names.iter().filter_map(|n| n.as_str().map(str::to_owned)).collect());
    }
    let mut names: Vec<String> = std::fs::read_dir(root)?
        .filter_map(|e| e.ok())
        .filter(|e| e.path().join("gt.txt").is_file())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    Ok(names)
}

fn main() -> anyhow::Result<()> {
    let a = Args::parse();
    let opts = FpfhOptions::for_voxel(a.voxel);
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let out = a.out.join("fpfh_compatible.jsonl");
    let mut file = std::fs::File::create(&out).with_context(|| format!("creating {}", out.display()))?;
    let names = pair_names(&a.root)?;
    let names = &names[..a.limit.unwrap_or(names.len()).min(names.len())];
    for (k, name) in names.iter().enumerate() {
        let p = read_ply(&a.root.join(name).join("P.ply"))?;
        let q = read_ply(&a.root.join(name).join("Q.ply"))?;
        let t0 = Instant::now();
        let matches = fpfh_matches(&fpfh_cloud(&p, &opts)?, &fpfh_cloud(&q, &opts)?);
        let est = ransac_on_matches(&matches, &opts, FpfhRansac::Compatible, a.seed);
        let seconds = t0.elapsed().as_secs_f64();
        let t = est.map(|e| e.0).unwrap_or_default();
        let line = serde_json::json!({"name": name, "T": t.to_rows(), "seconds": seconds,
            "matches": matches.len(), "inlier_fraction": est.map_or(0.0, |e| e.1)});
        writeln!(file, "{line}")?;
        file.flush()?;
        eprint!("\r{}/{} pairs", k + 1, names.len());
    }
    eprintln!();
    Ok(())
}
