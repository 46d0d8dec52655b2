//! The map tables (docs/DESIGN.md §7) in a map folder (`RUN/map/` for `build-map`, `RUN/maps/ckpt-N/`
//! for the trainer's stage maps): `landmarks.parquet` (the landmarks and
//! where they came from), `edges.parquet` (all `k²` network estimates and whether each survived
//! the τ clip) and `distances.parquet` (shortest paths over the kept edges, with next hops).
//!
//! Every file carries `landmark.env`, `obs_dim`, `goal_dim`, `k` and the planner settings the
//! map was built with (`tau`, `sampler`, `shortest_path`, ...). [`read_map`] rebuilds a
//! [`LandmarkMap`] from the landmarks and edges and recomputes the shortest paths.
use std::path::{Path, PathBuf};

use arrow::array::{Array, BooleanArray, Float32Array, UInt32Array, UInt64Array};
use arrow::datatypes::{DataType, Float32Type, UInt32Type, UInt64Type};

use super::config::{PlannerConfig, Sampler, ShortestPathKind};
use crate::error::{Error, Result};
use crate::table::{self, ColumnType, Columns, TableFile, TableMeta, vector_array};

use super::graph::Weights;
use super::planner::{LandmarkMap, shortest_path_method};

/// Schema version of `landmarks.parquet`.
pub const LANDMARKS_SCHEMA: &str = "landmarks/1";
/// Schema version of `edges.parquet`.
pub const EDGES_SCHEMA: &str = "edges/1";
/// Schema version of `distances.parquet`.
pub const DISTANCES_SCHEMA: &str = "distances/1";

const LANDMARKS_FILE: &str = "landmarks.parquet";
const EDGES_FILE: &str = "edges.parquet";
const DISTANCES_FILE: &str = "distances.parquet";

/// `DIR/landmarks.parquet` of the map folder `DIR`.
pub fn landmarks_path(dir: &Path) -> PathBuf {
    dir.join(LANDMARKS_FILE)
}

/// `DIR/edges.parquet` of the map folder `DIR`.
pub fn edges_path(dir: &Path) -> PathBuf {
    dir.join(EDGES_FILE)
}

/// `DIR/distances.parquet` of the map folder `DIR`.
pub fn distances_path(dir: &Path) -> PathBuf {
    dir.join(DISTANCES_FILE)
}

/// The name of a sampler in tables and flags (`fps`, `uniform`).
pub fn sampler_name(s: Sampler) -> &'static str {
    match s {
        Sampler::Fps => "fps",
        Sampler::Uniform => "uniform",
    }
}

fn shortest_path_name(s: ShortestPathKind) -> &'static str {
    match s {
        ShortestPathKind::Exact => "exact",
        ShortestPathKind::Soft => "soft",
    }
}

/// Parse a sampler name as the `--sampler` flag and the tables spell it (`fps`, `uniform`).
pub fn parse_sampler(s: &str) -> Result<Sampler> {
    match s {
        "fps" => Ok(Sampler::Fps),
        "uniform" => Ok(Sampler::Uniform),
        other => Err(Error::input(format!("unknown sampler `{other}`; expected fps or uniform"))),
    }
}

/// The checkpoint a map was built from: its learner measured the edges, and the replay it
/// covered gave the landmarks. Recorded in every map table (`checkpoint_episode`,
/// `checkpoint_env_steps`), so a map older than the run's learner is recognised.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MapCheckpoint {
    /// Training episodes of the checkpoint.
    pub episode: u64,
    /// Training env steps of the checkpoint.
    pub env_steps: u64,
}

fn meta(
    schema: &str,
    env_name: &str,
    map: &LandmarkMap,
    cfg: &PlannerConfig,
    from: MapCheckpoint,
) -> TableMeta {
    TableMeta::new(schema, env_name)
        .with("checkpoint_episode", from.episode)
        .with("checkpoint_env_steps", from.env_steps)
        .with("obs_dim", map.obs_dim)
        .with("goal_dim", map.goal_dim)
        .with("k", map.k)
        .with("tau", cfg.tau)
        .with("sampler", sampler_name(cfg.sampler))
        .with("candidates", cfg.candidates)
        .with("best_incoming", cfg.best_incoming)
        .with("min_edge", cfg.min_edge)
        .with("shortest_path", shortest_path_name(cfg.shortest_path))
        .with("soft_rounds", cfg.soft_rounds)
        .with("soft_temperature", cfg.soft_temperature)
}

fn u32_index(i: usize) -> u32 {
    u32::try_from(i).expect("landmark index fits in u32")
}

/// Write the three map tables of `map` (built with `cfg` on env `env_name` from the checkpoint
/// `from`) into folder `dir` (`RUN/map/` for `build-map`, see `run::map_dir`), each atomically
/// replacing any older file.
pub fn write_map(
    dir: &Path,
    env_name: &str,
    map: &LandmarkMap,
    cfg: &PlannerConfig,
    from: MapCheckpoint,
) -> Result<()> {
    let k = map.k;
    let landmarks = Columns::new()
        .with("landmark", UInt32Array::from_iter_values((0..k).map(u32_index)))
        .with("obs", vector_array(&map.obs, map.obs_dim))
        .with("achieved_goal", vector_array(&map.goals, map.goal_dim))
        .with("episode", UInt64Array::from_iter_values(map.sources.iter().map(|s| s.0)))
        .with("t", UInt32Array::from_iter_values(map.sources.iter().map(|s| s.1)))
        .batch("the landmarks table")?;

    let pairs = || (0..k).flat_map(move |i| (0..k).map(move |j| (i, j)));
    let pair_columns = || {
        Columns::new()
            .with("src", UInt32Array::from_iter_values(pairs().map(|(i, _)| u32_index(i))))
            .with("dst", UInt32Array::from_iter_values(pairs().map(|(_, j)| u32_index(j))))
    };
    let edges = pair_columns()
        .with("distance", Float32Array::from_iter_values(pairs().map(|(i, j)| map.estimates.get(i, j))))
        .with("kept", BooleanArray::from_iter(pairs().map(|(i, j)| Some(map.kept.get(i, j).is_finite()))))
        .batch("the edges table")?;

    let distances = pair_columns()
        .with("distance", Float32Array::from_iter_values(pairs().map(|(i, j)| map.paths.distance(i, j))))
        .with_nullable(
            "next_hop",
            UInt32Array::from_iter(pairs().map(|(i, j)| map.paths.next_hop(i, j).map(u32_index))),
        )
        .batch("the distances table")?;

    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let path = |name: &str| dir.join(name);
    let meta = |schema| meta(schema, env_name, map, cfg, from);
    table::write_table(&path(LANDMARKS_FILE), &landmarks, &meta(LANDMARKS_SCHEMA))?;
    table::write_table(&path(EDGES_FILE), &edges, &meta(EDGES_SCHEMA))?;
    table::write_table(&path(DISTANCES_FILE), &distances, &meta(DISTANCES_SCHEMA))?;
    Ok(())
}

fn open(path: &Path, schema: &str) -> Result<TableFile> {
    if !path.exists() {
        return Err(Error::input(format!(
            "{} does not exist; run `build-map --run RUN` first",
            path.display()
        )));
    }
    TableFile::open(path, schema)
}

/// `cfg` with the map settings recorded in `DIR/landmarks.parquet` (landmarks, candidates,
/// tau, sampler, best_incoming, min_edge, shortest_path and its soft parameters): the settings a planner
/// over that map should use.
pub fn map_planner_config(dir: &Path, cfg: &PlannerConfig) -> Result<PlannerConfig> {
    let file = open(&landmarks_path(dir), LANDMARKS_SCHEMA)?;
    let mut out = cfg.clone();
    out.landmarks = file.meta_parse("k")?;
    out.candidates = file.meta_parse("candidates")?;
    out.tau = file.meta_parse("tau")?;
    out.sampler =
        parse_sampler(file.meta_str("sampler")?).map_err(|e| Error::table(file.path(), e.to_string()))?;
    out.best_incoming = file.meta_parse("best_incoming")?;
    out.min_edge = file.meta_parse("min_edge")?;
    out.shortest_path = match file.meta_str("shortest_path")? {
        "exact" => ShortestPathKind::Exact,
        "soft" => ShortestPathKind::Soft,
        other => return Err(Error::table(file.path(), format!("unknown shortest_path `{other}`"))),
    };
    out.soft_rounds = file.meta_parse("soft_rounds")?;
    out.soft_temperature = file.meta_parse("soft_temperature")?;
    Ok(out)
}

/// The checkpoint the map in `dir` was built from, as its landmarks table records it (`None` for a
/// map written before maps recorded it).
pub fn map_checkpoint(dir: &Path) -> Result<Option<MapCheckpoint>> {
    let file = open(&landmarks_path(dir), LANDMARKS_SCHEMA)?;
    if file.meta().get("checkpoint_episode").is_none() {
        return Ok(None);
    }
    Ok(Some(MapCheckpoint {
        episode: file.meta_parse("checkpoint_episode")?,
        env_steps: file.meta_parse("checkpoint_env_steps")?,
    }))
}

/// Check that a pair table holds every `(src, dst)` of `0..k` exactly once; returns each row's
/// row-major position `src · k + dst`.
fn pair_positions(path: &Path, src: &[u32], dst: &[u32], k: usize) -> Result<Vec<usize>> {
    if src.len() != k * k {
        return Err(Error::table(path, format!("holds {} rows, expected {k}² = {}", src.len(), k * k)));
    }
    let mut seen = vec![false; k * k];
    let mut out = Vec::with_capacity(k * k);
    for (row, (&s, &d)) in src.iter().zip(dst).enumerate() {
        let (s, d) = (s as usize, d as usize);
        if s >= k || d >= k {
            return Err(Error::table(path, format!("row {row}: pair ({s}, {d}) is outside 0..{k}")));
        }
        let p = s * k + d;
        if std::mem::replace(&mut seen[p], true) {
            return Err(Error::table(path, format!("row {row}: pair ({s}, {d}) appears twice")));
        }
        out.push(p);
    }
    Ok(out)
}

fn no_nan(path: &Path, column: &str, values: &[f32]) -> Result<()> {
    match values.iter().position(|v| v.is_nan()) {
        None => Ok(()),
        Some(row) => {
            Err(Error::NonFinite(format!("column `{column}` of {} holds NaN at row {row}", path.display())))
        }
    }
}

/// Read the map in folder `dir`: landmarks and edge estimates from the tables, the kept
/// graph from the `kept` flags, shortest paths recomputed with `cfg`'s method (see
/// [`map_planner_config`] for the settings the map was built with). The three files must agree
/// on `k` and the shapes, hold landmark ids `0..k` and all `k²` pairs. A missing file is an
/// [`Error::Input`] asking to run `build-map` first.
pub fn read_map(dir: &Path, cfg: &PlannerConfig) -> Result<LandmarkMap> {
    let lpath = landmarks_path(dir);
    let file = open(&lpath, LANDMARKS_SCHEMA)?;
    let (env_name, od, gd, k) = (
        file.meta().env().to_string(),
        file.meta_parse::<usize>("obs_dim")?,
        file.meta_parse::<usize>("goal_dim")?,
        file.meta_parse::<usize>("k")?,
    );
    let t = file.read(&[
        ("landmark", ColumnType::Exact(DataType::UInt32)),
        ("obs", ColumnType::vector(od)),
        ("achieved_goal", ColumnType::vector(gd)),
        ("episode", ColumnType::Exact(DataType::UInt64)),
        ("t", ColumnType::Exact(DataType::UInt32)),
    ])?;
    let ids = t.primitive::<UInt32Type>("landmark")?;
    if ids.len() != k || ids.iter().enumerate().any(|(i, &id)| id as usize != i) {
        return Err(Error::table(&lpath, format!("landmark ids are not 0..{k} in order")));
    }
    let obs = t.vectors("obs", od)?;
    let goals = t.vectors("achieved_goal", gd)?;
    let sources =
        t.primitive::<UInt64Type>("episode")?.into_iter().zip(t.primitive::<UInt32Type>("t")?).collect();

    let check_same = |f: &TableFile| -> Result<()> {
        if f.meta().env() != env_name
            || f.meta_parse::<usize>("k")? != k
            || f.meta_parse::<usize>("obs_dim")? != od
            || f.meta_parse::<usize>("goal_dim")? != gd
        {
            return Err(Error::table(
                f.path(),
                format!("does not match {} (env, k, obs_dim or goal_dim differ)", lpath.display()),
            ));
        }
        Ok(())
    };

    let epath = edges_path(dir);
    let file = open(&epath, EDGES_SCHEMA)?;
    check_same(&file)?;
    let t = file.read(&[
        ("src", ColumnType::Exact(DataType::UInt32)),
        ("dst", ColumnType::Exact(DataType::UInt32)),
        ("distance", ColumnType::Exact(DataType::Float32)),
        ("kept", ColumnType::Exact(DataType::Boolean)),
    ])?;
    let pos =
        pair_positions(&epath, &t.primitive::<UInt32Type>("src")?, &t.primitive::<UInt32Type>("dst")?, k)?;
    let dist = t.primitive::<Float32Type>("distance")?;
    no_nan(&epath, "distance", &dist)?;
    let kept_flags = t.bools("kept")?;
    let mut est = vec![0.0; k * k];
    let mut kept = vec![f32::INFINITY; k * k];
    for (row, &p) in pos.iter().enumerate() {
        est[p] = dist[row];
        if kept_flags[row] {
            kept[p] = dist[row];
        }
    }
    let estimates = Weights::from_row_major(k, &est)?;
    // Kept edges weigh at least `min_edge`, as `connect` built them.
    let kept = Weights::from_row_major(k, &kept)?.with_floor(cfg.min_edge as f32);

    let dpath = distances_path(dir);
    let file = open(&dpath, DISTANCES_SCHEMA)?;
    check_same(&file)?;
    let t = file.read(&[
        ("src", ColumnType::Exact(DataType::UInt32)),
        ("dst", ColumnType::Exact(DataType::UInt32)),
        ("distance", ColumnType::Exact(DataType::Float32)),
        ("next_hop", ColumnType::Exact(DataType::UInt32)),
    ])?;
    pair_positions(&dpath, &t.primitive::<UInt32Type>("src")?, &t.primitive::<UInt32Type>("dst")?, k)?;
    let column = t.column("distance")?;
    let values = column
        .as_any()
        .downcast_ref::<Float32Array>()
        .ok_or_else(|| Error::table(&dpath, "column `distance` is not Float32"))?;
    if values.null_count() > 0 {
        return Err(Error::table(&dpath, "column `distance` holds null values"));
    }
    no_nan(&dpath, "distance", values.values())?;

    let paths = kept.shortest_paths(shortest_path_method(cfg));
    Ok(LandmarkMap { k, obs_dim: od, goal_dim: gd, obs, goals, sources, estimates, kept, paths })
}
