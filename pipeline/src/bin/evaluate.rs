//! `evaluate`: test-mode episodes with and without the planner (issue 4).
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;

/// Evaluate a trained run in the env's test setting.
#[derive(Parser)]
#[command(version, about)]
struct Args {
    /// Run folder.
    #[arg(long)]
    run: PathBuf,
    /// Whether episodes use the planner.
    #[arg(long, default_value = "both", value_parser = ["on", "off", "both"])]
    planner: String,
    /// Test episodes per setting.
    #[arg(long)]
    episodes: Option<u32>,
}

fn main() -> ExitCode {
    let _ = Args::parse();
    landmark::cli::not_yet("evaluate", 4)
}
