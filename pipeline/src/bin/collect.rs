//! `collect`: roll out a uniform random policy in an env's train mode and write replay shards.
use std::path::PathBuf;

use clap::Parser;
use landmark::cli::ConfigFlags;
use landmark::config::env_config_from_overrides;
use landmark::stages::collect::{CollectOptions, collect};

/// Collect random-policy episodes into RUN/replay/part-*.parquet.
#[derive(Parser)]
#[command(version, about)]
struct Args {
    /// Env name.
    #[arg(long, value_parser = landmark::env::NAMES.to_vec())]
    env: String,
    /// Number of episodes to collect.
    #[arg(long)]
    episodes: u64,
    /// Base random seed.
    #[arg(long)]
    seed: u64,
    /// Run folder.
    #[arg(long)]
    out: PathBuf,
    /// Add to a replay already in the run folder.
    #[arg(long)]
    append: bool,
    /// Episodes per shard.
    #[arg(long, default_value_t = 100)]
    shard_episodes: u64,
    /// Env options (`--set env_config.reward=dense`, `env_config.fixed_start=true`) and the
    /// threads that roll episodes out in parallel (the replay does not depend on them).
    #[command(flatten)]
    config_flags: ConfigFlags,
}

fn main() {
    let args: Args = landmark::cli::parse();
    landmark::cli::run(|| {
        landmark::run::set_threads(args.config_flags.threads.unwrap_or(1));
        let opts = CollectOptions {
            env_config: env_config_from_overrides(&args.config_flags.overrides)?,
            env: args.env,
            episodes: args.episodes,
            seed: args.seed,
            out: args.out,
            append: args.append,
            shard_episodes: args.shard_episodes,
        };
        let bar = landmark::cli::progress(opts.episodes, "episodes");
        let s = collect(&opts, &bar)?;
        tracing::info!(
            "collected episodes {}..{} ({} transitions, {} successful) into {} shard(s) under {}",
            s.first_episode,
            s.first_episode + s.episodes,
            s.transitions,
            s.successes,
            s.shards.len(),
            opts.out.join("replay").display()
        );
        Ok(())
    })
}
