//! The run-folder layout: the one place that knows where a run keeps its config, checkpoints,
//! metrics and maps ([`checkpoint_dir`], [`map_dir`], ...). Opening a checkpoint's learner and
//! the run-folder lock are the `landmark` crate's (`landmark::run`).
//!
//! ```text
//! RUN/config.toml                the resolved config (every value explicit)
//! RUN/metrics.parquet            the training curves (also inside every checkpoint)
//! RUN/replay/part-NNNNN.parquet  the replay, append-only shards
//! RUN/checkpoints/ckpt-N/        learner weights, trainer.json, metrics.parquet
//! RUN/map/                       build-map's landmarks, edges and distances tables
//! RUN/maps/ckpt-N/               the map the trainer evaluated with at checkpoint N
//! RUN/eval.parquet               evaluate's table (or --out NAME)
//! RUN/ablation.parquet           ablate's table (a shard's: RUN/ablation-i-of-n.parquet)
//! RUN/.lock                      the run-folder lock
//! ```
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

const CHECKPOINTS: &str = "checkpoints";
/// The trainer's counters inside a checkpoint folder.
pub const TRAINER_FILE: &str = "trainer.json";
/// The metrics table, in the run folder and inside every checkpoint.
pub const METRICS_FILE: &str = "metrics.parquet";

/// `RUN/metrics.parquet`.
pub fn metrics_file(run: &Path) -> PathBuf {
    run.join(METRICS_FILE)
}

/// The checkpoint folder for `episode` under `run`.
pub fn checkpoint_dir(run: &Path, episode: u64) -> PathBuf {
    run.join(CHECKPOINTS).join(format!("ckpt-{episode:08}"))
}

/// The complete checkpoints of `run`, oldest first (`*.tmp` folders are unfinished and skipped).
pub fn checkpoints(run: &Path) -> Result<Vec<(u64, PathBuf)>> {
    let dir = run.join(CHECKPOINTS);
    let entries = match std::fs::read_dir(&dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(Error::io(&dir, e)),
    };
    let mut found = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| Error::io(&dir, e))?;
        let name = entry.file_name();
        let Some(n) = name.to_str().and_then(|n| n.strip_prefix("ckpt-")).and_then(|n| n.parse().ok()) else {
            continue;
        };
        found.push((n, entry.path()));
    }
    found.sort();
    Ok(found)
}

/// The most recent complete checkpoint of `run`.
pub fn latest_checkpoint(run: &Path) -> Result<(u64, PathBuf)> {
    checkpoints(run)?.pop().ok_or_else(|| {
        Error::input(format!(
            "{} has no checkpoint (looked in {}/)",
            run.display(),
            run.join(CHECKPOINTS).display()
        ))
    })
}

/// The checkpoint of episode `episode` when given (it must exist), else the latest one.
pub fn checkpoint(run: &Path, episode: Option<u64>) -> Result<(u64, PathBuf)> {
    let Some(n) = episode else { return latest_checkpoint(run) };
    let all = checkpoints(run)?;
    match all.iter().find(|(e, _)| *e == n) {
        Some(found) => Ok(found.clone()),
        None => {
            let kept: Vec<String> = all.iter().map(|(e, _)| e.to_string()).collect();
            Err(Error::input(format!(
                "{} has no checkpoint at episode {n} (it keeps: {})",
                run.display(),
                if kept.is_empty() { "none".to_string() } else { kept.join(", ") }
            )))
        }
    }
}

/// The map folder of a run: `RUN/map`.
pub fn map_dir(run: &Path) -> PathBuf {
    run.join("map")
}

/// `RUN/maps/ckpt-N/`: the map the trainer evaluated with at the checkpoint of episode `N`
/// (the landmark map at several training stages, paper Fig. 6c).
pub fn stage_map_dir(run: &Path, episode: u64) -> PathBuf {
    run.join("maps").join(format!("ckpt-{episode}"))
}
