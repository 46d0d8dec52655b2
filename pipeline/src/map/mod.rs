//! The landmark map (paper §5.2–5.3), as pure algorithms over plain arrays: landmark
//! selection ([`landmarks`]) and the landmark graph with its shortest paths ([`graph`]).
//! Distance estimates come in from the caller (a network, or Euclidean for tests); nothing here
//! learns or touches files.
pub mod graph;
pub mod landmarks;
pub mod planner;
pub mod tables;

pub use graph::{GraphSummary, NO_HOP, ShortestPath, ShortestPaths, Weights};
pub use landmarks::{
    covering_radius, farthest_point_sampling, farthest_point_sampling_with, sample_candidates,
    uniform_landmarks,
};
