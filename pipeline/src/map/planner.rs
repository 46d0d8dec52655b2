//! The landmark map of a learner and the planner over it (paper §5.2–5.3, DESIGN §1 and §6).
//!
//! A map refresh costs one batched distance call over all landmark pairs plus all-pairs shortest
//! paths; a new goal costs one batched call of `k` rows plus an `O(k²)` min-plus for the goal
//! column `D(l_i, g)`; a step costs one batch of `k + 1` rows and an `O(k)` scan.
use rand::Rng as _;

use crate::agent::{Agent, distances};
use crate::config::{DistanceKind, PlannerConfig, Sampler, ShortestPathKind, SubgoalKind};
use crate::error::{Error, Result};
use crate::replay::ReplayStore;
use crate::rng::Rng;

use super::graph::{ShortestPath, ShortestPaths, Weights};
use super::landmarks;

/// Landmarks with their learned-distance graph and its shortest paths.
#[derive(Clone, Debug)]
pub struct LandmarkMap {
    /// Number of landmarks `k`.
    pub k: usize,
    /// Observation length.
    pub obs_dim: usize,
    /// Goal length.
    pub goal_dim: usize,
    /// Landmark observations, `k · obs_dim`.
    pub obs: Vec<f32>,
    /// Landmark achieved goals, `k · goal_dim`.
    pub goals: Vec<f32>,
    /// Where each landmark came from in the replay: `(episode, t)`.
    pub sources: Vec<(u64, u32)>,
    /// Network distance estimates `d(l_i, l_j)` before the clip.
    pub estimates: Weights,
    /// The graph after the τ clip (and best-incoming rule).
    pub kept: Weights,
    /// Shortest paths over the kept graph.
    pub paths: ShortestPaths,
}

impl LandmarkMap {
    /// Landmark `i`'s achieved goal.
    pub fn goal(&self, i: usize) -> &[f32] {
        &self.goals[i * self.goal_dim..(i + 1) * self.goal_dim]
    }
}

/// The shortest-path method a planner config asks for.
pub fn shortest_path_method(cfg: &PlannerConfig) -> ShortestPath {
    match cfg.shortest_path {
        ShortestPathKind::Exact => ShortestPath::Exact,
        ShortestPathKind::Soft => {
            ShortestPath::Soft { rounds: cfg.soft_rounds, temperature: cfg.soft_temperature as f32 }
        }
    }
}

/// Build the map of `agent` over the states in `store`: draw `cfg.candidates` transitions
/// uniformly, pick `cfg.landmarks` of them (FPS on achieved goals, or uniformly), estimate all
/// pairwise distances in one batched call, clip at τ and solve all-pairs shortest paths.
pub fn build_map(
    store: &ReplayStore,
    agent: &dyn Agent,
    cfg: &PlannerConfig,
    kind: DistanceKind,
    rng: &mut Rng,
) -> Result<LandmarkMap> {
    if store.is_empty() {
        return Err(Error::input("cannot build a landmark map from an empty replay"));
    }
    let spec = store.spec();
    let (od, gd) = (spec.obs_dim, spec.goal_dim);
    let n = cfg.candidates.min(store.len());
    let mut cand_obs = Vec::with_capacity(n * od);
    let mut cand_goal = Vec::with_capacity(n * gd);
    let mut cand_src = Vec::with_capacity(n);
    for _ in 0..n {
        let (e, t) = store.sample_index(rng);
        let ep = store.episode(e);
        cand_obs.extend_from_slice(ep.obs(t));
        cand_goal.extend_from_slice(ep.achieved_goal(t));
        cand_src.push((ep.id, t as u32));
    }
    let k = cfg.landmarks.min(n);
    let picked = match cfg.sampler {
        Sampler::Fps => landmarks::farthest_point_sampling(&cand_goal, gd, k, rng)?,
        Sampler::Uniform => landmarks::uniform_landmarks(n, k, rng),
    };
    let rows = |src: &[f32], w: usize| -> Vec<f32> {
        picked.iter().flat_map(|&i| src[i * w..(i + 1) * w].iter().copied()).collect()
    };
    let (obs, goals) = (rows(&cand_obs, od), rows(&cand_goal, gd));
    let sources = picked.iter().map(|&i| cand_src[i]).collect();

    // Row i·k + j asks for d(l_i, l_j): landmark i's observation with landmark j's goal.
    let mut pair_obs = Vec::with_capacity(k * k * od);
    let mut pair_goal = Vec::with_capacity(k * k * gd);
    for i in 0..k {
        for _ in 0..k {
            pair_obs.extend_from_slice(&obs[i * od..(i + 1) * od]);
        }
        pair_goal.extend_from_slice(&goals);
    }
    let d = distances(agent, &pair_obs, &pair_goal, kind)?;
    let estimates = Weights::from_row_major(k, &d)?;
    let kept = estimates.clip(cfg.tau as f32, cfg.best_incoming)?;
    let paths = kept.shortest_paths(shortest_path_method(cfg));
    Ok(LandmarkMap { k, obs_dim: od, goal_dim: gd, obs, goals, sources, estimates, kept, paths })
}

/// Plans subgoals for one goal at a time over a [`LandmarkMap`].
#[derive(Clone, Debug)]
pub struct Planner {
    cfg: PlannerConfig,
    kind: DistanceKind,
    map: LandmarkMap,
    goal: Vec<f32>,
    /// `D(l_i, g) = min_j D[i][j] + d(l_j, g)`, with `d(l_j, g)` clipped at τ.
    to_goal: Vec<f32>,
    /// Success threshold: a landmark within δ (goal-space Euclidean) counts as reached.
    delta: f32,
}

impl Planner {
    /// A planner over `map`; landmarks within `delta` of the achieved goal count as reached.
    pub fn new(map: LandmarkMap, cfg: &PlannerConfig, kind: DistanceKind, delta: f32) -> Planner {
        Planner { cfg: cfg.clone(), kind, to_goal: vec![f32::INFINITY; map.k], map, goal: Vec::new(), delta }
    }

    /// The map planned over.
    pub fn map(&self) -> &LandmarkMap {
        &self.map
    }

    /// The goal column `D(l_i, g)` of the current goal.
    pub fn to_goal(&self) -> &[f32] {
        &self.to_goal
    }

    /// Edges longer than τ are not trusted, except, with `best_incoming`, the shortest one (as
    /// the authors keep each node's best incoming edge): without it a goal or a state beyond τ
    /// of every landmark would have no route at all.
    fn trust_limit(&self, d: &[f32]) -> f32 {
        let tau = self.cfg.tau as f32;
        if self.cfg.best_incoming { tau.max(d.iter().copied().fold(f32::INFINITY, f32::min)) } else { tau }
    }

    /// Start planning for `goal`: one batched call for `d(l_j, g)` and an `O(k²)` min-plus.
    pub fn set_goal(&mut self, agent: &dyn Agent, goal: &[f32]) -> Result<()> {
        let k = self.map.k;
        let goals: Vec<f32> = goal.iter().copied().cycle().take(k * goal.len()).collect();
        let d = distances(agent, &self.map.obs, &goals, self.kind)?;
        let limit = self.trust_limit(&d);
        let last: Vec<f32> = d.iter().map(|x| if *x <= limit { *x } else { f32::INFINITY }).collect();
        self.to_goal = self.map.paths.min_plus_column(&last);
        self.goal = goal.to_vec();
        Ok(())
    }

    /// The goal to pursue from observation `obs` (achieved goal `achieved`): the episode's
    /// goal when `d(s, g) ≤ τ` or no landmark leads there, else the landmark minimising
    /// `d(s, l_i) + D(l_i, g)` over trusted edges `d(s, l_i)` (see `trust_limit`) among
    /// those not already reached.
    pub fn subgoal(
        &self,
        agent: &dyn Agent,
        obs: &[f32],
        achieved: &[f32],
        rng: &mut Rng,
    ) -> Result<Vec<f32>> {
        let (k, gd) = (self.map.k, self.map.goal_dim);
        let rows_obs: Vec<f32> = obs.iter().copied().cycle().take((k + 1) * obs.len()).collect();
        let mut rows_goal = self.map.goals.clone();
        rows_goal.extend_from_slice(&self.goal);
        let d = distances(agent, &rows_obs, &rows_goal, self.kind)?;
        if d[k] <= self.cfg.tau as f32 {
            return Ok(self.goal.clone());
        }
        // Landmarks already reached would hold the agent in place: leave them out.
        let open: Vec<f32> = (0..k)
            .map(|i| {
                let reached = euclidean(achieved, &self.map.goals[i * gd..(i + 1) * gd]) <= self.delta;
                if reached { f32::INFINITY } else { d[i] }
            })
            .collect();
        let limit = self.trust_limit(&open);
        let scores: Vec<f32> = open
            .iter()
            .zip(&self.to_goal)
            .map(|(d, g)| if *d <= limit { d + g } else { f32::INFINITY })
            .collect();
        let choice = match self.cfg.subgoal {
            SubgoalKind::Argmin => argmin(&scores),
            SubgoalKind::Softmax => softmax_sample(&scores, self.cfg.subgoal_temperature as f32, rng),
        };
        Ok(match choice {
            Some(i) => self.map.goal(i).to_vec(),
            None => self.goal.clone(),
        })
    }
}

fn euclidean(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f32>().sqrt()
}

/// Index of the smallest finite score (the first on ties).
fn argmin(scores: &[f32]) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (i, s) in scores.iter().enumerate() {
        if s.is_finite() && best.is_none_or(|b| *s < scores[b]) {
            best = Some(i);
        }
    }
    best
}

/// Sample an index with probability `∝ exp(−score / temperature)` over finite scores.
fn softmax_sample(scores: &[f32], temperature: f32, rng: &mut Rng) -> Option<usize> {
    let best = argmin(scores)?;
    let low = scores[best];
    let weights: Vec<f64> = scores
        .iter()
        .map(|s| if s.is_finite() { (-((s - low) / temperature) as f64).exp() } else { 0.0 })
        .collect();
    let total: f64 = weights.iter().sum();
    let mut x = rng.random::<f64>() * total;
    for (i, w) in weights.iter().enumerate() {
        if *w > 0.0 {
            if x < *w {
                return Some(i);
            }
            x -= w;
        }
    }
    Some(best)
}
