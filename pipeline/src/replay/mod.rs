//! The replay layer: episodes as flat arrays, a capacity-bounded episode store, the hindsight
//! (HER) batch sampler, and the Parquet shards `RUN/replay/part-NNNNN.parquet` they persist to.
//!
//! Data flow: a rollout feeds an [`EpisodeBuilder`] with the reset observation and each
//! `(action, step)`; the finished [`Episode`] goes into a [`ReplayStore`] and, through a
//! [`ReplayWriter`], into a new shard. [`read_replay`] rebuilds the episodes bit-exactly, so a
//! store loaded from disk samples exactly what the original store sampled under the same seed.
use serde::{Deserialize, Serialize};

use crate::env::{ActionSpace, EnvSpec};
use crate::error::{Error, Result};

mod episode;
mod her;
mod shards;
mod store;

#[cfg(test)]
mod testutil;

pub use episode::{Actions, Episode, EpisodeBuilder};
pub use her::{Batch, BatchActions, HerConfig, HerSampler};
pub use shards::{
    REPLAY_SCHEMA, ReplayWriter, list_shards, read_replay, read_shard, read_shard_spec, replay_dir,
    shard_path, write_shard,
};
pub use store::ReplayStore;

/// How actions are stored: discrete indices or continuous vectors.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ActionKind {
    /// Indices `0..n` (stored as `Int32`).
    Discrete {
        /// Number of actions.
        n: usize,
    },
    /// Vectors of length `dim` (stored as `FixedSizeList<Float32>`).
    Continuous {
        /// Vector length.
        dim: usize,
    },
}

impl ActionKind {
    /// The `action_dim` of the replay metadata: number of actions, or vector length.
    pub fn dim(&self) -> usize {
        match *self {
            ActionKind::Discrete { n } => n,
            ActionKind::Continuous { dim } => dim,
        }
    }

    /// Whether actions are discrete.
    pub fn is_discrete(&self) -> bool {
        matches!(self, ActionKind::Discrete { .. })
    }

    /// The `action_space` value of the replay metadata: `discrete` or `continuous`.
    pub fn name(&self) -> &'static str {
        match self {
            ActionKind::Discrete { .. } => "discrete",
            ActionKind::Continuous { .. } => "continuous",
        }
    }
}

impl From<&ActionSpace> for ActionKind {
    fn from(space: &ActionSpace) -> Self {
        match space {
            ActionSpace::Discrete(n) => ActionKind::Discrete { n: *n },
            ActionSpace::Continuous(b) => ActionKind::Continuous { dim: b.dim() },
        }
    }
}

/// The shape of a replay: which env, and the widths of its arrays. Every shard of a replay
/// folder and every episode of a store shares one.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ReplaySpec {
    /// Name of the env the data came from.
    pub env: String,
    /// Observation length.
    pub obs_dim: usize,
    /// Goal length (achieved and desired goals).
    pub goal_dim: usize,
    /// The action layout.
    pub action: ActionKind,
    /// Whether each transition records the subgoal in force, the absolute point in the goal
    /// space that a hierarchical agent's low level was steering to (HIRO and HAC runs; off for every
    /// other agent, whose shards have no such column).
    #[serde(default)]
    pub subgoals: bool,
}

impl ReplaySpec {
    /// The replay shape of an env.
    pub fn from_env(spec: &EnvSpec) -> Self {
        ReplaySpec {
            env: spec.name.clone(),
            obs_dim: spec.obs_dim(),
            goal_dim: spec.goal_dim(),
            action: ActionKind::from(&spec.action),
            subgoals: false,
        }
    }

    /// Fail with [`Error::Input`] unless data of this shape can be used with `env`.
    pub fn check_env(&self, env: &EnvSpec) -> Result<()> {
        self.check_matches(&ReplaySpec::from_env(env))
    }

    /// Fail with [`Error::Input`] unless this shape is `expected` (subgoals included).
    pub fn check_matches(&self, expected: &ReplaySpec) -> Result<()> {
        if self == expected {
            Ok(())
        } else {
            Err(Error::input(format!(
                "replay data ({}) does not match env `{}` ({})",
                self.describe(),
                expected.env,
                expected.describe()
            )))
        }
    }

    /// The same shape, recording subgoals when `subgoals`.
    pub fn with_subgoals(self, subgoals: bool) -> Self {
        ReplaySpec { subgoals, ..self }
    }

    /// A one-line description, for messages.
    pub fn describe(&self) -> String {
        format!(
            "env `{}`, obs_dim {}, goal_dim {}, {} action_dim {}",
            self.env,
            self.obs_dim,
            self.goal_dim,
            self.action.name(),
            self.action.dim()
        ) + if self.subgoals { ", with subgoals" } else { "" }
    }
}
