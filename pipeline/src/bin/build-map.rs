//! `build-map`: landmarks, the τ-clipped distance graph and its shortest paths, written as the
//! map tables of a trained run (`RUN/map/*.parquet`).
use std::path::PathBuf;

use clap::Parser;
use landmark::cli::ConfigFlags;
use landmark::map::tables::parse_sampler;
use landmark::stages::build_map::{BuildMapOptions, build_run_map};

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
    /// Build from the checkpoint of this episode instead of the latest.
    #[arg(long, value_name = "EPISODE")]
    checkpoint: Option<u64>,
    /// Config overrides (planner.*, distance, train.threads, ...) and threads.
    #[command(flatten)]
    config_flags: ConfigFlags,
}

fn main() {
    let args: Args = landmark::cli::parse();
    landmark::cli::run(|| {
        let options = BuildMapOptions {
            landmarks: args.landmarks.map(|k| k as usize),
            tau: args.tau.map(f64::from),
            sampler: args.sampler.as_deref().map(parse_sampler).transpose()?,
            overrides: args.config_flags.overrides(),
            checkpoint: args.checkpoint,
        };
        let bar = landmark::cli::progress(1, "maps");
        let built = build_run_map(&args.run, &options)?;
        bar.finish_and_clear();
        let s = &built.summary;
        println!(
            "map of {}: {} landmarks, {} kept edges, {} strongly connected component(s) (largest {}), {} unreachable pair(s); tau {}, sampler {:?}",
            args.run.display(),
            s.nodes,
            s.edges,
            s.strong_components,
            s.largest_strong_component,
            s.unreachable_pairs,
            built.planner.tau,
            built.planner.sampler
        );
        Ok(())
    })
}
