//! `ablate`: evaluate a trained run over a τ × landmarks × sampler × seed grid of planner
//! settings without retraining, into `RUN/ablation.parquet` or `--out NAME` (resumable,
//! shardable).
use std::path::PathBuf;

use clap::Parser;
use landmark::cli::ConfigFlags;
use landmark::map::tables::{parse_sampler, sampler_name};
use landmark::stages::ablate::{AblateOptions, Grid, Shard, ablate};

/// Sweep the planner's settings over a trained run without retraining.
#[derive(Parser)]
#[command(version, about)]
struct Args {
    /// Run folder.
    #[arg(long)]
    run: PathBuf,
    /// Clip thresholds τ (steps), comma separated.
    #[arg(long, value_delimiter = ',', required = true)]
    taus: Vec<f32>,
    /// Landmark counts, comma separated.
    #[arg(long, value_delimiter = ',', required = true)]
    landmarks: Vec<u32>,
    /// Samplers, comma separated.
    #[arg(long, value_delimiter = ',', value_parser = ["fps", "uniform"], default_value = "fps")]
    samplers: Vec<String>,
    /// Seeds of the landmark draws and episode resets, comma separated.
    #[arg(long, value_delimiter = ',', default_value = "1")]
    seeds: Vec<u64>,
    /// Test episodes per cell (default: the run's `train.eval_episodes`).
    #[arg(long)]
    episodes: Option<u32>,
    /// Run only part i of n of the grid (1-based), into `RUN/ablation-i-of-n.parquet`
    /// (`NAME-i-of-n.parquet` with `--out NAME.parquet`).
    #[arg(long)]
    shard: Option<String>,
    /// File name of the table in the run folder (default `ablation.parquet`): a run can keep
    /// several sweeps, e.g. one per checkpoint.
    #[arg(long, value_name = "NAME")]
    out: Option<String>,
    /// Sweep the checkpoint of this episode instead of the latest.
    #[arg(long, value_name = "EPISODE")]
    checkpoint: Option<u64>,
    /// Config overrides for every cell (planner.* except tau, landmarks and sampler, distance,
    /// train.escape_stuck, train.threads) and threads.
    #[command(flatten)]
    config_flags: ConfigFlags,
}

fn main() {
    let args: Args = landmark::cli::parse();
    landmark::cli::run(|| {
        let samplers = args.samplers.iter().map(|s| parse_sampler(s)).collect::<landmark::Result<_>>()?;
        let grid = Grid { taus: args.taus, landmarks: args.landmarks, samplers, seeds: args.seeds };
        let shard = args.shard.as_deref().map(Shard::parse).transpose()?;
        let bar =
            landmark::cli::progress(grid.cells().len() as u64 / shard.map_or(1, |s| s.count as u64), "cells");
        let options = AblateOptions {
            shard,
            episodes: args.episodes,
            overrides: args.config_flags.overrides(),
            checkpoint: args.checkpoint,
            out: args.out,
        };
        let report = ablate(&args.run, &grid, &options, |row| {
            bar.inc(1);
            tracing::info!(
                tau = row.cell.tau,
                landmarks = row.cell.landmarks,
                sampler = sampler_name(row.cell.sampler),
                seed = row.cell.seed,
                "success {:.2}, mean steps {:.1}",
                row.success_rate,
                row.mean_steps
            );
        })?;
        bar.finish_and_clear();
        println!(
            "{} cell(s) run, {} in the table; wrote {}",
            report.ran,
            report.rows.len(),
            report.path.display()
        );
        Ok(())
    })
}
