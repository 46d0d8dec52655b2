//! The `evaluate` stage: test-mode episodes of a trained run's latest learner, with the
//! deterministic policy alone and/or driven by the planner over the map in `RUN/map/`, written
//! as `RUN/eval.parquet` (docs/DESIGN.md §7, schema `eval/2`).
//!
//! Episode `i` of either setting resets from the same RNG stream, so both settings see the same
//! starts and goals.
use std::path::{Path, PathBuf};

use arrow::array::{BooleanArray, Float32Array, UInt8Array, UInt32Array, UInt64Array};

use indicatif::ProgressBar;

use crate::agent::Algo;
use crate::config::ExperimentConfig;
use crate::env::{GoalEnv, Mode};
use crate::error::{Error, Result};
use crate::eval::hops::Hop;
use crate::eval::pairs::{self, PairSource};
use crate::eval::planned::planned_outcome_to_horizon;
use crate::eval::run_to_horizon;
use crate::map::planner::{Planner, build_map};
use crate::map::tables::{self, MapCheckpoint};
use crate::rng::rng;
use crate::run;
use crate::run::load::Learner;
use crate::run::lock::{Access, RunLock};
use crate::table::{self, Columns, TableMeta, vector_array};

/// Schema version of a hops table (`evaluate --hops`).
pub const HOPS_SCHEMA: &str = "hops/1";

/// Schema version of `eval.parquet`.
pub const SCHEMA: &str = "eval/2";

/// File name of the table inside a run folder.
pub const FILE: &str = "eval.parquet";

/// RNG stream family of the `evaluate` stage's episodes (high bits, as in `train`).
const STREAM_EVALUATE: u64 = 9 << 60;
/// Streams of the maps `evaluate --maps` builds.
const STREAM_EVALUATE_MAP: u64 = 12 << 60;

/// Which settings to evaluate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlannerSetting {
    /// With the planner only.
    On,
    /// Without the planner only.
    Off,
    /// Both, without first.
    Both,
}

impl PlannerSetting {
    /// Parse `on`, `off` or `both`.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "on" => Ok(PlannerSetting::On),
            "off" => Ok(PlannerSetting::Off),
            "both" => Ok(PlannerSetting::Both),
            other => {
                Err(Error::input(format!("unknown planner setting `{other}`; expected on, off or both")))
            }
        }
    }

    /// The `planner` values to run, in order.
    pub fn settings(self) -> &'static [bool] {
        match self {
            PlannerSetting::On => &[true],
            PlannerSetting::Off => &[false],
            PlannerSetting::Both => &[false, true],
        }
    }
}

/// One row of `eval.parquet`.
#[derive(Clone, Debug, PartialEq)]
pub struct EvalRow {
    /// Episode index within its setting (its reset stream).
    pub episode: u64,
    /// Whether the planner drove the episode.
    pub planner: bool,
    /// The achieved goal at the start.
    pub start: Vec<f32>,
    /// The episode's goal.
    pub goal: Vec<f32>,
    /// Whether the goal was reached at any step within the horizon.
    pub success: bool,
    /// Whether the agent was within δ of the goal at the horizon's last step (the authors'
    /// score): the episode runs on after a success to tell.
    pub final_success: bool,
    /// Steps to the first success, or the horizon.
    pub steps: u32,
    /// Goal distance at the horizon's last step.
    pub final_distance: f32,
    /// The env oracle's distance from start to goal, where the env has an oracle.
    pub oracle_distance: Option<f32>,
    /// Difficulty level of the goal, where the env defines levels.
    pub level: Option<u8>,
    /// The planner's estimate of the steps from the start to the goal (`+∞`: no route), in
    /// planned episodes.
    pub planned_distance: Option<f32>,
    /// Env steps the evaluated learner was trained for.
    pub trained_env_steps: u64,
}

/// One row of a hops table: a hop of a planned episode ([`crate::eval::hops`]).
#[derive(Clone, Debug, PartialEq)]
pub struct HopRow {
    /// The episode's index (as in the eval table).
    pub episode: u64,
    /// The `--levels` level, if any.
    pub level: Option<u8>,
    /// The hop.
    pub hop: Hop,
    /// Whether the hop's subgoal is the episode's goal.
    pub to_goal: bool,
    /// The env oracle's distance from the hop's start to its subgoal, where the env has one.
    pub oracle_length: Option<f32>,
    /// Env steps the evaluated learner was trained for.
    pub trained_env_steps: u64,
}

/// What [`evaluate`] ran.
#[derive(Clone, Debug)]
pub struct EvalReport {
    /// One row per episode, settings in the order run.
    pub rows: Vec<EvalRow>,
    /// The hops of the planned episodes, in episode order.
    pub hops: Vec<HopRow>,
    /// What shaped the episodes, for the tables' metadata: the checkpoint, the pairs and their
    /// seed, the maps, and the planner's effective settings.
    pub settings: Vec<(String, String)>,
    /// The env name.
    pub env: String,
    /// The goal length.
    pub goal_dim: usize,
}

impl EvalReport {
    /// Success rate (at any step) of the rows with `planner` (None when there are none).
    pub fn success_rate(&self, planner: bool) -> Option<f64> {
        self.rate(planner, |r| r.success)
    }

    /// Success rate at the horizon's last step of the rows with `planner`.
    pub fn final_success_rate(&self, planner: bool) -> Option<f64> {
        self.rate(planner, |r| r.final_success)
    }

    fn rate(&self, planner: bool, hit: fn(&EvalRow) -> bool) -> Option<f64> {
        let rows: Vec<&EvalRow> = self.rows.iter().filter(|r| r.planner == planner).collect();
        if rows.is_empty() {
            return None;
        }
        Some(rows.iter().filter(|r| hit(r)).count() as f64 / rows.len() as f64)
    }
}

/// What [`evaluate`] runs.
#[derive(Clone, Debug)]
pub struct EvalOptions {
    /// With the planner, without, or both.
    pub setting: PlannerSetting,
    /// Test episodes per setting (default `train.eval_episodes`); not with `pairs`.
    pub episodes: Option<u32>,
    /// That many episodes at each of the env's goal difficulty levels; not with `pairs`.
    pub levels: bool,
    /// Maps to build afresh instead of reading `RUN/map/`.
    pub maps: Option<u32>,
    /// Start–goal pairs to run instead of the env's test distribution (one episode per pair
    /// and setting; `episode` is the pair's row index).
    pub pairs: Option<PairSource>,
    /// Seed of drawn pairs (`random:N`, `far:N`).
    pub pairs_seed: u64,
    /// `key=value` overrides of the run's config for this evaluation only: keys under
    /// [`super::PLANNING_KEYS`]; planner keys need `maps` (a prebuilt map keeps the settings it
    /// was built with).
    pub overrides: Vec<String>,
    /// The checkpoint's episode (the latest when `None`).
    pub checkpoint: Option<u64>,
    /// File name of the table in the run folder (default [`FILE`]).
    pub out: String,
    /// File name of a hops table to write beside it ([`write_hops_file`]), if any.
    pub hops: Option<String>,
}

impl EvalOptions {
    /// Both settings, the run's own episode count, RUN/map/.
    pub fn new(setting: PlannerSetting) -> EvalOptions {
        EvalOptions {
            setting,
            episodes: None,
            levels: false,
            maps: None,
            pairs: None,
            pairs_seed: 1,
            overrides: Vec::new(),
            checkpoint: None,
            out: FILE.to_string(),
            hops: None,
        }
    }
}

/// HIRO and HAC have no landmark planner: evaluating it with one, with maps or with planner overrides
/// is an [`Error::Input`] that says what to pass instead.
fn refuse_planner_options(options: &EvalOptions, algo: Algo) -> Result<()> {
    let planner_keys: Vec<&str> = options
        .overrides
        .iter()
        .map(String::as_str)
        .filter(|o| o.starts_with("planner.") || o.starts_with("distance"))
        .collect();
    if options.setting.settings().contains(&true) || options.maps.is_some() || !planner_keys.is_empty() {
        return Err(Error::input(format!(
            "this run's learner is {}, which plans with its own high level: the landmark planner's \
             options do not apply (asked for: {}); evaluate it with `--planner off` and no `--maps` or \
             `--set planner.*`",
            algo.name().to_uppercase(),
            [
                options
                    .setting
                    .settings()
                    .contains(&true)
                    .then(|| "`--planner on` or `both`, the default".to_string()),
                options.maps.map(|m| format!("--maps {m}")),
                (!planner_keys.is_empty()).then(|| format!("--set {}", planner_keys.join(" "))),
            ]
            .into_iter()
            .flatten()
            .collect::<Vec<_>>()
            .join(", ")
        )));
    }
    Ok(())
}

/// Run `episodes` test-mode episodes (default `train.eval_episodes`) of `run`'s learner (at
/// `options.checkpoint`, the latest by default)
/// per setting in `setting` — with `levels`, that many per setting at each of the env's goal
/// difficulty levels (paper Fig. 5; an error for envs without levels). With the planner, the
/// map comes from `RUN/map/` (see [`tables::read_map`]; `build-map` must have run on the same
/// checkpoint, else this is an [`Error::Input`] saying so) and the planner uses the settings it
/// was built with — or, with `maps`, that many maps are built
/// afresh from the checkpoint and its replay with the run's planner settings, and each
/// setting's episodes are spread evenly over them, as training evaluations do (`planner.eval_maps`):
/// where the test start and goal are fixed and the env deterministic (2DReach, 2DPush), one map
/// makes every episode the same. With `pairs`, one episode per pair and setting instead, from
/// the pair's start towards its goal ([`crate::eval::pairs`]). `bar` counts episodes.
pub fn evaluate(run: &Path, options: &EvalOptions, bar: &ProgressBar) -> Result<EvalReport> {
    let EvalOptions { setting, episodes, levels, maps, .. } = options.clone();
    if options.pairs.is_some() && (episodes.is_some() || levels) {
        return Err(Error::input("--pairs sets the episodes itself: drop --episodes and --levels"));
    }
    let learner = Learner::open(run, eval_config(run, options)?, options.checkpoint)?;
    if learner.config.algo.is_hierarchical() {
        refuse_planner_options(options, learner.config.algo)?;
    }
    let store = match maps {
        Some(m) if m > 0 && setting.settings().contains(&true) => Some(learner.replay(run)?),
        _ => None,
    };
    let Learner { config, mut env, agent, progress } = learner;
    let mut planners = match maps {
        Some(0) => return Err(Error::input("--maps must be at least 1")),
        _ if !setting.settings().contains(&true) => Vec::new(),
        Some(m) => {
            let store = store.as_ref().expect("loaded above for --maps");
            (0..u64::from(m))
                .map(|j| {
                    let mut r = rng(config.train.seed, STREAM_EVALUATE_MAP | j);
                    let metric = env.goal_metric();
                    let map =
                        build_map(store, agent.as_ref(), &config.planner, config.distance, &metric, &mut r)?;
                    Ok(Planner::new(map, &config.planner, config.distance, metric, env.spec().delta))
                })
                .collect::<Result<Vec<_>>>()?
        }
        None => {
            check_map_current(run, progress.map_checkpoint())?;
            vec![built_map_planner(run, &config, env.as_ref())?]
        }
    };
    let pairs = match &options.pairs {
        Some(source) => Some(pairs::pairs(source, env.as_mut(), options.pairs_seed)?),
        None => None,
    };
    let n = match &pairs {
        Some(p) => p.len() as u64,
        None => u64::from(episodes.unwrap_or(config.train.eval_episodes)),
    };
    let escape = config.train.escape_stuck;
    // Episode i's map: the i-th of n equal shares of the maps, in order.
    let maps_held = planners.len() as u64;
    let level_list: Vec<Option<u8>> = match levels {
        true if env.test_levels() == 0 => {
            return Err(Error::input(format!("env `{}` has no difficulty levels (--levels)", config.env)));
        }
        true => (1..=env.test_levels()).map(Some).collect(),
        false => vec![None],
    };
    bar.set_length(n * (level_list.len() * setting.settings().len()) as u64);
    let (mut rows, mut hops) = (Vec::new(), Vec::new());
    for &level in &level_list {
        env.set_test_level(level)?;
        for &with_planner in setting.settings() {
            for i in 0..n {
                let stream = STREAM_EVALUATE | (u64::from(level.unwrap_or(0)) << 32) | i;
                let mut r = rng(config.train.seed, stream);
                let obs = match &pairs {
                    Some(p) => {
                        env.reset_pair(Mode::Test, &p[i as usize].start, &p[i as usize].goal, &mut r)?
                    }
                    None => env.reset(Mode::Test, &mut r),
                };
                let (outcome, planned_distance, episode_hops) = match planners
                    .get_mut((i * maps_held / n) as usize)
                    .filter(|_| with_planner)
                {
                    Some(p) => {
                        p.set_goal(agent.as_ref(), &obs.desired_goal)?;
                        let planned = p.distance(agent.as_ref(), &obs.obs, &obs.achieved_goal)?;
                        let (o, h) =
                            planned_outcome_to_horizon(env.as_mut(), obs, &mut r, escape, agent.as_ref(), p)?;
                        (o, Some(planned), h)
                    }
                    None => {
                        let mut policy = agent.episode_policy(false, i);
                        let o =
                            run_to_horizon(env.as_mut(), obs, &mut r, escape, |obs, r| policy.act(obs, r))?;
                        (o, None, Vec::new())
                    }
                };
                let oracle_distance = env.oracle().map(|o| o.distance(&outcome.start, &outcome.goal));
                hops.extend(episode_hops.into_iter().map(|h| HopRow {
                    episode: i,
                    level,
                    to_goal: h.subgoal == outcome.goal,
                    oracle_length: env.oracle().map(|o| o.distance(&h.start, &h.subgoal)),
                    hop: h,
                    trained_env_steps: progress.env_steps,
                }));
                rows.push(EvalRow {
                    episode: i,
                    planner: with_planner,
                    level: level.or_else(|| env.goal_level(&outcome.goal)),
                    start: outcome.start,
                    goal: outcome.goal,
                    success: outcome.success,
                    final_success: outcome.final_success.expect("run to the horizon"),
                    steps: outcome.steps,
                    final_distance: outcome.final_distance,
                    oracle_distance,
                    planned_distance,
                    trained_env_steps: progress.env_steps,
                });
                bar.inc(1);
            }
        }
    }
    let planner_json = serde_json::to_string(&config.planner.effective())
        .map_err(|e| Error::caused("cannot write the planner settings", e))?;
    let settings = vec![
        ("checkpoint_episode".to_string(), progress.episode.to_string()),
        ("checkpoint_env_steps".to_string(), progress.env_steps.to_string()),
        ("pairs".to_string(), options.pairs.as_ref().map_or("test setting".to_string(), |p| p.to_string())),
        ("pairs_seed".to_string(), options.pairs_seed.to_string()),
        ("episodes_per_setting".to_string(), n.to_string()),
        ("maps".to_string(), maps.map_or("RUN/map".to_string(), |m| m.to_string())),
        ("distance".to_string(), format!("{:?}", config.distance)),
        ("escape_stuck".to_string(), escape.to_string()),
        ("planner".to_string(), planner_json),
        ("overrides".to_string(), options.overrides.join(" ")),
    ];
    Ok(EvalReport { rows, hops, settings, env: config.env.clone(), goal_dim: env.spec().goal_dim() })
}

/// The run's config with the evaluation's overrides, refusing keys outside
/// [`super::PLANNING_KEYS`] and planner overrides over a prebuilt map.
fn eval_config(run: &Path, options: &EvalOptions) -> Result<ExperimentConfig> {
    for raw in &options.overrides {
        let key = super::override_key(raw);
        if (key.starts_with("planner.") || key == "distance") && options.maps.is_none() {
            return Err(Error::input(format!(
                "evaluate --set {raw}: a map in RUN/map/ keeps the settings it was built with; add --maps M to plan over maps built now"
            )));
        }
    }
    super::check_table_name(&options.out)?;
    super::stage_config(run, "evaluate", &options.overrides)
}

/// Fail with [`Error::Input`] unless `RUN/map/` was built from the checkpoint `learner` (the
/// learner the evaluation plans with): a map built from another learner, or one that records no
/// checkpoint, has stale edges.
fn check_map_current(run: &Path, learner: MapCheckpoint) -> Result<()> {
    let built = tables::map_checkpoint(&run::map_dir(run))?;
    if built == Some(learner) {
        return Ok(());
    }
    let was = match built {
        Some(b) => format!("the checkpoint at episode {} ({} env steps)", b.episode, b.env_steps),
        None => "a checkpoint it does not record".to_string(),
    };
    Err(Error::input(format!(
        "{} was built from {was}, but the evaluated checkpoint is at episode {} ({} env steps); \
         `build-map --run {}` (with the same --checkpoint) rebuilds it",
        run::map_dir(run).display(),
        learner.episode,
        learner.env_steps,
        run.display()
    )))
}

/// The `evaluate` stage: [`evaluate`] under the run-folder lock, written as `RUN/eval.parquet`
/// (see [`write_eval`]); returns the report and the table's path.
pub fn evaluate_run(run: &Path, options: &EvalOptions, bar: &ProgressBar) -> Result<(EvalReport, PathBuf)> {
    // A folder without a run is reported as such before a lock file is made in it.
    ExperimentConfig::load_resolved(run)?;
    let _locks = eval_locks(run, &options.out)?;
    let _hops_lock = match &options.hops {
        Some(name) if *name == options.out => {
            return Err(Error::input(format!(
                "--hops {name}: the eval table's own name; give the hops table another"
            )));
        }
        Some(name) => {
            super::check_table_name(name)?;
            Some(super::table_lock(run, name, &format!("evaluate --hops {name}"))?)
        }
        None => None,
    };
    let report = evaluate(run, options, bar)?;
    let path = write_eval_file(&run.join(&options.out), &report)?;
    if let Some(name) = &options.hops {
        write_hops_file(&run.join(name), &report)?;
    }
    Ok((report, path))
}

/// The locks an evaluation holds: the run folder shared, so evaluations of one run into different
/// tables go side by side (e.g. the splits of a rule ablation on two cores) but never beside a
/// stage that rewrites its checkpoints or map; and the table's own lock
/// ([`super::table_lock`]) exclusively, so no two write the same table.
pub fn eval_locks(run: &Path, out: &str) -> Result<[RunLock; 2]> {
    super::check_table_name(out)?;
    let shared = RunLock::acquire(run, "evaluate", Access::Shared)?;
    let own = super::table_lock(run, out, &format!("evaluate --out {out}"))?;
    Ok([shared, own])
}

/// The planner over the map `build-map` wrote in `RUN/map/`, with the settings it was built with.
fn built_map_planner(run: &Path, config: &ExperimentConfig, env: &dyn GoalEnv) -> Result<Planner> {
    let spec = env.spec();
    let dir = run::map_dir(run);
    let cfg = tables::map_planner_config(&dir, &config.planner)?;
    let map = tables::read_map(&dir, &cfg)?;
    if map.obs_dim != spec.obs_dim() || map.goal_dim != spec.goal_dim() {
        return Err(Error::table(
            tables::landmarks_path(&dir),
            format!(
                "map has obs_dim {} and goal_dim {}, but env `{}` has {} and {}",
                map.obs_dim,
                map.goal_dim,
                config.env,
                spec.obs_dim(),
                spec.goal_dim()
            ),
        ));
    }
    Ok(Planner::new(map, &cfg, config.distance, env.goal_metric(), spec.delta))
}

/// Write `report` as `RUN/eval.parquet`, atomically replacing any older file.
pub fn write_eval(run: &Path, report: &EvalReport) -> Result<PathBuf> {
    write_eval_file(&run.join(FILE), report)
}

/// Write `report` as the eval table `path`, atomically replacing any older file.
pub fn write_eval_file(path: &Path, report: &EvalReport) -> Result<PathBuf> {
    let rows = &report.rows;
    let gd = report.goal_dim;
    let flat =
        |f: fn(&EvalRow) -> &[f32]| -> Vec<f32> { rows.iter().flat_map(|r| f(r).iter().copied()).collect() };
    let batch = Columns::new()
        .with("episode", UInt64Array::from_iter_values(rows.iter().map(|r| r.episode)))
        .with("planner", BooleanArray::from_iter(rows.iter().map(|r| Some(r.planner))))
        .with("start", vector_array(&flat(|r| &r.start), gd))
        .with("goal", vector_array(&flat(|r| &r.goal), gd))
        .with("success", BooleanArray::from_iter(rows.iter().map(|r| Some(r.success))))
        .with("final_success", BooleanArray::from_iter(rows.iter().map(|r| Some(r.final_success))))
        .with("steps", UInt32Array::from_iter_values(rows.iter().map(|r| r.steps)))
        .with("final_distance", Float32Array::from_iter_values(rows.iter().map(|r| r.final_distance)))
        .with_nullable("oracle_distance", Float32Array::from_iter(rows.iter().map(|r| r.oracle_distance)))
        .with_nullable("level", UInt8Array::from_iter(rows.iter().map(|r| r.level)))
        .with_nullable("planned_distance", Float32Array::from_iter(rows.iter().map(|r| r.planned_distance)))
        .with("trained_env_steps", UInt64Array::from_iter_values(rows.iter().map(|r| r.trained_env_steps)))
        .batch("the eval table")?;
    let meta = report
        .settings
        .iter()
        .fold(TableMeta::new(SCHEMA, &report.env).with("goal_dim", gd), |m, (k, v)| m.with(k, v));
    table::write_table(path, &batch, &meta)
}

/// Write `report`'s hops as the hops table `path` (schema [`HOPS_SCHEMA`]), atomically.
pub fn write_hops_file(path: &Path, report: &EvalReport) -> Result<PathBuf> {
    let (hops, gd) = (&report.hops, report.goal_dim);
    let flat =
        |f: fn(&HopRow) -> &[f32]| -> Vec<f32> { hops.iter().flat_map(|h| f(h).iter().copied()).collect() };
    let batch = Columns::new()
        .with("episode", UInt64Array::from_iter_values(hops.iter().map(|h| h.episode)))
        .with_nullable("level", UInt8Array::from_iter(hops.iter().map(|h| h.level)))
        .with("hop", UInt32Array::from_iter_values(hops.iter().map(|h| h.hop.index)))
        .with("start", vector_array(&flat(|h| &h.hop.start), gd))
        .with("subgoal", vector_array(&flat(|h| &h.hop.subgoal), gd))
        .with("to_goal", BooleanArray::from_iter(hops.iter().map(|h| Some(h.to_goal))))
        .with_nullable("oracle_length", Float32Array::from_iter(hops.iter().map(|h| h.oracle_length)))
        .with("steps", UInt32Array::from_iter_values(hops.iter().map(|h| h.hop.steps)))
        .with("reached", BooleanArray::from_iter(hops.iter().map(|h| Some(h.hop.reached))))
        .with("trained_env_steps", UInt64Array::from_iter_values(hops.iter().map(|h| h.trained_env_steps)))
        .batch("the hops table")?;
    let meta = report
        .settings
        .iter()
        .fold(TableMeta::new(HOPS_SCHEMA, &report.env).with("goal_dim", gd), |m, (k, v)| m.with(k, v));
    table::write_table(path, &batch, &meta)
}

/// Reached share of the hops by oracle length, in bins `width` wide (`[lo, lo + width)`):
/// `(lo, reached, hops)` for each bin holding any; hops without an oracle length are left out.
pub fn hops_by_length(hops: &[HopRow], width: f32) -> Vec<(f32, usize, usize)> {
    let mut bins: std::collections::BTreeMap<u32, (usize, usize)> = Default::default();
    for h in hops {
        if let Some(len) = h.oracle_length.filter(|l| l.is_finite()) {
            let bin = bins.entry((len / width).floor() as u32).or_default();
            bin.0 += usize::from(h.hop.reached);
            bin.1 += 1;
        }
    }
    bins.into_iter().map(|(b, (hit, n))| (b as f32 * width, hit, n)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn evaluations_into_different_tables_share_a_run_but_no_writer_joins_them() {
        let dir = tempfile::tempdir().unwrap();
        let run = dir.path();
        let _a = eval_locks(run, "eval-a.parquet").unwrap();
        let _b = eval_locks(run, "eval-b.parquet").unwrap();
        let same = eval_locks(run, "eval-a.parquet").unwrap_err();
        assert_eq!(same.exit_code(), 2);
        assert!(same.to_string().contains("evaluate --out eval-a.parquet"), "{same}");
        for stage in ["train", "build-map"] {
            assert!(RunLock::acquire(run, stage, Access::Exclusive).is_err(), "{stage} beside evaluations");
        }
        // No lock file passes for a table of the run.
        let names: Vec<String> =
            std::fs::read_dir(run).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
        assert!(names.iter().all(|n| !n.ends_with(".parquet")), "{names:?}");
        drop((_a, _b));
        RunLock::acquire(run, "train", Access::Exclusive).unwrap();
    }
}
