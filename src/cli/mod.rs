//! The command line: argument definitions (`flags` for the shared ones) and one module per
//! subcommand, each parsing its arguments, reading inputs, calling the library and writing outputs.

mod doctor;
mod eval;
mod flags;
mod inputs;
mod log;
mod make_triplets;
mod register;
mod synth;

use clap::{Parser, Subcommand};

use self::log::Log;

/// Register low-overlap point clouds with the help of a misaligned image (ImLoveNet).
#[derive(Parser, Debug)]
#[command(name = "imlove", version, about)]
pub struct Cli {
    /// No logs or progress bars on stderr.
    #[arg(short, long, global = true)]
    pub quiet: bool,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Build (P, I, Q) training/evaluation triplets from an RGB-D sequence.
    MakeTriplets(make_triplets::Args),
    /// Estimate T (T·P ≈ Q) for two clouds and an image taken between them.
    Register(register::Args),
    /// Evaluate a method on a dataset (OMNet metrics, registration recall), or compare results.
    Eval(eval::Args),
    /// Render a synthetic RGB-D sequence of a procedural room.
    Synth(synth::Args),
    /// Show which ONNX Runtime and model would be used, and check they load.
    Doctor(doctor::Args),
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    let log = Log { quiet: cli.quiet };
    match cli.command {
        Command::MakeTriplets(a) => make_triplets::run(a, &log),
        Command::Register(a) => register::run(a, &log),
        Command::Eval(a) => eval::run(a, &log),
        Command::Synth(a) => synth::run(a, &log),
        Command::Doctor(a) => doctor::run(a),
    }
}
