//! Evaluation: episodes run until success ([`episode`]), the same driven by the landmark
//! planner ([`planned`]) and split into the hops between its subgoals ([`hops`]), start–goal pair sets for universal goal reaching ([`pairs`]) and the
//! accuracy of a learner's distances against an oracle ([`accuracy`]).
pub mod accuracy;
pub mod episode;
pub mod hops;
pub mod pairs;
pub mod planned;

pub use episode::{Outcome, run_to_horizon, run_until_success, success_rate};
