//! Experiment configs: the TOML files in `experiments/`, their budget profiles, `--set`
//! overrides, validation, and the resolved config saved in a run folder.
//!
//! A config file holds the base config plus optional `[profile.quick]` and `[profile.paper]`
//! tables whose contents are merged over the base (`[profile.quick.train] episodes = 300`).
//! [`ExperimentConfig::load`] applies base → profile → each `--set key=value` in order, then
//! deserialises and [validates](ExperimentConfig::validate). Every error is an [`Error::Input`]
//! that names the file and the key, e.g.
//! ``experiments/x.toml: `train.gamma` = 1.5 is out of range (0, 1)``.
//!
//! `train` saves the result with [`ExperimentConfig::save_resolved`] as `RUN/config.toml`, every
//! value explicit, and later stages read it back with [`ExperimentConfig::load_resolved`].
//!
//! Each section is owned by the code that uses it, with its defaults and its own checks:
//! `[env_config]` by [`crate::env::EnvConfig`], `[her]` by [`crate::replay::HerConfig`],
//! `[ddpg]` / `[dqn]` by [`crate::agent::DdpgConfig`] / [`crate::agent::DqnConfig`],
//! `[planner]` by [`crate::map::PlannerConfig`]; `[train]` ([`TrainConfig`], the schedule of
//! the trainer and the settings of every stage) is this module's. This module holds what spans
//! sections: loading, profiles, overrides, and the checks across sections (the learner fits the
//! env's actions, only the learner's own table is given, the value's meaning fits the reward).
use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::LazyLock;

use serde::{Deserialize, Serialize};
use toml::{Table, Value};

use crate::agent::{Algo, DdpgConfig, DistanceKind, DqnConfig, HacConfig, HiroConfig, LearnerConfig};
use crate::check::{Check, Interval, Invalid, at_least, in_range};
use crate::env::{self, EnvConfig};
use crate::error::{Error, Result};
use crate::map::PlannerConfig;
use crate::replay::HerConfig;
use crate::table;

/// The budget profiles a config file may define, in `[profile.NAME]` tables.
pub const PROFILES: &[&str] = &["quick", "paper", "smoke"];

/// The profile used when none is asked for.
pub const DEFAULT_PROFILE: &str = "quick";

/// Name of the resolved config inside a run folder.
pub const RESOLVED_FILE: &str = "config.toml";

/// The most evaluation episodes one evaluation may have (`train.eval_episodes`): the trainer keys
/// each one's RNG stream by a 16-bit index.
pub const MAX_EVAL_EPISODES: u32 = 1 << 16;

/// The training loop's budget and schedule (`[train]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// The run's seed.
    pub seed: u64,
    /// Training episodes.
    pub episodes: u64,
    /// Episodes of experience before the first update.
    pub warmup_episodes: u64,
    /// Gradient updates after each training episode.
    pub updates_per_episode: u32,
    /// Transitions per update batch.
    pub batch_size: usize,
    /// Discount factor γ.
    pub gamma: f64,
    /// Replay capacity in transitions.
    pub replay_capacity: usize,
    /// Episodes between evaluations.
    pub eval_every: u64,
    /// Episodes per evaluation, in each of test and train mode.
    pub eval_episodes: u32,
    /// Evaluation episodes (with or without the planner, in `train` and `evaluate`): a step
    /// that would repeat the previous one exactly, observation and action, is replaced by one
    /// uniformly random action, since the deterministic env would repeat it to the horizon
    /// (see `eval::run_until_success`). Observations with velocities or time never
    /// repeat, so MuJoCo envs are unaffected.
    pub escape_stuck: bool,
    /// Episodes between checkpoints.
    pub checkpoint_every: u64,
    /// How many checkpoints to keep.
    pub keep_checkpoints: u32,
    /// Checkpoints at multiples of this many episodes are also kept, besides the latest
    /// `keep_checkpoints` (0: none), so a run can be evaluated along its training (e.g. the
    /// AntMaze ablations at 0.8M env steps). A multiple of `checkpoint_every`.
    pub keep_every: u64,
    /// `cpu`, `cuda` or `cuda:N`.
    pub device: String,
    /// Threads for libtorch and rayon (1 gives bit-reproducible runs).
    pub threads: u32,
    /// A run folder whose replay (e.g. from `collect`) seeds the replay before training.
    pub warm_start: Option<String>,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            seed: 1,
            episodes: 200,
            warmup_episodes: 5,
            updates_per_episode: 50,
            batch_size: 256,
            gamma: 0.98,
            replay_capacity: 1_000_000,
            eval_every: 10,
            eval_episodes: 10,
            escape_stuck: false,
            checkpoint_every: 50,
            keep_checkpoints: 2,
            keep_every: 0,
            device: "cpu".into(),
            threads: 1,
            warm_start: None,
        }
    }
}

/// A whole experiment config, after the profile and `--set` overrides are applied.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentConfig {
    /// Registry name of the env.
    pub env: String,
    /// The learner.
    pub algo: Algo,
    /// Seeds an experiment runs (`make reproduce` runs one training per seed).
    #[serde(default = "default_seeds")]
    pub seeds: Vec<u64>,
    /// Env options (`[env_config]`).
    #[serde(default)]
    pub env_config: EnvConfig,
    /// Distance conversion (`distance = "discount-inverse" | "neg-v"`); see [`DistanceKind`].
    #[serde(default)]
    pub distance: DistanceKind,
    /// DDPG settings (only with `algo = "ddpg"`).
    #[serde(default)]
    pub ddpg: Option<DdpgConfig>,
    /// DQN settings (only with `algo = "dqn"`).
    #[serde(default)]
    pub dqn: Option<DqnConfig>,
    /// HIRO settings (only with `algo = "hiro"`).
    #[serde(default)]
    pub hiro: Option<HiroConfig>,
    /// HAC settings (only with `algo = "hac"`).
    #[serde(default)]
    pub hac: Option<HacConfig>,
    /// Hindsight relabeling.
    #[serde(default)]
    pub her: HerConfig,
    /// Budget and schedule.
    #[serde(default)]
    pub train: TrainConfig,
    /// The landmark map and planner.
    #[serde(default)]
    pub planner: PlannerConfig,
}

fn default_seeds() -> Vec<u64> {
    vec![1, 2, 3]
}

static DEFAULT_DDPG: LazyLock<DdpgConfig> = LazyLock::new(DdpgConfig::default);
static DEFAULT_DQN: LazyLock<DqnConfig> = LazyLock::new(DqnConfig::default);
static DEFAULT_HIRO: LazyLock<HiroConfig> = LazyLock::new(HiroConfig::default);
static DEFAULT_HAC: LazyLock<HacConfig> = LazyLock::new(HacConfig::default);

/// Every key a config may hold, as a TOML table with each optional value present: the
/// reference for unknown-key checks and for finding the key behind a type error.
static TEMPLATE: LazyLock<Table> = LazyLock::new(|| {
    let full = ExperimentConfig {
        env: env::NAMES[0].to_string(),
        algo: Algo::Ddpg,
        seeds: default_seeds(),
        env_config: EnvConfig {
            ant: Some(env::AntModel::default()),
            train_horizon: Some(1),
            layout: Some(env::maze_task::LayoutSpec::Rows(vec!["r".into()])),
            preset: Some(String::new()),
            scale: Some(1.0),
            delta: Some(1.0),
            test_horizon: Some(1),
            ..EnvConfig::default()
        },
        distance: DistanceKind::default(),
        ddpg: Some(DdpgConfig {
            relative_goal: Some(vec![0]),
            critic_hidden: Some(vec![1]),
            ..DdpgConfig::default()
        }),
        dqn: Some(DqnConfig::default()),
        hiro: Some(HiroConfig {
            low: DdpgConfig {
                relative_goal: Some(vec![0]),
                critic_hidden: Some(vec![1]),
                ..HiroConfig::low_level()
            },
            high: DdpgConfig {
                relative_goal: Some(vec![0]),
                critic_hidden: Some(vec![1]),
                ..HiroConfig::high_level()
            },
            ..HiroConfig::default()
        }),
        hac: Some(HacConfig {
            low: DdpgConfig {
                relative_goal: Some(vec![0]),
                critic_hidden: Some(vec![1]),
                ..HacConfig::level()
            },
            high: DdpgConfig {
                relative_goal: Some(vec![0]),
                critic_hidden: Some(vec![1]),
                ..HacConfig::high_level()
            },
            subgoal_delta: Some(1.0),
            ..HacConfig::default()
        }),
        her: HerConfig { reward_delta: Some(1.0), ..HerConfig::default() },
        train: TrainConfig { warm_start: Some(String::new()), ..TrainConfig::default() },
        planner: PlannerConfig {
            reach_radius: Some(1.0),
            direct_within: Some(1.0),
            max_edge_length: Some(1.0),
            ..PlannerConfig::default()
        },
    };
    Table::try_from(&full).expect("the default config serialises to TOML")
});

/// Where a run came from (this binary's provenance), as the comment lines that open its
/// `config.toml`: the file's values stay the config alone.
fn provenance_lines() -> String {
    landmark_core::provenance::entries()
        .iter()
        .map(|(k, v)| format!("# {k} = {}\n", v.replace('\n', " ")))
        .collect()
}

impl ExperimentConfig {
    /// Load the config file at `path` with budget profile `profile` (one of [`PROFILES`]) and
    /// `--set key=value` overrides applied in order.
    ///
    /// The profile must be one the file defines, except that the default `quick` may be absent
    /// (the base config is then the quick budget). An override's key is a dotted path
    /// (`train.episodes`, `ddpg.hidden`, `env_config.reward`); its value is parsed as a TOML value
    /// and taken as a string when it does not parse, so `train.device=cuda` works. The result is
    /// validated, and the learner's table (`[ddpg]` or `[dqn]`) is filled in with its defaults when
    /// the file has none, so `load` → [`save_resolved`](Self::save_resolved) →
    /// [`load_resolved`](Self::load_resolved) gives back an equal config.
    pub fn load(path: &Path, profile: &str, overrides: &[String]) -> Result<ExperimentConfig> {
        let source = path.display().to_string();
        let mut base = read_extended(path, 0)?;
        let mut profiles = take_profiles(&mut base, &source)?;
        check_known(&base, &TEMPLATE, "").map_err(|m| Error::input(format!("{source}: {m}")))?;
        for (name, table) in &profiles {
            let table = table.as_table().expect("take_profiles checks that profiles are tables");
            check_known(table, &TEMPLATE, &format!("profile.{name}"))
                .map_err(|m| Error::input(format!("{source}: {m}")))?;
        }
        if !PROFILES.contains(&profile) {
            return Err(Error::input(format!(
                "unknown profile `{profile}`; expected one of: {}",
                PROFILES.join(", ")
            )));
        }
        match profiles.remove(profile) {
            Some(table) => merge(&mut base, table),
            None if profile == DEFAULT_PROFILE => {}
            None => {
                return Err(Error::input(format!(
                    "{source}: profile `{profile}` is not defined (no `[profile.{profile}]` table)"
                )));
            }
        }
        let overrides =
            overrides.iter().map(|raw| Override::parse(raw, &source)).collect::<Result<Vec<_>>>()?;
        for o in &overrides {
            o.apply(&mut base, &source)?;
        }
        Self::from_table(base, &source, &overrides)
    }

    /// The resolved config of a run: `RUN/config.toml`.
    pub fn resolved_path(run: &Path) -> PathBuf {
        run.join(RESOLVED_FILE)
    }

    /// Write the config as `RUN/config.toml` (atomically: a temporary file, then a rename), with
    /// every value explicit and the learner's table filled in, below comment lines naming its
    /// provenance (`# landmark.revision = …`, [`landmark_core::provenance::entries`]). Only `train.warm_start` may be
    /// absent, when it is unset (TOML has no null).
    pub fn save_resolved(&self, run: &Path) -> Result<()> {
        let text = provenance_lines() + &self.to_toml()?;
        table::write_file_atomic(&Self::resolved_path(run), text.as_bytes())
    }

    /// Save this config as the resolved config of `run`, forked from run `from` at checkpoint
    /// `episode` with the keys `changed` differing from `from`'s: this binary's provenance, a
    /// line naming the fork, then the values.
    pub fn save_forked(&self, run: &Path, from: &Path, episode: u64, changed: &[String]) -> Result<()> {
        let mut text = provenance_lines();
        let changed = if changed.is_empty() { "none".to_string() } else { changed.join(", ") };
        text.push_str(&format!(
            "# landmark.forked_from = {} at episode {episode}; changed: {changed}\n",
            from.display()
        ));
        text.push_str(&self.to_toml()?);
        table::write_file_atomic(&Self::resolved_path(run), text.as_bytes())
    }

    /// Rewrite `RUN/config.toml` for a resume that changed the budget from `was` episodes to
    /// this config's: the file's provenance lines stay, a line records the change and the
    /// command that made it, and the values are this config's.
    pub fn note_budget_change(&self, run: &Path, was: u64) -> Result<()> {
        let path = Self::resolved_path(run);
        let old = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
        let mut text: String =
            old.lines().take_while(|l| l.starts_with("# landmark.")).map(|l| format!("{l}\n")).collect();
        text.push_str(&format!(
            "# landmark.budget_change = train.episodes {was} → {} by {}\n",
            self.train.episodes,
            landmark_core::provenance::command_line()
        ));
        text.push_str(&self.to_toml()?);
        table::write_file_atomic(&path, text.as_bytes())
    }

    /// Read `RUN/config.toml` as written by [`save_resolved`](Self::save_resolved): no profiles,
    /// no overrides, the same unknown-key checks and validation as [`load`](Self::load).
    pub fn load_resolved(run: &Path) -> Result<ExperimentConfig> {
        Self::load_resolved_with(run, &[])
    }

    /// [`load_resolved`](Self::load_resolved) with `--set key=value` overrides applied (as in
    /// [`load`](Self::load)) and the result validated; the file itself is not changed.
    pub fn load_resolved_with(run: &Path, overrides: &[String]) -> Result<ExperimentConfig> {
        let path = Self::resolved_path(run);
        let source = path.display().to_string();
        let mut table = read_toml(&path, &source)?;
        check_known(&table, &TEMPLATE, "").map_err(|m| Error::input(format!("{source}: {m}")))?;
        let overrides =
            overrides.iter().map(|raw| Override::parse(raw, &source)).collect::<Result<Vec<_>>>()?;
        for o in &overrides {
            o.apply(&mut table, &source)?;
        }
        Self::from_table(table, &source, &overrides)
    }

    /// The config as TOML, validated, every value explicit and the learner's table filled in.
    pub fn to_toml(&self) -> Result<String> {
        self.validate()?;
        let body = toml::to_string(&self.clone().filled())
            .map_err(|e| Error::caused("cannot write the config as TOML", e))?;
        Ok(format!(
            "# Resolved experiment config (profile and overrides applied, defaults filled in).\n{body}"
        ))
    }

    /// The dotted keys whose values differ between `self` and `other` (defaults filled in),
    /// sorted: what a refused resume names.
    pub fn differing_keys(&self, other: &ExperimentConfig) -> Vec<String> {
        let as_table = |c: &ExperimentConfig| Table::try_from(c.clone().filled()).unwrap_or_default();
        crate::check::differing_keys(&as_table(self), &as_table(other))
    }

    /// The DDPG settings: the `[ddpg]` table, or the defaults when there is none.
    pub fn ddpg(&self) -> &DdpgConfig {
        self.ddpg.as_ref().unwrap_or(&DEFAULT_DDPG)
    }

    /// The DQN settings: the `[dqn]` table, or the defaults when there is none.
    pub fn dqn(&self) -> &DqnConfig {
        self.dqn.as_ref().unwrap_or(&DEFAULT_DQN)
    }

    /// The HIRO settings: the `[hiro]` table, or the defaults when there is none.
    pub fn hiro(&self) -> &HiroConfig {
        self.hiro.as_ref().unwrap_or(&DEFAULT_HIRO)
    }

    /// The HAC settings: the `[hac]` table, or the defaults when there is none.
    pub fn hac(&self) -> &HacConfig {
        self.hac.as_ref().unwrap_or(&DEFAULT_HAC)
    }

    /// The learner `algo` names, with its settings, for [`crate::agent::build`].
    pub fn learner(&self) -> LearnerConfig<'_> {
        match self.algo {
            Algo::Ddpg => LearnerConfig::Ddpg(self.ddpg()),
            Algo::Dqn => LearnerConfig::Dqn(self.dqn()),
            Algo::Hiro => LearnerConfig::Hiro(self.hiro()),
            Algo::Hac => LearnerConfig::Hac(self.hac()),
        }
    }

    /// Check every value: the env is known and `algo` fits its action space, only the learner's
    /// own table is given, every section passes its owner's `check` ([`HerConfig::check`],
    /// [`DdpgConfig::check`], [`DqnConfig::check`], [`PlannerConfig::check`], [`TrainConfig`]'s)
    /// and the reward fits the value's reading. Fails with [`Error::Input`] naming the key.
    pub fn validate(&self) -> Result<()> {
        self.check().map_err(Error::from)
    }

    /// Deserialise a merged table, check it and fill in the learner's table. Errors are prefixed
    /// with `source`, and with the `--set` that set the key when one did.
    fn from_table(table: Table, source: &str, overrides: &[Override]) -> Result<ExperimentConfig> {
        let mut config: ExperimentConfig = match table.clone().try_into() {
            Ok(config) => config,
            Err(e) => {
                let invalid = blame_type_error(&table)
                    .unwrap_or_else(|| Invalid { keys: Vec::new(), message: e.message().trim().to_string() });
                return Err(blame(invalid, source, overrides));
            }
        };
        // A layout file is read here, so the run's config.toml holds the layout itself.
        config.env_config = config
            .env_config
            .resolved()
            .map_err(|e| blame(Invalid::new("env_config.layout", e.to_string()), source, overrides))?;
        config.check().map_err(|e| blame(e, source, overrides))?;
        Ok(config.filled())
    }

    /// The config with the learner's table present.
    fn filled(mut self) -> ExperimentConfig {
        match self.algo {
            Algo::Ddpg => {
                self.ddpg.get_or_insert_with(DdpgConfig::default);
            }
            Algo::Dqn => {
                self.dqn.get_or_insert_with(DqnConfig::default);
            }
            Algo::Hiro => {
                self.hiro.get_or_insert_with(HiroConfig::default);
            }
            Algo::Hac => {
                self.hac.get_or_insert_with(HacConfig::default);
            }
        }
        self
    }

    fn check(&self) -> Check {
        if !env::NAMES.contains(&self.env.as_str()) {
            return Err(Invalid::new(
                "env",
                format!("`env` = {:?} is not a known env; known envs: {}", self.env, env::NAMES.join(", ")),
            ));
        }
        if self.seeds.is_empty() {
            return Err(Invalid::new("seeds", "`seeds` is empty; list at least one seed"));
        }
        let mut seen = BTreeSet::new();
        if let Some(seed) = self.seeds.iter().find(|&&s| !seen.insert(s)) {
            return Err(Invalid::new(
                "seeds",
                format!("`seeds` lists seed {seed} twice (each seed gets its own run folder)"),
            ));
        }
        let made = env::make(&self.env, &self.env_config).map_err(|e| Invalid::new("env", e.to_string()))?;
        let discrete = made.spec().action.is_discrete();
        let fits = match self.algo {
            Algo::Ddpg | Algo::Hiro | Algo::Hac => !discrete,
            Algo::Dqn => discrete,
        };
        if !fits {
            let (has, other) = if discrete { ("discrete", Algo::Dqn) } else { ("continuous", Algo::Ddpg) };
            return Err(Invalid::across(
                &["algo", "env"],
                format!(
                    "`algo` = \"{}\" does not fit env `{}`, which has {has} actions; use algo = \"{other}\"",
                    self.algo, self.env
                ),
            ));
        }
        let given = [
            (Algo::Ddpg, self.ddpg.is_some()),
            (Algo::Dqn, self.dqn.is_some()),
            (Algo::Hiro, self.hiro.is_some()),
            (Algo::Hac, self.hac.is_some()),
        ];
        let stray = given.iter().find(|&&(algo, is)| is && algo != self.algo).map(|&(algo, _)| algo);
        if let Some(stray) = stray {
            return Err(Invalid::new(
                stray.name(),
                format!(
                    "a `[{stray}]` table is given but `algo` = \"{}\"; remove the table or set algo = \"{stray}\"",
                    self.algo
                ),
            ));
        }
        match self.algo {
            Algo::Ddpg => self.ddpg().check()?,
            Algo::Dqn => self.dqn().check()?,
            Algo::Hiro => {
                self.hiro().check()?;
                self.check_hierarchical()?
            }
            Algo::Hac => {
                self.hac().check(self.train.gamma)?;
                self.check_hierarchical()?
            }
        }
        self.her.check()?;
        self.train.check()?;
        self.planner.check()?;
        self.check_reward_meaning()
    }

    /// What does not apply to a hierarchical learner (HIRO, HAC): the landmark planner (its
    /// high level is its planner) and a warm start from another run's replay (which records no
    /// subgoals).
    fn check_hierarchical(&self) -> Check {
        let algo = self.algo;
        if self.planner.enabled {
            return Err(Invalid::across(
                &["planner.enabled", "algo"],
                format!(
                    "`planner.enabled` = true with `algo` = \"{algo}\": {} plans with its own high level, \
                     and the landmark planner's settings do not apply to it; set `planner.enabled = false`",
                    algo.name().to_uppercase()
                ),
            ));
        }
        if self.train.warm_start.is_some() {
            return Err(Invalid::across(
                &["train.warm_start", "algo"],
                format!(
                    "`train.warm_start` with `algo` = \"{algo}\": it trains on the subgoals its own \
                     episodes record, which another run's replay does not have; remove it"
                ),
            ));
        }
        Ok(())
    }

    /// Combinations that give the critic's value no meaning: the TD clamp `[−1/(1−γ), 0]` and
    /// the step conversion both assume −1 per step, while the dense reward `−‖ag − g‖` is
    /// unbounded below by it and counts no steps (see [`DistanceKind`]).
    fn check_reward_meaning(&self) -> Check {
        if self.env_config.reward != env::RewardKind::Dense {
            return Ok(());
        }
        if self.her.reward_delta.is_some() {
            return Err(Invalid::across(
                &["her.reward_delta", "env_config.reward"],
                "`her.reward_delta` with `env_config.reward` = \"dense\": it is the sparse reward's \
                 radius, and the dense reward −‖ag − g‖ has none; remove it",
            ));
        }
        if self.algo == Algo::Ddpg && self.ddpg().critic_head == crate::agent::CriticHead::Distance {
            return Err(Invalid::across(
                &["ddpg.critic_head", "env_config.reward"],
                "`ddpg.critic_head` = \"distance\" with `env_config.reward` = \"dense\": the head reads \
                 its output as steps of reward −1, so its values lie in [−1/(1−γ), 0], and dense returns \
                 do not; use `critic_head = \"q\"`",
            ));
        }
        let (clip, table) = match self.algo {
            Algo::Ddpg => (self.ddpg().clip_target, "ddpg"),
            Algo::Dqn => (self.dqn().clip_target, "dqn"),
            Algo::Hiro => (self.hiro().high.clip_target, "hiro.high"),
            // HAC's rewards are its own (0, −1 and the testing penalty), not the env's.
            Algo::Hac => (false, "hac"),
        };
        if clip {
            let key = format!("{table}.clip_target");
            return Err(Invalid::across(
                &[&key, "env_config.reward"],
                format!(
                    "`{key}` = true with `env_config.reward` = \"dense\": the clamp [−1/(1−γ), 0] holds \
                     only for rewards in [−1, 0], and the dense reward −‖ag − g‖ is not; set `{key} = false`"
                ),
            ));
        }
        // The conversion serves the landmark planner, which HIRO does not use.
        if self.distance == DistanceKind::DiscountInverse && !self.algo.is_hierarchical() {
            return Err(Invalid::across(
                &["distance", "env_config.reward"],
                "`distance` = \"discount-inverse\" with `env_config.reward` = \"dense\": the \
                 conversion inverts a stream of −1 rewards, which a dense value is not; set \
                 `distance = \"neg-v\"` (distances and `planner.tau` are then −V, a discounted sum \
                 of goal distances)",
            ));
        }
        Ok(())
    }
}

impl TrainConfig {
    // `seed`, `warmup_episodes` and `updates_per_episode` take any value (0 updates per
    // episode trains nothing: a data-collection run).
    fn check(&self) -> Check {
        at_least("train.episodes", self.episodes, 1)?;
        at_least("train.batch_size", self.batch_size as u64, 1)?;
        in_range("train.gamma", self.gamma, Interval::Discount)?;
        if self.replay_capacity < self.batch_size {
            return Err(Invalid::across(
                &["train.replay_capacity", "train.batch_size"],
                format!(
                    "`train.replay_capacity` = {} is out of range; it must be at least `train.batch_size` = {}",
                    self.replay_capacity, self.batch_size
                ),
            ));
        }
        at_least("train.eval_every", self.eval_every, 1)?;
        at_least("train.eval_episodes", self.eval_episodes.into(), 1)?;
        if self.eval_episodes > MAX_EVAL_EPISODES {
            return Err(Invalid::new(
                "train.eval_episodes",
                format!(
                    "`train.eval_episodes` = {} is out of range; it must be at most {MAX_EVAL_EPISODES}",
                    self.eval_episodes
                ),
            ));
        }
        at_least("train.checkpoint_every", self.checkpoint_every, 1)?;
        at_least("train.keep_checkpoints", self.keep_checkpoints.into(), 1)?;
        if !self.keep_every.is_multiple_of(self.checkpoint_every) {
            return Err(Invalid::across(
                &["train.keep_every", "train.checkpoint_every"],
                format!(
                    "`train.keep_every` = {} is not a multiple of `train.checkpoint_every` = {}, so no checkpoint would fall on it",
                    self.keep_every, self.checkpoint_every
                ),
            ));
        }
        if !is_device_name(&self.device) {
            return Err(Invalid::new("train.device", bad_device(&self.device)));
        }
        at_least("train.threads", self.threads.into(), 1)?;
        if self.warm_start.as_deref().is_some_and(|s| s.trim().is_empty()) {
            return Err(Invalid::new(
                "train.warm_start",
                "`train.warm_start` is empty; omit it or name a run folder",
            ));
        }
        Ok(())
    }
}

/// Whether `text` names a device: `cpu`, `cuda` or `cuda:N`. Only the syntax is checked (a
/// resolved config must load on a machine without the GPU); `agent::parse_device` opens it.
fn is_device_name(text: &str) -> bool {
    match text.strip_prefix("cuda:") {
        Some(index) => !index.is_empty() && index.len() <= 9 && index.bytes().all(|b| b.is_ascii_digit()),
        None => text == "cpu" || text == "cuda",
    }
}

fn bad_device(text: &str) -> String {
    format!("`train.device` = {text:?} is not a device; expected cpu, cuda or cuda:N")
}

/// `invalid`'s message prefixed with the file, and with the `--set` that set one of its keys,
/// if any.
fn blame(invalid: Invalid, source: &str, overrides: &[Override]) -> Error {
    let related = |a: &str, b: &str| {
        !a.is_empty()
            && (a == b
                || a.strip_prefix(b).is_some_and(|r| r.starts_with('.'))
                || b.strip_prefix(a).is_some_and(|r| r.starts_with('.')))
    };
    match overrides.iter().rev().find(|o| invalid.keys.iter().any(|k| related(k, &o.key))) {
        Some(o) => Error::input(format!("{source}: --set {}: {}", o.raw, invalid.message)),
        None => Error::input(format!("{source}: {}", invalid.message)),
    }
}

/// Read and parse a TOML file; a missing file or a syntax error is bad input.
fn read_toml(path: &Path, source: &str) -> Result<Table> {
    let text = fs::read_to_string(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => Error::input(format!("{source}: no such config file")),
        _ => Error::io(path, e),
    })?;
    text.parse::<Table>().map_err(|e| Error::input(format!("{source}: {}", e.to_string().trim_end())))
}

/// Remove the `profile` table from `base` and return its profiles, each a table.
fn take_profiles(base: &mut Table, source: &str) -> Result<Table> {
    let Some(profiles) = base.remove("profile") else {
        return Ok(Table::new());
    };
    let Value::Table(profiles) = profiles else {
        return Err(Error::input(format!(
            "{source}: `profile` must be a table of profiles ([profile.quick], [profile.paper])"
        )));
    };
    for (name, table) in &profiles {
        if !PROFILES.contains(&name.as_str()) {
            return Err(Error::input(format!(
                "{source}: unknown profile `profile.{name}`; profiles are: {}",
                PROFILES.join(", ")
            )));
        }
        if !table.is_table() {
            return Err(Error::input(format!("{source}: `profile.{name}` must be a table")));
        }
    }
    Ok(profiles)
}

/// Merge `over` into `base`: tables merge key by key, anything else replaces.
/// Read a config file; one with `extends = "OTHER.toml"` (a path relative to it) is that file
/// with this one's keys merged over it, profiles included.
fn read_extended(path: &Path, depth: usize) -> Result<Table> {
    let source = path.display().to_string();
    let mut table = read_toml(path, &source)?;
    let Some(parent) = table.remove("extends") else {
        return Ok(table);
    };
    let Value::String(parent) = parent else {
        return Err(Error::input(format!("{source}: `extends` must be a file name (a string)")));
    };
    if depth >= 4 {
        return Err(Error::input(format!("{source}: `extends` chains deeper than 4 files (a cycle?)")));
    }
    let mut base = read_extended(&path.parent().unwrap_or(Path::new(".")).join(parent), depth + 1)?;
    merge(&mut base, Value::Table(table));
    Ok(base)
}

fn merge(base: &mut Table, over: Value) {
    let Value::Table(over) = over else { return };
    for (key, value) in over {
        match (base.get_mut(&key), value) {
            (Some(Value::Table(inner)), Value::Table(value)) => merge(inner, Value::Table(value)),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() { key.to_string() } else { format!("{prefix}.{key}") }
}

/// The first key of `user` (shown under `prefix`) that `template` lacks, as a message. Tables are
/// checked key by key where the template has a table too; other mismatches are type errors, left
/// to deserialisation.
fn check_known(user: &Table, template: &Table, prefix: &str) -> std::result::Result<(), String> {
    for (key, value) in user {
        match (template.get(key), value) {
            (None, _) => {
                let known = template.keys().map(String::as_str).collect::<Vec<_>>().join(", ");
                let place = if prefix.is_empty() { String::new() } else { format!(" in `{prefix}`") };
                return Err(format!("unknown key `{}`; the keys{place} are: {known}", join(prefix, key)));
            }
            (Some(Value::Table(t)), Value::Table(u)) => check_known(u, t, &join(prefix, key))?,
            _ => {}
        }
    }
    Ok(())
}

/// Find the key behind a deserialisation error: put each leaf of `user` alone into the template
/// and see which one fails.
fn blame_type_error(user: &Table) -> Option<Invalid> {
    let mut leaves = Vec::new();
    collect_leaves(user, &TEMPLATE, &mut Vec::new(), &mut leaves);
    leaves.into_iter().find_map(|(path, value)| {
        let mut probe = TEMPLATE.clone();
        set_path(&mut probe, &path, value.clone()).ok()?;
        let err = probe.try_into::<ExperimentConfig>().err()?;
        let key = path.join(".");
        let message = format!("`{key}` = {value}: {}", err.message().trim());
        Some(Invalid { keys: vec![key], message })
    })
}

fn collect_leaves(
    user: &Table,
    template: &Table,
    path: &mut Vec<String>,
    out: &mut Vec<(Vec<String>, Value)>,
) {
    for (key, value) in user {
        path.push(key.clone());
        match (template.get(key), value) {
            (Some(Value::Table(t)), Value::Table(u)) => collect_leaves(u, t, path, out),
            _ => out.push((path.clone(), value.clone())),
        }
        path.pop();
    }
}

/// Set `path` in `table` to `value`, creating missing tables; fails with the dotted name of a
/// prefix that holds something other than a table.
fn set_path(table: &mut Table, path: &[String], value: Value) -> std::result::Result<(), String> {
    let (last, parents) = path.split_last().expect("key paths are not empty");
    let mut here = table;
    for (i, key) in parents.iter().enumerate() {
        let slot = here.entry(key.clone()).or_insert_with(|| Value::Table(Table::new()));
        here = match slot {
            Value::Table(t) => t,
            _ => return Err(path[..=i].join(".")),
        };
    }
    here.insert(last.clone(), value);
    Ok(())
}

/// One `--set key=value`.
#[derive(Debug)]
struct Override {
    /// The argument as given.
    raw: String,
    /// The dotted key.
    key: String,
    path: Vec<String>,
    value: Value,
}

impl Override {
    fn parse(raw: &str, source: &str) -> Result<Override> {
        let fail = |m: String| Error::input(format!("{source}: --set {raw}: {m}"));
        let (key, text) = raw.split_once('=').ok_or_else(|| fail("expected key=value".into()))?;
        let path = key.trim().split('.').map(|s| s.trim().to_string()).collect::<Vec<_>>();
        if path.iter().any(String::is_empty) {
            return Err(fail(format!("`{}` is not a dotted key such as train.episodes", key.trim())));
        }
        let key = path.join(".");
        // Known keys only: walk the template.
        let mut here: &Table = &TEMPLATE;
        for (i, part) in path.iter().enumerate() {
            let prefix = path[..i].join(".");
            let Some(next) = here.get(part) else {
                let known = here.keys().map(String::as_str).collect::<Vec<_>>().join(", ");
                let place = if prefix.is_empty() { String::new() } else { format!(" in `{prefix}`") };
                return Err(fail(format!("unknown key `{key}`; the keys{place} are: {known}")));
            };
            match next {
                Value::Table(t) => here = t,
                _ if i + 1 < path.len() => {
                    return Err(fail(format!(
                        "unknown key `{key}`: `{}` is not a table",
                        join(&prefix, part)
                    )));
                }
                _ => {}
            }
        }
        let text = text.trim();
        let value = text.parse::<Value>().unwrap_or_else(|_| Value::String(text.to_string()));
        // An inline table (`--set 'ddpg={hidden=[64]}'`) must hold known keys too.
        if let Value::Table(inline) = &value
            && let Some(template) = path.iter().try_fold(&*TEMPLATE, |t, k| t.get(k)?.as_table())
        {
            check_known(inline, template, &key).map_err(fail)?;
        }
        Ok(Override { raw: raw.to_string(), key, path, value })
    }

    fn apply(&self, table: &mut Table, source: &str) -> Result<()> {
        set_path(table, &self.path, self.value.clone()).map_err(|prefix| {
            Error::input(format!("{source}: --set {}: `{prefix}` in the file is not a table", self.raw))
        })
    }
}

/// The env options of `--set env_config.KEY=VALUE` overrides alone, for `collect`, which runs
/// an env without a config file. Keys outside `env_config` are bad input.
pub fn env_config_from_overrides(overrides: &[String]) -> Result<EnvConfig> {
    let source = "collect";
    let mut table = Table::new();
    table.insert("env_config".to_string(), Value::Table(Table::new()));
    for raw in overrides {
        let o = Override::parse(raw, source)?;
        if o.path.first().map(String::as_str) != Some("env_config") {
            return Err(Error::input(format!(
                "collect --set {raw}: only env_config.* keys apply to collect"
            )));
        }
        o.apply(&mut table, source)?;
    }
    let value = table.remove("env_config").unwrap_or_else(|| Value::Table(Table::new()));
    value
        .try_into::<EnvConfig>()
        .map_err(|e| Error::input(format!("collect --set: {}", e.to_string().trim_end())))?
        .resolved()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::{CriticHead, neg_v_in_steps};

    const CONTINUOUS: &str = r#"
env = "reach2d"
algo = "ddpg"
seeds = [1, 2]

[train]
episodes = 100
gamma = 0.99

[ddpg]
hidden = [64, 64]

[profile.quick.train]
episodes = 20
eval_every = 5

[profile.paper]
seeds = [1, 2, 3, 4, 5]

[profile.paper.train]
episodes = 5000

[profile.paper.ddpg]
actor_lr = 0.0005
"#;

    const DISCRETE: &str = r#"
env = "fourroom"
algo = "dqn"

[profile.quick.train]
episodes = 30
"#;

    struct Fixture {
        _dir: tempfile::TempDir,
        path: PathBuf,
    }

    fn file(text: &str) -> Fixture {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.toml");
        fs::write(&path, text).unwrap();
        Fixture { _dir: dir, path }
    }

    fn sets(items: &[&str]) -> Vec<String> {
        items.iter().map(|s| s.to_string()).collect()
    }

    fn load(text: &str, profile: &str, overrides: &[&str]) -> Result<ExperimentConfig> {
        let f = file(text);
        ExperimentConfig::load(&f.path, profile, &sets(overrides))
    }

    /// The message of a load that must fail with `Error::Input`, which names the file.
    fn load_err(text: &str, profile: &str, overrides: &[&str]) -> String {
        let f = file(text);
        let err = ExperimentConfig::load(&f.path, profile, &sets(overrides)).unwrap_err();
        assert!(matches!(err, Error::Input(_)), "{err:?}");
        assert_eq!(err.exit_code(), 2);
        let msg = err.to_string();
        assert!(msg.starts_with(&format!("{}: ", f.path.display())), "{msg}");
        msg
    }

    fn experiment(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../experiments").join(format!("{name}.toml"))
    }

    #[test]
    fn a_config_extends_another() {
        let dir = tempfile::tempdir().unwrap();
        let base = std::fs::read_to_string(experiment("reach2d")).unwrap();
        std::fs::write(dir.path().join("base.toml"), base).unwrap();
        let child = dir.path().join("child.toml");
        std::fs::write(
            &child,
            "extends = \"base.toml\"\n[train]\ngamma = 0.9\n[profile.quick.train]\nepisodes = 7\n",
        )
        .unwrap();
        let c = ExperimentConfig::load(&child, "quick", &[]).unwrap();
        let b = ExperimentConfig::load(&dir.path().join("base.toml"), "quick", &[]).unwrap();
        assert_eq!((c.env.as_str(), c.train.gamma, c.train.episodes), ("reach2d", 0.9, 7));
        assert_eq!((c.planner.clone(), c.train.batch_size), (b.planner.clone(), b.train.batch_size));
        let paper = ExperimentConfig::load(&child, "paper", &[]).unwrap();
        assert_eq!(
            paper.train.episodes,
            ExperimentConfig::load(&experiment("reach2d"), "paper", &[]).unwrap().train.episodes
        );
        std::fs::write(&child, "extends = \"child.toml\"\n").unwrap();
        assert!(matches!(ExperimentConfig::load(&child, "quick", &[]), Err(Error::Input(_))));
        std::fs::write(&child, "extends = \"nowhere.toml\"\n").unwrap();
        let err = ExperimentConfig::load(&child, "quick", &[]).unwrap_err().to_string();
        assert!(err.contains("nowhere.toml"), "{err}");
    }

    #[test]
    fn profiles_merge_over_the_base() {
        let quick = load(CONTINUOUS, "quick", &[]).unwrap();
        let paper = load(CONTINUOUS, "paper", &[]).unwrap();
        assert_eq!(quick.train.episodes, 20);
        assert_eq!(quick.train.eval_every, 5);
        assert_eq!(quick.seeds, [1, 2]);
        assert_eq!(paper.train.episodes, 5000);
        assert_eq!(paper.train.eval_every, TrainConfig::default().eval_every);
        assert_eq!(paper.seeds, [1, 2, 3, 4, 5]);
        // Merging is key by key: the base's other values survive.
        for c in [&quick, &paper] {
            assert_eq!(c.train.gamma, 0.99);
            assert_eq!(c.ddpg().hidden, [64, 64]);
        }
        assert_eq!(paper.ddpg().actor_lr, 0.0005);
        assert_eq!(quick.ddpg().actor_lr, DdpgConfig::default().actor_lr);
        // The learner's table is filled in; the other one stays absent.
        assert!(quick.ddpg.is_some() && quick.dqn.is_none());

        let dqn = load(DISCRETE, "quick", &[]).unwrap();
        assert_eq!(dqn.train.episodes, 30);
        assert_eq!(dqn.dqn.as_ref(), Some(&DqnConfig::default()));
        assert_eq!(dqn.seeds, default_seeds());
    }

    #[test]
    fn unknown_or_undefined_profiles_are_rejected() {
        let f = file(CONTINUOUS);
        let msg = ExperimentConfig::load(&f.path, "fast", &[]).unwrap_err().to_string();
        assert!(msg.contains("unknown profile `fast`") && msg.contains("quick, paper"), "{msg}");
        // `paper` must be defined to be asked for; the default `quick` may be absent.
        let msg = load_err(DISCRETE, "paper", &[]);
        assert!(msg.contains("profile `paper` is not defined"), "{msg}");
        let base_only = "env = \"fourroom\"\nalgo = \"dqn\"\n";
        assert_eq!(load(base_only, "quick", &[]).unwrap().train.episodes, TrainConfig::default().episodes);
        // A profile table of another name in the file.
        let msg = load_err(&format!("{DISCRETE}\n[profile.fast.train]\nepisodes = 1\n"), "quick", &[]);
        assert!(msg.contains("unknown profile `profile.fast`"), "{msg}");
    }

    #[test]
    fn dense_reward_refuses_the_step_clamp_and_the_step_conversion() {
        // Defaults (clip on, discount-inverse) are meaningless under the dense reward.
        let msg = load_err(CONTINUOUS, "quick", &["env_config.reward=dense"]);
        assert!(msg.contains("`ddpg.clip_target` = true") && msg.contains("dense"), "{msg}");
        let msg = load_err(DISCRETE, "quick", &["env_config.reward=dense"]);
        assert!(msg.contains("`dqn.clip_target` = true"), "{msg}");
        let msg = load_err(CONTINUOUS, "quick", &["env_config.reward=dense", "ddpg.clip_target=false"]);
        assert!(msg.contains("`distance` = \"discount-inverse\"") && msg.contains("neg-v"), "{msg}");
        // The combination with a meaning loads; the sparse reward keeps both defaults.
        let dense = &["env_config.reward=dense", "ddpg.clip_target=false", "distance=neg-v"];
        assert_eq!(load(CONTINUOUS, "quick", dense).unwrap().distance, DistanceKind::NegV);
        // The distance head's values are those of a −1 reward stream.
        let msg =
            load_err(CONTINUOUS, "quick", &[dense.as_slice(), &["ddpg.critic_head=\"distance\""]].concat());
        assert!(msg.contains("`ddpg.critic_head` = \"distance\"") && msg.contains("dense"), "{msg}");
        // The sparse reward's radius has no meaning under the dense reward.
        let msg = load_err(CONTINUOUS, "quick", &[dense.as_slice(), &["her.reward_delta=0.1"]].concat());
        assert!(msg.contains("`her.reward_delta`") && msg.contains("dense"), "{msg}");
        let sparse = load(CONTINUOUS, "quick", &["her.reward_delta=0.1"]).unwrap();
        assert_eq!(sparse.her.reward_delta, Some(0.1));
        let sparse = load(CONTINUOUS, "quick", &[]).unwrap();
        assert_eq!((sparse.distance, sparse.ddpg().clip_target), (DistanceKind::DiscountInverse, true));
    }

    /// The AntMaze configs' τ = 48 reads the authors' clip −38 as a value `−V`; their planner
    /// clips their distance head's output, so theirs is 38 steps (docs/DESIGN.md §2). The
    /// results were made at 48; this keeps the configs and that record in step.
    #[test]
    fn the_antmaze_taus_are_the_authors_clip_read_as_a_value() {
        for name in ["antmaze", "antmaze-large", "antmaze-complex"] {
            let c = ExperimentConfig::load(&experiment(name), "paper", &[]).unwrap();
            assert_eq!(c.distance, DistanceKind::DiscountInverse, "{name}");
            let authors = neg_v_in_steps(38.0, c.train.gamma);
            assert!((c.planner.tau - authors).abs() < 0.5, "{name}: τ {} vs {authors}", c.planner.tau);
        }
        let dense = ExperimentConfig::load(&experiment("antmaze-large-dense"), "paper", &[]).unwrap();
        assert_eq!((dense.distance, dense.ddpg().clip_target), (DistanceKind::NegV, false));
    }

    #[test]
    fn the_sparse_antmazes_reward_within_the_authors_radius() {
        // The authors' 0.1 in the 12-wide maze; twice it in the 24-wide one, whose critic could
        // not resolve 0.1 (BENCHMARKS, Large AntMaze); the complex maze is not measured yet.
        for (name, radius) in [
            ("antmaze", 0.1),
            ("antmaze-fps", 0.1),
            ("antmaze-levels", 0.1),
            ("antmaze-large", 0.2),
            ("antmaze-complex", 0.1),
        ] {
            let c = ExperimentConfig::load(&experiment(name), "paper", &[]).unwrap();
            assert_eq!(c.her.reward_delta, Some(radius), "{name}");
        }
        let dense = ExperimentConfig::load(&experiment("antmaze-large-dense"), "paper", &[]).unwrap();
        assert_eq!(dense.her.reward_delta, None);
    }

    #[test]
    fn the_antmazes_run_hiros_ant_and_the_key_is_checked() {
        for name in [
            "antmaze",
            "antmaze-large",
            "antmaze-large-dense",
            "antmaze-complex",
            "antmaze-fps",
            "antmaze-levels",
        ] {
            let c = ExperimentConfig::load(&experiment(name), "paper", &[]).unwrap();
            assert_eq!(c.env_config.ant, Some(env::AntModel::Hiro), "{name}");
        }
        let antmaze = experiment("antmaze");
        let gym = ExperimentConfig::load(&antmaze, "paper", &["env_config.ant=gymnasium".into()]).unwrap();
        assert_eq!(gym.env_config.ant, Some(env::AntModel::Gymnasium));
        let msg = ExperimentConfig::load(&antmaze, "paper", &["env_config.ant=mujoco".into()])
            .unwrap_err()
            .to_string();
        assert!(msg.contains("env_config.ant"), "{msg}");
        let msg = ExperimentConfig::load(&experiment("pointmaze"), "paper", &["env_config.ant=hiro".into()])
            .unwrap_err()
            .to_string();
        assert!(msg.contains("AntMaze envs"), "{msg}");
    }

    #[test]
    fn the_authors_learner_and_planner_options_are_settable_keys() {
        let c = ExperimentConfig::load(
            &experiment("antmaze-large"),
            "paper",
            &[
                "ddpg.critic_hidden=[400, 400]".into(),
                "ddpg.critic_head=\"distance\"".into(),
                "ddpg.next_goal_loss=1.0".into(),
                "ddpg.lr_halve_every=600000".into(),
                "ddpg.grad_clip=0.8".into(),
                "planner.reach_radius=2.5".into(),
                "planner.direct_within=10".into(),
                "planner.mix=\"step\"".into(),
                "planner.max_edge_length=3".into(),
            ],
        )
        .unwrap();
        let d = c.ddpg();
        assert_eq!(
            (d.critic_widths(), d.critic_head, d.next_goal_loss),
            (&[400, 400][..], CriticHead::Distance, 1.0)
        );
        assert_eq!((d.lr_halve_every, d.grad_clip), (600_000, 0.8));
        assert_eq!((c.planner.reach_radius, c.planner.direct_within), (Some(2.5), Some(10.0)));
        assert_eq!(c.planner.mix, crate::map::PlanMix::Step);
        assert_eq!(c.planner.max_edge_length, Some(3.0));
        // Saved and read back, they stay.
        let dir = tempfile::tempdir().unwrap();
        c.save_resolved(dir.path()).unwrap();
        assert_eq!(ExperimentConfig::load_resolved(dir.path()).unwrap(), c);
        let bad = ExperimentConfig::load(
            &experiment("antmaze-large"),
            "paper",
            &["planner.reach_radius=-1".into()],
        );
        assert!(bad.unwrap_err().to_string().contains("planner.reach_radius"));
        let bad = ExperimentConfig::load(
            &experiment("antmaze-large"),
            "paper",
            &["planner.max_edge_length=0".into()],
        );
        assert!(bad.unwrap_err().to_string().contains("planner.max_edge_length"));
    }

    #[test]
    fn neg_v_thresholds_convert_to_the_steps_they_stand_for() {
        // The authors' AntMaze clip −38 at γ = 0.99: (1 − 0.99ᵏ)/0.01 = 38 at k ≈ 47.6.
        let k = neg_v_in_steps(38.0, 0.99);
        assert!((k - 47.56).abs() < 0.01, "{k}");
        let back = (1.0 - 0.99f64.powf(k)) / 0.01;
        assert!((back - 38.0).abs() < 1e-9, "{back}");
        assert!((neg_v_in_steps(4.0, 0.99) - 4.06).abs() < 0.01);
        assert_eq!(neg_v_in_steps(0.0, 0.98), 0.0);
        assert_eq!(neg_v_in_steps(100.0, 0.99), f64::INFINITY, "−V at the floor is never reached");
    }

    #[test]
    fn set_overrides_nested_keys_arrays_and_strings() {
        let c = load(
            CONTINUOUS,
            "paper",
            &[
                "train.episodes=300",
                "ddpg.hidden=[32, 16, 8]",
                "env_config.reward=dense",
                "train.device=cuda:1",
                "train.warm_start=runs/collect/seed-1",
                "ddpg.clip_target=false",
                "ddpg.action_noise = 0.5",
                "distance=neg-v",
                "her={relabel_prob = 0.5}",
                "seeds=[7]",
                "train.gamma=0.9",
                "train.gamma=0.95", // the last one wins
            ],
        )
        .unwrap();
        assert_eq!(c.train.episodes, 300);
        assert_eq!(c.ddpg().hidden, [32, 16, 8]);
        assert_eq!(c.ddpg().actor_lr, 0.0005, "the profile still applies");
        assert_eq!(c.env_config.reward, env::RewardKind::Dense);
        assert_eq!(c.train.device, "cuda:1");
        assert_eq!(c.train.warm_start.as_deref(), Some("runs/collect/seed-1"));
        assert!(!c.ddpg().clip_target);
        assert_eq!(c.ddpg().action_noise, 0.5);
        assert_eq!(c.distance, DistanceKind::NegV);
        assert_eq!(c.her, HerConfig { relabel_prob: 0.5, ..HerConfig::default() });
        assert_eq!(c.seeds, [7]);
        assert_eq!(c.train.gamma, 0.95);
        // A quoted string stays a string; an integer for a float field is accepted.
        let c = load(DISCRETE, "quick", &["train.device=\"cuda\"", "dqn.lr=1"]).unwrap();
        assert_eq!(c.train.device, "cuda");
        assert_eq!(c.dqn().lr, 1.0);
        // A set table is created where the file has none.
        assert_eq!(load(DISCRETE, "quick", &["dqn.hidden=[8]"]).unwrap().dqn().hidden, [8]);
    }

    #[test]
    fn unknown_keys_are_named_with_the_file() {
        let msg = load_err(&format!("{DISCRETE}\n[train]\nepisods = 3\n"), "quick", &[]);
        assert!(msg.contains("unknown key `train.episods`") && msg.contains("episodes"), "{msg}");
        let msg = load_err(&format!("colour = 1\n{DISCRETE}"), "quick", &[]);
        assert!(msg.contains("unknown key `colour`"), "{msg}");
        let msg = load_err(&format!("{DISCRETE}\n[profile.paper.dqn]\nlearning_rate = 0.1\n"), "quick", &[]);
        assert!(msg.contains("unknown key `profile.paper.dqn.learning_rate`"), "{msg}");
        let msg =
            load_err(&format!("{DISCRETE}\n[env_config]\nreward = \"dense\"\nnoise = 1\n"), "quick", &[]);
        assert!(msg.contains("unknown key `env_config.noise`"), "{msg}");

        let msg = load_err(DISCRETE, "quick", &["train.episods=3"]);
        assert!(
            msg.contains("--set train.episods=3") && msg.contains("unknown key `train.episods`"),
            "{msg}"
        );
        let msg = load_err(DISCRETE, "quick", &["optimizer.lr=3"]);
        assert!(msg.contains("unknown key `optimizer.lr`"), "{msg}");
        let msg = load_err(DISCRETE, "quick", &["train.episodes.max=3"]);
        assert!(msg.contains("unknown key `train.episodes.max`"), "{msg}");
        let msg = load_err(DISCRETE, "quick", &["profile.quick.train.episodes=3"]);
        assert!(msg.contains("unknown key `profile.quick.train.episodes`"), "{msg}");
        let msg = load_err(DISCRETE, "quick", &["her={relabel_prob = 0.5, k = 4}"]);
        assert!(msg.contains("unknown key `her.k`"), "{msg}");
        let msg = load_err(DISCRETE, "quick", &["train.episodes"]);
        assert!(msg.contains("--set train.episodes: expected key=value"), "{msg}");
        let msg = load_err(DISCRETE, "quick", &["train..episodes=1"]);
        assert!(msg.contains("not a dotted key"), "{msg}");
    }

    #[test]
    fn wrong_types_name_the_key() {
        let msg = load_err(DISCRETE, "quick", &["train.episodes=many"]);
        assert!(msg.contains("--set train.episodes=many: `train.episodes` = \"many\""), "{msg}");
        let msg = load_err(&format!("{DISCRETE}\n[dqn]\nhidden = [64, \"wide\"]\n"), "quick", &[]);
        assert!(msg.contains("`dqn.hidden` = [64, \"wide\"]"), "{msg}");
        let msg = load_err(DISCRETE, "quick", &["train.batch_size=-1"]);
        assert!(msg.contains("`train.batch_size` = -1"), "{msg}");
        let msg = load_err(DISCRETE, "quick", &["algo=ppo"]);
        assert!(msg.contains("`algo` = \"ppo\"") && msg.contains("ppo"), "{msg}");
        let msg = load_err(DISCRETE, "quick", &["env_config.reward=shaped"]);
        assert!(msg.contains("`env_config.reward` = \"shaped\""), "{msg}");
        let msg = load_err(&format!("seeds = 5\n{DISCRETE}"), "quick", &[]);
        assert!(msg.contains("`seeds` = 5"), "{msg}");
        let msg = load_err(&format!("her = 5\n{DISCRETE}"), "quick", &[]);
        assert!(msg.contains("`her` = 5"), "{msg}");
        let msg = load_err("algo = \"dqn\"\n", "quick", &[]);
        assert!(msg.contains("missing field `env`"), "{msg}");
        let msg = load_err("env = \"fourroom\"\nalgo = \"dqn\"\n[train\n", "quick", &[]);
        assert!(msg.contains("TOML parse error"), "{msg}");
        let missing = ExperimentConfig::load(Path::new("/nonexistent/x.toml"), "quick", &[]).unwrap_err();
        assert!(matches!(missing, Error::Input(_)) && missing.to_string().contains("no such config file"));
    }

    #[test]
    fn every_class_of_out_of_range_value_is_named() {
        let continuous: &[(&str, &str)] = &[
            ("train.gamma=1.5", "`train.gamma` = 1.5 is out of range (0, 1)"),
            ("train.gamma=0", "`train.gamma` = 0.0 is out of range (0, 1)"),
            ("train.gamma=nan", "`train.gamma` = NaN is out of range (0, 1)"),
            ("ddpg.actor_lr=0", "`ddpg.actor_lr` = 0.0 is out of range (0, 1]"),
            ("ddpg.critic_lr=1.5", "`ddpg.critic_lr` = 1.5 is out of range (0, 1]"),
            ("ddpg.polyak=1", "`ddpg.polyak` = 1.0 is out of range [0, 1)"),
            ("ddpg.random_eps=-0.1", "`ddpg.random_eps` = -0.1 is out of range [0, 1]"),
            ("ddpg.action_noise=-1", "`ddpg.action_noise` = -1.0 is out of range [0, ∞)"),
            ("ddpg.action_l2=inf", "`ddpg.action_l2` = inf is out of range [0, ∞)"),
            ("ddpg.norm_clip=0", "`ddpg.norm_clip` = 0.0 is out of range (0, ∞)"),
            ("ddpg.hidden=[]", "`ddpg.hidden` is empty"),
            ("ddpg.hidden=[64, 0]", "`ddpg.hidden` = [64, 0] holds width 0"),
            ("ddpg.target_update_every=0", "`ddpg.target_update_every` = 0 is out of range"),
            ("ddpg.policy_delay=0", "`ddpg.policy_delay` = 0 is out of range"),
            ("ddpg.target_noise=-0.1", "`ddpg.target_noise` = -0.1 is out of range [0, ∞)"),
            ("ddpg.target_noise_clip=nan", "`ddpg.target_noise_clip` = NaN is out of range [0, ∞)"),
            ("train.batch_size=0", "`train.batch_size` = 0 is out of range; it must be at least 1"),
            ("train.replay_capacity=100", "`train.replay_capacity` = 100 is out of range"),
            ("train.eval_every=0", "`train.eval_every` = 0 is out of range"),
            ("train.eval_episodes=0", "`train.eval_episodes` = 0 is out of range"),
            (
                "train.eval_episodes=65537",
                "`train.eval_episodes` = 65537 is out of range; it must be at most 65536",
            ),
            ("train.checkpoint_every=0", "`train.checkpoint_every` = 0 is out of range"),
            ("train.keep_checkpoints=0", "`train.keep_checkpoints` = 0 is out of range"),
            ("train.keep_every=7", "`train.keep_every` = 7 is not a multiple of `train.checkpoint_every`"),
            ("train.episodes=0", "`train.episodes` = 0 is out of range"),
            ("train.threads=0", "`train.threads` = 0 is out of range"),
            ("train.device=gpu", "`train.device` = \"gpu\" is not a device"),
            ("train.device=cuda:", "`train.device` = \"cuda:\" is not a device"),
            ("train.device=cuda:+1", "`train.device` = \"cuda:+1\" is not a device"),
            ("train.warm_start=\"\"", "`train.warm_start` is empty"),
            ("her.relabel_prob=1.5", "`her.relabel_prob` = 1.5 is out of range [0, 1]"),
            ("her.future_window=0", "`her.future_window` = 0 is out of range"),
            ("her.moved_share=2", "`her.moved_share` = 2.0 is out of range [0, 1]"),
            ("her.reward_delta=0", "`her.reward_delta` = 0.0 is out of range (0, ∞)"),
            ("planner.landmarks=1", "`planner.landmarks` = 1 is out of range; it must be at least 2"),
            (
                "planner.candidates=10",
                "`planner.candidates` = 10 is out of range; it must be at least `planner.landmarks` = 100",
            ),
            ("planner.tau=0", "`planner.tau` = 0.0 is out of range (0, ∞)"),
            ("planner.min_edge=-1", "`planner.min_edge` = -1.0 is out of range [0, ∞)"),
            (
                "planner.tau=0.5",
                "`planner.min_edge` = 1.0 exceeds `planner.tau` = 0.5: every edge would be raised",
            ),
            ("planner.plan_prob=1.5", "`planner.plan_prob` = 1.5 is out of range [0, 1]"),
            ("planner.eval_maps=0", "`planner.eval_maps` = 0 is out of range"),
            ("seeds=[]", "`seeds` is empty"),
            ("seeds=[1, 2, 1]", "`seeds` lists seed 1 twice"),
            ("env=maze", "`env` = \"maze\" is not a known env; known envs: fourroom"),
        ];
        for (set, needle) in continuous {
            let msg = load_err(CONTINUOUS, "quick", &[set]);
            assert!(msg.contains(&format!("--set {set}: {needle}")), "{set}: {msg}");
        }
        let discrete: &[(&str, &str)] = &[
            ("dqn.lr=0", "`dqn.lr` = 0.0 is out of range (0, 1]"),
            ("dqn.polyak=-0.5", "`dqn.polyak` = -0.5 is out of range [0, 1)"),
            ("dqn.hidden=[-3]", "`dqn.hidden` = [-3] holds width -3"),
            ("dqn.target_update_every=0", "`dqn.target_update_every` = 0 is out of range"),
            ("dqn.epsilon_start=1.5", "`dqn.epsilon_start` = 1.5 is out of range [0, 1]"),
            ("dqn.epsilon_end=-0.1", "`dqn.epsilon_end` = -0.1 is out of range [0, 1]"),
            ("dqn.epsilon_start=0.05", "`dqn.epsilon_end` = 0.1 exceeds `dqn.epsilon_start` = 0.05"),
        ];
        for (set, needle) in discrete {
            let msg = load_err(DISCRETE, "quick", &[set]);
            assert!(msg.contains(&format!("--set {set}: {needle}")), "{set}: {msg}");
        }
        // From the file, the message has no --set part.
        let msg = load_err(&format!("{DISCRETE}\n[train]\ngamma = 1.5\n"), "quick", &[]);
        assert!(msg.ends_with("x.toml: `train.gamma` = 1.5 is out of range (0, 1)"), "{msg}");
        // Valid edge values pass.
        let c = load(
            CONTINUOUS,
            "quick",
            &[
                "ddpg.polyak=0",
                "ddpg.actor_lr=1",
                "ddpg.random_eps=1",
                "train.replay_capacity=256",
                "train.device=cuda:0",
            ],
        )
        .unwrap();
        assert_eq!(c.ddpg().polyak, 0.0);
        // The paper's rule ignores `min_edge`, so τ below it is fine there.
        let c = load(CONTINUOUS, "quick", &["planner.tau=0.5", "planner.rule=paper"]).unwrap();
        assert_eq!(c.planner.effective().min_edge, 0.0);
    }

    #[test]
    fn algo_must_fit_the_env() {
        let msg = load_err(DISCRETE, "quick", &["env=reach2d"]);
        assert!(
            msg.contains(
                "--set env=reach2d: `algo` = \"dqn\" does not fit env `reach2d`, which has continuous actions"
            ),
            "{msg}"
        );
        let msg = load_err(CONTINUOUS, "quick", &["env=fourroom", "ddpg.hidden=[8]"]);
        assert!(
            msg.contains("`algo` = \"ddpg\" does not fit env `fourroom`, which has discrete actions"),
            "{msg}"
        );
        let msg = load_err(&format!("{DISCRETE}\n[ddpg]\nhidden = [8]\n"), "quick", &[]);
        assert!(msg.contains("a `[ddpg]` table is given but `algo` = \"dqn\""), "{msg}");
        let msg = load_err(CONTINUOUS, "quick", &["dqn.lr=0.1"]);
        assert!(msg.contains("--set dqn.lr=0.1: a `[dqn]` table is given but `algo` = \"ddpg\""), "{msg}");
    }

    #[test]
    fn resolved_config_round_trips_exactly() {
        let dir = tempfile::tempdir().unwrap();
        let f = file(CONTINUOUS);
        let overrides = sets(&["train.warm_start=runs/c/seed-1", "ddpg.norm_clip=0.1", "train.gamma=0.3"]);
        let config = ExperimentConfig::load(&f.path, "paper", &overrides).unwrap();
        let run = dir.path().join("runs/x/seed-1");
        config.save_resolved(&run).unwrap();
        let text = fs::read_to_string(run.join(RESOLVED_FILE)).unwrap();
        assert!(!table::tmp_path(&run.join(RESOLVED_FILE)).exists());
        // Every value is explicit, the profile is gone.
        for key in
            ["distance", "norm_clip", "target_update_every", "relabel_prob", "keep_checkpoints", "reward"]
        {
            assert!(text.contains(key), "{key} missing from\n{text}");
        }
        assert!(!text.contains("[profile") && !text.contains("[dqn]"), "{text}");
        assert_eq!(ExperimentConfig::load_resolved(&run).unwrap(), config);

        // A config built in code, with awkward floats and no learner table: it comes back with
        // the defaults filled in, bit for bit.
        let mut odd = load(DISCRETE, "quick", &[]).unwrap();
        odd.dqn = None;
        odd.train.gamma = 0.1 + 0.2;
        odd.her.relabel_prob = 1.0 / 3.0;
        odd.train.seed = i64::MAX as u64;
        odd.seeds = vec![0, 9, 4];
        let mut dqn = DqnConfig {
            lr: 1e-7,
            epsilon_end: 5e-324,
            epsilon_start: 0.9999999999999999,
            ..DqnConfig::default()
        };
        dqn.polyak = 0.995;
        odd.dqn = Some(dqn);
        odd.save_resolved(&run).unwrap();
        assert_eq!(ExperimentConfig::load_resolved(&run).unwrap(), odd);
        odd.dqn = None;
        odd.save_resolved(&run).unwrap();
        let back = ExperimentConfig::load_resolved(&run).unwrap();
        assert_eq!(back.dqn.as_ref(), Some(&DqnConfig::default()));
        assert_eq!(back, odd.clone().filled());

        // What load_resolved refuses: an invalid value, a stray profile, no file.
        let path = run.join(RESOLVED_FILE);
        fs::write(&path, text.replace("gamma = 0.3", "gamma = 3.0")).unwrap();
        let msg = ExperimentConfig::load_resolved(&run).unwrap_err().to_string();
        assert!(msg.contains("config.toml: `train.gamma` = 3.0 is out of range (0, 1)"), "{msg}");
        fs::write(&path, format!("{text}\n[profile.quick.train]\nepisodes = 1\n")).unwrap();
        let msg = ExperimentConfig::load_resolved(&run).unwrap_err().to_string();
        assert!(msg.contains("unknown key `profile`"), "{msg}");
        let err = ExperimentConfig::load_resolved(&dir.path().join("nowhere")).unwrap_err();
        assert!(matches!(err, Error::Input(_)) && err.to_string().contains("no such config file"), "{err}");
        // An invalid config is not saved.
        let mut bad = config.clone();
        bad.train.batch_size = 0;
        assert!(bad.save_resolved(&dir.path().join("bad")).is_err());
        assert!(!dir.path().join("bad").join(RESOLVED_FILE).exists());
    }

    #[test]
    fn shipped_experiment_files_load_under_every_profile() {
        let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("../experiments");
        let mut files = fs::read_dir(&folder)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect::<Vec<_>>();
        files.sort();
        let dir = tempfile::tempdir().unwrap();
        for path in &files {
            let quick = ExperimentConfig::load(path, "quick", &[]).unwrap();
            let paper = ExperimentConfig::load(path, "paper", &[]).unwrap();
            assert!(paper.train.episodes >= quick.train.episodes, "{}", path.display());
            // Smoke budgets are seconds: a few short episodes, few updates, a tiny map.
            let smoke = ExperimentConfig::load(path, "smoke", &[]).unwrap();
            assert!(smoke.train.episodes <= 4 && smoke.train.updates_per_episode <= 4, "{}", path.display());
            let tiny_map = smoke.planner.landmarks <= 8 && smoke.planner.eval_maps == 1;
            assert!(!smoke.planner.enabled || tiny_map, "{}", path.display());
            quick.save_resolved(dir.path()).unwrap();
            assert_eq!(ExperimentConfig::load_resolved(dir.path()).unwrap(), quick, "{}", path.display());
        }
    }

    #[test]
    fn accessors_fall_back_to_defaults() {
        let mut c = load(DISCRETE, "quick", &["dqn.lr=0.01"]).unwrap();
        assert_eq!(c.dqn().lr, 0.01);
        assert_eq!(c.ddpg(), &DdpgConfig::default());
        c.dqn = None;
        assert_eq!(c.dqn(), &DqnConfig::default());
        assert!(c.validate().is_ok());
        c.train.gamma = 1.0;
        assert_eq!(c.validate().unwrap_err().to_string(), "`train.gamma` = 1.0 is out of range (0, 1)");
    }
}
