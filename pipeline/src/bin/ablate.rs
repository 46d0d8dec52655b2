//! `ablate`: evaluate a trained checkpoint over a τ × landmarks × sampler grid (issue 6).
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;

/// Sweep the planner's settings over a trained run without retraining.
#[derive(Parser)]
#[command(version, about)]
struct Args {
    /// Run folder.
    #[arg(long)]
    run: PathBuf,
    /// Clip thresholds τ, comma separated.
    #[arg(long, value_delimiter = ',')]
    taus: Vec<f32>,
    /// Landmark counts, comma separated.
    #[arg(long, value_delimiter = ',')]
    landmarks: Vec<u32>,
    /// Samplers, comma separated.
    #[arg(long, value_delimiter = ',', value_parser = ["fps", "uniform"])]
    samplers: Vec<String>,
    /// Seeds, comma separated.
    #[arg(long, value_delimiter = ',')]
    seeds: Vec<u64>,
}

fn main() -> ExitCode {
    let _ = Args::parse();
    landmark::cli::not_yet("ablate", 6)
}
