//! `build-map`: landmarks, the τ-clipped distance graph and its shortest paths (issue 4).
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;

/// Build the landmark map of a trained run.
#[derive(Parser)]
#[command(version, about)]
struct Args {
    /// Run folder holding a checkpoint and a replay.
    #[arg(long)]
    run: PathBuf,
    /// Number of landmarks.
    #[arg(long)]
    landmarks: Option<u32>,
    /// Edge clip threshold τ, in steps.
    #[arg(long)]
    tau: Option<f32>,
    /// Landmark sampler.
    #[arg(long, value_parser = ["fps", "uniform"])]
    sampler: Option<String>,
}

fn main() -> ExitCode {
    let _ = Args::parse();
    landmark::cli::not_yet("build-map", 4)
}
