//! The `collect` stage: uniform-random rollouts in an env's train mode, written as replay shards.
use std::path::{Path, PathBuf};

use indicatif::ProgressBar;
use rayon::prelude::*;

use crate::env::{self, EnvConfig, Mode, random_action};
use crate::error::{Error, Result};
use crate::replay::{self, ReplaySpec, ReplayWriter};
use crate::rng::rng;
use crate::rollout::run_episode;
use crate::run::lock::{Access, RunLock};

/// What to collect and where.
#[derive(Clone, Debug)]
pub struct CollectOptions {
    /// Registry name of the env.
    pub env: String,
    /// Its options (`--set env_config.KEY=VALUE`).
    pub env_config: EnvConfig,
    /// Number of episodes to add.
    pub episodes: u64,
    /// Base seed; episode `i` draws from the stream `(seed, i)`.
    pub seed: u64,
    /// Run folder; the replay goes to `RUN/replay/`.
    pub out: PathBuf,
    /// Add to an existing replay instead of refusing it.
    pub append: bool,
    /// Episodes per shard.
    pub shard_episodes: u64,
}

/// What a collection wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct CollectSummary {
    /// Id of the first episode written.
    pub first_episode: u64,
    /// Episodes written.
    pub episodes: u64,
    /// Transitions written.
    pub transitions: u64,
    /// Successful transitions among them.
    pub successes: u64,
    /// The shards written, in order.
    pub shards: Vec<PathBuf>,
}

/// Roll out a uniform random policy and write the episodes as replay shards of
/// `opts.shard_episodes` episodes each, the episodes of a shard in parallel on rayon's pool.
/// Episode `id` draws from the stream `(seed, id)` alone, so the shards do not depend on the
/// thread count. `progress` counts episodes.
pub fn collect(opts: &CollectOptions, progress: &ProgressBar) -> Result<CollectSummary> {
    if opts.episodes == 0 {
        return Err(Error::input("--episodes must be at least 1"));
    }
    if opts.shard_episodes == 0 {
        return Err(Error::input("--shard-episodes must be at least 1"));
    }
    let env = env::make(&opts.env, &opts.env_config)?;
    let spec = ReplaySpec::from_env(env.spec());
    let action_space = env.spec().action.clone();
    let dir = replay::replay_dir(&opts.out);
    prepare_out(&opts.out)?;
    let _lock = RunLock::acquire(&opts.out, "collect", Access::Exclusive)?;
    let existing = replay::list_shards(&dir)?;
    let first_episode = match existing.last() {
        None => 0,
        Some(_) if !opts.append => {
            return Err(Error::input(format!(
                "{} already holds a replay ({} shards); pass --append to add to it or choose another --out",
                opts.out.display(),
                existing.len()
            )));
        }
        Some((_, last)) => {
            let (_, episodes) = replay::read_shard(last)?;
            episodes.iter().map(|e| e.id + 1).max().unwrap_or(0)
        }
    };
    let mut writer = ReplayWriter::open(&dir, spec)?;

    progress.set_length(opts.episodes);
    let mut summary =
        CollectSummary { first_episode, episodes: 0, transitions: 0, successes: 0, shards: Vec::new() };
    let ids: Vec<u64> = (first_episode..first_episode + opts.episodes).collect();
    for chunk in ids.chunks(opts.shard_episodes as usize) {
        let episodes = chunk
            .par_iter()
            .map_init(
                || env::make(&opts.env, &opts.env_config),
                |made, &id| {
                    let env = made.as_mut().map_err(|e| Error::runtime(e.to_string()))?;
                    let mut r = rng(opts.seed, id);
                    let episode = run_episode(env.as_mut(), Mode::Train, id, &mut r, |_, r| {
                        Ok(random_action(&action_space, r))
                    })?;
                    progress.inc(1);
                    Ok(episode)
                },
            )
            .collect::<Result<Vec<_>>>()?;
        for episode in &episodes {
            summary.episodes += 1;
            summary.transitions += episode.len() as u64;
            summary.successes += episode.is_success.iter().filter(|s| **s).count() as u64;
        }
        summary.shards.extend(writer.write(&episodes)?);
    }
    progress.finish_and_clear();
    Ok(summary)
}

/// Create the run folder and make sure files can be written in it, so an unusable `--out`
/// is reported as bad input before any work is done.
fn prepare_out(out: &Path) -> Result<()> {
    let unusable = |e: std::io::Error| Error::input(format!("cannot write to {}: {e}", out.display()));
    std::fs::create_dir_all(out).map_err(unusable)?;
    let probe = out.join(".collect-probe.tmp");
    std::fs::write(&probe, b"").map_err(unusable)?;
    std::fs::remove_file(&probe).map_err(unusable)
}
