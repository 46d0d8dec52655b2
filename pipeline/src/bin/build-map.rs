//! `build-map`: landmarks, the τ-clipped distance graph and its shortest paths, written as the
//! map tables of a trained run (`RUN/map/*.parquet`).
use std::path::PathBuf;

use clap::Parser;
use landmark::map::tables::{MapOverrides, build_run_map, parse_sampler};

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

fn main() {
    let args: Args = landmark::cli::parse();
    landmark::cli::run(|| {
        let overrides = MapOverrides {
            landmarks: args.landmarks.map(|k| k as usize),
            tau: args.tau.map(f64::from),
            sampler: args.sampler.as_deref().map(parse_sampler).transpose()?,
        };
        let built = build_run_map(&args.run, &overrides)?;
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
