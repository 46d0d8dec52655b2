//! The replay table (docs/DESIGN.md §7) on disk: one row per transition, in append-only shards
//! `RUN/replay/part-NNNNN.parquet`.
//!
//! Columns: `episode` u64, `t` u32, `obs`, `achieved_goal`, `desired_goal` (vectors), `action`
//! (vector, or `Int32` for discrete actions), `reward` f32, `next_obs`, `next_achieved_goal`
//! (vectors), `is_success` bool. File metadata: `landmark.schema` = [`REPLAY_SCHEMA`],
//! `landmark.env`, `obs_dim`, `goal_dim`, `action_dim`, `action_space` (`discrete` or
//! `continuous`).
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow::array::{ArrayRef, BooleanArray, Float32Array, Int32Array, UInt32Array, UInt64Array};
use arrow::datatypes::{DataType, Field, Int32Type, Schema, UInt32Type, UInt64Type};
use arrow::record_batch::RecordBatch;

use crate::error::{Error, Result};
use crate::table::{self, ColumnType, TableFile, TableMeta, WriteMode};

use super::{ActionKind, Actions, Episode, ReplaySpec};

/// The schema version of replay shards.
pub const REPLAY_SCHEMA: &str = "replay/1";

const SHARD_PREFIX: &str = "part-";
const SHARD_SUFFIX: &str = ".parquet";

/// The replay folder of a run: `RUN/replay`.
pub fn replay_dir(run: &Path) -> PathBuf {
    run.join("replay")
}

/// The path of shard `index` in replay folder `dir`: `dir/part-NNNNN.parquet`.
pub fn shard_path(dir: &Path, index: u32) -> PathBuf {
    dir.join(format!("{SHARD_PREFIX}{index:05}{SHARD_SUFFIX}"))
}

fn shard_index(name: &str) -> Option<u32> {
    let digits = name.strip_prefix(SHARD_PREFIX)?.strip_suffix(SHARD_SUFFIX)?;
    if digits.len() < 5 || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.parse().ok()
}

/// The shards in `dir` as `(index, path)`, by increasing index; an absent folder has none.
/// Other files (including `*.tmp` left by an interrupted write) are ignored.
pub fn list_shards(dir: &Path) -> Result<Vec<(u32, PathBuf)>> {
    let entries = match std::fs::read_dir(dir) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(Error::io(dir, e)),
    };
    let mut shards = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| Error::io(dir, e))?;
        if let Some(index) = entry.file_name().to_str().and_then(shard_index) {
            shards.push((index, entry.path()));
        }
    }
    shards.sort();
    Ok(shards)
}

fn action_type(action: ActionKind) -> ColumnType {
    match action {
        ActionKind::Discrete { .. } => ColumnType::Exact(DataType::Int32),
        ActionKind::Continuous { dim } => ColumnType::vector(dim),
    }
}

fn columns(spec: &ReplaySpec) -> Vec<(&'static str, ColumnType)> {
    vec![
        ("episode", ColumnType::Exact(DataType::UInt64)),
        ("t", ColumnType::Exact(DataType::UInt32)),
        ("obs", ColumnType::vector(spec.obs_dim)),
        ("achieved_goal", ColumnType::vector(spec.goal_dim)),
        ("desired_goal", ColumnType::vector(spec.goal_dim)),
        ("action", action_type(spec.action)),
        ("reward", ColumnType::Exact(DataType::Float32)),
        ("next_obs", ColumnType::vector(spec.obs_dim)),
        ("next_achieved_goal", ColumnType::vector(spec.goal_dim)),
        ("is_success", ColumnType::Exact(DataType::Boolean)),
    ]
    .into_iter()
    .chain(spec.subgoals.then(|| ("subgoal", ColumnType::vector(spec.goal_dim))))
    .collect()
}

fn arrow_schema(spec: &ReplaySpec) -> Schema {
    let action = match spec.action {
        ActionKind::Discrete { .. } => Field::new("action", DataType::Int32, false),
        ActionKind::Continuous { dim } => table::vector_field("action", dim),
    };
    let subgoal = spec.subgoals.then(|| table::vector_field("subgoal", spec.goal_dim));
    let fields: Vec<Field> = vec![
        Field::new("episode", DataType::UInt64, false),
        Field::new("t", DataType::UInt32, false),
        table::vector_field("obs", spec.obs_dim),
        table::vector_field("achieved_goal", spec.goal_dim),
        table::vector_field("desired_goal", spec.goal_dim),
        action,
        Field::new("reward", DataType::Float32, false),
        table::vector_field("next_obs", spec.obs_dim),
        table::vector_field("next_achieved_goal", spec.goal_dim),
        Field::new("is_success", DataType::Boolean, false),
    ];
    Schema::new(fields.into_iter().chain(subgoal).collect::<Vec<_>>())
}

fn meta(spec: &ReplaySpec) -> TableMeta {
    let mut meta = TableMeta::new(REPLAY_SCHEMA, &spec.env)
        .with("obs_dim", spec.obs_dim)
        .with("goal_dim", spec.goal_dim)
        .with("action_dim", spec.action.dim())
        .with("action_space", spec.action.name());
    // Only where they are recorded: every other replay's shards stay as they were.
    if spec.subgoals {
        meta.insert("subgoals", true);
    }
    meta
}

/// The record batch of `episodes`, one row per transition in episode order.
fn to_batch(spec: &ReplaySpec, episodes: &[&Episode]) -> Result<RecordBatch> {
    let (od, gd) = (spec.obs_dim, spec.goal_dim);
    let rows: usize = episodes.iter().map(|e| e.len()).sum();
    let mut episode = Vec::with_capacity(rows);
    let mut t = Vec::with_capacity(rows);
    let mut obs = Vec::with_capacity(rows * od);
    let mut next_obs = Vec::with_capacity(rows * od);
    let mut ag = Vec::with_capacity(rows * gd);
    let mut next_ag = Vec::with_capacity(rows * gd);
    let mut dg = Vec::with_capacity(rows * gd);
    let mut discrete = Vec::new();
    let mut continuous = Vec::new();
    let mut reward = Vec::with_capacity(rows);
    let mut success = Vec::with_capacity(rows);
    let mut subgoals = Vec::new();
    let mut ids = HashSet::new();
    for e in episodes {
        e.validate(spec)?;
        if !ids.insert(e.id) {
            return Err(Error::input(format!("episode {} appears twice in one shard", e.id)));
        }
        let n = e.len();
        let steps = u32::try_from(n).map_err(|_| Error::input(format!("episode {} is too long", e.id)))?;
        episode.extend(std::iter::repeat_n(e.id, n));
        t.extend(0..steps);
        // Rows t and t + 1 of the (T + 1)-row arrays are a transition's before and after.
        obs.extend_from_slice(&e.obs[..n * od]);
        next_obs.extend_from_slice(&e.obs[od..]);
        ag.extend_from_slice(&e.achieved_goal[..n * gd]);
        next_ag.extend_from_slice(&e.achieved_goal[gd..]);
        dg.extend_from_slice(&e.desired_goal);
        match &e.actions {
            Actions::Discrete(a) => discrete.extend_from_slice(a),
            Actions::Continuous(a) => continuous.extend_from_slice(a),
        }
        reward.extend_from_slice(&e.reward);
        success.extend_from_slice(&e.is_success);
        subgoals.extend_from_slice(e.subgoals.as_deref().unwrap_or_default());
    }
    let action: ArrayRef = match spec.action {
        ActionKind::Discrete { .. } => Arc::new(Int32Array::from(discrete)),
        ActionKind::Continuous { dim } => Arc::new(table::vector_array(&continuous, dim)),
    };
    let mut arrays: Vec<ArrayRef> = vec![
        Arc::new(UInt64Array::from(episode)),
        Arc::new(UInt32Array::from(t)),
        Arc::new(table::vector_array(&obs, od)),
        Arc::new(table::vector_array(&ag, gd)),
        Arc::new(table::vector_array(&dg, gd)),
        action,
        Arc::new(Float32Array::from(reward)),
        Arc::new(table::vector_array(&next_obs, od)),
        Arc::new(table::vector_array(&next_ag, gd)),
        Arc::new(BooleanArray::from(success)),
    ];
    if spec.subgoals {
        arrays.push(Arc::new(table::vector_array(&subgoals, gd)));
    }
    RecordBatch::try_new(Arc::new(arrow_schema(spec)), arrays)
        .map_err(|e| Error::caused("cannot assemble replay batch", e))
}

/// Write `episodes` (validated against `spec`; ids unique) as one new shard at `path`.
/// Refuses to overwrite an existing file: shards are never rewritten.
pub fn write_shard<'a>(
    path: &Path,
    spec: &ReplaySpec,
    episodes: impl IntoIterator<Item = &'a Episode>,
) -> Result<()> {
    let episodes: Vec<&Episode> = episodes.into_iter().collect();
    let batch = to_batch(spec, &episodes)?;
    table::write_table_with(path, &batch, &meta(spec), WriteMode::CreateNew)?;
    Ok(())
}

fn spec_of(file: &TableFile) -> Result<ReplaySpec> {
    let positive = |key: &str| -> Result<usize> {
        let v: usize = file.meta_parse(key)?;
        if v == 0 {
            return Err(Error::table(file.path(), format!("file metadata `{key}` must be positive")));
        }
        Ok(v)
    };
    let action_dim = positive("action_dim")?;
    let action = match file.meta_str("action_space")? {
        "discrete" => ActionKind::Discrete { n: action_dim },
        "continuous" => ActionKind::Continuous { dim: action_dim },
        other => {
            return Err(Error::table(
                file.path(),
                format!("file metadata `action_space` = `{other}`, expected `discrete` or `continuous`"),
            ));
        }
    };
    // Shards written before subgoals existed have no such key: they record none.
    let subgoals = match file.meta().get("subgoals") {
        None | Some("false") => false,
        Some("true") => true,
        Some(other) => {
            return Err(Error::table(
                file.path(),
                format!("file metadata `subgoals` = `{other}`, expected `true` or `false`"),
            ));
        }
    };
    Ok(ReplaySpec {
        env: file.meta().env().to_string(),
        obs_dim: positive("obs_dim")?,
        goal_dim: positive("goal_dim")?,
        action,
        subgoals,
    })
}

/// The replay shape a shard declares in its metadata, without reading its rows.
pub fn read_shard_spec(path: &Path) -> Result<ReplaySpec> {
    spec_of(&TableFile::open(path, REPLAY_SCHEMA)?)
}

fn same_bits(a: &[f32], b: &[f32]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// Read one shard: check its metadata, column types and values, and rebuild its episodes
/// exactly, in order of first appearance. Rows of an episode may come in any order, but their
/// `t` must be exactly `0..T` and consecutive rows must agree (`next_obs` of `t` is `obs` of
/// `t + 1`, likewise achieved goals); anything else is an [`Error::Table`].
pub fn read_shard(path: &Path) -> Result<(ReplaySpec, Vec<Episode>)> {
    let file = TableFile::open(path, REPLAY_SCHEMA)?;
    let spec = spec_of(&file)?;
    let table = file.read(&columns(&spec))?;
    let (od, gd) = (spec.obs_dim, spec.goal_dim);
    let ids = table.primitive::<UInt64Type>("episode")?;
    let ts = table.primitive::<UInt32Type>("t")?;
    let obs = table.vectors("obs", od)?;
    let ag = table.vectors("achieved_goal", gd)?;
    let dg = table.vectors("desired_goal", gd)?;
    let next_obs = table.vectors("next_obs", od)?;
    let next_ag = table.vectors("next_achieved_goal", gd)?;
    let reward = table.finite_f32("reward")?;
    let success = table.bools("is_success")?;
    let subgoals = if spec.subgoals { Some(table.vectors("subgoal", gd)?) } else { None };
    let actions = match spec.action {
        ActionKind::Discrete { n } => {
            let a = table.primitive::<Int32Type>("action")?;
            if let Some(r) = a.iter().position(|&x| x < 0 || x as usize >= n) {
                return Err(Error::table(path, format!("row {r}: discrete action {} outside 0..{n}", a[r])));
            }
            Actions::Discrete(a)
        }
        ActionKind::Continuous { dim } => Actions::Continuous(table.vectors("action", dim)?),
    };
    let adim = spec.action.dim();

    // Group rows by episode (first appearance order), then by t; sort is stable and linear on
    // the already ordered files we write.
    let mut rank: HashMap<u64, usize> = HashMap::new();
    let keys: Vec<(usize, u32)> = ids
        .iter()
        .zip(&ts)
        .map(|(&id, &t)| {
            let next = rank.len();
            (*rank.entry(id).or_insert(next), t)
        })
        .collect();
    let mut rows: Vec<usize> = (0..ids.len()).collect();
    rows.sort_by_key(|&r| keys[r]);

    let mut episodes = Vec::with_capacity(rank.len());
    let mut start = 0;
    while start < rows.len() {
        let id = ids[rows[start]];
        let end = start + rows[start..].iter().take_while(|&&r| ids[r] == id).count();
        let run = &rows[start..end];
        for (k, &r) in run.iter().enumerate() {
            if ts[r] as usize != k {
                let what = if k > 0 && ts[r] == ts[run[k - 1]] { "duplicate" } else { "missing" };
                let at = if what == "duplicate" { ts[r] as usize } else { k };
                return Err(Error::table(path, format!("episode {id}: {what} step t = {at}")));
            }
        }
        let len = run.len();
        let mut e = Episode {
            id,
            obs_dim: od,
            goal_dim: gd,
            obs: Vec::with_capacity((len + 1) * od),
            achieved_goal: Vec::with_capacity((len + 1) * gd),
            desired_goal: Vec::with_capacity(len * gd),
            actions: match &actions {
                Actions::Discrete(_) => Actions::Discrete(Vec::with_capacity(len)),
                Actions::Continuous(_) => Actions::Continuous(Vec::with_capacity(len * adim)),
            },
            reward: Vec::with_capacity(len),
            is_success: Vec::with_capacity(len),
            subgoals: subgoals.as_ref().map(|_| Vec::with_capacity(len * gd)),
        };
        for (k, &r) in run.iter().enumerate() {
            if k > 0 {
                let p = run[k - 1];
                if !same_bits(&next_obs[p * od..(p + 1) * od], &obs[r * od..(r + 1) * od])
                    || !same_bits(&next_ag[p * gd..(p + 1) * gd], &ag[r * gd..(r + 1) * gd])
                {
                    return Err(Error::table(
                        path,
                        format!(
                            "episode {id}: next_obs/next_achieved_goal of t = {} differ from t = {k}",
                            k - 1
                        ),
                    ));
                }
            }
            e.obs.extend_from_slice(&obs[r * od..(r + 1) * od]);
            e.achieved_goal.extend_from_slice(&ag[r * gd..(r + 1) * gd]);
            e.desired_goal.extend_from_slice(&dg[r * gd..(r + 1) * gd]);
            match (&mut e.actions, &actions) {
                (Actions::Discrete(dst), Actions::Discrete(src)) => dst.push(src[r]),
                (Actions::Continuous(dst), Actions::Continuous(src)) => {
                    dst.extend_from_slice(&src[r * adim..(r + 1) * adim]);
                }
                _ => unreachable!("one action kind per shard"),
            }
            e.reward.push(reward[r]);
            e.is_success.push(success[r]);
            if let (Some(dst), Some(src)) = (&mut e.subgoals, &subgoals) {
                dst.extend_from_slice(&src[r * gd..(r + 1) * gd]);
            }
        }
        let last = run[len - 1];
        e.obs.extend_from_slice(&next_obs[last * od..(last + 1) * od]);
        e.achieved_goal.extend_from_slice(&next_ag[last * gd..(last + 1) * gd]);
        e.validate(&spec).map_err(|err| Error::table(path, err.to_string()))?;
        episodes.push(e);
        start = end;
    }
    Ok((spec, episodes))
}

/// Read every shard of replay folder `dir` in index order. All shards must declare the same
/// shape, and an episode id may appear in one shard only. A folder without shards is an
/// [`Error::Table`].
pub fn read_replay(dir: &Path) -> Result<(ReplaySpec, Vec<Episode>)> {
    let shards = list_shards(dir)?;
    if shards.is_empty() {
        return Err(Error::table(dir, "no replay shards (part-NNNNN.parquet)"));
    }
    let mut spec: Option<(ReplaySpec, PathBuf)> = None;
    let mut seen: HashMap<u64, PathBuf> = HashMap::new();
    let mut all = Vec::new();
    for (_, path) in shards {
        let (s, episodes) = read_shard(&path)?;
        match &spec {
            None => spec = Some((s, path.clone())),
            Some((first, first_path)) if *first != s => {
                return Err(Error::table(
                    &path,
                    format!(
                        "holds {}, but {} holds {}",
                        s.describe(),
                        first_path.display(),
                        first.describe()
                    ),
                ));
            }
            Some(_) => {}
        }
        for e in &episodes {
            if let Some(other) = seen.insert(e.id, path.clone()) {
                return Err(Error::table(
                    &path,
                    format!("episode {} also appears in {}", e.id, other.display()),
                ));
            }
        }
        all.extend(episodes);
    }
    Ok((spec.expect("at least one shard").0, all))
}

/// Appends shards to a replay folder, each under the next free index.
#[derive(Debug)]
pub struct ReplayWriter {
    dir: PathBuf,
    spec: ReplaySpec,
    next: u32,
}

impl ReplayWriter {
    /// A writer for replay folder `dir` (created if absent). Existing shards must declare
    /// `spec` ([`Error::Table`] otherwise); new ones are numbered after the highest present.
    pub fn open(dir: &Path, spec: ReplaySpec) -> Result<Self> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        let shards = list_shards(dir)?;
        for (_, path) in &shards {
            let found = read_shard_spec(path)?;
            if found != spec {
                return Err(Error::table(
                    path,
                    format!("holds {}, cannot append {}", found.describe(), spec.describe()),
                ));
            }
        }
        let next = match shards.last() {
            None => 0,
            Some((i, path)) => {
                i.checked_add(1).ok_or_else(|| Error::table(path, "no shard index left after this one"))?
            }
        };
        Ok(ReplayWriter { dir: dir.to_path_buf(), spec, next })
    }

    /// The replay folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The shape every shard has.
    pub fn spec(&self) -> &ReplaySpec {
        &self.spec
    }

    /// The index the next shard will get.
    pub fn next_index(&self) -> u32 {
        self.next
    }

    /// Write `episodes` as the next shard and return its path; nothing is written (and `None`
    /// returned) when there are no episodes.
    pub fn write<'a>(&mut self, episodes: impl IntoIterator<Item = &'a Episode>) -> Result<Option<PathBuf>> {
        let episodes: Vec<&Episode> = episodes.into_iter().collect();
        if episodes.is_empty() {
            return Ok(None);
        }
        let path = shard_path(&self.dir, self.next);
        write_shard(&path, &self.spec, episodes)?;
        self.next += 1;
        Ok(Some(path))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::replay::testutil::{Line, coded_episode, line_spec};
    use crate::replay::{HerConfig, HerSampler, ReplayStore};
    use crate::rng::rng;

    fn continuous_spec() -> ReplaySpec {
        ReplaySpec {
            env: "plane".into(),
            obs_dim: 4,
            goal_dim: 2,
            action: ActionKind::Continuous { dim: 3 },
            subgoals: false,
        }
    }

    fn bits(e: &Episode) -> Vec<u32> {
        let actions: Vec<u32> = match &e.actions {
            Actions::Discrete(a) => a.iter().map(|&x| x as u32).collect(),
            Actions::Continuous(a) => a.iter().map(|x| x.to_bits()).collect(),
        };
        [&e.obs, &e.achieved_goal, &e.desired_goal, &e.reward]
            .into_iter()
            .flat_map(|v| v.iter().map(|x| x.to_bits()))
            .chain(actions)
            .collect()
    }

    fn assert_exact(a: &[Episode], b: &[Episode]) {
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(b) {
            assert_eq!(x, y);
            assert_eq!(bits(x), bits(y), "episode {} differs in bits", x.id);
        }
    }

    fn round_trip(spec: &ReplaySpec) {
        let dir = tempfile::tempdir().unwrap();
        let mut episodes: Vec<Episode> =
            [3, 1, 17, 8].iter().enumerate().map(|(i, &n)| coded_episode(i as u64 * 5, n, spec)).collect();
        // Values that a lossy path would change: -0.0, subnormals, extremes.
        episodes[0].obs[1] = -0.0;
        episodes[0].reward[0] = f32::from_bits(1);
        episodes[2].achieved_goal[3] = f32::MAX;
        let mut w = ReplayWriter::open(dir.path(), spec.clone()).unwrap();
        let p0 = w.write(&episodes[..2]).unwrap().unwrap();
        let p1 = w.write(&episodes[2..]).unwrap().unwrap();
        assert_eq!(p0, dir.path().join("part-00000.parquet"));
        assert_eq!(p1, dir.path().join("part-00001.parquet"));
        let (back_spec, back) = read_replay(dir.path()).unwrap();
        assert_eq!(&back_spec, spec);
        assert_exact(&episodes, &back);
    }

    #[test]
    fn round_trip_is_exact_for_discrete_actions() {
        round_trip(&line_spec());
    }

    #[test]
    fn round_trip_is_exact_for_continuous_actions() {
        round_trip(&continuous_spec());
    }

    #[test]
    fn subgoals_round_trip_where_recorded_and_nowhere_else() {
        let spec = ReplaySpec { subgoals: true, ..continuous_spec() };
        round_trip(&spec);
        let dir = tempfile::tempdir().unwrap();
        let path = shard_path(dir.path(), 0);
        write_shard(&path, &spec, &[coded_episode(1, 4, &spec)]).unwrap();
        let file = TableFile::open(&path, REPLAY_SCHEMA).unwrap();
        assert_eq!(file.meta().get("subgoals"), Some("true"));
        // A replay without them: no column, no key, so its shards are as they always were.
        let plain = continuous_spec();
        let other = shard_path(dir.path(), 1);
        write_shard(&other, &plain, &[coded_episode(2, 4, &plain)]).unwrap();
        let file = TableFile::open(&other, REPLAY_SCHEMA).unwrap();
        assert_eq!(file.meta().get("subgoals"), None);
        assert!(file.read(&[("subgoal", ColumnType::vector(2))]).is_err(), "no subgoal column");
        // Episodes must match their replay: with subgoals where it records them, none elsewhere.
        let err = write_shard(&shard_path(dir.path(), 2), &spec, &[coded_episode(3, 4, &plain)]).unwrap_err();
        assert!(err.to_string().contains("has no subgoals"), "{err}");
        let err = write_shard(&shard_path(dir.path(), 3), &plain, &[coded_episode(4, 4, &spec)]).unwrap_err();
        assert!(err.to_string().contains("has subgoals"), "{err}");
        let mut short = coded_episode(5, 4, &spec);
        short.subgoals.as_mut().unwrap().pop();
        let err = write_shard(&shard_path(dir.path(), 4), &spec, &[short]).unwrap_err();
        assert!(err.to_string().contains("`subgoal` holds 7 values, expected 8"), "{err}");
        // Shards of both kinds in one folder are refused as shapes that differ.
        assert!(read_replay(dir.path()).is_err());
    }

    #[test]
    fn read_back_replay_samples_what_was_written() {
        let spec = line_spec();
        let dir = tempfile::tempdir().unwrap();
        let episodes: Vec<Episode> = (0..6).map(|id| coded_episode(id, 5 + 3 * id as usize, &spec)).collect();
        let original = ReplayStore::from_episodes(spec.clone(), 1000, episodes.clone()).unwrap();
        let mut w = ReplayWriter::open(dir.path(), spec.clone()).unwrap();
        w.write(&episodes[..4]).unwrap();
        w.write(&episodes[4..]).unwrap();
        let (back_spec, back) = read_replay(dir.path()).unwrap();
        let loaded = ReplayStore::from_episodes(back_spec, 1000, back).unwrap();
        let her = HerSampler::new(HerConfig {
            relabel_prob: 0.8,
            future_window: 4,
            moved_share: 0.0,
            reward_delta: None,
        })
        .unwrap();
        let a = her.sample(&original, &Line::new(), 512, &mut rng(9, 2)).unwrap();
        let b = her.sample(&loaded, &Line::new(), 512, &mut rng(9, 2)).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn metadata_and_columns_follow_the_design() {
        let spec = continuous_spec();
        let dir = tempfile::tempdir().unwrap();
        let path = shard_path(dir.path(), 0);
        write_shard(&path, &spec, &[coded_episode(1, 4, &spec)]).unwrap();
        let file = TableFile::open(&path, REPLAY_SCHEMA).unwrap();
        let m = file.meta();
        assert_eq!(m.schema(), "replay/1");
        assert_eq!(m.env(), "plane");
        for (k, v) in
            [("obs_dim", "4"), ("goal_dim", "2"), ("action_dim", "3"), ("action_space", "continuous")]
        {
            assert_eq!(m.get(k), Some(v), "{k}");
        }
        assert_eq!(file.num_rows(), 4);
        let table = file.read(&columns(&spec)).unwrap();
        let names: Vec<_> = table.batch().schema().fields().iter().map(|f| f.name().clone()).collect();
        assert_eq!(
            names,
            [
                "episode",
                "t",
                "obs",
                "achieved_goal",
                "desired_goal",
                "action",
                "reward",
                "next_obs",
                "next_achieved_goal",
                "is_success"
            ]
        );
        assert_eq!(table.primitive::<UInt32Type>("t").unwrap(), vec![0, 1, 2, 3]);
    }

    #[test]
    fn shard_numbering_appends_and_never_rewrites() {
        let spec = line_spec();
        let dir = tempfile::tempdir().unwrap();
        let mut w = ReplayWriter::open(dir.path(), spec.clone()).unwrap();
        assert_eq!(w.next_index(), 0);
        assert_eq!(w.write(std::iter::empty()).unwrap(), None);
        w.write(&[coded_episode(0, 2, &spec)]).unwrap();
        w.write(&[coded_episode(1, 2, &spec)]).unwrap();
        // Leftovers of an interrupted write and foreign files are not shards.
        std::fs::write(dir.path().join("part-00007.parquet.tmp"), b"junk").unwrap();
        std::fs::write(dir.path().join("notes.txt"), b"hi").unwrap();
        // A fresh writer (a later stage) continues after the highest index, even past a gap.
        std::fs::rename(shard_path(dir.path(), 1), shard_path(dir.path(), 4)).unwrap();
        let mut w = ReplayWriter::open(dir.path(), spec.clone()).unwrap();
        assert_eq!(w.next_index(), 5);
        assert_eq!(w.write(&[coded_episode(2, 3, &spec)]).unwrap(), Some(shard_path(dir.path(), 5)));
        let indices: Vec<u32> = list_shards(dir.path()).unwrap().into_iter().map(|(i, _)| i).collect();
        assert_eq!(indices, vec![0, 4, 5]);
        let (_, back) = read_replay(dir.path()).unwrap();
        assert_eq!(back.iter().map(|e| e.id).collect::<Vec<_>>(), vec![0, 1, 2]);
        // An existing shard is never overwritten.
        let err =
            write_shard(&shard_path(dir.path(), 0), &spec, &[coded_episode(9, 2, &spec)]).err().unwrap();
        assert!(err.to_string().contains("already exists"), "{err}");
        // Appending data of another shape is refused.
        let err = ReplayWriter::open(dir.path(), continuous_spec()).err().unwrap();
        assert!(matches!(err, Error::Table { .. }) && err.to_string().contains("cannot append"), "{err}");
    }

    fn expect_table_error(dir: &Path, needle: &str) {
        let err = read_replay(dir).expect_err("the replay should be rejected");
        assert!(matches!(err, Error::Table { .. }), "{err:?}");
        let msg = err.to_string();
        assert!(msg.contains(needle), "`{msg}` does not mention `{needle}`");
    }

    #[test]
    fn rejects_truncated_shard() {
        let spec = line_spec();
        let dir = tempfile::tempdir().unwrap();
        let path = shard_path(dir.path(), 0);
        write_shard(&path, &spec, &[coded_episode(0, 20, &spec)]).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
        expect_table_error(dir.path(), "part-00000.parquet: not a readable Parquet file");
    }

    /// Write `batch` as shard 0 of `dir` with the replay metadata of `spec` under `schema`.
    fn write_raw(dir: &Path, spec: &ReplaySpec, schema: &str, batch: &RecordBatch) {
        let mut m = meta(spec);
        m.insert(table::SCHEMA_KEY, schema);
        table::write_table(&shard_path(dir, 0), batch, &m).unwrap();
    }

    fn good_batch(spec: &ReplaySpec, episodes: &[Episode]) -> RecordBatch {
        to_batch(spec, &episodes.iter().collect::<Vec<_>>()).unwrap()
    }

    /// `batch` with column `name` replaced by `array` (and its field's type adjusted).
    fn replace(batch: &RecordBatch, name: &str, array: ArrayRef) -> RecordBatch {
        let i = batch.schema().index_of(name).unwrap();
        let mut fields: Vec<Field> = batch.schema().fields().iter().map(|f| f.as_ref().clone()).collect();
        fields[i] = Field::new(name, array.data_type().clone(), false);
        let mut columns = batch.columns().to_vec();
        columns[i] = array;
        RecordBatch::try_new(Arc::new(Schema::new(fields)), columns).unwrap()
    }

    #[test]
    fn rejects_wrong_schema_version() {
        let spec = line_spec();
        let dir = tempfile::tempdir().unwrap();
        write_raw(dir.path(), &spec, "replay/0", &good_batch(&spec, &[coded_episode(0, 3, &spec)]));
        expect_table_error(dir.path(), "schema version is `replay/0`, expected `replay/1`");
    }

    #[test]
    fn rejects_wrong_column_type() {
        let spec = line_spec();
        let dir = tempfile::tempdir().unwrap();
        let batch = good_batch(&spec, &[coded_episode(0, 3, &spec)]);
        let batch = replace(&batch, "reward", Arc::new(arrow::array::Float64Array::from(vec![0.0; 3])));
        write_raw(dir.path(), &spec, REPLAY_SCHEMA, &batch);
        expect_table_error(dir.path(), "column `reward` has type Float64, expected Float32");
    }

    #[test]
    fn rejects_vector_width_not_matching_metadata() {
        let spec = line_spec();
        let dir = tempfile::tempdir().unwrap();
        let batch = good_batch(&spec, &[coded_episode(0, 3, &spec)]);
        let mut wide = spec.clone();
        wide.obs_dim = 2;
        write_raw(dir.path(), &wide, REPLAY_SCHEMA, &batch);
        expect_table_error(dir.path(), "column `obs` has type");
    }

    #[test]
    fn rejects_non_finite_values() {
        let spec = line_spec();
        let dir = tempfile::tempdir().unwrap();
        let e = coded_episode(0, 3, &spec);
        let mut obs = e.obs[..3].to_vec();
        obs[1] = f32::NAN;
        let batch = replace(&good_batch(&spec, &[e]), "obs", Arc::new(table::vector_array(&obs, 1)));
        write_raw(dir.path(), &spec, REPLAY_SCHEMA, &batch);
        let err = read_replay(dir.path()).err().unwrap();
        assert!(matches!(err, Error::NonFinite(_)), "{err:?}");
        let msg = err.to_string();
        assert!(msg.contains("NaN") && msg.contains("column `obs`") && msg.contains("part-00000"), "{msg}");
        // Writing NaN through the replay API is refused up front.
        let mut bad = coded_episode(1, 3, &spec);
        bad.reward[2] = f32::INFINITY;
        let err = write_shard(&shard_path(dir.path(), 1), &spec, &[bad]).err().unwrap();
        assert!(matches!(err, Error::NonFinite(_)), "{err:?}");
        assert!(!shard_path(dir.path(), 1).exists());
    }

    #[test]
    fn rejects_gaps_duplicates_and_inconsistent_rows() {
        let spec = line_spec();
        let e = coded_episode(4, 5, &spec);
        let batch = good_batch(&spec, std::slice::from_ref(&e));
        let case = |ts: Vec<u32>, needle: &str| {
            let dir = tempfile::tempdir().unwrap();
            write_raw(
                dir.path(),
                &spec,
                REPLAY_SCHEMA,
                &replace(&batch, "t", Arc::new(UInt32Array::from(ts))),
            );
            expect_table_error(dir.path(), needle);
        };
        case(vec![0, 1, 2, 4, 5], "episode 4: missing step t = 3");
        case(vec![0, 1, 1, 2, 3], "episode 4: duplicate step t = 1");
        case(vec![1, 2, 3, 4, 5], "episode 4: missing step t = 0");

        // Rows out of order are fine as long as the steps are complete.
        let dir = tempfile::tempdir().unwrap();
        let order = UInt32Array::from(vec![4, 0, 3, 1, 2]);
        let shuffled = arrow::compute::take_record_batch(&batch, &order).unwrap();
        write_raw(dir.path(), &spec, REPLAY_SCHEMA, &shuffled);
        assert_exact(&read_replay(dir.path()).unwrap().1, std::slice::from_ref(&e));

        // next_obs must chain into the following obs.
        let dir = tempfile::tempdir().unwrap();
        let mut next = e.obs[1..].to_vec();
        next[1] += 1.0;
        write_raw(
            dir.path(),
            &spec,
            REPLAY_SCHEMA,
            &replace(&batch, "next_obs", Arc::new(table::vector_array(&next, 1))),
        );
        expect_table_error(dir.path(), "episode 4: next_obs/next_achieved_goal of t = 1 differ from t = 2");
    }

    #[test]
    fn rejects_inconsistent_shards_and_repeated_episodes() {
        let spec = line_spec();
        let dir = tempfile::tempdir().unwrap();
        write_shard(&shard_path(dir.path(), 0), &spec, &[coded_episode(0, 3, &spec)]).unwrap();
        write_shard(&shard_path(dir.path(), 1), &spec, &[coded_episode(0, 2, &spec)]).unwrap();
        expect_table_error(dir.path(), "episode 0 also appears in");

        let dir = tempfile::tempdir().unwrap();
        let mut other = spec.clone();
        other.env = "elsewhere".into();
        write_shard(&shard_path(dir.path(), 0), &spec, &[coded_episode(0, 3, &spec)]).unwrap();
        write_shard(&shard_path(dir.path(), 1), &other, &[coded_episode(1, 3, &other)]).unwrap();
        expect_table_error(dir.path(), "part-00001.parquet: holds env `elsewhere`");

        let dir = tempfile::tempdir().unwrap();
        expect_table_error(dir.path(), "no replay shards");
        assert!(
            write_shard(
                &shard_path(dir.path(), 0),
                &spec,
                &[coded_episode(0, 3, &spec), coded_episode(0, 2, &spec)]
            )
            .is_err()
        );
    }

    #[test]
    fn rejects_discrete_action_out_of_range() {
        let spec = line_spec();
        let dir = tempfile::tempdir().unwrap();
        let batch = good_batch(&spec, &[coded_episode(0, 3, &spec)]);
        write_raw(
            dir.path(),
            &spec,
            REPLAY_SCHEMA,
            &replace(&batch, "action", Arc::new(Int32Array::from(vec![0, 5, 1]))),
        );
        expect_table_error(dir.path(), "row 1: discrete action 5 outside 0..2");
    }
}
