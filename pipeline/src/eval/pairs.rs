//! Start–goal pairs for evaluation on goals of the user's choosing (`evaluate --pairs`): read
//! from a table, or drawn from the env's train distribution (`random:N`) or from its far end
//! (`far:N`, by the env's distance oracle).
//!
//! A pair is two goal-space points: where the episode starts (the agent's position; in 2DPush
//! the block's) and the goal. The rest of the state is the env's default
//! ([`GoalEnv::reset_pair`]).
//!
//! Tables: **CSV** with a header naming the columns `start_0 … start_{D−1}` and
//! `goal_0 … goal_{D−1}` (D = the env's goal length, any column order, extra columns ignored), or
//! **Parquet** with list columns `start` and `goal` (fixed-size or variable lists of Float32 or
//! Float64) of length D. A row of the wrong length, with a non-finite or unparsable number, or
//! outside free space is refused with [`Error::Input`] naming its row (1-based, after the header).
use std::fs::File;
use std::path::{Path, PathBuf};

use arrow::array::{Array, Float32Array, ListArray};
use arrow::datatypes::{DataType, Field};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

use crate::env::{GoalEnv, Mode};
use crate::error::{Error, Result};
use crate::rng::{Rng, rng};

/// Share of train-distribution pairs that `far:N` pairs lie beyond: a pair is far when its oracle
/// distance exceeds the 75th percentile of [`FAR_REFERENCE`] pairs drawn from the same seed.
pub const FAR_QUANTILE: f64 = 0.75;

/// Train-distribution pairs drawn to set the `far:N` threshold.
pub const FAR_REFERENCE: usize = 2000;

/// RNG stream of pair draws (high bits, as elsewhere).
const STREAM_PAIRS: u64 = 14 << 60;

/// Where pairs come from.
#[derive(Clone, Debug, PartialEq)]
pub enum PairSource {
    /// A CSV or Parquet table (by extension).
    File(PathBuf),
    /// `random:N`: N pairs from the env's train-mode starts and goals.
    Random(usize),
    /// `far:N`: N train-mode pairs whose oracle distance is above [`FAR_QUANTILE`].
    Far(usize),
}

impl std::fmt::Display for PairSource {
    /// The spelling [`PairSource::parse`] reads.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PairSource::File(path) => write!(f, "{}", path.display()),
            PairSource::Random(n) => write!(f, "random:{n}"),
            PairSource::Far(n) => write!(f, "far:{n}"),
        }
    }
}

impl PairSource {
    /// Parse `random:N`, `far:N` or a table path.
    pub fn parse(s: &str) -> Result<PairSource> {
        let count = |n: &str| -> Result<usize> {
            match n.parse::<usize>() {
                Ok(n) if n > 0 => Ok(n),
                _ => Err(Error::input(format!("--pairs `{s}`: the count must be a positive integer"))),
            }
        };
        if let Some(n) = s.strip_prefix("random:") {
            return Ok(PairSource::Random(count(n)?));
        }
        if let Some(n) = s.strip_prefix("far:") {
            return Ok(PairSource::Far(count(n)?));
        }
        let path = PathBuf::from(s);
        match path.extension().and_then(|e| e.to_str()) {
            Some("csv" | "parquet") => Ok(PairSource::File(path)),
            _ => Err(Error::input(format!(
                "--pairs `{s}`: expected random:N, far:N, or a .csv or .parquet table"
            ))),
        }
    }
}

/// One start–goal pair in goal space.
#[derive(Clone, Debug, PartialEq)]
pub struct Pair {
    /// The start's goal-space point.
    pub start: Vec<f32>,
    /// The goal.
    pub goal: Vec<f32>,
}

/// The pairs `source` names, for `env`, drawn (where drawn) from `seed`. Every pair is checked
/// by resetting `env` to it, so a bad one is refused before any episode runs.
pub fn pairs(source: &PairSource, env: &mut dyn GoalEnv, seed: u64) -> Result<Vec<Pair>> {
    let mut r = rng(seed, STREAM_PAIRS);
    let pairs = match source {
        PairSource::File(path) => read_pairs(path, env.spec().goal_dim())?,
        PairSource::Random(n) => (0..*n).map(|_| train_pair(env, &mut r)).collect(),
        PairSource::Far(n) => far_pairs(env, *n, &mut r)?,
    };
    for (i, p) in pairs.iter().enumerate() {
        env.reset_pair(Mode::Test, &p.start, &p.goal, &mut r)
            .map_err(|e| Error::input(format!("pair row {}: {e}", i + 1)))?;
    }
    Ok(pairs)
}

/// A pair from a train-mode reset.
fn train_pair(env: &mut dyn GoalEnv, r: &mut Rng) -> Pair {
    let obs = env.reset(Mode::Train, r);
    Pair { start: obs.achieved_goal, goal: obs.desired_goal }
}

/// `n` train-mode pairs beyond the [`FAR_QUANTILE`] of the oracle distances of
/// [`FAR_REFERENCE`] train-mode pairs.
fn far_pairs(env: &mut dyn GoalEnv, n: usize, r: &mut Rng) -> Result<Vec<Pair>> {
    let name = env.spec().name.clone();
    let distance = |env: &dyn GoalEnv, p: &Pair| {
        env.oracle().map(|o| o.distance(&p.start, &p.goal)).ok_or_else(|| {
            Error::input(format!("--pairs far:N needs a distance oracle, and env `{name}` has none"))
        })
    };
    let mut reference = Vec::with_capacity(FAR_REFERENCE);
    for _ in 0..FAR_REFERENCE {
        let p = train_pair(env, r);
        reference.push(distance(env, &p)?);
    }
    let threshold = quantile(&mut reference, FAR_QUANTILE);
    take_far(&name, n, n * FAR_DRAWS_PER_PAIR, threshold, || {
        let p = train_pair(env, r);
        let d = distance(env, &p)?;
        Ok((p, d))
    })
}

/// Draws allowed per far pair asked for before `far:N` gives up.
const FAR_DRAWS_PER_PAIR: usize = 1000;

/// The first `n` of at most `draws` draws whose distance exceeds `threshold` (NaN never does);
/// an error naming `env` and what was found when the draws run out first, never a shorter list.
fn take_far<T>(
    env: &str,
    n: usize,
    draws: usize,
    threshold: f32,
    mut draw: impl FnMut() -> Result<(T, f32)>,
) -> Result<Vec<T>> {
    let mut far = Vec::with_capacity(n);
    for _ in 0..draws {
        if far.len() == n {
            break;
        }
        let (p, d) = draw()?;
        if d > threshold {
            far.push(p);
        }
    }
    if far.len() == n {
        Ok(far)
    } else {
        Err(Error::runtime(format!("env `{env}`: found only {} far pairs in {draws} draws", far.len())))
    }
}

/// The `q` quantile of the finite values (nearest rank).
fn quantile(values: &mut [f32], q: f64) -> f32 {
    values.sort_by(f32::total_cmp);
    let finite: Vec<f32> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if finite.is_empty() {
        return f32::INFINITY;
    }
    finite[(((finite.len() - 1) as f64) * q).round() as usize]
}

/// Pairs from a CSV or Parquet table, each of `dim` coordinates per point.
pub fn read_pairs(path: &Path, dim: usize) -> Result<Vec<Pair>> {
    let pairs = match path.extension().and_then(|e| e.to_str()) {
        Some("csv") => read_csv(path, dim)?,
        _ => read_parquet(path, dim)?,
    };
    if pairs.is_empty() {
        return Err(Error::input(format!("{}: no pairs in the table", path.display())));
    }
    for (i, p) in pairs.iter().enumerate() {
        if let Some(x) = p.start.iter().chain(&p.goal).find(|x| !x.is_finite()) {
            return Err(Error::input(format!("{} row {}: non-finite coordinate {x}", path.display(), i + 1)));
        }
    }
    Ok(pairs)
}

fn read_csv(path: &Path, dim: usize) -> Result<Vec<Pair>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').map(str::trim).collect();
    let column = |name: String| {
        header.iter().position(|h| *h == name).ok_or_else(|| {
            Error::input(format!(
                "{}: no column `{name}` (expected start_0 … start_{m} and goal_0 … goal_{m})",
                path.display(),
                m = dim - 1
            ))
        })
    };
    let starts = (0..dim).map(|i| column(format!("start_{i}"))).collect::<Result<Vec<_>>>()?;
    let goals = (0..dim).map(|i| column(format!("goal_{i}"))).collect::<Result<Vec<_>>>()?;
    lines
        .enumerate()
        .map(|(row, line)| {
            let cells: Vec<&str> = line.split(',').map(str::trim).collect();
            let take = |cols: &[usize]| {
                cols.iter()
                    .map(|&c| {
                        let cell = cells.get(c).copied().unwrap_or("");
                        cell.parse::<f32>().map_err(|_| {
                            Error::input(format!(
                                "{} row {}: `{}` = {cell:?} is not a number",
                                path.display(),
                                row + 1,
                                header[c]
                            ))
                        })
                    })
                    .collect::<Result<Vec<f32>>>()
            };
            Ok(Pair { start: take(&starts)?, goal: take(&goals)? })
        })
        .collect()
}

fn read_parquet(path: &Path, dim: usize) -> Result<Vec<Pair>> {
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    let reader = ParquetRecordBatchReaderBuilder::try_new(file)
        .and_then(|b| b.build())
        .map_err(|e| Error::input(format!("{}: not a readable Parquet file: {e}", path.display())))?;
    let list = DataType::List(Field::new_list_field(DataType::Float32, true).into());
    let mut pairs = Vec::new();
    for batch in reader {
        let batch = batch.map_err(|e| Error::input(format!("{}: corrupt data: {e}", path.display())))?;
        let points = |name: &str| -> Result<Vec<Vec<f32>>> {
            let col = batch
                .column_by_name(name)
                .ok_or_else(|| Error::input(format!("{}: no column `{name}`", path.display())))?;
            let cast = arrow::compute::cast(col, &list).map_err(|_| {
                Error::input(format!(
                    "{}: column `{name}` has type {}, expected a list of floats",
                    path.display(),
                    col.data_type()
                ))
            })?;
            let lists = cast.as_any().downcast_ref::<ListArray>().expect("cast to a list");
            (0..lists.len())
                .map(|i| {
                    let row = pairs.len() + i + 1;
                    if lists.is_null(i) {
                        return Err(Error::input(format!("{} row {row}: `{name}` is null", path.display())));
                    }
                    let values = lists.value(i);
                    let floats = values.as_any().downcast_ref::<Float32Array>().expect("floats");
                    if floats.len() != dim || floats.null_count() > 0 {
                        return Err(Error::input(format!(
                            "{} row {row}: `{name}` has {} coordinates, the env's goals have {dim}",
                            path.display(),
                            floats.len() - floats.null_count()
                        )));
                    }
                    Ok(floats.values().to_vec())
                })
                .collect()
        };
        let (starts, goals) = (points("start")?, points("goal")?);
        pairs.extend(starts.into_iter().zip(goals).map(|(start, goal)| Pair { start, goal }));
    }
    Ok(pairs)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::{EnvConfig, make};

    fn csv(text: &str) -> (tempfile::TempDir, PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("pairs.csv");
        std::fs::write(&path, text).unwrap();
        (dir, path)
    }

    /// `batch` written as `pairs.parquet` in `dir`.
    fn parquet_file(
        dir: tempfile::TempDir,
        batch: &arrow::record_batch::RecordBatch,
    ) -> (tempfile::TempDir, PathBuf) {
        let path = dir.path().join("pairs.parquet");
        let mut w =
            parquet::arrow::ArrowWriter::try_new(File::create(&path).unwrap(), batch.schema(), None).unwrap();
        w.write(batch).unwrap();
        w.close().unwrap();
        (dir, path)
    }

    fn input_err(r: Result<Vec<Pair>>) -> String {
        match r {
            Err(e @ Error::Input(_)) => e.to_string(),
            other => panic!("expected an input error, got {other:?}"),
        }
    }

    #[test]
    fn sources_parse() {
        assert_eq!(PairSource::parse("random:5").unwrap(), PairSource::Random(5));
        assert_eq!(PairSource::parse("far:3").unwrap(), PairSource::Far(3));
        assert_eq!(PairSource::parse("p.csv").unwrap(), PairSource::File("p.csv".into()));
        for bad in ["random:0", "far:x", "pairs.txt", "random:"] {
            assert!(PairSource::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn csv_pairs_are_read_by_column_name_and_bad_rows_are_named() {
        let mut env = make("reach2d", &EnvConfig::default()).unwrap();
        let (_d, path) =
            csv("goal_1,goal_0,start_0,start_1,note\n12.5,2.5,2.5,2.5,a\n2.5,12.5,12.5,12.5,b\n");
        let got = pairs(&PairSource::File(path), env.as_mut(), 1).unwrap();
        assert_eq!(got[0], Pair { start: vec![2.5, 2.5], goal: vec![2.5, 12.5] });
        assert_eq!(got[1], Pair { start: vec![12.5, 12.5], goal: vec![12.5, 2.5] });
        // (5, 7.5) is inside the U's obstacle (x ∈ [0, 10], y ∈ [5, 10]).
        let (_d, path) = csv("start_0,start_1,goal_0,goal_1\n2.5,2.5,2.5,12.5\n2.5,2.5,5,7.5\n");
        let msg = input_err(pairs(&PairSource::File(path), env.as_mut(), 1));
        assert!(msg.contains("pair row 2") && msg.contains("goal"), "{msg}");
        let (_d, path) = csv("start_0,start_1,goal_0,goal_1\n2.5,2.5,nan,12.5\n");
        assert!(input_err(pairs(&PairSource::File(path), env.as_mut(), 1)).contains("row 1: non-finite"));
        let (_d, path) = csv("start_0,start_1,goal_0,goal_1\n2.5,2.5,x,12.5\n");
        assert!(input_err(pairs(&PairSource::File(path), env.as_mut(), 1)).contains("is not a number"));
        let (_d, path) = csv("start_0,goal_0\n2.5,2.5\n");
        assert!(input_err(pairs(&PairSource::File(path), env.as_mut(), 1)).contains("no column `start_1`"));
    }

    #[test]
    fn parquet_pairs_need_lists_of_the_goal_length() {
        use std::sync::Arc;

        use arrow::array::{ArrayRef, FixedSizeListArray};
        use arrow::record_batch::RecordBatch;
        let write = |width: i32, values: Vec<f32>| {
            let dir = tempfile::tempdir().unwrap();
            let item = Arc::new(Field::new_list_field(DataType::Float32, true));
            let list = |v: Vec<f32>| -> ArrayRef {
                Arc::new(FixedSizeListArray::new(item.clone(), width, Arc::new(Float32Array::from(v)), None))
            };
            let batch = RecordBatch::try_from_iter([("start", list(values.clone())), ("goal", list(values))])
                .unwrap();
            parquet_file(dir, &batch)
        };
        let (_d, path) = write(2, vec![2.5, 2.5, 12.5, 2.5]);
        assert_eq!(read_pairs(&path, 2).unwrap().len(), 2);
        let (_d, path) = write(3, vec![2.5, 2.5, 1.0]);
        let msg = read_pairs(&path, 2).unwrap_err().to_string();
        assert!(msg.contains("row 1") && msg.contains("has 3 coordinates"), "{msg}");
    }

    #[test]
    fn empty_tables_float64_lists_and_null_lists() {
        use std::sync::Arc;

        use arrow::array::{ArrayRef, Float64Array, ListArray as List};
        use arrow::buffer::{NullBuffer, OffsetBuffer};
        use arrow::record_batch::RecordBatch;
        // A header without rows.
        let (_d, path) = csv("start_0,start_1,goal_0,goal_1\n");
        let msg = read_pairs(&path, 2).unwrap_err().to_string();
        assert!(msg.contains("no pairs in the table"), "{msg}");
        // Parquet lists of f64, one row null in `start`, or none at all.
        let write = |rows: usize, null_row: Option<usize>| {
            let dir = tempfile::tempdir().unwrap();
            let item = Arc::new(Field::new_list_field(DataType::Float64, true));
            let list = |nulls: Option<NullBuffer>| -> ArrayRef {
                let values: Vec<f64> = (0..2 * rows).map(|i| 2.5 + 5.0 * (i % 3) as f64).collect();
                let offsets = OffsetBuffer::from_lengths(std::iter::repeat_n(2, rows));
                Arc::new(List::new(item.clone(), offsets, Arc::new(Float64Array::from(values)), nulls))
            };
            let nulls = null_row.map(|n| NullBuffer::from_iter((0..rows).map(|i| i != n)));
            let batch = RecordBatch::try_from_iter([("start", list(nulls)), ("goal", list(None))]).unwrap();
            parquet_file(dir, &batch)
        };
        let (_d, path) = write(3, None);
        let got = read_pairs(&path, 2).unwrap();
        assert_eq!(got[0], Pair { start: vec![2.5, 7.5], goal: vec![2.5, 7.5] });
        assert_eq!(got.len(), 3);
        let (_d, path) = write(3, Some(1));
        let msg = read_pairs(&path, 2).unwrap_err().to_string();
        assert!(msg.contains("row 2: `start` is null"), "{msg}");
        let (_d, path) = write(0, None);
        assert!(read_pairs(&path, 2).unwrap_err().to_string().contains("no pairs in the table"));
    }

    #[test]
    fn far_pairs_give_up_with_an_error_when_the_draws_run_out() {
        // Every draw at the threshold (none beyond it): an error after exactly `draws` draws.
        let mut calls = 0;
        let err = take_far("flat", 3, 50, 1.0, || {
            calls += 1;
            Ok((calls, 1.0))
        })
        .unwrap_err();
        assert_eq!(calls, 50);
        assert!(err.to_string().contains("env `flat`: found only 0 far pairs in 50 draws"), "{err}");
        // Two beyond it in the budget, three asked for: still an error, naming what was found.
        let mut d = [2.0, f32::NAN, 0.5, 3.0, 0.1].into_iter();
        let err = take_far("sparse", 3, 5, 1.0, || Ok(((), d.next().unwrap()))).unwrap_err();
        assert!(err.to_string().contains("found only 2 far pairs in 5 draws"), "{err}");
        // Enough of them: the first n beyond the threshold, and no draw after the n-th.
        let mut i = 0;
        let got = take_far("ok", 2, 100, 1.0, || {
            i += 1;
            Ok((i, if i % 3 == 0 { 5.0 } else { 0.0 }))
        })
        .unwrap();
        assert_eq!((got, i), (vec![3, 6], 6));
        // A failing draw (an env without an oracle) stops it with that error.
        let err = take_far::<()>("x", 1, 10, 0.0, || Err(Error::input("no oracle"))).unwrap_err();
        assert!(err.to_string().contains("no oracle"));
    }

    #[test]
    fn drawn_pairs_follow_the_seed_and_far_ones_are_far() {
        let mut env = make("fourroom", &EnvConfig::default()).unwrap();
        let a = pairs(&PairSource::Random(20), env.as_mut(), 4).unwrap();
        assert_eq!(a, pairs(&PairSource::Random(20), env.as_mut(), 4).unwrap());
        assert_ne!(a, pairs(&PairSource::Random(20), env.as_mut(), 5).unwrap());
        let far = pairs(&PairSource::Far(30), env.as_mut(), 4).unwrap();
        let oracle = env.oracle().unwrap();
        let d = |p: &Pair| oracle.distance(&p.start, &p.goal);
        let mut random: Vec<f32> = a.iter().map(d).collect();
        let threshold = quantile(&mut random, 0.5);
        assert!(far.iter().all(|p| d(p) > threshold), "far pairs beyond the random median {threshold}");
        // Maze starts carry the agent's reset noise; they are still valid starts.
        let mut maze = make("pointmaze", &EnvConfig::default()).unwrap();
        assert_eq!(pairs(&PairSource::Far(30), maze.as_mut(), 2).unwrap().len(), 30);
        let mut no_oracle = make("acrobot", &EnvConfig::default()).unwrap();
        let err = pairs(&PairSource::Far(2), no_oracle.as_mut(), 1).unwrap_err().to_string();
        assert!(err.contains("distance oracle") || err.contains("does not take"), "{err}");
    }
}
