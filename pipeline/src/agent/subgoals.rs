//! What the hierarchical learners (HIRO, HAC) share: reading a replay that records the subgoal
//! in force at each step, building batch rows from it, and their levels' config tables read
//! over each method's own defaults.
use std::path::Path;

use serde::de::Error as _;
use serde::{Deserialize, Deserializer};
use tch::Device;

use crate::agent::ddpg::{Ddpg, DdpgConfig};
use crate::agent::{Agent, EpisodePolicy, Losses, OwnBatches, Precision};
use crate::check::{Check, Invalid};
use crate::env::{Action, ActionSpace, ActionValue, BoxSpace, EnvSpec};
use crate::error::{Error, Result};
use crate::replay::{Batch, Episode};
use crate::rng::Rng;

/// A level's `[ddpg]`-style table read over `base`: the keys given replace `base`'s, so a config
/// that sets one key of a level keeps the method's values for the others (plain serde defaults
/// would be HER-DDPG's).
pub(crate) fn level_over_defaults<'de, D: Deserializer<'de>>(
    d: D,
    base: DdpgConfig,
) -> std::result::Result<DdpgConfig, D::Error> {
    let given = toml::Table::deserialize(d)?;
    let mut table = toml::Table::try_from(&base).map_err(D::Error::custom)?;
    table.extend(given);
    table.try_into().map_err(D::Error::custom)
}

/// The absolute subgoal point recorded at transition `t` of `ep`.
pub(crate) fn subgoal_point(ep: &Episode, t: usize) -> Result<&[f32]> {
    let Some(s) = &ep.subgoals else {
        return Err(Error::input(format!(
            "episode {} has no recorded subgoals: hierarchical learners train only on replays of \
             their own runs",
            ep.id
        )));
    };
    Ok(&s[t * ep.goal_dim..(t + 1) * ep.goal_dim])
}

/// The continuous action of transition `t`.
pub(crate) fn continuous(ep: &Episode, t: usize) -> Result<&[f32]> {
    match ep.action(t) {
        Action::Continuous(a) => Ok(a),
        Action::Discrete(_) => Err(Error::input("hierarchical learners need continuous actions")),
    }
}

/// A row's origin, `ep` at step `t`, and its achieved goals there and at `next`.
pub(crate) fn push_origin(b: &mut Batch, ep: &Episode, t: usize, next: usize) {
    b.achieved_goal.extend_from_slice(ep.achieved_goal(t));
    b.next_achieved_goal.extend_from_slice(ep.achieved_goal(next));
    b.episode.push(ep.id);
    b.t.push(t as u32);
    b.relabeled.push(false);
    b.future.push(None);
}

/// Check one level's table (`[hiro.low]`, `[hac.high]`, …) as `[ddpg]` is checked, with its
/// keys named under `table`, and refuse what the hierarchical levels do not keep: input
/// normalisation (the low level's goal is a subgoal, not the episode's) and `relative_goal`
/// (their subgoals are relative already).
pub(crate) fn check_level(table: &str, cfg: &DdpgConfig) -> Check {
    cfg.check().map_err(|e| Invalid {
        keys: e.keys.iter().map(|k| k.replacen("ddpg.", &format!("{table}."), 1)).collect(),
        message: e.message.replace("`ddpg.", &format!("`{table}.")),
    })?;
    for (key, set) in [("normalize", cfg.normalize), ("relative_goal", cfg.relative_goal.is_some())] {
        if set {
            return Err(Invalid::new(
                &format!("{table}.{key}"),
                format!(
                    "`{table}.{key}`: a hierarchical learner's levels take relative subgoals on raw \
                     inputs (no input statistics are kept); remove it"
                ),
            ));
        }
    }
    Ok(())
}

/// The low and high level of a two-level learner for an env with `spec` (continuous actions;
/// `name` says which learner refused otherwise): the low level's goal is a relative subgoal in
/// `±range` per goal coordinate, and the high level's action is one. `seeds` are the levels'
/// target-noise seeds.
pub(crate) fn two_levels(
    name: &str,
    (low, high): (&DdpgConfig, &DdpgConfig),
    range: f32,
    spec: &EnvSpec,
    gamma: f64,
    device: Device,
    seeds: (u64, u64),
) -> Result<(Ddpg, Ddpg)> {
    if !matches!(spec.action, ActionSpace::Continuous(_)) {
        return Err(Error::input(format!(
            "{name} needs continuous actions; `{}` has discrete ones",
            spec.name
        )));
    }
    let subgoals = BoxSpace::uniform(spec.goal_dim(), -range, range);
    let low_spec = EnvSpec { goal: subgoals.clone(), ..spec.clone() };
    let high_spec = EnvSpec { action: ActionSpace::Continuous(subgoals), ..spec.clone() };
    Ok((
        Ddpg::new(low, &low_spec, gamma, device)?.seeded(seeds.0),
        Ddpg::new(high, &high_spec, gamma, device)?.seeded(seeds.1),
    ))
}

/// A two-level learner (HIRO, HAC): its levels and its episode policy. Every such learner is
/// an [`Agent`] through them: it acts per episode only, draws its own batches, reports the high
/// level's values and saves both levels.
pub trait TwoLevels: OwnBatches + Send {
    /// The method's name, for messages.
    const NAME: &'static str;

    /// The low and the high level.
    fn levels(&self) -> (&Ddpg, &Ddpg);

    /// The same, mutably.
    fn levels_mut(&mut self) -> (&mut Ddpg, &mut Ddpg);

    /// The policy of one episode.
    fn two_level_policy(&self, explore: bool, episode: u64) -> Box<dyn EpisodePolicy + '_>;
}

impl<T: TwoLevels> Agent for T {
    fn act(&self, _obs: &[f32], _goals: &[f32], _explore: bool, _rng: &mut Rng) -> Result<Vec<ActionValue>> {
        Err(Error::input(format!(
            "{} acts per episode (a subgoal holds over several steps): use `Agent::episode_policy`",
            T::NAME
        )))
    }

    fn episode_policy(&self, explore: bool, episode: u64) -> Box<dyn EpisodePolicy + '_> {
        self.two_level_policy(explore, episode)
    }

    fn update(&mut self, _batch: &Batch) -> Result<Losses> {
        Err(Error::input(format!(
            "{} draws its own batches from the replay: use `OwnBatches::train_step`",
            T::NAME
        )))
    }

    fn observe(&mut self, _episode: &Episode) {}

    /// The high level's `Q(s, π_hi(s, g), g)`.
    fn values(&self, obs: &[f32], goals: &[f32], precision: Precision) -> Result<Vec<f32>> {
        self.levels().1.values(obs, goals, precision)
    }

    fn gamma(&self) -> f64 {
        self.levels().1.gamma()
    }

    /// Both levels, into `low/` and `high/` of the checkpoint folder.
    fn save(&self, dir: &Path) -> Result<()> {
        let (low, high) = self.levels();
        for (name, level) in [("low", low), ("high", high)] {
            let sub = dir.join(name);
            std::fs::create_dir_all(&sub).map_err(|e| Error::io(&sub, e))?;
            level.save(&sub)?;
        }
        Ok(())
    }

    fn load(&mut self, dir: &Path) -> Result<()> {
        let (low, high) = self.levels_mut();
        low.load(&dir.join("low"))?;
        high.load(&dir.join("high"))
    }

    fn own_batches(&mut self) -> Option<&mut dyn OwnBatches> {
        Some(self)
    }
}
