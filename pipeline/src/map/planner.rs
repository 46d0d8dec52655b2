//! The landmark map of a learner and the planner over it (paper §5.3–5.4, docs/DESIGN.md §1 and §6).
//!
//! A map refresh costs one batched distance call over all landmark pairs plus all-pairs shortest
//! paths; a new goal costs one batched call of `k` rows plus an `O(k²)` min-plus for the goal
//! column `D(l_i, g)`; a step costs one batch of `k + 1` rows and an `O(k)` scan.
use rand::Rng as _;

use super::config::{PlannerConfig, Sampler, ShortestPathKind, SubgoalKind};
use crate::agent::{Agent, distances};
use crate::agent::{DistanceKind, Precision};
use crate::env::GoalMetric;
use crate::error::{Error, Result};
use crate::replay::ReplayStore;
use crate::rng::Rng;

use super::graph::{NO_HOP, ShortestPath, ShortestPaths, Weights};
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
/// uniformly, pick `cfg.landmarks` of them (FPS on achieved goals under the env's goal
/// `metric`, or uniformly), estimate all pairwise distances in one batched call (only the pairs
/// within `max_edge_length` under `metric`, where that is set), clip at τ and solve all-pairs
/// shortest paths.
pub fn build_map(
    store: &ReplayStore,
    agent: &dyn Agent,
    cfg: &PlannerConfig,
    kind: DistanceKind,
    metric: &GoalMetric,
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
        Sampler::Fps => {
            landmarks::farthest_point_sampling(&cand_goal, gd, |a, b| metric.distance(a, b), k, rng)?
        }
        Sampler::Uniform => landmarks::uniform_landmarks(n, k, rng),
    };
    let rows = |src: &[f32], w: usize| -> Vec<f32> {
        picked.iter().flat_map(|&i| src[i * w..(i + 1) * w].iter().copied()).collect()
    };
    let (obs, goals) = (rows(&cand_obs, od), rows(&cand_goal, gd));
    let sources = picked.iter().map(|&i| cand_src[i]).collect();
    let near = cfg.effective().max_edge_length.map(|r| (metric, r as f32));
    let estimates = landmark_estimates(agent, k, &obs, &goals, kind, cfg.precision, near)?;
    let (kept, paths) = connect(&estimates, cfg)?;
    Ok(LandmarkMap { k, obs_dim: od, goal_dim: gd, obs, goals, sources, estimates, kept, paths })
}

/// The network's distance estimates `d(l_i, l_j)` between `k` landmarks given by their
/// observations (`k · obs_dim` values) and achieved goals (`k · goal_dim`): one batched call,
/// row by row (landmark `i`'s observation with landmark `j`'s goal, `j` fastest). With
/// `near = Some((metric, r))` only the pairs whose goals lie within `r` under `metric` are
/// evaluated; the others are +∞, no edge.
pub fn landmark_estimates(
    agent: &dyn Agent,
    k: usize,
    obs: &[f32],
    goals: &[f32],
    kind: DistanceKind,
    precision: Precision,
    near: Option<(&GoalMetric, f32)>,
) -> Result<Weights> {
    let od = obs.len() / k.max(1);
    let gd = goals.len() / k.max(1);
    let goal = |i: usize| &goals[i * gd..(i + 1) * gd];
    let within = |i: usize, j: usize| near.is_none_or(|(m, r)| m.distance(goal(i), goal(j)) <= r);
    let pairs: Vec<(usize, usize)> =
        (0..k).flat_map(|i| (0..k).map(move |j| (i, j))).filter(|&(i, j)| within(i, j)).collect();
    let mut pair_obs = Vec::with_capacity(pairs.len() * od);
    let mut pair_goal = Vec::with_capacity(pairs.len() * gd);
    for &(i, j) in &pairs {
        pair_obs.extend_from_slice(&obs[i * od..(i + 1) * od]);
        pair_goal.extend_from_slice(goal(j));
    }
    let d = distances(agent, &pair_obs, &pair_goal, kind, precision)?;
    let mut all = vec![f32::INFINITY; k * k];
    for (&(i, j), x) in pairs.iter().zip(d) {
        all[i * k + j] = x;
    }
    Weights::from_row_major(k, &all)
}

/// The graph a planner trusts from landmark distance `estimates`: edges raised to `min_edge`,
/// clipped at τ (keeping best incoming edges if asked), and its shortest paths.
pub fn connect(estimates: &Weights, cfg: &PlannerConfig) -> Result<(Weights, ShortestPaths)> {
    let cfg = &cfg.effective();
    let kept = estimates.with_floor(cfg.min_edge as f32).clip(cfg.tau as f32, cfg.best_incoming)?;
    let paths = kept.shortest_paths(shortest_path_method(cfg));
    Ok((kept, paths))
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
    /// The minimising `j` of `to_goal[i]`: where the route from `l_i` leaves the map for the goal.
    exit: Vec<u32>,
    /// The landmarks with a route to the goal, by `to_goal` ascending (then index): the order in
    /// which a step's search evaluates `d(s, l_i)`.
    by_to_goal: Vec<u32>,
    /// Distances `d(l_j, g)` of the landmarks to the goal (raised to `min_edge` where not within δ).
    goal_links: Vec<f32>,
    /// Landmarks taken out for the current goal by [`Planner::block`].
    blocked: Vec<bool>,
    /// Shortest paths without the blocked landmarks, once any is.
    rerouted: Option<ShortestPaths>,
    /// The env's goal metric, by which a landmark within `delta` counts as reached.
    metric: GoalMetric,
    /// Success threshold δ.
    delta: f32,
}

impl Planner {
    /// A planner over `map`; landmarks within `delta` of the achieved goal under the env's goal
    /// `metric` count as reached.
    pub fn new(
        map: LandmarkMap,
        cfg: &PlannerConfig,
        kind: DistanceKind,
        metric: GoalMetric,
        delta: f32,
    ) -> Planner {
        let (to_goal, exit) = (vec![f32::INFINITY; map.k], vec![NO_HOP; map.k]);
        Planner {
            cfg: cfg.effective(),
            kind,
            to_goal,
            exit,
            by_to_goal: Vec::new(),
            goal_links: vec![f32::INFINITY; map.k],
            blocked: vec![false; map.k],
            rerouted: None,
            map,
            goal: Vec::new(),
            metric,
            delta,
        }
    }

    /// The planner's options, as it applies them ([`PlannerConfig::effective`]).
    pub fn config(&self) -> &PlannerConfig {
        &self.cfg
    }

    /// The env's goal metric the planner measures reaching with.
    pub fn metric(&self) -> &GoalMetric {
        &self.metric
    }

    /// The map planned over.
    pub fn map(&self) -> &LandmarkMap {
        &self.map
    }

    /// The goal column `D(l_i, g)` of the current goal.
    pub fn to_goal(&self) -> &[f32] {
        &self.to_goal
    }

    /// Edges longer than τ are not trusted, except the shortest one when nothing is within τ: a
    /// goal or a state beyond τ of every landmark is linked to its nearest landmark, so an
    /// unmapped goal is approached through the map's frontier instead of straight through walls.
    /// (The graph itself keeps long edges only with `best_incoming`.)
    fn trust_limit(&self, d: &[f32]) -> f32 {
        let tau = self.cfg.tau as f32;
        if !self.cfg.nearest_fallback {
            return tau;
        }
        tau.max(d.iter().copied().fold(f32::INFINITY, f32::min))
    }

    /// Raise `d(l_i, target)` to `min_edge` for landmarks not within δ of `target`.
    fn floor_unreached(&self, d: &mut [f32], target: &[f32]) {
        let floor = self.cfg.min_edge as f32;
        for (i, x) in d.iter_mut().enumerate() {
            if self.metric.distance(self.map.goal(i), target) > self.delta {
                *x = x.max(floor);
            }
        }
    }

    /// Start planning for `goal`: one batched call for `d(l_j, g)` and an `O(k²)` min-plus.
    /// Forgets the landmarks blocked for the previous goal.
    pub fn set_goal(&mut self, agent: &dyn Agent, goal: &[f32]) -> Result<()> {
        let k = self.map.k;
        let goals: Vec<f32> = goal.iter().copied().cycle().take(k * goal.len()).collect();
        let mut d = distances(agent, &self.map.obs, &goals, self.kind, self.cfg.precision)?;
        self.floor_unreached(&mut d, goal);
        (self.goal_links, self.blocked, self.rerouted) = (d, vec![false; k], None);
        self.goal = goal.to_vec();
        self.solve_column();
        Ok(())
    }

    /// The shortest paths planned over: the map's, or those without the blocked landmarks.
    fn paths(&self) -> &ShortestPaths {
        self.rerouted.as_ref().unwrap_or(&self.map.paths)
    }

    /// `to_goal`, `exit` and `by_to_goal` from the goal links of the landmarks not blocked
    /// (trusted up to `trust_limit` among them) and the current paths.
    fn solve_column(&mut self) {
        let open: Vec<f32> = self
            .goal_links
            .iter()
            .zip(&self.blocked)
            .map(|(&x, &b)| if b { f32::INFINITY } else { x })
            .collect();
        let limit = self.trust_limit(&open);
        let links: Vec<f32> = open.iter().map(|&x| if x <= limit { x } else { f32::INFINITY }).collect();
        (self.to_goal, self.exit) = self.paths().min_plus_column(&links);
        let k = self.map.k as u32;
        self.by_to_goal = (0..k).filter(|&i| self.to_goal[i as usize].is_finite()).collect();
        self.by_to_goal
            .sort_by(|&a, &b| self.to_goal[a as usize].total_cmp(&self.to_goal[b as usize]).then(a.cmp(&b)));
    }

    /// Take the landmarks at `subgoal` out of the map until the next [`Planner::set_goal`]: the
    /// policy was seen unable to reach them (see `planner.replan_stuck`). Routes are solved
    /// again without them (one all-pairs shortest-path solve). Returns whether a landmark was
    /// newly blocked (the episode's goal itself cannot be).
    pub fn block(&mut self, subgoal: &[f32]) -> Result<bool> {
        let k = self.map.k;
        let newly: Vec<usize> = (0..k).filter(|&i| !self.blocked[i] && self.map.goal(i) == subgoal).collect();
        if newly.is_empty() {
            return Ok(false);
        }
        for &i in &newly {
            self.blocked[i] = true;
        }
        let (kept, blocked) = (&self.map.kept, &self.blocked);
        let without = Weights::from_fn(k, |a, b| {
            if a != b && (blocked[a] || blocked[b]) { f32::INFINITY } else { kept.get(a, b) }
        })?;
        self.rerouted = Some(without.shortest_paths(shortest_path_method(&self.cfg)));
        self.solve_column();
        Ok(true)
    }

    /// One batched call for `d(s, l_i)` of the landmarks `which`, then `d(s, g)` when `with_goal`.
    /// Always in `f32`: on these small batches bfloat16 was measured slower, not faster
    /// (`benches/planner_latency.rs`).
    fn distances_from(
        &self,
        agent: &dyn Agent,
        obs: &[f32],
        which: &[usize],
        with_goal: bool,
    ) -> Result<Vec<f32>> {
        let rows = which.len() + usize::from(with_goal);
        let rows_obs: Vec<f32> = obs.iter().copied().cycle().take(rows * obs.len()).collect();
        let mut rows_goal: Vec<f32> = which.iter().flat_map(|&i| self.map.goal(i).iter().copied()).collect();
        if with_goal {
            rows_goal.extend_from_slice(&self.goal);
        }
        distances(agent, &rows_obs, &rows_goal, self.kind, Precision::F32)
    }

    /// All landmarks' `d(s, l_i)`, then `d(s, g)` (the last entry).
    fn all_distances_from(&self, agent: &dyn Agent, obs: &[f32]) -> Result<Vec<f32>> {
        self.distances_from(agent, obs, &(0..self.map.k).collect::<Vec<_>>(), true)
    }

    /// The best route from `obs`: [`Route::Direct`] when `d(s, g) ≤ τ` (or `direct_within`), else the landmark
    /// minimising the score of [`Planner::scores`] (the first on ties) — found without scoring
    /// every landmark. Landmarks are evaluated in batches of doubling size by increasing
    /// `D(l_i, g)`; a landmark not yet reached costs at least `min_edge`, so once one is trusted
    /// (within τ) the search stops at the first landmark with `min_edge + D(l_i, g)` above the
    /// best score. Only when none is within τ are all evaluated, for the nearest-landmark rule.
    fn best_route(&self, agent: &dyn Agent, obs: &[f32], achieved: &[f32]) -> Result<Route> {
        let (tau, floor, k) = (self.cfg.tau as f32, self.cfg.min_edge as f32, self.map.k);
        // NaN: not evaluated yet; a blocked landmark is never a first hop.
        let mut first: Vec<f32> =
            self.blocked.iter().map(|&b| if b { f32::INFINITY } else { f32::NAN }).collect();
        let mut best: Option<(usize, f32)> = None;
        let mut trusted = false;
        let consider = |i: usize, d: f32, best: &mut Option<(usize, f32)>| {
            let score = d + self.to_goal[i];
            if d <= tau && score.is_finite() && best.is_none_or(|(j, b)| score < b || (score == b && i < j)) {
                *best = Some((i, score));
            }
        };
        for (i, f) in first.iter_mut().enumerate() {
            if f.is_nan() && self.reached(i, achieved) {
                (*f, trusted) = (0.0, true);
                consider(i, 0.0, &mut best);
            }
        }
        let pending: Vec<usize> =
            self.by_to_goal.iter().map(|&i| i as usize).filter(|&i| first[i].is_nan()).collect();
        let (mut next, mut batch, mut direct) = (0, FIRST_BATCH, None);
        while direct.is_none() || next < pending.len() {
            if direct.is_some()
                && trusted
                && best.is_some_and(|(_, b)| floor + self.to_goal[pending[next]] > b)
            {
                break;
            }
            let which = &pending[next..(next + batch).min(pending.len())];
            let d = self.distances_from(agent, obs, which, direct.is_none())?;
            if direct.is_none() {
                let to_goal = d[which.len()];
                if to_goal <= self.direct_limit() {
                    return Ok(Route::Direct(to_goal));
                }
                direct = Some(to_goal);
            }
            for (&i, &x) in which.iter().zip(&d) {
                first[i] = x.max(floor);
                trusted |= first[i] <= tau;
                consider(i, first[i], &mut best);
            }
            (next, batch) = (next + which.len(), batch * 2);
        }
        if !trusted && !self.cfg.nearest_fallback {
            return Ok(Route::Map(None));
        }
        if !trusted {
            // Nothing within τ: the nearest landmark is trusted, so every distance is needed.
            let rest: Vec<usize> = (0..k).filter(|&i| first[i].is_nan()).collect();
            if !rest.is_empty() {
                for (&i, &x) in rest.iter().zip(&self.distances_from(agent, obs, &rest, false)?) {
                    first[i] = x.max(floor);
                }
            }
            let scores = self.scores_of_first(first);
            best = argmin(&scores).map(|i| (i, scores[i]));
        }
        Ok(Route::Map(best))
    }

    /// Route scores `d(s, l_i) + D(l_i, g)` over trusted edges `d(s, l_i)` (see `trust_limit`),
    /// `+∞` elsewhere and for blocked landmarks; a landmark already reached (within δ of
    /// `achieved`) costs 0 to reach.
    fn scores(&self, d: &[f32], achieved: &[f32]) -> Vec<f32> {
        let first: Vec<f32> = (0..self.map.k)
            .map(|i| match (self.blocked[i], self.reached(i, achieved)) {
                (true, _) => f32::INFINITY,
                (false, true) => 0.0,
                (false, false) => d[i].max(self.cfg.min_edge as f32),
            })
            .collect();
        self.scores_of_first(first)
    }

    /// [`Planner::scores`] from the costs `first[i]` of reaching each landmark.
    fn scores_of_first(&self, first: Vec<f32>) -> Vec<f32> {
        let limit = self.trust_limit(&first);
        first
            .iter()
            .zip(&self.to_goal)
            .map(|(d, g)| if *d <= limit { d + g } else { f32::INFINITY })
            .collect()
    }

    /// Whether landmark `i` counts as reached (within `reach_radius`, by default δ, of
    /// `achieved`), which only the `follow_route` addition acts on.
    fn reached(&self, i: usize, achieved: &[f32]) -> bool {
        let radius = self.cfg.reach_radius.map_or(self.delta, |r| r as f32);
        self.cfg.follow_route && self.metric.distance(achieved, self.map.goal(i)) <= radius
    }

    /// The goal is pursued directly when `d(s, g)` is at most this: `direct_within`, else τ.
    fn direct_limit(&self) -> f32 {
        self.cfg.direct_within.unwrap_or(self.cfg.tau) as f32
    }

    /// The goal to pursue from observation `obs` (achieved goal `achieved`): the episode's
    /// goal when `d(s, g) ≤ τ` or no landmark leads there, else the landmark `l_i` minimising
    /// `d(s, l_i) + D(l_i, g)` — or, when `l_i` is already reached, the next landmark on its
    /// route (the goal itself where the route leaves the map at `l_i`).
    pub fn subgoal(
        &self,
        agent: &dyn Agent,
        obs: &[f32],
        achieved: &[f32],
        rng: &mut Rng,
    ) -> Result<Vec<f32>> {
        let choice = match self.cfg.subgoal {
            SubgoalKind::Argmin => match self.best_route(agent, obs, achieved)? {
                Route::Direct(_) => return Ok(self.goal.clone()),
                Route::Map(best) => best.map(|(i, _)| i),
            },
            SubgoalKind::Softmax => {
                let d = self.all_distances_from(agent, obs)?;
                if d[self.map.k] <= self.direct_limit() {
                    return Ok(self.goal.clone());
                }
                softmax_sample(&self.scores(&d, achieved), self.cfg.subgoal_temperature as f32, rng)
            }
        };
        let target = match choice {
            Some(i) if self.reached(i, achieved) => match self.exit[i] {
                NO_HOP => None,
                exit if exit as usize == i => None,
                exit => self.paths().next_hop(i, exit as usize),
            },
            other => other,
        };
        Ok(match target {
            Some(i) => self.map.goal(i).to_vec(),
            None => self.goal.clone(),
        })
    }

    /// The planner's estimate of the steps from `obs` to the current goal: `d(s, g)` when it is
    /// within τ, else the best route through the map (`+∞` when there is none).
    pub fn distance(&self, agent: &dyn Agent, obs: &[f32], achieved: &[f32]) -> Result<f32> {
        Ok(match self.best_route(agent, obs, achieved)? {
            Route::Direct(d) => d,
            Route::Map(best) => best.map_or(f32::INFINITY, |(_, score)| score),
        })
    }
}

/// Landmarks a step's route search evaluates first; each further batch is twice as large.
const FIRST_BATCH: usize = 32;

/// Where a step's best route goes.
#[derive(Debug, PartialEq)]
enum Route {
    /// Straight to the goal, `d(s, g)` ≤ τ away.
    Direct(f32),
    /// Through the landmark with the best score, and that score; `None` when no route.
    Map(Option<(usize, f32)>),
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

#[cfg(test)]
pub(crate) mod tests {
    use std::path::Path;

    use super::*;
    use crate::agent::Losses;
    use crate::env::{ActionValue, euclidean};
    use crate::replay::{Batch, Episode};

    /// A learner whose value is minus a known distance between the observation (a point in the
    /// plane, equal to its achieved goal) and the goal: no learning involved. It acts by heading
    /// straight for the goal at full speed, pressing into any wall between.
    pub(crate) struct KnownDistance(pub(crate) fn(&[f32], &[f32]) -> f32);

    impl Agent for KnownDistance {
        fn act(&self, obs: &[f32], goals: &[f32], _: bool, _: &mut Rng) -> Result<Vec<ActionValue>> {
            let step = |s: &[f32], g: &[f32]| {
                let d = [g[0] - s[0], g[1] - s[1]];
                let scale = d[0].abs().max(d[1].abs()).max(1.0);
                ActionValue::Continuous(vec![d[0] / scale, d[1] / scale])
            };
            Ok(obs.chunks(2).zip(goals.chunks(2)).map(|(s, g)| step(s, g)).collect())
        }
        fn update(&mut self, _: &Batch) -> Result<Losses> {
            unreachable!("the planner never trains")
        }
        fn observe(&mut self, _: &Episode) {}
        fn values(&self, obs: &[f32], goals: &[f32], _: Precision) -> Result<Vec<f32>> {
            Ok(obs.chunks(2).zip(goals.chunks(2)).map(|(s, g)| -(self.0)(s, g)).collect())
        }
        fn gamma(&self) -> f64 {
            1.0
        }
        fn save(&self, _: &Path) -> Result<()> {
            unreachable!("the planner never saves")
        }
        fn load(&mut self, _: &Path) -> Result<()> {
            unreachable!("the planner never loads")
        }
    }

    /// Euclidean, plus 10 for crossing the wall `y = 1, x < 1.5` (which blocks the direct way
    /// from the bottom-left to the top-left corner of a 2 × 2 square).
    fn walled(a: &[f32], b: &[f32]) -> f32 {
        let straight = euclidean(a, b);
        let crosses = (a[1] - 1.0) * (b[1] - 1.0) < 0.0 && {
            let x = a[0] + (b[0] - a[0]) * (1.0 - a[1]) / (b[1] - a[1]);
            x < 1.5
        };
        if crosses { straight + 10.0 } else { straight }
    }

    /// The map over landmarks at `points` (plane points, `x, y` pairs) under `agent`'s distance.
    pub(crate) fn map_of(points: &[f32], agent: &dyn Agent, cfg: &PlannerConfig) -> LandmarkMap {
        let k = points.len() / 2;
        let at = |i: usize| &points[2 * i..2 * i + 2];
        let estimates =
            Weights::from_fn(k, |i, j| -agent.values(at(i), at(j), Precision::F32).unwrap()[0]).unwrap();
        let (kept, paths) = connect(&estimates, cfg).unwrap();
        let (obs, goals, sources) = (points.to_vec(), points.to_vec(), vec![(0, 0); k]);
        LandmarkMap { k, obs_dim: 2, goal_dim: 2, obs, goals, sources, estimates, kept, paths }
    }

    /// A planner over `map` with the Euclidean goal metric and `neg-v` distances (the known
    /// distances below are minus the values).
    pub(crate) fn euclidean_planner(map: LandmarkMap, cfg: &PlannerConfig, delta: f32) -> Planner {
        Planner::new(map, cfg, DistanceKind::NegV, GoalMetric::euclidean(), delta)
    }

    /// Landmarks at the corners A (0,0), C (2,0), D (2,2), B (0,2), in that order.
    fn square_map(agent: &dyn Agent, tau: f32) -> (LandmarkMap, PlannerConfig) {
        let cfg = PlannerConfig { tau: tau as f64, best_incoming: false, ..PlannerConfig::default() };
        (map_of(&[0.0, 0.0, 2.0, 0.0, 2.0, 2.0, 0.0, 2.0], agent, &cfg), cfg)
    }

    /// The square map under the walled distance, τ 2.5, planning for B (0, 2).
    fn planner_to_b() -> (KnownDistance, Planner) {
        let agent = KnownDistance(walled);
        let (map, cfg) = square_map(&agent, 2.5);
        let mut planner = euclidean_planner(map, &cfg, 0.1);
        planner.set_goal(&agent, &[0.0, 2.0]).unwrap();
        (agent, planner)
    }

    fn plan(planner: &Planner, agent: &dyn Agent, at: [f32; 2]) -> Vec<f32> {
        planner.subgoal(agent, &at, &at, &mut crate::rng::rng(1, 0)).unwrap()
    }

    /// The full scan the route search must agree with: every landmark scored.
    fn full_route(planner: &Planner, agent: &dyn Agent, at: &[f32]) -> Route {
        let d = planner.all_distances_from(agent, at).unwrap();
        if d[planner.map.k] <= planner.direct_limit() {
            return Route::Direct(d[planner.map.k]);
        }
        let scores = planner.scores(&d, at);
        Route::Map(argmin(&scores).map(|i| (i, scores[i])))
    }

    proptest::proptest! {
        // Landmarks on a half-unit lattice make ties common; up to 150 of them need several
        // batches.
        #[test]
        fn the_route_search_finds_the_full_scans_argmin(
            cells in proptest::collection::vec((0u8..13, 0u8..13), 2..150),
            goal in (0u8..13, 0u8..13),
            states in proptest::collection::vec((0u8..13, 0u8..13), 1..8),
            blocked in proptest::collection::vec((0u8..13, 0u8..13), 0..6),
            tau in 0.5f32..6.0,
            min_edge in 0.0f32..2.0,
            delta in 0.0f32..0.6,
            follow_route in proptest::bool::ANY,
            nearest_fallback in proptest::bool::ANY,
            reach_radius in proptest::option::of(0.0f64..1.0),
            direct_within in proptest::option::of(0.0f64..6.0),
        ) {
            let half = |(x, y): (u8, u8)| [f32::from(x) * 0.5, f32::from(y) * 0.5];
            let points: Vec<f32> = cells.iter().flat_map(|&c| half(c)).collect();
            let agent = KnownDistance(walled);
            let cfg = PlannerConfig {
                tau: tau.into(),
                min_edge: min_edge.into(),
                best_incoming: false,
                follow_route,
                nearest_fallback,
                reach_radius,
                direct_within,
                ..PlannerConfig::default()
            };
            let mut planner = euclidean_planner(map_of(&points, &agent, &cfg), &cfg, delta);
            planner.set_goal(&agent, &half(goal)).unwrap();
            for b in blocked {
                planner.block(&half(b)).unwrap();
            }
            for s in states {
                let at = half(s);
                let (got, want) = (planner.best_route(&agent, &at, &at).unwrap(), full_route(&planner, &agent, &at));
                proptest::prop_assert_eq!(got, want);
            }
        }
    }

    #[test]
    fn a_blocked_landmark_leaves_the_map_until_the_next_goal() {
        let (agent, mut planner) = planner_to_b();
        // At C (reached) the route goes on to D (see below).
        assert_eq!(plan(&planner, &agent, [2.0, 0.0]), vec![2.0, 2.0]);
        assert!(planner.block(&[2.0, 2.0]).unwrap());
        assert!(!planner.block(&[2.0, 2.0]).unwrap(), "already blocked");
        assert!(!planner.block(&[1.0, 1.0]).unwrap(), "not a landmark");
        // D was the only way round the wall: no route is left, so straight for the goal.
        assert_eq!(planner.to_goal(), &[f32::INFINITY, f32::INFINITY, f32::INFINITY, 0.0]);
        assert_eq!(plan(&planner, &agent, [2.0, 0.0]), vec![0.0, 2.0]);
        assert_eq!(planner.distance(&agent, &[2.0, 0.0], &[2.0, 0.0]).unwrap(), f32::INFINITY);
        // A new goal brings D back.
        planner.set_goal(&agent, &[0.0, 2.0]).unwrap();
        assert_eq!(planner.to_goal(), &[6.0, 4.0, 2.0, 0.0]);
        assert_eq!(plan(&planner, &agent, [2.0, 0.0]), vec![2.0, 2.0]);
    }

    #[test]
    fn subgoals_go_around_the_wall() {
        let (agent, planner) = planner_to_b();
        // D(l, g) by hand: A 6 (A→C→D→B), C 4, D 2, B 0.
        assert_eq!(planner.to_goal(), &[6.0, 4.0, 2.0, 0.0]);
        // At A (reached): its route A → C → D → B goes on to C; D is 2.83 > τ away and B is
        // behind the wall.
        assert_eq!(plan(&planner, &agent, [0.0, 0.0]), vec![2.0, 0.0]);
        // Near A, not within δ: C (1.5 + 4) beats A (0.5, raised to min_edge 1, + 6).
        assert_eq!(plan(&planner, &agent, [0.5, 0.0]), vec![2.0, 0.0]);
        // At C (reached): on to D, never back to A.
        assert_eq!(plan(&planner, &agent, [2.0, 0.0]), vec![2.0, 2.0]);
        // Within τ of the goal: straight for it.
        assert_eq!(plan(&planner, &agent, [2.0, 2.0]), vec![0.0, 2.0]);
        // Half-way from A to C: D, now within τ (√5 + 2), beats C (1 + 4) and A (1 + 6).
        assert_eq!(plan(&planner, &agent, [1.0, 0.0]), vec![2.0, 2.0]);
        // The planned distances: through the map from A (a landmark already reached costs 0)
        // and from half-way; direct within τ.
        let dist = |at: [f32; 2]| planner.distance(&agent, &at, &at).unwrap();
        assert_eq!(dist([0.0, 0.0]), 6.0);
        assert_eq!(dist([1.0, 0.0]), 5f32.sqrt() + 2.0);
        assert_eq!(dist([2.0, 2.0]), 2.0);
    }

    #[test]
    fn landmarks_count_as_reached_by_the_envs_goal_metric() {
        let agent = KnownDistance(walled);
        let (map, cfg) = square_map(&agent, 2.5);
        let at = [2.0, 0.3];
        // Euclidean: C is 0.3 away, beyond δ, so D (1.7 + 2) beats C (raised to 1, + 4).
        let mut planner = euclidean_planner(map.clone(), &cfg, 0.1);
        planner.set_goal(&agent, &[0.0, 2.0]).unwrap();
        assert_eq!(plan(&planner, &agent, at), vec![2.0, 2.0]);
        // A metric that sees only x: C and D are both reached, D's route leaves for the goal.
        let x_only = GoalMetric::new(|a, b| (a[0] - b[0]).abs());
        let mut planner = Planner::new(map, &cfg, DistanceKind::NegV, x_only, 0.1);
        planner.set_goal(&agent, &[0.0, 2.0]).unwrap();
        assert_eq!(plan(&planner, &agent, at), vec![0.0, 2.0]);
    }

    #[test]
    fn the_reach_radius_and_the_direct_radius_are_their_own_keys() {
        let agent = KnownDistance(walled);
        let (map, cfg) = square_map(&agent, 2.5);
        let distance_from = |cfg: &PlannerConfig, at: [f32; 2]| {
            let mut planner = euclidean_planner(map.clone(), cfg, 0.1);
            planner.set_goal(&agent, &[0.0, 2.0]).unwrap();
            planner.distance(&agent, &at, &at).unwrap()
        };
        // 0.3 from C: beyond δ, so D (√4.09 + 2) beats C (0.3 raised to 1, + 4); within a reach
        // radius of 0.5, C is reached and costs 0 (0 + 4).
        assert_eq!(distance_from(&cfg, [1.7, 0.0]), 4.09f32.sqrt() + 2.0);
        assert_eq!(distance_from(&PlannerConfig { reach_radius: Some(0.5), ..cfg.clone() }, [1.7, 0.0]), 4.0);

        // At D, 1.5 from a goal off the map: within τ, so straight for it; with `direct_within`
        // 1.0 the planner routes instead, and without `follow_route` its best landmark is D itself
        // (raised to 1, + 1.5) rather than B (2 + 0.5 raised to 1).
        let direct = PlannerConfig { follow_route: false, ..cfg.clone() };
        let goal = [0.5, 2.0];
        for (direct_within, subgoal) in [(None, goal), (Some(1.0), [2.0, 2.0])] {
            let cfg = PlannerConfig { direct_within, ..direct.clone() };
            let mut planner = euclidean_planner(map.clone(), &cfg, 0.1);
            planner.set_goal(&agent, &goal).unwrap();
            assert_eq!(plan(&planner, &agent, [2.0, 2.0]), subgoal, "direct_within {direct_within:?}");
        }
    }

    #[test]
    fn the_paper_rule_turns_every_addition_off() {
        use crate::map::PlannerRule;
        let agent = KnownDistance(walled);
        let (map, ours) = square_map(&agent, 2.5);
        let paper_cfg =
            PlannerConfig { rule: PlannerRule::Paper, min_edge: 1.0, best_incoming: true, ..ours.clone() };
        let paper = euclidean_planner(map.clone(), &paper_cfg, 0.1);
        let c = paper.config();
        assert_eq!((c.min_edge, c.best_incoming, c.replan_stuck), (0.0, false, false));
        let long = PlannerConfig { max_edge_length: Some(3.0), ..paper_cfg.clone() };
        assert_eq!(long.effective().max_edge_length, None);
        assert!(!c.follow_route && !c.nearest_fallback);
        let mut ours = euclidean_planner(map, &ours, 0.1);
        let mut paper = paper;
        for p in [&mut ours, &mut paper] {
            p.set_goal(&agent, &[0.0, 2.0]).unwrap();
        }
        // At A: A (0 + 6) and C (2 + 4) tie; the paper's argmin keeps A, where the agent already
        // is, while ours follows A's route on to C.
        assert_eq!(plan(&paper, &agent, [0.0, 0.0]), vec![0.0, 0.0]);
        assert_eq!(plan(&ours, &agent, [0.0, 0.0]), vec![2.0, 0.0]);
        // An unmapped goal: no landmark within τ of it, so the paper has no route and heads
        // straight for it; ours goes through its nearest landmark D.
        for p in [&mut ours, &mut paper] {
            p.set_goal(&agent, &[2.0, 6.0]).unwrap();
        }
        assert!(paper.to_goal().iter().all(|d| d.is_infinite()));
        assert_eq!(plan(&paper, &agent, [2.0, 0.0]), vec![2.0, 6.0]);
        assert_eq!(plan(&ours, &agent, [2.0, 0.0]), vec![2.0, 2.0]);
    }

    /// 60 landmarks spread over a 10 × 10 square (fixed draw).
    fn scattered(k: usize) -> Vec<f32> {
        let mut r = crate::rng::rng(5, 0);
        (0..2 * k).map(|_| r.random_range(0.0f32..10.0)).collect()
    }

    /// The Euclidean distance, except that the critic rates the far corners (0, 0)–(10, 10)
    /// region pairs `x + y < 4` to `x + y > 16` at 1: a wormhole no agent can travel.
    fn wormholed(a: &[f32], b: &[f32]) -> f32 {
        if a[0] + a[1] < 4.0 && b[0] + b[1] > 16.0 { 1.0 } else { euclidean(a, b) }
    }

    #[test]
    fn a_maximum_edge_length_evaluates_only_the_near_pairs() {
        let (k, r) = (60, 3.0f32);
        let points = scattered(k);
        let agent = KnownDistance(wormholed);
        let at = |i: usize| &points[2 * i..2 * i + 2];
        let all = landmark_estimates(&agent, k, &points, &points, DistanceKind::NegV, Precision::F32, None)
            .unwrap();
        let metric = GoalMetric::euclidean();
        let near = landmark_estimates(
            &agent,
            k,
            &points,
            &points,
            DistanceKind::NegV,
            Precision::F32,
            Some((&metric, r)),
        )
        .unwrap();
        let (mut kept, mut wormholes) = (0, 0);
        for i in 0..k {
            for j in 0..k {
                if euclidean(at(i), at(j)) <= r {
                    assert_eq!(near.get(i, j).to_bits(), all.get(i, j).to_bits(), "({i}, {j})");
                    kept += 1;
                } else {
                    assert_eq!(
                        near.get(i, j),
                        f32::INFINITY,
                        "({i}, {j}) is {} apart",
                        euclidean(at(i), at(j))
                    );
                    wormholes += usize::from(all.get(i, j) == 1.0);
                }
            }
        }
        // Both kinds occur in this draw: pairs dropped, and wormholes among them.
        assert!(kept > k && kept < k * k / 2, "{kept} of {} pairs near", k * k);
        assert!(wormholes > 0, "the draw has no wormhole pair");
    }

    #[test]
    fn a_maximum_edge_length_no_agent_can_exceed_leaves_the_graph_as_it_was() {
        // Distances are Euclidean (one unit a step), so no pair farther apart than τ is ever
        // within τ: pruning at r = τ must give the same graph and the same routes, bit for bit.
        let (k, tau) = (60, 2.5);
        let points = scattered(k);
        let agent = KnownDistance(euclidean);
        let cfg = PlannerConfig { tau, best_incoming: false, ..PlannerConfig::default() };
        let metric = GoalMetric::euclidean();
        let graph = |near| {
            let est =
                landmark_estimates(&agent, k, &points, &points, DistanceKind::NegV, Precision::F32, near)
                    .unwrap();
            connect(&est, &cfg).unwrap()
        };
        let ((kept_all, paths_all), (kept_near, paths_near)) =
            (graph(None), graph(Some((&metric, tau as f32))));
        for i in 0..k {
            for j in 0..k {
                assert_eq!(kept_near.get(i, j).to_bits(), kept_all.get(i, j).to_bits(), "edge ({i}, {j})");
                assert_eq!(paths_near.distance(i, j).to_bits(), paths_all.distance(i, j).to_bits());
                assert_eq!(paths_near.next_hops()[(i, j)], paths_all.next_hops()[(i, j)]);
            }
        }
        assert!((0..k).any(|j| paths_all.distance(0, j).is_finite() && j != 0), "a connected map");
    }

    #[test]
    fn an_unmapped_goal_is_approached_through_its_nearest_landmark() {
        let agent = KnownDistance(walled);
        let (map, cfg) = square_map(&agent, 2.5);
        let mut planner = euclidean_planner(map, &cfg, 0.1);
        // (2, 6) is 4 from D, more than τ from every landmark: D is its only trusted link.
        planner.set_goal(&agent, &[2.0, 6.0]).unwrap();
        assert_eq!(planner.to_goal(), &[8.0, 6.0, 4.0, 6.0]);
        assert_eq!(plan(&planner, &agent, [2.0, 0.0]), vec![2.0, 2.0]);
        // At D, where the route leaves the map: straight for the goal.
        assert_eq!(plan(&planner, &agent, [2.0, 2.0]), vec![2.0, 6.0]);
        // A state beyond τ of every landmark heads for its nearest one.
        assert_eq!(plan(&planner, &agent, [2.0, -3.0]), vec![2.0, 0.0]);
    }

    /// Steps until within 1.5 of the goal, as a critic trained with a success radius learns it.
    fn until_within(a: &[f32], b: &[f32]) -> f32 {
        (euclidean(a, b) - 1.5).max(0.0)
    }

    #[test]
    fn the_least_edge_cost_stops_zero_distance_chains() {
        let agent = KnownDistance(until_within);
        let line: Vec<f32> = (0..6).flat_map(|i| [i as f32, 0.0]).collect();
        let goal = [5.0, 0.0];
        let to_goal = |min_edge: f64| {
            let cfg = PlannerConfig { tau: 2.0, best_incoming: false, min_edge, ..PlannerConfig::default() };
            let mut planner = euclidean_planner(map_of(&line, &agent, &cfg), &cfg, 0.1);
            planner.set_goal(&agent, &goal).unwrap();
            planner.to_goal().to_vec()
        };
        // Without a floor, hops of length ≤ 1.5 are free: every landmark looks 0 from the goal.
        assert_eq!(to_goal(0.0), vec![0.0; 6]);
        // With it, by hand: from 0, a hop of 3 costs 1.5 and any shorter one 1; two hops reach 5
        // (0 → 2 → 5: 1 + 1.5, or 0 → 3 → 5: 1.5 + 1).
        assert_eq!(to_goal(1.0), vec![2.5, 2.0, 1.5, 1.0, 1.0, 0.0]);
    }

    #[test]
    fn softmax_subgoals_follow_the_scores() {
        let scores = [3.0, f32::INFINITY, 1.0, 2.0];
        let mut r = crate::rng::rng(7, 0);
        let mut counts = [0usize; 4];
        for _ in 0..4000 {
            counts[softmax_sample(&scores, 1.0, &mut r).unwrap()] += 1;
        }
        assert_eq!(counts[1], 0, "an infinite score is never drawn");
        // exp(−0) : exp(−1) : exp(−2) = 0.665 : 0.245 : 0.090.
        assert!((counts[2] as f64 / 4000.0 - 0.665).abs() < 0.03, "{counts:?}");
        assert!((counts[0] as f64 / 4000.0 - 0.090).abs() < 0.02, "{counts:?}");
        assert_eq!(argmin(&scores), Some(2));
        assert_eq!(argmin(&[f32::INFINITY; 3]), None);
    }
}
