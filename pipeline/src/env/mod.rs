//! Goal-conditioned environments: the [`GoalEnv`] trait, its spaces, and the registry of envs.
//!
//! Every env exposes an observation, an achieved goal and a desired goal (the gym `GoalEnv`
//! convention), a sparse or dense reward computed from goals alone (so hindsight relabeling can
//! recompute it), a train mode and a test mode with their own start/goal distributions and
//! horizons, and optionally a ground-truth [`DistanceOracle`].
use std::fmt;
use std::sync::{Arc, LazyLock};

use rand::Rng as _;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::rng::Rng;

pub mod acrobot;
pub mod fetch;
pub mod fourroom;
pub mod grid;
pub mod maze_env;
pub mod plane;
pub mod sim;

// Planar geometry, mazes and the oracle trait need no MuJoCo: they live in `landmark-core`.
pub use landmark_core::geometry::DistanceOracle;
pub use landmark_core::{geometry, maze};

/// Which start/goal distribution and horizon an episode uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Training distribution (usually random starts and goals).
    Train,
    /// The evaluation setting of the paper (usually a fixed, hard start/goal pair).
    Test,
}

/// The reward signal: sparse `0 / −1`, or dense `−‖achieved − desired‖`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RewardKind {
    /// `0` when the goal is reached (distance ≤ δ), else `−1`.
    #[default]
    Sparse,
    /// `−distance(achieved, desired)`.
    Dense,
}

/// Which ant the AntMaze envs simulate. Both are gymnasium's `ant.xml` body (the only ant model
/// on this project's package index); they differ in motor strength and physics step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AntModel {
    /// The ant of HIRO's AntMaze, which the paper's code uses: physics step 0.02 s, motor torque
    /// at most 30 (gear 30 on controls in `[−1, 1]`), so an env step of 5 physics steps is 0.1 s.
    #[default]
    Hiro,
    /// gymnasium's `ant.xml` as shipped: physics step 0.01 s, gear 150. Under HER's exploration
    /// it flips onto its back in a quarter of 200-step episodes and rarely rights itself
    /// (BENCHMARKS, "AntMaze: the ant that flipped").
    Gymnasium,
}

/// A box in ℝⁿ: per-dimension lower and upper bounds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoxSpace {
    /// Lower bound of each dimension.
    pub low: Vec<f32>,
    /// Upper bound of each dimension.
    pub high: Vec<f32>,
}

impl BoxSpace {
    /// A box with the same bounds on each of `dim` dimensions.
    pub fn uniform(dim: usize, low: f32, high: f32) -> Self {
        BoxSpace { low: vec![low; dim], high: vec![high; dim] }
    }

    /// Number of dimensions.
    pub fn dim(&self) -> usize {
        self.low.len()
    }

    /// Clamp `x` into the box, in place.
    pub fn clamp(&self, x: &mut [f32]) {
        for ((v, lo), hi) in x.iter_mut().zip(&self.low).zip(&self.high) {
            *v = v.clamp(*lo, *hi);
        }
    }
}

/// The action space: a number of discrete actions, or a continuous box.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ActionSpace {
    /// Actions `0..n`.
    Discrete(usize),
    /// Real vectors inside the box.
    Continuous(BoxSpace),
}

impl ActionSpace {
    /// Width of the action column: the number of actions (discrete) or the vector length.
    pub fn dim(&self) -> usize {
        match self {
            ActionSpace::Discrete(n) => *n,
            ActionSpace::Continuous(b) => b.dim(),
        }
    }

    /// Whether the actions are discrete.
    pub fn is_discrete(&self) -> bool {
        matches!(self, ActionSpace::Discrete(_))
    }
}

/// One action, borrowed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Action<'a> {
    /// Index of a discrete action.
    Discrete(usize),
    /// A continuous action vector (clipped to the action box by the env).
    Continuous(&'a [f32]),
}

/// An action a policy chose, owned so it can outlive the policy call.
#[derive(Clone, Debug, PartialEq)]
pub enum ActionValue {
    /// A discrete action index.
    Discrete(usize),
    /// A continuous action vector.
    Continuous(Vec<f32>),
}

impl ActionValue {
    /// Borrow as the env's [`Action`].
    pub fn as_action(&self) -> Action<'_> {
        match self {
            ActionValue::Discrete(a) => Action::Discrete(*a),
            ActionValue::Continuous(v) => Action::Continuous(v),
        }
    }
}

/// A uniformly random action from `space`.
pub fn random_action(space: &ActionSpace, rng: &mut Rng) -> ActionValue {
    match space {
        ActionSpace::Discrete(n) => ActionValue::Discrete(rng.random_range(0..*n)),
        ActionSpace::Continuous(b) => ActionValue::Continuous(
            b.low.iter().zip(&b.high).map(|(lo, hi)| rng.random_range(*lo..=*hi)).collect(),
        ),
    }
}

/// Static facts about an env, fixed at construction.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EnvSpec {
    /// Registry name (`fourroom`, `reach2d`, ...).
    pub name: String,
    /// Observation bounds (its dimension is the observation length).
    pub observation: BoxSpace,
    /// Goal-space bounds (achieved and desired goals share it).
    pub goal: BoxSpace,
    /// The action space.
    pub action: ActionSpace,
    /// Episode length in train mode.
    pub train_horizon: u32,
    /// Episode length in test mode.
    pub test_horizon: u32,
    /// Success threshold δ on the goal distance.
    pub delta: f32,
    /// The reward signal.
    pub reward: RewardKind,
}

impl EnvSpec {
    /// Observation length.
    pub fn obs_dim(&self) -> usize {
        self.observation.dim()
    }

    /// Goal length.
    pub fn goal_dim(&self) -> usize {
        self.goal.dim()
    }

    /// Episode length in `mode`.
    pub fn horizon(&self, mode: Mode) -> u32 {
        match mode {
            Mode::Train => self.train_horizon,
            Mode::Test => self.test_horizon,
        }
    }
}

/// What the agent sees: observation, achieved goal, desired goal.
#[derive(Clone, Debug, PartialEq)]
pub struct Observation {
    /// The observation vector.
    pub obs: Vec<f32>,
    /// The goal-space point the current state achieves.
    pub achieved_goal: Vec<f32>,
    /// The goal of the episode.
    pub desired_goal: Vec<f32>,
}

/// The outcome of one step.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// The observation after the step.
    pub observation: Observation,
    /// Reward of the transition, as [`GoalEnv::compute_reward`] gives it.
    pub reward: f32,
    /// Whether the new achieved goal is within δ of the desired goal.
    pub is_success: bool,
    /// Whether the episode reached its horizon with this step.
    pub truncated: bool,
}

impl Step {
    /// The step that ends at `observation`, with reward and success scored by `env` from the
    /// observation's achieved and desired goals.
    pub fn scored<E: GoalEnv + ?Sized>(env: &E, observation: Observation, truncated: bool) -> Step {
        let (ag, g) = (&observation.achieved_goal, &observation.desired_goal);
        Step { reward: env.compute_reward(ag, g), is_success: env.is_success(ag, g), truncated, observation }
    }
}

/// Euclidean distance between two goal-space points.
pub fn euclidean(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f32>().sqrt()
}

/// An env's goal-space metric as a value of its own: what [`GoalEnv::goal_distance`] measures,
/// kept by what outlives a borrow of the env (the landmark map's sampler, the planner's
/// "reached" test). Cloning shares it.
#[derive(Clone)]
pub struct GoalMetric(Arc<MetricFn>);

/// A goal-space distance function.
type MetricFn = dyn Fn(&[f32], &[f32]) -> f32 + Send + Sync;

impl GoalMetric {
    /// The metric `distance`.
    pub fn new(distance: impl Fn(&[f32], &[f32]) -> f32 + Send + Sync + 'static) -> GoalMetric {
        GoalMetric(Arc::new(distance))
    }

    /// The Euclidean metric, every env's unless it says otherwise (one shared instance: it is
    /// asked for on every reward).
    pub fn euclidean() -> GoalMetric {
        static EUCLIDEAN: LazyLock<GoalMetric> = LazyLock::new(|| GoalMetric::new(euclidean));
        EUCLIDEAN.clone()
    }

    /// The distance between goal-space points `a` and `b`.
    pub fn distance(&self, a: &[f32], b: &[f32]) -> f32 {
        (self.0)(a, b)
    }
}

impl fmt::Debug for GoalMetric {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("GoalMetric")
    }
}

/// The reward of a transition whose achieved goal is `distance` from the desired one: 0 within
/// `delta` and −1 beyond (sparse), or `−distance` (dense).
fn reward_at(kind: RewardKind, delta: f32, distance: f32) -> f32 {
    match kind {
        RewardKind::Sparse if distance <= delta => 0.0,
        RewardKind::Sparse => -1.0,
        RewardKind::Dense => -distance,
    }
}

/// A goal-conditioned environment.
pub trait GoalEnv: Send {
    /// Static facts: spaces, horizons, δ, reward kind.
    fn spec(&self) -> &EnvSpec;

    /// Start a new episode in `mode`, drawing the start and goal from `rng`.
    fn reset(&mut self, mode: Mode, rng: &mut Rng) -> Observation;

    /// Start an episode in `mode` from the goal-space point `start` towards `goal`, for
    /// evaluation on given pairs (`evaluate --pairs`): the agent (or, in 2DPush, the block) is
    /// put where `start` says and the rest of the state at the env's default. Both must be in
    /// free space; an [`Error::Input`] says what is wrong. Callers check lengths and finiteness.
    /// Envs without such a reset say so.
    fn reset_pair(&mut self, mode: Mode, start: &[f32], goal: &[f32], rng: &mut Rng) -> Result<Observation> {
        let _ = (mode, start, goal, rng);
        Err(Error::input(format!("env `{}` does not take start–goal pairs", self.spec().name)))
    }

    /// Apply `action` (continuous actions are clipped to the action box).
    ///
    /// Panics if `action` does not match the action space or no episode was started: both are
    /// programming errors, not input errors.
    fn step(&mut self, action: Action<'_>) -> Step;

    /// The env's goal-space metric: Euclidean unless the env says otherwise. Success, dense
    /// rewards, landmark sampling (FPS) and the planner's "reached" all measure with it.
    fn goal_metric(&self) -> GoalMetric {
        GoalMetric::euclidean()
    }

    /// Distance between two goal-space points under [`GoalEnv::goal_metric`] (an env defines
    /// its metric there, not here).
    fn goal_distance(&self, a: &[f32], b: &[f32]) -> f32 {
        self.goal_metric().distance(a, b)
    }

    /// Whether `achieved` is within δ of `desired`.
    fn is_success(&self, achieved: &[f32], desired: &[f32]) -> bool {
        self.goal_distance(achieved, desired) <= self.spec().delta
    }

    /// Reward for reaching `achieved` when the goal is `desired`.
    fn compute_reward(&self, achieved: &[f32], desired: &[f32]) -> f32 {
        let spec = self.spec();
        reward_at(spec.reward, spec.delta, self.goal_distance(achieved, desired))
    }

    /// Vectorised [`GoalEnv::compute_reward`]: `achieved` and `desired` hold `out.len()` goals
    /// each, row after row.
    fn compute_rewards(&self, achieved: &[f32], desired: &[f32], out: &mut [f32]) {
        self.compute_rewards_within(achieved, desired, self.spec().delta, out);
    }

    /// [`GoalEnv::compute_rewards`] with the sparse reward's "reached" radius `delta` in place of
    /// the env's δ (the learner's own threshold, `her.reward_delta`); the dense reward ignores it.
    fn compute_rewards_within(&self, achieved: &[f32], desired: &[f32], delta: f32, out: &mut [f32]) {
        let (g, kind) = (self.spec().goal_dim(), self.spec().reward);
        assert_eq!(achieved.len(), out.len() * g, "achieved goals do not match the output length");
        assert_eq!(desired.len(), out.len() * g, "desired goals do not match the output length");
        // One metric for the whole batch (HER relabels whole batches through here).
        let metric = self.goal_metric();
        for ((r, a), d) in out.iter_mut().zip(achieved.chunks_exact(g)).zip(desired.chunks_exact(g)) {
            *r = reward_at(kind, delta, metric.distance(a, d));
        }
    }

    /// The ground-truth distance oracle, where the env has one.
    fn oracle(&self) -> Option<&dyn DistanceOracle> {
        None
    }

    /// Number of goal difficulty levels (paper Fig. 5) the env defines; 0 when it has none.
    fn test_levels(&self) -> u8 {
        0
    }

    /// The difficulty level of a test goal, where the env defines levels.
    fn goal_level(&self, _goal: &[f32]) -> Option<u8> {
        None
    }

    /// Draw the goals of later test-mode resets at difficulty `level` (`1..=test_levels()`),
    /// or, with `None`, use the env's usual test goal again.
    fn set_test_level(&mut self, level: Option<u8>) -> Result<()> {
        match level {
            None => Ok(()),
            Some(l) => Err(Error::input(format!(
                "env `{}` has no difficulty levels (asked for {l})",
                self.spec().name
            ))),
        }
    }
}

/// Options shared by every env, from the `[env]` table of a config.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnvConfig {
    /// Sparse (default) or dense reward.
    pub reward: RewardKind,
    /// Train from the test start towards the test goal too (the paper's fixed-start AntMaze of
    /// the FPS-vs-uniform ablation). Maze envs only.
    pub fixed_start: bool,
    /// The ant's motors and physics step (AntMaze envs only; unset: [`AntModel::Hiro`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ant: Option<AntModel>,
    /// Steps of a training episode instead of the env's own train horizon (maze envs only; test
    /// episodes keep theirs). The authors train AntMaze on 200-step episodes and test on 500.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub train_horizon: Option<u32>,
    /// A maze layout of one's own instead of the env's (maze envs only): rows of `1` wall, `0`
    /// free, `r` the start, `g` the test goal (else the free cell farthest from the start);
    /// gymnasium-robotics' `maze_map` lists; or a file of rows (read into the config).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub layout: Option<maze_task::LayoutSpec>,
    /// A benchmark maze instead of `layout` ([`maze_task::PRESETS`]: gymnasium-robotics' U,
    /// medium and large mazes), with its suite's AntMaze cell side, success radius and episode
    /// length as defaults for the AntMaze envs (maze envs only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// The maze's cell side instead of the env's (maze envs only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scale: Option<f32>,
    /// The success radius δ instead of the env's (maze envs only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub delta: Option<f32>,
    /// Steps of a test episode instead of the env's (maze envs only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub test_horizon: Option<u32>,
}

/// The maze tasks and a user's layouts, from `landmark-core`.
pub use landmark_core::tasks as maze_task;

impl EnvConfig {
    /// The maze keys as [`maze_task::MazeOptions`].
    pub fn maze_options(&self) -> maze_task::MazeOptions<'_> {
        maze_task::MazeOptions {
            preset: self.preset.as_deref(),
            layout: self.layout.as_ref(),
            scale: self.scale,
            delta: self.delta,
            test_horizon: self.test_horizon,
        }
    }

    /// The config with a layout file read into its rows (a run's `config.toml` holds the
    /// layout itself, so it reproduces without the file).
    pub fn resolved(mut self) -> Result<Self> {
        if let Some(spec) = &self.layout {
            self.layout = Some(spec.resolved()?);
        }
        Ok(self)
    }
}

/// Names accepted by [`make`].
pub const NAMES: &[&str] = &[
    "fourroom",
    "reach2d",
    "push2d",
    "grid-open",
    "plane-open",
    "pointmaze",
    "antmaze",
    "antmaze-large",
    "antmaze-complex",
    "acrobot",
    "fetch-reach-blocked",
    "fetch-push",
];

/// Build the env registered under `name`.
pub fn make(name: &str, config: &EnvConfig) -> Result<Box<dyn GoalEnv>> {
    let maze = matches!(name, "pointmaze" | "antmaze" | "antmaze-large" | "antmaze-complex");
    for (key, set) in [
        ("fixed_start", config.fixed_start),
        ("train_horizon", config.train_horizon.is_some()),
        ("layout", config.layout.is_some()),
        ("preset", config.preset.is_some()),
        ("scale", config.scale.is_some()),
        ("delta", config.delta.is_some()),
        ("test_horizon", config.test_horizon.is_some()),
    ] {
        if set && !maze {
            return Err(Error::input(format!("`env_config.{key}` is for the maze envs, not `{name}`")));
        }
    }
    if config.train_horizon == Some(0) {
        return Err(Error::input("`env_config.train_horizon` = 0 is out of range; it must be at least 1"));
    }
    if config.ant.is_some() && !name.starts_with("antmaze") {
        return Err(Error::input(format!("`env_config.ant` is for the AntMaze envs, not `{name}`")));
    }
    match name {
        "fourroom" => Ok(Box::new(fourroom::FourRoom::new(config))),
        "reach2d" => Ok(Box::new(plane::Reach2d::new(config))),
        "push2d" => Ok(Box::new(plane::Push2d::new(config))),
        "pointmaze" => Ok(Box::new(maze_env::PointMaze::pointmaze(config)?)),
        "antmaze" | "antmaze-large" | "antmaze-complex" => {
            let task = maze_env::MazeTask::by_name(name).expect("a maze task");
            ant(
                task.with_options(
                    &config.maze_options(),
                    <maze_env::AntAgent as maze_env::MazeAgent>::CLEARANCE,
                )?,
                config,
            )
        }
        "acrobot" => Ok(Box::new(acrobot::Acrobot::new(config))),
        "fetch-reach-blocked" => fetch(fetch::FetchTask::reach_blocked(), config),
        "fetch-push" => fetch(fetch::FetchTask::push(), config),
        "grid-open" => Ok(Box::new(grid::GridWorld::open(config))),
        "plane-open" => Ok(Box::new(plane::Reach2d::open(config))),
        _ => Err(Error::input(format!("unknown env `{name}`; known envs: {}", NAMES.join(", ")))),
    }
}

/// A Fetch env with the models from the default assets folder.
fn fetch(task: fetch::FetchTask, config: &EnvConfig) -> Result<Box<dyn GoalEnv>> {
    Ok(Box::new(fetch::Fetch::with_assets(task, &sim::Assets::from_env()?, config)?))
}

/// An AntMaze env with the ant from the default assets folder.
fn ant(task: maze_env::MazeTask, config: &EnvConfig) -> Result<Box<dyn GoalEnv>> {
    Ok(Box::new(maze_env::AntMaze::with_assets(task, &sim::Assets::from_env()?, config)?))
}
