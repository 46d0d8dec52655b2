//! The `build-map` stage: the landmark map of one checkpoint of a run, written as the map tables
//! under `RUN/map/` (see [`crate::map::tables`]).
use std::path::Path;

use crate::error::{Error, Result};
use crate::map::GraphSummary;
use crate::map::planner::{LandmarkMap, build_map};
use crate::map::tables::write_map;
use crate::map::{PlannerConfig, Sampler};
use crate::rng::rng;
use crate::run;
use crate::run::load::Learner;
use crate::run::lock::{Access, RunLock};

/// RNG stream family of the `build-map` stage (high bits, as in `train`).
const STREAM_BUILD_MAP: u64 = 8 << 60;

/// What `build-map` builds: the run's `[planner]` settings after `--set` overrides and the
/// shorthand flags, from the checkpoint `checkpoint` (the latest when `None`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BuildMapOptions {
    /// Number of landmarks (`--landmarks`).
    pub landmarks: Option<usize>,
    /// Edge clip threshold τ (`--tau`).
    pub tau: Option<f64>,
    /// Landmark sampler (`--sampler`).
    pub sampler: Option<Sampler>,
    /// `key=value` overrides (`--set`), keys under [`super::PLANNING_KEYS`].
    pub overrides: Vec<String>,
    /// The checkpoint's episode (`--checkpoint N`).
    pub checkpoint: Option<u64>,
}

/// What the `build-map` stage made.
#[derive(Clone, Debug)]
pub struct BuiltMap {
    /// The map written to `RUN/map/`.
    pub map: LandmarkMap,
    /// The planner settings it was built with.
    pub planner: PlannerConfig,
    /// Counts of the kept graph.
    pub summary: GraphSummary,
}

/// The `build-map` stage: load the run's resolved config, the checkpoint's learner and the
/// replay it was trained on (plus `train.warm_start`), build the map with the `[planner]`
/// settings after `options`, and write the map tables under `RUN/map/`.
pub fn build_run_map(run: &Path, options: &BuildMapOptions) -> Result<BuiltMap> {
    let mut config = super::stage_config(run, "build-map", &options.overrides)?;
    if let Some(k) = options.landmarks {
        if k == 0 {
            return Err(Error::input("--landmarks must be at least 1"));
        }
        config.planner.landmarks = k;
    }
    if let Some(tau) = options.tau {
        if tau.is_nan() || tau < 0.0 {
            return Err(Error::input(format!("--tau {tau} must be ≥ 0")));
        }
        config.planner.tau = tau;
    }
    if let Some(s) = options.sampler {
        config.planner.sampler = s;
    }
    let _lock = RunLock::acquire(run, "build-map", Access::Exclusive)?;
    let learner = Learner::open(run, config, options.checkpoint)?;
    let store = learner.replay(run)?;
    let Learner { config, env, agent, progress } = learner;
    let mut r = rng(config.train.seed, STREAM_BUILD_MAP);
    let map =
        build_map(&store, agent.as_ref(), &config.planner, config.distance, &env.goal_metric(), &mut r)?;
    write_map(&run::map_dir(run), &config.env, &map, &config.planner, progress.map_checkpoint())?;
    let summary = GraphSummary::new(&map.kept, &map.paths);
    Ok(BuiltMap { map, planner: config.planner, summary })
}
