//! The landmark map and planner's config section (`[planner]`): which landmarks, which edges,
//! which shortest paths and which subgoal rule, the planner rule (`paper` or `ours`) and each
//! addition of ours as its own key, with their defaults and checks.
use serde::{Deserialize, Serialize};

use crate::agent::Precision;
use crate::check::{Check, Interval, Invalid, at_least, in_range};

/// How landmarks are picked from the candidates.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Sampler {
    /// Farthest point sampling (the paper's choice).
    #[default]
    Fps,
    /// Uniformly random candidates (the ablation).
    Uniform,
}

/// How the planner takes part in training episodes once warm (`planner.mix`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PlanMix {
    /// A `plan_prob` share of the episodes is planned, every step of them with the exploration
    /// policy towards the planner's subgoal.
    #[default]
    Episode,
    /// Every episode has a map; each step follows the planner's subgoal with the greedy actor with
    /// probability `plan_prob`, else the exploration policy towards the episode's goal (the
    /// authors' training loop).
    Step,
}

/// All-pairs shortest paths over the landmark graph.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ShortestPathKind {
    /// Exact Floyd–Warshall.
    #[default]
    Exact,
    /// The authors' softmax-weighted min-plus iteration (`soft_rounds`, `soft_temperature`).
    Soft,
}

/// How the next subgoal is chosen among the landmarks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SubgoalKind {
    /// `argmin_i d(s, l_i) + D(l_i, g)` (the paper).
    #[default]
    Argmin,
    /// Sampled with probabilities `softmax(−score / subgoal_temperature)` (the authors' code).
    Softmax,
}

/// Which planner rules apply (`planner.rule`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PlannerRule {
    /// The paper's planner exactly: shortest paths over the τ-clipped graph, the landmark
    /// minimising `d(s, l) + D(l, g)` from the network's distances, straight for `g` when
    /// `d(s, g) ≤ τ`. Each addition below is off whatever its key says: `min_edge` = 0,
    /// `best_incoming`, `replan_stuck`, `follow_route` and `nearest_fallback` false,
    /// `stall_steps` = 0.
    Paper,
    /// The paper's planner with each addition as its own key says.
    #[default]
    Ours,
}

/// The landmark map and planner (`[planner]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerConfig {
    /// Use the planner at all (training exploration and test-mode evaluation).
    pub enabled: bool,
    /// Landmarks in the map.
    pub landmarks: usize,
    /// Replay states drawn uniformly as candidates before sampling landmarks.
    pub candidates: usize,
    /// Edge clip threshold τ in the distance's unit (steps under the default `discount-inverse`;
    /// see [`crate::agent::DistanceKind`]): estimated distances above it are not trusted.
    pub tau: f64,
    /// Landmark sampler.
    pub sampler: Sampler,
    /// `paper` (exactly the paper's planner) or `ours` (with the additions below as set).
    pub rule: PlannerRule,
    /// Addition: keep each landmark's best incoming edge even above τ, as the authors' code
    /// does (the paper keeps only edges within τ).
    pub best_incoming: bool,
    /// Addition: least cost, in steps, of a move to a landmark (or goal) the agent is not
    /// already within δ of. The learned distance counts steps until *within δ*, so it is ≈ 0 between landmarks
    /// closer than δ plus one step; summed along a path such zeros made every landmark look a
    /// step from every goal (measured on reach2d: `D(l, g)` ≈ 0.7 for all landmarks).
    pub min_edge: f64,
    /// Shortest-path algorithm.
    pub shortest_path: ShortestPathKind,
    /// Rounds of the soft min-plus iteration.
    pub soft_rounds: u32,
    /// Temperature T of the soft min-plus iteration, in steps (the authors' `heat = 0.9` on
    /// values is T = 1/0.9).
    pub soft_temperature: f64,
    /// Number format of the planner's distance calls.
    pub precision: Precision,
    /// Subgoal rule.
    pub subgoal: SubgoalKind,
    /// Temperature of softmax subgoal sampling.
    pub subgoal_temperature: f64,
    /// Training episodes between map rebuilds.
    pub refresh_every: u64,
    /// Addition: landmark pairs whose achieved goals lie farther apart than this (goal units,
    /// the env's goal metric) are not evaluated and never become edges. A distance counts the
    /// steps until the achieved goal is within the reward's radius δ of the goal, so an edge
    /// within τ spans at most τ × the largest goal displacement of one step + δ: set to that,
    /// it drops only edges the critic rates within τ that no agent could travel in τ steps,
    /// and the refresh evaluates only the pairs that can be edges (PointMaze, τ = 4 steps at
    /// ≤ 0.2 units a step and δ = 2.5: 3.3 units, 10% of the pairs of OGBench's large maze).
    /// Unset: every pair.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_edge_length: Option<f64>,
    /// Maps a planned evaluation spreads its test episodes over, each built afresh from the
    /// replay (the authors rebuild the map for every test episode): success then averages over
    /// landmark draws instead of hanging on one map.
    pub eval_maps: u32,
    /// Addition: in test episodes, drop the subgoal landmark and plan again when the observation repeats
    /// exactly while heading for it: env and greedy policy are deterministic, so the agent
    /// would stay there for good (on the plane, pressed into a wall towards a landmark round a
    /// corner). Observations with velocities or time never repeat, so MuJoCo envs are
    /// unaffected.
    pub replan_stuck: bool,
    /// Addition (0 = off): in test episodes, when the achieved goal has moved less than
    /// `stall_radius` over the last `stall_steps` steps towards one subgoal, drop that landmark
    /// and plan again; when the subgoal is the goal itself (nothing to drop), act with the
    /// exploration policy until the achieved goal moves again. The continuous form of
    /// `replan_stuck`, whose exact repeats never happen in MuJoCo: there the greedy ant was seen
    /// pressed for hundreds of steps into a wall's corner towards a landmark round it, or
    /// standing still in free space towards the goal (BENCHMARKS, AntMaze).
    pub stall_steps: u32,
    /// The net displacement (goal units, the env's goal metric) under which `stall_steps` steps
    /// count as stalled.
    pub stall_radius: f64,
    /// Addition: a landmark already within δ costs 0 to reach, and when it is the best one the
    /// planner heads for the next landmark on its route (or the goal, where the route leaves the
    /// map): under the paper's rule an agent at its subgoal keeps that subgoal.
    pub follow_route: bool,
    /// The radius (goal units, the env's goal metric) within which `follow_route` counts a
    /// landmark as reached; unset: δ. In Large AntMaze (δ = 5) a hop from a landmark counted
    /// reached at δ is δ plus an edge, where the greedy ant begins to fail.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reach_radius: Option<f64>,
    /// Head straight for the goal when `d(s, g)` is at most this (the distance's unit); unset:
    /// τ. The authors go straight only within 10 steps.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub direct_within: Option<f64>,
    /// Addition: when no landmark is within τ of the goal (or of the state), trust the nearest
    /// one, so an unmapped goal is approached through the map's frontier rather than straight
    /// through walls (the paper then has no route and heads straight for the goal).
    pub nearest_fallback: bool,
    /// Fraction of training episodes (under `mix = "episode"`) or of training steps (under
    /// `mix = "step"`) driven by the planner once warm.
    pub plan_prob: f64,
    /// Whether the planner drives whole training episodes or single steps.
    pub mix: PlanMix,
    /// Training episodes before the planner drives any.
    pub warmup_episodes: u64,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig {
            enabled: false,
            landmarks: 100,
            candidates: 1000,
            tau: 5.0,
            sampler: Sampler::Fps,
            rule: PlannerRule::Ours,
            best_incoming: true,
            min_edge: 1.0,
            shortest_path: ShortestPathKind::Exact,
            soft_rounds: 20,
            soft_temperature: 1.0 / 0.9,
            precision: Precision::F32,
            subgoal: SubgoalKind::Argmin,
            subgoal_temperature: 1.0,
            refresh_every: 1,
            max_edge_length: None,
            eval_maps: 10,
            replan_stuck: true,
            stall_steps: 0,
            stall_radius: 0.5,
            follow_route: true,
            reach_radius: None,
            direct_within: None,
            nearest_fallback: true,
            plan_prob: 0.5,
            mix: PlanMix::Episode,
            warmup_episodes: 20,
        }
    }
}

impl PlannerConfig {
    /// The settings the planner runs with: these, or under `rule = "paper"` these with every
    /// addition turned off.
    pub fn effective(&self) -> PlannerConfig {
        match self.rule {
            PlannerRule::Ours => self.clone(),
            PlannerRule::Paper => PlannerConfig {
                min_edge: 0.0,
                best_incoming: false,
                replan_stuck: false,
                stall_steps: 0,
                follow_route: false,
                nearest_fallback: false,
                max_edge_length: None,
                ..self.clone()
            },
        }
    }

    /// Check every `[planner]` value, naming the key of a rejected one.
    pub fn check(&self) -> Check {
        at_least("planner.landmarks", self.landmarks as u64, 2)?;
        if self.candidates < self.landmarks {
            return Err(Invalid::across(
                &["planner.candidates", "planner.landmarks"],
                format!(
                    "`planner.candidates` = {} is out of range; it must be at least `planner.landmarks` = {}",
                    self.candidates, self.landmarks
                ),
            ));
        }
        in_range("planner.tau", self.tau, Interval::Positive)?;
        in_range("planner.min_edge", self.min_edge, Interval::NonNegative)?;
        in_range("planner.stall_radius", self.stall_radius, Interval::Positive)?;
        if let Some(r) = self.reach_radius {
            in_range("planner.reach_radius", r, Interval::NonNegative)?;
        }
        if let Some(d) = self.direct_within {
            in_range("planner.direct_within", d, Interval::NonNegative)?;
        }
        if let Some(r) = self.max_edge_length {
            in_range("planner.max_edge_length", r, Interval::Positive)?;
        }
        if self.rule == PlannerRule::Ours && self.min_edge > self.tau {
            // Edges are raised to `min_edge` before the τ clip (`planner::connect`).
            return Err(Invalid::across(
                &["planner.min_edge", "planner.tau"],
                format!(
                    "`planner.min_edge` = {:?} exceeds `planner.tau` = {:?}: every edge would be raised \
                     above τ and dropped; lower `planner.min_edge` or raise `planner.tau`",
                    self.min_edge, self.tau
                ),
            ));
        }
        at_least("planner.soft_rounds", self.soft_rounds.into(), 1)?;
        in_range("planner.soft_temperature", self.soft_temperature, Interval::Positive)?;
        in_range("planner.subgoal_temperature", self.subgoal_temperature, Interval::Positive)?;
        at_least("planner.refresh_every", self.refresh_every, 1)?;
        at_least("planner.eval_maps", u64::from(self.eval_maps), 1)?;
        in_range("planner.plan_prob", self.plan_prob, Interval::Probability)
    }
}
