//! `imlove synth`: render a synthetic RGB-D sequence.

use std::path::PathBuf;

use anyhow::Context;

use super::log::Log;
use imlove::data::synthetic::{generate, PathKind, SynthConfig};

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
    /// Camera path: a hand-held walk-through, or a steady orbit turning exactly
    /// --deg-per-frame per frame.
    #[arg(long, value_enum, default_value_t = PathArg::Walk)]
    pub path: PathArg,
    /// Write the true depth (to the millimetre) instead of the simulated sensor's (noise
    /// growing with distance, holes at grazing angles, on dark surfaces and at edges, 4.5 m range).
    #[arg(long)]
    pub ideal_depth: bool,
    /// Walk only: scale the pace per room so that frames 100 apart overlap by about this
    /// ratio (the paper's 15-40%); 0 walks at --deg-per-frame.
    #[arg(long, default_value_t = 0.25)]
    pub walk_overlap: f64,
}

/// `synth --path`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum PathArg {
    /// A hand-held walk-through (pauses, turns, varying height, pitch and roll).
    Walk,
    /// A steady circle turning exactly --deg-per-frame per frame.
    Orbit,
}

impl From<PathArg> for PathKind {
    fn from(a: PathArg) -> PathKind {
        match a {
            PathArg::Walk => PathKind::Walk,
            PathArg::Orbit => PathKind::Orbit,
        }
    }
}

pub fn run(a: Args, log: &Log) -> anyhow::Result<()> {
    let cfg = SynthConfig {
        seed: a.seed,
        frames: a.frames,
        width: a.width,
        height: a.height,
        deg_per_frame: a.deg_per_frame,
        path: a.path.into(),
        ideal_depth: a.ideal_depth,
        walk_overlap: a.walk_overlap,
    };
    let bar = log.progress(cfg.frames as u64, "rendering");
    generate(&cfg, &a.out, &|| bar.inc(1)).with_context(|| format!("synth into {}", a.out.display()))?;
    bar.finish_and_clear();
    log.info(format!("wrote {} frames to {}", cfg.frames, a.out.display()));
    Ok(())
}
