//! # landmark
//!
//! Long-horizon goal reaching by mapping the state space with landmarks (Huang, Liu, Su,
//! NeurIPS 2019): hindsight-relabelled goal-conditioned learners, a landmark graph over the
//! visited states, and planning over that graph.
//!
//! The data flows env → replay → learner ([`agent`]) → [`map`] → [`eval`] → [`config`] →
//! [`run`] folder → [`stages`], over the modules of `landmark-core` (tables, layout, geometry,
//! graph), which are re-exported here under their paths; each module uses only the modules of
//! lower layers (docs/DESIGN.md §8, checked by `tests/layers.rs`). Each stage binary in
//! `src/bin/` is a thin shell over one stage function, and stages talk only through the run
//! folder's Parquet tables.
#![warn(missing_docs)]

pub mod agent;
pub mod config;
pub mod env;
pub mod eval;
pub mod map;
pub mod replay;
pub mod rollout;
pub mod run;
pub mod stages;

// The modules that need neither libtorch nor MuJoCo live in `landmark-core`; they keep their
// paths here.
pub use landmark_core::{check, cli, error, metrics, rng, table};

pub use error::{Error, Result};
