//! The landmark map (paper §5.2–5.3), as pure algorithms over plain arrays: landmark
//! selection ([`landmarks`]) and the landmark graph with its shortest paths ([`graph`]), the
//! planner over it ([`planner`]), its tables ([`tables`]) and its accuracy against an oracle
//! ([`accuracy`]). Distance estimates come from a learner's values; the graph algorithms
//! themselves work on plain arrays.
pub mod accuracy;
pub mod graph;
pub mod landmarks;
pub mod planner;
pub mod tables;

pub use graph::{GraphSummary, NO_HOP, ShortestPath, ShortestPaths, Weights};
pub use landmarks::{
    covering_radius, farthest_point_sampling, farthest_point_sampling_with, sample_candidates,
    uniform_landmarks,
};
