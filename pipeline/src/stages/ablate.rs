//! The `ablate` stage: evaluate a trained run's latest learner with the planner over a grid of
//! planner settings (τ × landmarks × sampler × seed), without retraining, into
//! `RUN/ablation.parquet` (docs/DESIGN.md §7, schema `ablation/1`).
//!
//! Each cell plans over a map of the run's replay (landmark draws from the cell's seed) and
//! runs test-mode episodes whose resets depend on the seed only, so every setting of one seed
//! faces the same starts and goals. Landmarks and their distance estimates do not depend on τ,
//! so cells that differ only in τ share one map's estimates and redo only the clip and the
//! shortest paths: a τ axis costs one distance call per (landmarks, sampler, seed), not one per
//! cell, and gives the same rows as building each cell's map afresh. Cells are written as they
//! finish, so an interrupted sweep resumes where it stopped; `--shard i/n` takes every n-th cell, writing
//! `RUN/ablation-i-of-n.parquet`, and a later unsharded call merges the shard files it finds
//! (cells already done are never redone). `--out NAME.parquet` keeps a sweep in a table of its
//! own (shards `NAME-i-of-n.parquet`), so one run can hold several, e.g. one per checkpoint.
use std::path::{Path, PathBuf};

use arrow::array::{Float32Array, Float64Array, StringArray, UInt32Array, UInt64Array};
use arrow::datatypes::{DataType, Float32Type, Float64Type, UInt32Type, UInt64Type};

use crate::error::{Error, Result};
use crate::eval::planned::planned_test_outcome;
use crate::map::Sampler;
use crate::map::planner::{LandmarkMap, Planner, build_map, connect};
use crate::map::tables::{parse_sampler, sampler_name};
use crate::rng::rng;
use crate::run::load::Learner;
use crate::run::lock::{Access, RunLock};
use crate::table::{self, ColumnType, Columns, TableFile, TableMeta};

/// Schema version of `ablation.parquet`.
pub const SCHEMA: &str = "ablation/1";

/// File name of the (merged) table inside a run folder.
pub const FILE: &str = "ablation.parquet";

/// RNG stream families of the stage: map building, and episode resets.
const STREAM_ABLATE_MAP: u64 = 10 << 60;
const STREAM_ABLATE_EPISODES: u64 = (10 << 60) | (1 << 40);

/// One point of the grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cell {
    /// Edge clip threshold τ.
    pub tau: f32,
    /// Number of landmarks.
    pub landmarks: u32,
    /// Landmark sampler.
    pub sampler: Sampler,
    /// Seed of the landmark draws and of the episode resets.
    pub seed: u64,
}

/// The grid to sweep: every combination, τ varying slowest and the seed fastest.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    /// Clip thresholds.
    pub taus: Vec<f32>,
    /// Landmark counts.
    pub landmarks: Vec<u32>,
    /// Samplers.
    pub samplers: Vec<Sampler>,
    /// Seeds.
    pub seeds: Vec<u64>,
}

impl Grid {
    /// Check that every axis is non-empty and every value usable.
    pub fn validate(&self) -> Result<()> {
        for (name, empty) in [
            ("--taus", self.taus.is_empty()),
            ("--landmarks", self.landmarks.is_empty()),
            ("--samplers", self.samplers.is_empty()),
            ("--seeds", self.seeds.is_empty()),
        ] {
            if empty {
                return Err(Error::input(format!("{name} needs at least one value")));
            }
        }
        if let Some(t) = self.taus.iter().find(|t| !(t.is_finite() && **t > 0.0)) {
            return Err(Error::input(format!("--taus: {t} is not a positive finite threshold")));
        }
        if let Some(k) = self.landmarks.iter().find(|k| **k < 2) {
            return Err(Error::input(format!("--landmarks: {k} is too few (at least 2)")));
        }
        Ok(())
    }

    /// Every cell, in sweep order.
    pub fn cells(&self) -> Vec<Cell> {
        let mut out = Vec::new();
        for &tau in &self.taus {
            for &landmarks in &self.landmarks {
                for &sampler in &self.samplers {
                    for &seed in &self.seeds {
                        out.push(Cell { tau, landmarks, sampler, seed });
                    }
                }
            }
        }
        out
    }
}

/// Part `index` (1-based) of `count` equal interleaved parts of a grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// Which part, `1..=count`.
    pub index: u32,
    /// How many parts.
    pub count: u32,
}

impl Shard {
    /// Parse `i/n` with `1 ≤ i ≤ n`.
    pub fn parse(s: &str) -> Result<Shard> {
        let bad = || Error::input(format!("--shard `{s}`: expected i/n with 1 ≤ i ≤ n, e.g. 2/4"));
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count) = (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
        if index == 0 || index > count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// Whether the cell at position `i` of the sweep order belongs to this shard.
    pub fn holds(&self, i: usize) -> bool {
        i % self.count as usize == (self.index - 1) as usize
    }
}

/// One row of `ablation.parquet`: a cell's outcome.
#[derive(Clone, Debug, PartialEq)]
pub struct AblationRow {
    /// The grid point.
    pub cell: Cell,
    /// Test episodes run.
    pub episodes: u32,
    /// Fraction of them that reached the goal.
    pub success_rate: f64,
    /// Mean steps per episode (to the first success, or the horizon).
    pub mean_steps: f64,
    /// Env steps the evaluated learner was trained for.
    pub trained_env_steps: u64,
}

/// Where a sweep into the table `out` (or one shard of it) writes.
pub fn table_path(run: &Path, out: &str, shard: Option<Shard>) -> PathBuf {
    run.join(table_name(out, shard))
}

/// The file name of the table `out`, or of one shard of it: `STEM-i-of-n.parquet`.
fn table_name(out: &str, shard: Option<Shard>) -> String {
    match shard {
        None => out.to_string(),
        Some(s) => format!("{}-{}-of-{}.parquet", super::table_stem(out), s.index, s.count),
    }
}

/// The run-folder locks a sweep holds: the whole folder, or for a shard the folder shared with
/// the other shards and the shard's own table exclusively (see [`crate::run::lock`]).
fn lock_run(run: &Path, out: &str, shard: Option<Shard>) -> Result<Vec<RunLock>> {
    match shard {
        None => Ok(vec![RunLock::acquire(run, "ablate", Access::Exclusive)?]),
        Some(s) => {
            let stage = format!("ablate --shard {}/{}", s.index, s.count);
            let shared = RunLock::acquire(run, &stage, Access::Shared)?;
            Ok(vec![shared, super::table_lock(run, &table_name(out, shard), &stage)?])
        }
    }
}

/// The shard tables of the table `out` present in `run`: exactly `STEM-i-of-n.parquet`, so the
/// shards of `ablation.parquet` are not confused with those of `ablation-fps.parquet`.
fn shard_tables(run: &Path, out: &str) -> Result<Vec<PathBuf>> {
    let stem = super::table_stem(out);
    let is_shard = |name: &str| table::shard_of(name).is_some_and(|(of, ..)| of == stem);
    let mut found = Vec::new();
    let entries = std::fs::read_dir(run).map_err(|e| Error::io(run, e))?;
    for entry in entries {
        let path = entry.map_err(|e| Error::io(run, e))?.path();
        if path.file_name().and_then(|n| n.to_str()).is_some_and(is_shard) {
            found.push(path);
        }
    }
    found.sort();
    Ok(found)
}

/// Metadata key of the `--set` overrides a sweep ran with (a JSON list of `key=value`).
const OVERRIDES_KEY: &str = "overrides";

/// Read an ablation table: its rows and the `--set` overrides they were measured with.
pub fn read_rows(path: &Path) -> Result<(Vec<AblationRow>, Vec<String>)> {
    let file = TableFile::open(path, SCHEMA)?;
    let overrides = match file.meta().get(OVERRIDES_KEY) {
        None => Vec::new(),
        Some(json) => serde_json::from_str(json).map_err(|e| {
            Error::table(path, format!("metadata `{OVERRIDES_KEY}` is not a list of strings: {e}"))
        })?,
    };
    let t = file.read(&[
        ("tau", ColumnType::Exact(DataType::Float32)),
        ("n_landmarks", ColumnType::Exact(DataType::UInt32)),
        ("sampler", ColumnType::Exact(DataType::Utf8)),
        ("seed", ColumnType::Exact(DataType::UInt64)),
        ("episodes", ColumnType::Exact(DataType::UInt32)),
        ("success_rate", ColumnType::Exact(DataType::Float64)),
        ("mean_steps", ColumnType::Exact(DataType::Float64)),
        ("trained_env_steps", ColumnType::Exact(DataType::UInt64)),
    ])?;
    let taus = t.primitive::<Float32Type>("tau")?;
    let ks = t.primitive::<UInt32Type>("n_landmarks")?;
    let samplers = t.strings("sampler")?;
    let seeds = t.primitive::<UInt64Type>("seed")?;
    let episodes = t.primitive::<UInt32Type>("episodes")?;
    let rates = t.primitive::<Float64Type>("success_rate")?;
    let steps = t.primitive::<Float64Type>("mean_steps")?;
    let trained = t.primitive::<UInt64Type>("trained_env_steps")?;
    let mut rows = Vec::with_capacity(taus.len());
    for i in 0..taus.len() {
        let sampler = parse_sampler(&samplers[i]).map_err(|e| Error::table(path, e.to_string()))?;
        if !(rates[i].is_finite() && steps[i].is_finite() && taus[i].is_finite()) {
            return Err(Error::table(path, format!("row {i} holds a non-finite value")));
        }
        rows.push(AblationRow {
            cell: Cell { tau: taus[i], landmarks: ks[i], sampler, seed: seeds[i] },
            episodes: episodes[i],
            success_rate: rates[i],
            mean_steps: steps[i],
            trained_env_steps: trained[i],
        });
    }
    Ok((rows, overrides))
}

/// Write `rows`, measured with the `--set` overrides `overrides`, as an ablation table at `path`
/// (atomically).
pub fn write_rows(path: &Path, env_name: &str, overrides: &[String], rows: &[AblationRow]) -> Result<()> {
    let batch = Columns::new()
        .with("tau", Float32Array::from_iter_values(rows.iter().map(|r| r.cell.tau)))
        .with("n_landmarks", UInt32Array::from_iter_values(rows.iter().map(|r| r.cell.landmarks)))
        .with("sampler", StringArray::from_iter_values(rows.iter().map(|r| sampler_name(r.cell.sampler))))
        .with("seed", UInt64Array::from_iter_values(rows.iter().map(|r| r.cell.seed)))
        .with("episodes", UInt32Array::from_iter_values(rows.iter().map(|r| r.episodes)))
        .with("success_rate", Float64Array::from_iter_values(rows.iter().map(|r| r.success_rate)))
        .with("mean_steps", Float64Array::from_iter_values(rows.iter().map(|r| r.mean_steps)))
        .with("trained_env_steps", UInt64Array::from_iter_values(rows.iter().map(|r| r.trained_env_steps)))
        .batch("the ablation table")?;
    let overrides =
        serde_json::to_string(overrides).map_err(|e| Error::caused("cannot write the overrides", e))?;
    table::write_table(path, &batch, &TableMeta::new(SCHEMA, env_name).with(OVERRIDES_KEY, overrides))?;
    Ok(())
}

/// What [`ablate`] did.
#[derive(Clone, Debug)]
pub struct AblationReport {
    /// Every row of the written table (cells found done and cells run now), in sweep order.
    pub rows: Vec<AblationRow>,
    /// Cells run by this call.
    pub ran: usize,
    /// Maps built (distance calls) by this call: one per (landmarks, sampler, seed) it ran.
    pub maps_built: usize,
    /// The table written.
    pub path: PathBuf,
}

/// How [`ablate`] runs beside its grid.
#[derive(Clone, Debug, Default)]
pub struct AblateOptions {
    /// One shard of the grid's cells (`--shard i/n`), or all of them.
    pub shard: Option<Shard>,
    /// Test episodes per cell (default `train.eval_episodes`).
    pub episodes: Option<u32>,
    /// `key=value` overrides (`--set`), keys under [`super::PLANNING_KEYS`] except the grid's
    /// own (`planner.tau`, `planner.landmarks`, `planner.sampler`).
    pub overrides: Vec<String>,
    /// The checkpoint's episode (`--checkpoint N`; the latest when `None`).
    pub checkpoint: Option<u64>,
    /// The table's file name in the run folder (`--out`; [`FILE`] when `None`).
    pub out: Option<String>,
}

/// Config keys each cell of the grid sets itself.
const GRID_KEYS: &[&str] = &["planner.tau", "planner.landmarks", "planner.sampler"];

/// Sweep `grid` (or its `options.shard`) over `run`'s learner with `options.episodes` test
/// episodes per cell. Rows already in the output table, or with no shard in any shard table of
/// the run, count as done when they were measured on the same checkpoint with the same number
/// of episodes and the same overrides. `on_cell` sees each cell as it finishes.
pub fn ablate(
    run: &Path,
    grid: &Grid,
    options: &AblateOptions,
    mut on_cell: impl FnMut(&AblationRow),
) -> Result<AblationReport> {
    grid.validate()?;
    let AblateOptions { shard, episodes, ref overrides, checkpoint, ref out } = *options;
    let out = out.as_deref().unwrap_or(FILE);
    super::check_table_name(out)?;
    if let Some(raw) = overrides.iter().find(|raw| GRID_KEYS.contains(&super::override_key(raw))) {
        return Err(Error::input(format!(
            "ablate --set {raw}: the grid sets this key (--taus, --landmarks, --samplers)"
        )));
    }
    let config = super::stage_config(run, "ablate", overrides)?;
    let _locks = lock_run(run, out, shard)?;
    let learner = Learner::open(run, config, checkpoint)?;
    let n = episodes.unwrap_or(learner.config.train.eval_episodes);
    if n == 0 {
        return Err(Error::input("--episodes must be at least 1"));
    }
    let path = table_path(run, out, shard);
    let mut sources = vec![path.clone()];
    if shard.is_none() {
        sources.extend(shard_tables(run, out)?);
    }
    let mut done: Vec<AblationRow> = Vec::new();
    for source in sources.iter().filter(|p| p.exists()) {
        let (found, measured_with) = read_rows(source)?;
        for row in found.into_iter().filter(|_| measured_with == *overrides) {
            let current = row.trained_env_steps == learner.progress.env_steps && row.episodes == n;
            if current && !done.iter().any(|d| d.cell == row.cell) {
                done.push(row);
            }
        }
    }
    let store = learner.replay(run)?;
    let Learner { config, mut env, agent, progress } = learner;
    let mut rows = Vec::new();
    let mut ran = 0;
    // Maps by (landmarks, sampler, seed): the estimates a later τ of the same draw reuses.
    let mut maps: Vec<((u32, Sampler, u64), LandmarkMap)> = Vec::new();
    let metric = env.goal_metric();
    for (i, cell) in grid.cells().into_iter().enumerate() {
        if shard.is_some_and(|s| !s.holds(i)) {
            continue;
        }
        if let Some(row) = done.iter().find(|d| d.cell == cell) {
            rows.push(row.clone());
            continue;
        }
        let mut cfg = config.planner.clone();
        cfg.tau = cell.tau as f64;
        cfg.landmarks = cell.landmarks as usize;
        cfg.candidates = cfg.candidates.max(cfg.landmarks);
        cfg.sampler = cell.sampler;
        let draw = (cell.landmarks, cell.sampler, cell.seed);
        let map = match maps.iter().find(|(key, _)| *key == draw) {
            Some((_, built)) => {
                let (kept, paths) = connect(&built.estimates, &cfg)?;
                LandmarkMap { kept, paths, ..built.clone() }
            }
            None => {
                let built = build_map(
                    &store,
                    agent.as_ref(),
                    &cfg,
                    config.distance,
                    &metric,
                    &mut rng(cell.seed, STREAM_ABLATE_MAP),
                )?;
                maps.push((draw, built.clone()));
                built
            }
        };
        let mut planner = Planner::new(map, &cfg, config.distance, metric.clone(), env.spec().delta);
        let escape = config.train.escape_stuck;
        let (mut successes, mut steps) = (0u32, 0u64);
        for e in 0..u64::from(n) {
            let mut r = rng(cell.seed, STREAM_ABLATE_EPISODES | e);
            let o = planned_test_outcome(env.as_mut(), &mut r, escape, agent.as_ref(), &mut planner)?;
            successes += u32::from(o.success);
            steps += u64::from(o.steps);
        }
        let row = AblationRow {
            cell,
            episodes: n,
            success_rate: f64::from(successes) / f64::from(n),
            mean_steps: steps as f64 / f64::from(n),
            trained_env_steps: progress.env_steps,
        };
        on_cell(&row);
        rows.push(row);
        ran += 1;
        write_rows(&path, &config.env, overrides, &rows)?;
    }
    write_rows(&path, &config.env, overrides, &rows)?;
    Ok(AblationReport { rows, ran, maps_built: maps.len(), path })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Grid {
        Grid {
            taus: vec![2.0, 4.0, 8.0],
            landmarks: vec![10, 20],
            samplers: vec![Sampler::Fps, Sampler::Uniform],
            seeds: vec![1, 2],
        }
    }

    #[test]
    fn shards_partition_the_grid() {
        let cells = grid().cells();
        assert_eq!(cells.len(), 24);
        for count in 1..=5u32 {
            let mut owners = vec![0; cells.len()];
            for index in 1..=count {
                let s = Shard::parse(&format!("{index}/{count}")).unwrap();
                for (i, owner) in owners.iter_mut().enumerate() {
                    if s.holds(i) {
                        *owner += 1;
                    }
                }
            }
            assert!(owners.iter().all(|&o| o == 1), "{count} shards: {owners:?}");
        }
        for bad in ["0/2", "3/2", "2", "a/b", "1/0"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn grids_are_checked() {
        assert!(grid().validate().is_ok());
        for broken in [
            Grid { taus: vec![], ..grid() },
            Grid { taus: vec![f32::NAN], ..grid() },
            Grid { taus: vec![-1.0], ..grid() },
            Grid { landmarks: vec![1], ..grid() },
            Grid { seeds: vec![], ..grid() },
        ] {
            assert!(matches!(broken.validate(), Err(Error::Input(_))), "{broken:?}");
        }
    }

    #[test]
    fn tables_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(FILE);
        let rows: Vec<AblationRow> = grid()
            .cells()
            .into_iter()
            .enumerate()
            .map(|(i, cell)| AblationRow {
                cell,
                episodes: 5,
                success_rate: i as f64 / 24.0,
                mean_steps: 10.0 + i as f64,
                trained_env_steps: 1234,
            })
            .collect();
        write_rows(&path, "reach2d", &["planner.min_edge=1".to_string()], &rows).unwrap();
        assert_eq!(read_rows(&path).unwrap(), (rows, vec!["planner.min_edge=1".to_string()]));
        std::fs::write(&path, b"not parquet").unwrap();
        assert!(matches!(read_rows(&path), Err(Error::Table { .. })));
    }
}
