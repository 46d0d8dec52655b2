//! Reading the pipeline's Parquet tables with polars, checking the columns the summaries use.
//!
//! A missing column, a column of the wrong type or a file that is not Parquet is a
//! [`Error::Table`] (exit code 2). Extra columns are allowed (docs/DESIGN.md §7: columns may be added,
//! never renamed).
use std::path::Path;

use polars::prelude::*;

use crate::{Error, Result};

/// What a required column must hold.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// UInt64.
    U64,
    /// UInt32.
    U32,
    /// UInt8.
    U8,
    /// Float64.
    F64,
    /// Float32.
    F32,
    /// Boolean.
    Bool,
    /// Utf8 text.
    Str,
    /// `FixedSizeList<Float32>` of any width.
    Vector,
}

impl Kind {
    fn matches(self, dtype: &DataType) -> bool {
        match self {
            Kind::U64 => dtype == &DataType::UInt64,
            Kind::U32 => dtype == &DataType::UInt32,
            Kind::U8 => dtype == &DataType::UInt8,
            Kind::F64 => dtype == &DataType::Float64,
            Kind::F32 => dtype == &DataType::Float32,
            Kind::Bool => dtype == &DataType::Boolean,
            Kind::Str => dtype == &DataType::String,
            Kind::Vector => matches!(dtype, DataType::Array(inner, _) if **inner == DataType::Float32),
        }
    }
}

/// `metrics.parquet` (docs/DESIGN.md §7).
pub const METRICS: &[(&str, Kind)] = &[
    ("env_steps", Kind::U64),
    ("episode", Kind::U64),
    ("wall_s", Kind::F64),
    ("phase", Kind::Str),
    ("metric", Kind::Str),
    ("value", Kind::F64),
];
/// The `eval.parquet` columns the summaries use.
pub const EVAL: &[(&str, Kind)] = &[
    ("episode", Kind::U64),
    ("planner", Kind::Bool),
    ("success", Kind::Bool),
    ("steps", Kind::U32),
    ("level", Kind::U8),
    ("trained_env_steps", Kind::U64),
];
/// The `ablation.parquet` columns the summaries use.
pub const ABLATION: &[(&str, Kind)] = &[
    ("tau", Kind::F32),
    ("n_landmarks", Kind::U32),
    ("sampler", Kind::Str),
    ("seed", Kind::U64),
    ("success_rate", Kind::F64),
    ("mean_steps", Kind::F64),
    ("trained_env_steps", Kind::U64),
];
/// `map/landmarks.parquet`.
pub const LANDMARKS: &[(&str, Kind)] = &[("landmark", Kind::U32), ("achieved_goal", Kind::Vector)];
/// `map/edges.parquet`.
pub const EDGES: &[(&str, Kind)] =
    &[("src", Kind::U32), ("dst", Kind::U32), ("distance", Kind::F32), ("kept", Kind::Bool)];

/// Read the Parquet file at `path` and check it has `columns` with their kinds.
pub fn read(path: &Path, columns: &[(&str, Kind)]) -> Result<DataFrame> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let df = ParquetReader::new(file)
        .finish()
        .map_err(|e| Error::table(path, format!("not a readable Parquet table: {e}")))?;
    check(path, &df, columns)?;
    Ok(df)
}

/// Check that `df` (read from `path`) has `columns` with their kinds.
pub fn check(path: &Path, df: &DataFrame, columns: &[(&str, Kind)]) -> Result<()> {
    for &(name, kind) in columns {
        let column = df
            .column(name)
            .map_err(|_| Error::table(path, format!("missing column `{name}` (expected {kind:?})")))?;
        if !kind.matches(column.dtype()) {
            return Err(Error::table(
                path,
                format!("column `{name}` is {}, expected {kind:?}", column.dtype()),
            ));
        }
    }
    Ok(())
}

/// A polars error while summarising the table at `path`.
pub fn polars_error(path: &Path) -> impl Fn(PolarsError) -> Error + '_ {
    move |e| Error::table(path, format!("polars: {e}"))
}

/// Column `name` as `f64` values (nulls as `None`).
pub fn f64s(df: &DataFrame, name: &str) -> Result<Vec<Option<f64>>> {
    let err = |e: PolarsError| Error::caused(format!("column `{name}`"), e);
    let s = df.column(name).map_err(err)?.cast(&DataType::Float64).map_err(err)?;
    Ok(s.f64().map_err(err)?.iter().collect())
}

/// Column `name` as strings (nulls as empty).
pub fn strings(df: &DataFrame, name: &str) -> Result<Vec<String>> {
    let err = |e: PolarsError| Error::caused(format!("column `{name}`"), e);
    let s = df.column(name).map_err(err)?.cast(&DataType::String).map_err(err)?;
    Ok(s.str().map_err(err)?.iter().map(|v| v.unwrap_or_default().to_string()).collect())
}

/// Column `name` as booleans (nulls as false).
pub fn bools(df: &DataFrame, name: &str) -> Result<Vec<bool>> {
    let err = |e: PolarsError| Error::caused(format!("column `{name}`"), e);
    let s = df.column(name).map_err(err)?;
    Ok(s.bool().map_err(err)?.iter().map(|v| v.unwrap_or(false)).collect())
}

/// The first two components of each row of the vector column `name` (for goal-space xy).
pub fn xy(path: &Path, df: &DataFrame, name: &str) -> Result<Vec<[f64; 2]>> {
    let err = |e: PolarsError| Error::table(path, format!("column `{name}`: {e}"));
    let column = df.column(name).map_err(err)?.as_materialized_series().rechunk();
    let array = column.array().map_err(err)?;
    let width = array.width();
    if width < 2 {
        return Err(Error::table(path, format!("column `{name}` has width {width}; a 2-D goal is needed")));
    }
    if array.null_count() > 0 {
        return Err(Error::table(path, format!("column `{name}` has null rows")));
    }
    let leaf = array.get_leaf_array().cast(&DataType::Float64).map_err(err)?;
    let values: Vec<f64> = leaf.f64().map_err(err)?.iter().map(|v| v.unwrap_or(f64::NAN)).collect();
    if values.len() != array.len() * width {
        return Err(Error::table(path, format!("column `{name}`: ragged vectors")));
    }
    Ok(values.chunks(width).map(|c| [c[0], c[1]]).collect())
}
