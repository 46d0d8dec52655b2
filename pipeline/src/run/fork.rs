//! A run started from another run's checkpoint with changed settings (`train --fork-from`):
//! "what if the learning rate had dropped here" without retraining up to that point.
use std::path::Path;

use super::lock::{Access, RunLock};
use super::{checkpoint, checkpoint_dir, checkpoints, read_progress};
use crate::config::ExperimentConfig;
use crate::error::{Error, Result};
use crate::replay;

/// Start run `out` from run `from`'s checkpoint at `episode` (the latest when `None`) with
/// `config`, and return that episode. The replay shards the checkpoint counts are hard-linked
/// (copied where the file system cannot link; shards are never rewritten), the checkpoint's
/// files copied, and `out/config.toml` is `config` with a line naming the source, the episode
/// and the keys that differ from the source's config. `Trainer::open(config, out, true)` then
/// continues it exactly as the source would have continued with `config`. `out` must not hold
/// a run.
pub fn fork(from: &Path, episode: Option<u64>, out: &Path, config: &ExperimentConfig) -> Result<u64> {
    let _source = RunLock::acquire(from, "train --fork-from", Access::Shared)?;
    let _dest = RunLock::acquire(out, "train --fork-from", Access::Exclusive)?;
    let out_replay = replay::replay_dir(out);
    if out.join("config.toml").exists()
        || !checkpoints(out)?.is_empty()
        || !replay::list_shards(&out_replay)?.is_empty()
    {
        return Err(Error::input(format!("{} already holds a run; fork into a new folder", out.display())));
    }
    let (at, ckpt) = checkpoint(from, episode)?;
    let progress = read_progress(&ckpt)?;
    let source = ExperimentConfig::load_resolved(from)?;
    let changed = config.differing_keys(&source);

    let shards: Vec<_> = replay::list_shards(&replay::replay_dir(from))?
        .into_iter()
        .filter(|(i, _)| u64::from(*i) < u64::from(progress.replay_shards))
        .collect();
    if shards.len() != progress.replay_shards as usize {
        return Err(Error::input(format!(
            "{} lacks replay shards: its checkpoint at episode {at} counts {}, the replay folder has {} of them",
            from.display(),
            progress.replay_shards,
            shards.len()
        )));
    }
    std::fs::create_dir_all(&out_replay).map_err(|e| Error::io(&out_replay, e))?;
    for (_, path) in &shards {
        let to = out_replay.join(path.file_name().expect("a shard has a file name"));
        if std::fs::hard_link(path, &to).is_err() {
            std::fs::copy(path, &to).map_err(|e| Error::io(&to, e))?;
        }
    }
    // The checkpoint under a temporary name first: a folder without its files is never taken
    // for a checkpoint.
    let dest = checkpoint_dir(out, at);
    let tmp = dest.with_extension("tmp");
    std::fs::create_dir_all(&tmp).map_err(|e| Error::io(&tmp, e))?;
    for entry in std::fs::read_dir(&ckpt).map_err(|e| Error::io(&ckpt, e))? {
        let path = entry.map_err(|e| Error::io(&ckpt, e))?.path();
        let to = tmp.join(path.file_name().expect("a checkpoint file has a name"));
        std::fs::copy(&path, &to).map_err(|e| Error::io(&to, e))?;
    }
    std::fs::rename(&tmp, &dest).map_err(|e| Error::io(&dest, e))?;
    config.save_forked(out, from, at, &changed)?;
    Ok(at)
}
