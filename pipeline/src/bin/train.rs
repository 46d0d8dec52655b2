//! `train`: fit a goal-conditioned learner from a TOML experiment config (issue 3).
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;

/// Train a HER learner (DQN or DDPG) with the landmark planner driving exploration.
#[derive(Parser)]
#[command(version, about)]
struct Args {
    /// Experiment config, e.g. experiments/reach2d.toml.
    #[arg(long)]
    config: PathBuf,
    /// Budget profile from the config.
    #[arg(long, default_value = "quick", value_parser = ["quick", "paper"])]
    profile: String,
    /// Override one config key, e.g. `--set agent.lr=1e-3` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    overrides: Vec<String>,
    /// Run folder.
    #[arg(long)]
    out: PathBuf,
    /// Continue from the last checkpoint in the run folder.
    #[arg(long)]
    resume: bool,
}

fn main() -> ExitCode {
    let _ = Args::parse();
    landmark::cli::not_yet("train", 3)
}
