//! The stages, each a library function that its thin binary in `src/bin/` calls: [`collect`]
//! (random-policy replay), [`train`] (HER learner, checkpoints, metrics), [`build_map`] (the
//! landmark map of a checkpoint), [`evaluate`] (test episodes, fixed or from pair sets) and
//! [`ablate`] (sweeps over map settings). Stages talk to each other only through the run folder
//! ([`crate::run`]) and its tables.
use std::path::Path;

use crate::config::ExperimentConfig;
use crate::error::{Error, Result};
use crate::run::lock::RunLock;

pub mod ablate;
pub mod build_map;
pub mod collect;
pub mod evaluate;
pub mod train;

/// Config keys a stage over a trained learner (`build-map`, `evaluate`, `ablate`) may override
/// with `--set`: how the planner plans and how test episodes run, never the learner's own.
pub const PLANNING_KEYS: &[&str] =
    &["planner.", "distance", "train.escape_stuck", "train.eval_episodes", "train.threads"];

/// A stage's `--out`: the name of a table in the run folder itself.
pub fn check_table_name(out: &str) -> Result<()> {
    if out.contains('/') || !out.ends_with(".parquet") || out.starts_with('.') {
        return Err(Error::input(format!("--out {out}: expected a file name ending in .parquet")));
    }
    Ok(())
}

/// A table name without `.parquet` (the stem of its shards' and locks' names).
pub fn table_stem(out: &str) -> &str {
    out.strip_suffix(".parquet").unwrap_or(out)
}

/// The exclusive lock of one table a stage writes: `RUN/.lock-<table stem>`, a name that does not
/// end in `.parquet`, so nothing that gathers a run's tables takes it for one.
pub fn table_lock(run: &Path, table: &str, stage: &str) -> Result<RunLock> {
    RunLock::acquire_named(run, &format!(".lock-{}", table_stem(table)), stage)
}

/// Whether `--set` key `key` is one of [`PLANNING_KEYS`] (a key ending in `.` covers its table).
pub fn is_planning_key(key: &str) -> bool {
    PLANNING_KEYS.iter().any(|k| if k.ends_with('.') { key.starts_with(k) } else { key == *k })
}

/// The `key` of a `key=value` override, trimmed.
pub fn override_key(raw: &str) -> &str {
    raw.split_once('=').map_or(raw, |(k, _)| k).trim()
}

/// The resolved config of `run` with `stage`'s `--set` overrides, refusing keys outside
/// [`PLANNING_KEYS`] with [`Error::Input`].
pub fn stage_config(run: &Path, stage: &str, overrides: &[String]) -> Result<ExperimentConfig> {
    if let Some(raw) = overrides.iter().find(|raw| !is_planning_key(override_key(raw))) {
        let keys: Vec<String> = PLANNING_KEYS
            .iter()
            .map(|k| if k.ends_with('.') { format!("{k}*") } else { k.to_string() })
            .collect();
        return Err(Error::input(format!(
            "{stage} --set {raw}: only {} can change after training (the rest is the trained learner's)",
            keys.join(", ")
        )));
    }
    ExperimentConfig::load_resolved_with(run, overrides)
}
