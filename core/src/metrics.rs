//! The metrics table of a run (`metrics.parquet`, docs/DESIGN.md §7): one row per recorded value, long
//! format, with columns `env_steps` u64, `episode` u64, `wall_s` f64, `phase` utf8
//! (`train` / `eval` / `map`), `metric` utf8 and `value` f64.
//!
//! A [`MetricsLog`] accumulates rows in memory and is written whole (it is small) through
//! [`crate::table`], so the file is always complete. When a run resumes from a checkpoint,
//! [`MetricsLog::truncate_after`] drops the rows recorded after it.
use std::fmt;
use std::path::Path;
use std::str::FromStr;

use arrow::array::{Float64Array, StringArray, UInt64Array};
use arrow::datatypes::{DataType, Float64Type, UInt64Type};

use crate::error::{Error, Result};
use crate::table::{self, ColumnType, Columns, TableFile, TableMeta};

/// Schema version written to and required from `metrics.parquet`.
pub const SCHEMA: &str = "metrics/1";

/// File name of the table inside a run folder.
pub const FILE: &str = "metrics.parquet";

/// Success rate: \[eval\] in test mode, with the planner where the run uses one; \[train\] over the
/// training episodes since the last evaluation.
pub const SUCCESS_RATE: &str = "success_rate";
/// \[eval\] Success rate of the goal-conditioned policy alone, in test mode.
pub const SUCCESS_RATE_NO_PLANNER: &str = "success_rate_no_planner";
/// \[eval\] Success rate of the deterministic policy on train-mode starts and goals.
pub const SUCCESS_RATE_TRAIN_MODE: &str = "success_rate_train_mode";
/// \[train\] Mean critic (or Q) loss since the last evaluation.
pub const CRITIC_LOSS: &str = "critic_loss";
/// \[train\] Mean actor loss since the last evaluation (DDPG).
pub const ACTOR_LOSS: &str = "actor_loss";
/// \[eval\] Mean distance error of the map's shortest paths against the oracle (where one exists).
pub const MDE: &str = "mde";
/// \[eval\] Mean distance error of the network's direct estimates against the oracle.
pub const MDE_NETWORK: &str = "mde_network";
/// \[eval\] Largest finite map distance (where an oracle exists).
pub const MAX_DISTANCE: &str = "max_distance";
/// \[eval\] Largest network distance estimate (where an oracle exists).
pub const MAX_DISTANCE_NETWORK: &str = "max_distance_network";
/// \[eval\] Mean `−V(s, ag(s))` over replay states: the critic's cost of a goal the state already
/// meets (for small values ≈ steps; bounded by `1/(1−γ)` with `clip_target`, so always finite).
/// Small, and well below the value of far goals, when it resolves `her.reward_delta`; tens when
/// the reward radius is too fine for the goal scale (Large AntMaze at 0.1: 17–58).
pub const SELF_VALUE: &str = "self_value";
/// \[train\] Mean distance, in the env's goal metric, between the first and the last achieved
/// goal of the training episodes since the last evaluation: what exploration noise alone gives
/// while the agent has not learned to move what the goal measures (Large AntMaze at
/// `reward_delta` 0.1: 1.2–3.1 per 500-step episode to 1M env steps; 4.5–6.5 once it walked).
pub const GOAL_DISPLACEMENT: &str = "goal_displacement";
/// \[map\] Milliseconds to refresh the map (landmark sampling, edge weights, shortest paths).
pub const PLANNER_REFRESH_MS: &str = "planner_refresh_ms";
/// \[map\] Milliseconds of per-goal planner work (one batched call plus the min-plus).
pub const PLANNER_GOAL_MS: &str = "planner_goal_ms";
/// \[map\] Milliseconds of per-step planner work.
pub const PLANNER_STEP_MS: &str = "planner_step_ms";

/// Every metric name the reports rely on.
pub const NAMES: &[&str] = &[
    SUCCESS_RATE,
    SUCCESS_RATE_NO_PLANNER,
    SUCCESS_RATE_TRAIN_MODE,
    CRITIC_LOSS,
    ACTOR_LOSS,
    MDE,
    MDE_NETWORK,
    MAX_DISTANCE,
    MAX_DISTANCE_NETWORK,
    SELF_VALUE,
    GOAL_DISPLACEMENT,
    PLANNER_REFRESH_MS,
    PLANNER_GOAL_MS,
    PLANNER_STEP_MS,
];

/// Which part of a run recorded a value; stored lowercase in the `phase` column.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Phase {
    /// The training loop.
    Train,
    /// An evaluation.
    Eval,
    /// Map building and planning.
    Map,
}

impl Phase {
    /// Every phase.
    pub const ALL: [Phase; 3] = [Phase::Train, Phase::Eval, Phase::Map];

    /// The name stored in the table: `train`, `eval` or `map`.
    pub fn as_str(self) -> &'static str {
        match self {
            Phase::Train => "train",
            Phase::Eval => "eval",
            Phase::Map => "map",
        }
    }
}

impl fmt::Display for Phase {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Phase {
    type Err = Error;

    fn from_str(s: &str) -> Result<Phase> {
        Phase::ALL
            .into_iter()
            .find(|p| p.as_str() == s)
            .ok_or_else(|| Error::input(format!("unknown phase `{s}`; expected train, eval or map")))
    }
}

/// One row of the table.
#[derive(Clone, Debug, PartialEq)]
pub struct MetricRow {
    /// Env steps taken by training so far.
    pub env_steps: u64,
    /// Training episodes completed so far.
    pub episode: u64,
    /// Seconds since the run started (summed over resumes).
    pub wall_s: f64,
    /// Which part of the run recorded it.
    pub phase: Phase,
    /// The metric's name (see the constants of this module; others are allowed).
    pub metric: String,
    /// The value.
    pub value: f64,
}

/// The metrics of one run, in memory, in the order they were recorded.
#[derive(Clone, Debug, PartialEq)]
pub struct MetricsLog {
    env: String,
    rows: Vec<MetricRow>,
}

impl MetricsLog {
    /// An empty log for a run on env `env` (written as the file's `landmark.env`).
    pub fn new(env: &str) -> Self {
        MetricsLog { env: env.to_string(), rows: Vec::new() }
    }

    /// The env name.
    pub fn env(&self) -> &str {
        &self.env
    }

    /// The rows, in recording order.
    pub fn rows(&self) -> &[MetricRow] {
        &self.rows
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether no row was recorded.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Append a row. Values are checked when the log is written, not here.
    pub fn record(
        &mut self,
        env_steps: u64,
        episode: u64,
        wall_s: f64,
        phase: Phase,
        metric: &str,
        value: f64,
    ) {
        self.rows.push(MetricRow { env_steps, episode, wall_s, phase, metric: metric.to_string(), value });
    }

    /// `(env_steps, value)` of every row of `metric` in `phase`, in recording order.
    pub fn series(&self, phase: Phase, metric: &str) -> Vec<(u64, f64)> {
        self.rows
            .iter()
            .filter(|r| r.phase == phase && r.metric == metric)
            .map(|r| (r.env_steps, r.value))
            .collect()
    }

    /// Drop every row with `episode > episode` (a run resuming from the checkpoint taken after
    /// that episode records them again).
    pub fn truncate_after(&mut self, episode: u64) {
        self.rows.retain(|r| r.episode <= episode);
    }

    /// Write the whole log to `path`, atomically replacing any old file. A NaN or infinite
    /// `value` or `wall_s` fails with [`Error::NonFinite`] naming the metric, before anything is
    /// written.
    pub fn write(&self, path: &Path) -> Result<()> {
        self.check_finite(path)?;
        let rows = &self.rows;
        let batch = Columns::new()
            .with("env_steps", UInt64Array::from_iter_values(rows.iter().map(|r| r.env_steps)))
            .with("episode", UInt64Array::from_iter_values(rows.iter().map(|r| r.episode)))
            .with("wall_s", Float64Array::from_iter_values(rows.iter().map(|r| r.wall_s)))
            .with("phase", StringArray::from_iter_values(rows.iter().map(|r| r.phase.as_str())))
            .with("metric", StringArray::from_iter_values(rows.iter().map(|r| r.metric.as_str())))
            .with("value", Float64Array::from_iter_values(rows.iter().map(|r| r.value)))
            .batch(&format!("the metrics of {}", path.display()))?;
        table::write_table(path, &batch, &TableMeta::new(SCHEMA, &self.env))?;
        Ok(())
    }

    /// Read a log written by [`MetricsLog::write`]: schema version [`SCHEMA`], the six columns
    /// with their types and no nulls, known phases ([`Error::Table`] otherwise) and finite values
    /// ([`Error::NonFinite`]).
    pub fn read(path: &Path) -> Result<MetricsLog> {
        let file = TableFile::open(path, SCHEMA)?;
        let env = file.meta().env().to_string();
        let columns = [
            ("env_steps", ColumnType::Exact(DataType::UInt64)),
            ("episode", ColumnType::Exact(DataType::UInt64)),
            ("wall_s", ColumnType::Exact(DataType::Float64)),
            ("phase", ColumnType::Exact(DataType::Utf8)),
            ("metric", ColumnType::Exact(DataType::Utf8)),
            ("value", ColumnType::Exact(DataType::Float64)),
        ];
        let t = file.read(&columns)?;
        let env_steps = t.primitive::<UInt64Type>("env_steps")?;
        let episode = t.primitive::<UInt64Type>("episode")?;
        let wall_s = t.primitive::<Float64Type>("wall_s")?;
        let phase = t.strings("phase")?;
        let metric = t.strings("metric")?;
        let value = t.primitive::<Float64Type>("value")?;
        let mut rows = Vec::with_capacity(t.num_rows());
        for (i, (metric, phase)) in metric.into_iter().zip(phase).enumerate() {
            let phase = phase.parse::<Phase>().map_err(|_| {
                Error::table(
                    path,
                    format!("column `phase` row {i} holds `{phase}`; expected train, eval or map"),
                )
            })?;
            rows.push(MetricRow {
                env_steps: env_steps[i],
                episode: episode[i],
                wall_s: wall_s[i],
                phase,
                metric,
                value: value[i],
            });
        }
        let log = MetricsLog { env, rows };
        log.check_finite(path)?;
        Ok(log)
    }

    fn check_finite(&self, path: &Path) -> Result<()> {
        for (i, r) in self.rows.iter().enumerate() {
            for (column, v) in [("value", r.value), ("wall_s", r.wall_s)] {
                if !v.is_finite() {
                    return Err(Error::NonFinite(format!(
                        "{}: metric `{}` ({}, episode {}, row {i}) has {column} = {v}",
                        path.display(),
                        r.metric,
                        r.phase,
                        r.episode
                    )));
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use arrow::array::ArrayRef;
    use arrow::datatypes::{Field, Schema};
    use arrow::record_batch::RecordBatch;

    use super::*;

    fn sample() -> MetricsLog {
        let mut log = MetricsLog::new("fourroom");
        log.record(0, 0, 0.0, Phase::Eval, SUCCESS_RATE, 0.0);
        log.record(500, 10, 1.25, Phase::Train, CRITIC_LOSS, 0.031_25);
        log.record(500, 10, 1.5, Phase::Eval, SUCCESS_RATE, 0.3);
        log.record(1000, 20, 2.75, Phase::Map, PLANNER_REFRESH_MS, 12.5);
        log.record(1000, 20, 3.0, Phase::Eval, "custom_metric", -1e-300);
        log
    }

    #[test]
    fn round_trip_keeps_rows_order_env_and_bits() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run/metrics.parquet");
        let log = sample();
        log.write(&path).unwrap();
        assert!(!table::tmp_path(&path).exists());
        let back = MetricsLog::read(&path).unwrap();
        assert_eq!(back, log);
        assert_eq!(back.env(), "fourroom");
        let bits = |l: &MetricsLog| {
            l.rows().iter().map(|r| (r.value.to_bits(), r.wall_s.to_bits())).collect::<Vec<_>>()
        };
        assert_eq!(bits(&back), bits(&log));
        assert_eq!(back.series(Phase::Eval, SUCCESS_RATE), vec![(0, 0.0), (500, 0.3)]);

        // The file is the docs/DESIGN.md §7 contract: column names, types, metadata.
        let file = TableFile::open(&path, SCHEMA).unwrap();
        assert_eq!(file.meta().get(table::SCHEMA_KEY), Some("metrics/1"));
        assert_eq!(file.meta().get(table::ENV_KEY), Some("fourroom"));
        let t = file.read(&[("phase", ColumnType::Exact(DataType::Utf8))]).unwrap();
        assert_eq!(t.strings("phase").unwrap(), ["eval", "train", "eval", "map", "eval"]);

        // An empty log round-trips too, and a rewrite replaces the file whole.
        MetricsLog::new("reach2d").write(&path).unwrap();
        let empty = MetricsLog::read(&path).unwrap();
        assert!(empty.is_empty() && empty.env() == "reach2d");
    }

    #[test]
    fn truncate_after_drops_later_episodes() {
        let mut log = sample();
        log.truncate_after(10);
        assert_eq!(log.len(), 3);
        assert!(log.rows().iter().all(|r| r.episode <= 10));
        log.truncate_after(0);
        assert_eq!(log.rows().len(), 1);
        assert_eq!(log.rows()[0].metric, SUCCESS_RATE);
    }

    #[test]
    fn non_finite_values_are_rejected_on_write() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("metrics.parquet");
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut log = sample();
            log.record(2000, 30, 4.0, Phase::Train, ACTOR_LOSS, bad);
            let err = log.write(&path).unwrap_err();
            assert!(matches!(err, Error::NonFinite(_)), "{err:?}");
            assert!(err.to_string().contains("metric `actor_loss`"), "{err}");
            assert_eq!(err.exit_code(), 2);
            assert!(!path.exists() && !table::tmp_path(&path).exists());
        }
        let mut log = sample();
        log.record(2000, 30, f64::NAN, Phase::Eval, MDE, 1.0);
        let msg = log.write(&path).unwrap_err().to_string();
        assert!(msg.contains("metric `mde`") && msg.contains("wall_s"), "{msg}");
    }

    #[test]
    fn rejects_wrong_schema_types_and_phases() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("metrics.parquet");
        let write = |schema_version: &str, phase: &str, value_type: DataType| {
            let value: ArrayRef = match value_type {
                DataType::Float32 => Arc::new(arrow::array::Float32Array::from(vec![0.5f32])),
                _ => Arc::new(Float64Array::from(vec![0.5])),
            };
            let fields = vec![
                Field::new("env_steps", DataType::UInt64, false),
                Field::new("episode", DataType::UInt64, false),
                Field::new("wall_s", DataType::Float64, false),
                Field::new("phase", DataType::Utf8, false),
                Field::new("metric", DataType::Utf8, false),
                Field::new("value", value.data_type().clone(), false),
            ];
            let columns: Vec<ArrayRef> = vec![
                Arc::new(UInt64Array::from(vec![1])),
                Arc::new(UInt64Array::from(vec![1])),
                Arc::new(Float64Array::from(vec![0.1])),
                Arc::new(StringArray::from(vec![phase])),
                Arc::new(StringArray::from(vec![SUCCESS_RATE])),
                value,
            ];
            let batch = RecordBatch::try_new(Arc::new(Schema::new(fields)), columns).unwrap();
            table::write_table(&path, &batch, &TableMeta::new(schema_version, "fourroom")).unwrap();
        };

        write("replay/1", "eval", DataType::Float64);
        let err = MetricsLog::read(&path).unwrap_err();
        assert!(matches!(err, Error::Table { .. }), "{err:?}");
        assert!(err.to_string().contains("expected `metrics/1`"), "{err}");

        write(SCHEMA, "eval", DataType::Float32);
        let msg = MetricsLog::read(&path).unwrap_err().to_string();
        assert!(msg.contains("column `value` has type Float32, expected Float64"), "{msg}");

        write(SCHEMA, "test", DataType::Float64);
        let msg = MetricsLog::read(&path).unwrap_err().to_string();
        assert!(msg.contains("column `phase` row 0 holds `test`"), "{msg}");

        write(SCHEMA, "eval", DataType::Float64);
        assert_eq!(MetricsLog::read(&path).unwrap().len(), 1);

        let missing = MetricsLog::read(&dir.path().join("absent.parquet")).unwrap_err();
        assert!(matches!(missing, Error::Table { .. }), "{missing:?}");
    }

    #[test]
    fn phases_and_names() {
        for p in Phase::ALL {
            assert_eq!(p.as_str().parse::<Phase>().unwrap(), p);
            assert_eq!(p.to_string(), p.as_str());
        }
        assert!("Train".parse::<Phase>().is_err());
        assert_eq!(NAMES.len(), 14);
        assert!(NAMES.iter().all(|n| !n.is_empty() && n.chars().all(|c| c.is_ascii_lowercase() || c == '_')));
    }
}
