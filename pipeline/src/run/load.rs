//! Opening what a checkpoint holds: its counters ([`Progress`]), its learner ([`load_agent`])
//! and the replay it was trained on ([`load_replay`]).
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::agent::{self, Agent};
use crate::config::ExperimentConfig;
use crate::env::{self, GoalEnv};
use crate::error::{Error, Result};
use crate::map::tables::MapCheckpoint;
use crate::replay::{self, ReplaySpec, ReplayStore};

use super::TRAINER_FILE;

/// Counters saved in every checkpoint; with the config they determine the whole run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Progress {
    /// Training episodes completed.
    pub episode: u64,
    /// Env steps taken in training episodes.
    pub env_steps: u64,
    /// Gradient updates taken.
    pub updates: u64,
    /// Replay shards of this run that the checkpoint covers.
    pub replay_shards: u32,
    /// Training wall-clock seconds so far, across resumes.
    pub wall_s: f64,
    /// Train-episode successes and losses since the last evaluation. Empty in a checkpoint
    /// taken at an evaluation (the regular ones, and those written before this field existed);
    /// kept so that a checkpoint between evaluations (a run stopped by a signal) resumes exactly.
    #[serde(default)]
    pub window: Window,
}

/// What the trainer sums between two evaluations, for the train-phase metrics it records then.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Window {
    /// Training episodes since the last evaluation.
    pub episodes: u64,
    /// How many of them reached their goal.
    pub successes: u64,
    /// Sum and count of critic losses.
    pub critic: (f64, u64),
    /// Sum and count of actor losses.
    pub actor: (f64, u64),
    /// Sum and count of the episodes' achieved-goal displacement (first to last). Absent from
    /// checkpoints written before it existed, where it starts empty: it only feeds a diagnostic.
    #[serde(default)]
    pub displacement: (f64, u64),
}

impl Progress {
    /// The checkpoint a map built from this learner records.
    pub fn map_checkpoint(&self) -> MapCheckpoint {
        MapCheckpoint { episode: self.episode, env_steps: self.env_steps }
    }
}

/// Read a checkpoint's counters.
pub fn read_progress(ckpt: &Path) -> Result<Progress> {
    let path = ckpt.join(TRAINER_FILE);
    let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
    serde_json::from_str(&text).map_err(|e| Error::table(&path, format!("not a trainer state: {e}")))
}

/// Build the learner of `config` for `env` and, when `ckpt` is given, load its state.
pub fn load_agent(
    config: &ExperimentConfig,
    env: &dyn GoalEnv,
    ckpt: Option<&Path>,
) -> Result<Box<dyn Agent>> {
    let device = agent::parse_device(&config.train.device)?;
    let mut agent =
        agent::build(config.learner(), env.spec(), config.train.gamma, device, config.train.seed)?;
    if let Some(dir) = ckpt {
        agent.load(dir)?;
    }
    Ok(agent)
}

/// Push the episodes of `train.warm_start`'s replay (when set) into `store`.
pub fn push_warm_start(store: &mut ReplayStore, config: &ExperimentConfig, env: &dyn GoalEnv) -> Result<()> {
    if let Some(warm) = &config.train.warm_start {
        let (warm_spec, episodes) = replay::read_replay(&replay::replay_dir(Path::new(warm)))?;
        warm_spec.check_env(env.spec())?;
        for e in episodes {
            store.push(e)?;
        }
    }
    Ok(())
}

/// The replay a run's learner was trained on, in a [`ReplayStore`] of the config's capacity:
/// `train.warm_start`'s episodes (if set), then the run's own shards with index below `shards`
/// (all of them with `None`; a checkpoint's `replay_shards` covers what it was trained on),
/// checked against `env` (the config's). Fails with [`Error::Input`] when no episode at all is
/// found.
pub fn load_replay(
    config: &ExperimentConfig,
    env: &dyn GoalEnv,
    run: &Path,
    shards: Option<u32>,
) -> Result<ReplayStore> {
    let mut store = ReplayStore::new(ReplaySpec::from_env(env.spec()), config.train.replay_capacity)?;
    push_warm_start(&mut store, config, env)?;
    let dir = replay::replay_dir(run);
    for (index, path) in replay::list_shards(&dir)? {
        if shards.is_some_and(|n| index >= n) {
            continue;
        }
        let (spec, episodes) = replay::read_shard(&path)?;
        spec.check_env(env.spec())?;
        for e in episodes {
            store.push(e)?;
        }
    }
    if store.is_empty() {
        return Err(Error::input(format!(
            "{} holds no replay (looked in {}/); train the run first",
            run.display(),
            dir.display()
        )));
    }
    Ok(store)
}

/// A run's learner at one of its checkpoints, with the config and env it was trained for.
pub struct Learner {
    /// The run's config, with any overrides of the stage that opened it.
    pub config: ExperimentConfig,
    /// The env of the config.
    pub env: Box<dyn GoalEnv>,
    /// The learner with the checkpoint's weights.
    pub agent: Box<dyn Agent>,
    /// The checkpoint's counters.
    pub progress: Progress,
}

impl Learner {
    /// Open the checkpoint of episode `checkpoint` of `run` (the latest with `None`) for
    /// `config`, with libtorch's threads set to `train.threads`.
    pub fn open(run: &Path, config: ExperimentConfig, checkpoint: Option<u64>) -> Result<Learner> {
        super::set_threads(config.train.threads);
        let env = env::make(&config.env, &config.env_config)?;
        let (_, ckpt) = super::checkpoint(run, checkpoint)?;
        let progress = read_progress(&ckpt)?;
        let agent = load_agent(&config, env.as_ref(), Some(&ckpt))?;
        Ok(Learner { config, env, agent, progress })
    }

    /// The replay the checkpoint was trained on (see [`load_replay`]), for the landmark map:
    /// an [`Error::Input`] for a HIRO or HAC run, which has none.
    pub fn replay(&self, run: &Path) -> Result<ReplayStore> {
        if self.config.algo.is_hierarchical() {
            return Err(Error::input(format!(
                "{} is a {} run, which plans with its own high level: landmark maps (build-map, \
                 ablate, evaluate --maps) do not apply to it; evaluate it with `--planner off`",
                run.display(),
                self.config.algo.name().to_uppercase()
            )));
        }
        load_replay(&self.config, self.env.as_ref(), run, Some(self.progress.replay_shards))
    }
}
