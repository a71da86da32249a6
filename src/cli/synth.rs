//! `imlove synth`: render a synthetic RGB-D sequence.

use std::path::PathBuf;

use anyhow::Context;

use super::Log;
use crate::data::synthetic::{generate, SynthConfig};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output folder (per-frame layout, readable by make-triplets).
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[arg(long, default_value_t = 300)]
    pub frames: usize,
    #[arg(long, default_value_t = 640)]
    pub width: u32,
    #[arg(long, default_value_t = 480)]
    pub height: u32,
    /// Camera yaw per frame in degrees (gap x this = the P-Q rotation).
    #[arg(long, default_value_t = 0.3)]
    pub deg_per_frame: f64,
}

pub fn run(a: Args, log: &Log) -> anyhow::Result<()> {
    let cfg = SynthConfig { seed: a.seed, frames: a.frames, width: a.width, height: a.height, deg_per_frame: a.deg_per_frame };
    let bar = log.progress(cfg.frames as u64, "rendering");
    generate(&cfg, &a.out, &|| bar.inc(1)).with_context(|| format!("synth into {}", a.out.display()))?;
    bar.finish_and_clear();
    log.info(format!("wrote {} frames to {}", cfg.frames, a.out.display()));
    Ok(())
}
