//! # landmark-core
//!
//! The parts of the landmark toolkit that need neither libtorch nor MuJoCo, so that tools over
//! its tables (the `landmark-analysis` crate, a user's own) link none of them: the error type,
//! seeded RNG streams, Parquet tables and the metrics table, the run-folder layout, what every
//! binary shares, planar geometry and mazes with their oracles, the fixed layouts of the envs,
//! landmark selection and the landmark graph with its shortest paths.
//!
//! The `landmark` crate re-exports each module under its old path (`landmark::table`,
//! `landmark::env::geometry`, `landmark::map::graph`, ...), and the layering of
//! docs/DESIGN.md §8 spans both crates.
#![warn(missing_docs)]

pub mod check;
pub mod cli;
pub mod error;
pub mod floyd_warshall;
pub mod geometry;
pub mod graph;
pub mod landmarks;
pub mod layout;
pub mod maze;
pub mod metrics;
pub mod provenance;
pub mod rng;
pub mod table;
pub mod tasks;

pub use error::{Error, Result};
