//! # landmark
//!
//! Long-horizon goal reaching by mapping the state space with landmarks (Huang, Liu, Su,
//! NeurIPS 2019): hindsight-relabelled goal-conditioned learners, a landmark graph over the
//! visited states, and planning over that graph.
//!
//! The data flows env → replay → learner → map → planner → eval; each stage binary in
//! `src/bin/` is a thin shell over these modules, and stages talk only through Parquet tables.
#![warn(missing_docs)]

pub mod ablate;
pub mod agent;
pub mod cli;
pub mod collect;
pub mod config;
pub mod env;
pub mod error;
pub mod eval;
pub mod evaluate;
pub mod lock;
pub mod map;
pub mod metrics;
pub mod pairs;
pub mod replay;
pub mod rng;
pub mod rollout;
pub mod table;
pub mod train;

pub use error::{Error, Result};
