//! The landmark map (paper §5.3–5.4): landmark selection ([`landmarks`]) and the landmark graph
//! with its shortest paths ([`graph`]), both over plain arrays; the map of a learner and the
//! planner over it ([`planner`], which reads distances from an [`crate::agent::Agent`]'s
//! values); the map's tables ([`tables`]); and its config section, `[planner]` ([`config`]).
pub mod config;
pub mod planner;
pub mod tables;

pub use landmark_core::{graph, landmarks};

pub use config::{PlanMix, PlannerConfig, PlannerRule, Sampler, ShortestPathKind, SubgoalKind};
pub use graph::{GraphSummary, NO_HOP, ShortestPath, ShortestPaths, Weights};
pub use landmarks::{
    covering_radius, farthest_point_sampling, farthest_point_sampling_with, sample_candidates,
    uniform_landmarks,
};
