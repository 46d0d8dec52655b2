//! Summaries, figures and the report over the Parquet tables of landmark runs.
//!
//! The pipeline (`landmark`) writes one folder per run, `runs/<profile>/<experiment>/seed-<n>/`,
//! holding `config.toml`, `metrics.parquet`, `eval.parquet`, `map/` (and `maps/ckpt-N/`) and,
//! for sweeps, `ablation.parquet` (docs/DESIGN.md §7). This crate finds those folders
//! ([`runs::discover`]), reads the tables with polars and checks their schemas ([`tables`]),
//! computes the paper's summaries ([`summary`]), draws PNG figures ([`plot`]) and writes a
//! Markdown report linking all of them ([`report`]). It links neither libtorch nor MuJoCo: what it
//! shares with the pipeline (errors, the run layout, the envs' layouts) is `landmark-core`'s.
//! Errors are [`landmark_core::error::Error`]: bad input (a corrupt table, a wrong schema) exits
//! with 2, anything else with 1.
pub mod answer;
pub mod paper;
pub mod plot;
pub mod report;
pub mod runs;
pub mod summary;
pub mod tables;
pub mod text;

pub use landmark_core::error::{Error, Result};
