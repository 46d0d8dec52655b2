//! The paper's 2-D plane envs, 2DReach ([`Reach2d`]) and 2DPush ([`Push2d`]), and the
//! obstacle-free sanity instance `plane-open` ([`Reach2d::open`]).
//!
//! The paper's envs live on the plane `[0, 15]²` with one obstacle, the rectangle
//! `x ∈ [0, 10]`, `y ∈ [5, 10]` attached to the left border, so free space is a U from the
//! lower-left arm around `x = 10..15` to the upper-left arm; δ = 1. `plane-open` is the empty
//! square `[0, 5]²` with δ = 0.5. Actions are displacements `Δ ∈ [−1, 1]²` (clipped to the box
//! first). A move stops at its first contact with an obstacle or the border, without sliding;
//! faces and the border are free (see [`geometry`](super::geometry)). Distances are Euclidean
//! in plane units.
use super::geometry::{Arena, Point};
use super::{
    Action, ActionSpace, BoxSpace, DistanceOracle, EnvConfig, EnvSpec, GoalEnv, Mode, Observation, Step,
};
use crate::error::{Error, Result};
use crate::rng::Rng;

pub use landmark_core::tasks::plane::*;

/// Ground truth for a plane env: the exact length of the shortest obstacle-avoiding path
/// between two goal-space points `(x, y)` (plane units). Points that are not free, or not
/// 2-vectors, are at distance `f32::INFINITY`.
#[derive(Clone, Debug)]
pub struct PlaneOracle {
    arena: Arena,
}

impl PlaneOracle {
    /// The oracle of `arena`.
    pub fn new(arena: Arena) -> Self {
        PlaneOracle { arena }
    }

    /// The arena the distances are measured in.
    pub fn arena(&self) -> &Arena {
        &self.arena
    }
}

impl DistanceOracle for PlaneOracle {
    fn distance(&self, from: &[f32], to: &[f32]) -> f32 {
        match (<[f32; 2]>::try_from(from), <[f32; 2]>::try_from(to)) {
            (Ok(a), Ok(b)) => self.arena.shortest_path(a, b),
            _ => f32::INFINITY,
        }
    }

    fn counts_steps(&self) -> bool {
        false
    }
}

/// Episode bookkeeping shared by both envs.
#[derive(Clone, Copy, Debug, Default)]
struct Clock {
    mode: Option<Mode>,
    steps: u32,
}

impl Clock {
    fn start(&mut self, mode: Mode) {
        *self = Clock { mode: Some(mode), steps: 0 };
    }

    /// Count one step; whether the episode has reached its horizon.
    fn tick(&mut self, spec: &EnvSpec) -> bool {
        let mode = self.mode.expect("step called before reset");
        self.steps += 1;
        self.steps >= spec.horizon(mode)
    }
}

/// The spec of an env whose observation is the positions of `bodies` points in `arena` and
/// whose goal is one point of it.
fn plane_spec(
    name: &str,
    arena: &Arena,
    bodies: usize,
    [train_horizon, test_horizon]: [u32; 2],
    delta: f32,
    config: &EnvConfig,
) -> EnvSpec {
    let (lo, hi) = (arena.bounds().min, arena.bounds().max);
    EnvSpec {
        name: name.to_string(),
        observation: BoxSpace { low: lo.repeat(bodies), high: hi.repeat(bodies) },
        goal: BoxSpace { low: lo.to_vec(), high: hi.to_vec() },
        action: ActionSpace::Continuous(BoxSpace::uniform(2, -1.0, 1.0)),
        train_horizon,
        test_horizon,
        delta,
        reward: config.reward,
    }
}

/// The clipped displacement of a continuous action; panics on anything else (a programming
/// error, per [`GoalEnv::step`]).
fn displacement(spec: &EnvSpec, action: Action<'_>) -> Point {
    let Action::Continuous(a) = action else {
        panic!("{} takes continuous actions, got {action:?}", spec.name);
    };
    let mut d: Point =
        a.try_into().unwrap_or_else(|_| panic!("{} takes 2-d actions, got {} values", spec.name, a.len()));
    assert!(d.iter().all(|v| v.is_finite()), "{}: non-finite action {d:?}", spec.name);
    if let ActionSpace::Continuous(b) = &spec.action {
        b.clamp(&mut d);
    }
    d
}

fn check_free(arena: &Arena, what: &str, p: Point) -> Result<()> {
    if arena.is_free(p) { Ok(()) } else { Err(Error::input(format!("{what} {p:?} is not in free space"))) }
}

/// Where an episode's start or goal comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Placement {
    /// Always this point.
    At(Point),
    /// Uniform over the arena's free space.
    Uniform,
}

impl Placement {
    fn draw(self, arena: &Arena, rng: &mut Rng) -> Point {
        match self {
            Placement::At(p) => p,
            Placement::Uniform => arena.sample_free(rng),
        }
    }
}

/// The start and goal distribution of one mode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StartGoal {
    /// Where the agent starts.
    pub start: Placement,
    /// Where the goal is (drawn after the start).
    pub goal: Placement,
}

/// Everything that tells one reach env from another: name, arena, horizons, δ and the
/// start/goal distribution of each mode.
#[derive(Clone, Debug)]
pub struct ReachSetting {
    /// Registry name.
    pub name: String,
    /// Border and obstacles.
    pub arena: Arena,
    /// Episode length in train mode.
    pub train_horizon: u32,
    /// Episode length in test mode.
    pub test_horizon: u32,
    /// Success threshold δ.
    pub delta: f32,
    /// Train-mode starts and goals.
    pub train: StartGoal,
    /// Test-mode starts and goals.
    pub test: StartGoal,
}

impl ReachSetting {
    /// `reach2d`, the paper's 2DReach: the U arena, horizon 50, δ = 1; train from [`START`] to
    /// a uniform goal, test from [`START`] to [`TEST_GOAL`] (the far end of the U).
    pub fn reach2d() -> Self {
        ReachSetting {
            name: "reach2d".to_string(),
            arena: u_arena(),
            train_horizon: 50,
            test_horizon: 50,
            delta: DELTA,
            train: StartGoal { start: Placement::At(START), goal: Placement::Uniform },
            test: StartGoal { start: Placement::At(START), goal: Placement::At(TEST_GOAL) },
        }
    }

    /// `plane-open`, a sanity instance: the empty square [`open_arena`], horizon
    /// [`OPEN_HORIZON`], δ = [`OPEN_DELTA`]; train from a uniform start to a uniform goal, test
    /// from [`OPEN_TEST_START`] to [`OPEN_TEST_GOAL`] (corner to corner).
    pub fn open() -> Self {
        ReachSetting {
            name: "plane-open".to_string(),
            arena: open_arena(),
            train_horizon: OPEN_HORIZON,
            test_horizon: OPEN_HORIZON,
            delta: OPEN_DELTA,
            train: StartGoal { start: Placement::Uniform, goal: Placement::Uniform },
            test: StartGoal { start: Placement::At(OPEN_TEST_START), goal: Placement::At(OPEN_TEST_GOAL) },
        }
    }
}

/// 2DReach: a point agent on a plane arena must reach a goal point.
///
/// Observation and achieved goal are the position `(x, y)`. The arena, horizons, δ and the
/// start/goal distributions come from a [`ReachSetting`]: [`Reach2d::new`] is the paper's
/// `reach2d` ([`ReachSetting::reach2d`]), [`Reach2d::open`] the sanity instance `plane-open`.
#[derive(Clone, Debug)]
pub struct Reach2d {
    spec: EnvSpec,
    oracle: PlaneOracle,
    train: StartGoal,
    test: StartGoal,
    pos: Point,
    goal: Point,
    clock: Clock,
}

impl Reach2d {
    /// `reach2d` with `config`'s reward kind.
    pub fn new(config: &EnvConfig) -> Self {
        Self::with_setting(ReachSetting::reach2d(), config)
    }

    /// `plane-open` with `config`'s reward kind.
    pub fn open(config: &EnvConfig) -> Self {
        Self::with_setting(ReachSetting::open(), config)
    }

    /// The env `setting` describes, with `config`'s reward kind.
    ///
    /// Panics if a fixed start or goal of `setting` is not free (settings are fixed env data,
    /// so a bad one is a programming error).
    pub fn with_setting(setting: ReachSetting, config: &EnvConfig) -> Self {
        let ReachSetting { name, arena, train_horizon, test_horizon, delta, train, test } = setting;
        for placement in [train.start, train.goal, test.start, test.goal] {
            if let Placement::At(p) = placement {
                assert!(arena.is_free(p), "{name}: fixed point {p:?} is not in free space");
            }
        }
        // Placeholders until the first reset (`step` panics before it).
        let at = |p: Placement| match p {
            Placement::At(p) => p,
            Placement::Uniform => arena.bounds().min,
        };
        let (pos, goal) = (at(test.start), at(test.goal));
        Reach2d {
            spec: plane_spec(&name, &arena, 1, [train_horizon, test_horizon], delta, config),
            oracle: PlaneOracle::new(arena),
            train,
            test,
            pos,
            goal,
            clock: Clock::default(),
        }
    }

    /// The arena (border and obstacle).
    pub fn arena(&self) -> &Arena {
        self.oracle.arena()
    }

    /// The agent's position.
    pub fn position(&self) -> Point {
        self.pos
    }

    /// The episode's goal.
    pub fn goal(&self) -> Point {
        self.goal
    }

    /// Start an episode in `mode` from `start` towards `goal` (both must be free).
    pub fn reset_to(&mut self, mode: Mode, start: Point, goal: Point) -> Result<Observation> {
        check_free(self.arena(), "start", start)?;
        check_free(self.arena(), "goal", goal)?;
        self.pos = start;
        self.goal = goal;
        self.clock.start(mode);
        Ok(self.observe())
    }

    fn observe(&self) -> Observation {
        Observation {
            obs: self.pos.to_vec(),
            achieved_goal: self.pos.to_vec(),
            desired_goal: self.goal.to_vec(),
        }
    }
}

impl GoalEnv for Reach2d {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset_pair(&mut self, mode: Mode, start: &[f32], goal: &[f32], _: &mut Rng) -> Result<Observation> {
        self.reset_to(mode, [start[0], start[1]], [goal[0], goal[1]])
    }

    fn reset(&mut self, mode: Mode, rng: &mut Rng) -> Observation {
        let StartGoal { start, goal } = match mode {
            Mode::Train => self.train,
            Mode::Test => self.test,
        };
        self.pos = start.draw(self.arena(), rng);
        self.goal = goal.draw(self.arena(), rng);
        self.clock.start(mode);
        self.observe()
    }

    fn step(&mut self, action: Action<'_>) -> Step {
        let d = displacement(&self.spec, action);
        let truncated = self.clock.tick(&self.spec);
        let mut body = [self.pos];
        self.oracle.arena.move_bodies(&mut body, d);
        self.pos = body[0];
        Step {
            reward: self.compute_reward(&self.pos, &self.goal),
            is_success: self.is_success(&self.pos, &self.goal),
            truncated,
            observation: self.observe(),
        }
    }

    fn oracle(&self) -> Option<&dyn DistanceOracle> {
        Some(&self.oracle)
    }
}

/// 2DPush: the agent A must bring a block B to a goal point on the U plane.
///
/// Observation `(xA, yA, xB, yB)`; achieved goal `(xB, yB)`. Actions move A. B follows A once
/// A has reached it: when `‖A − B‖ ≤` [`ATTACH_RADIUS`] at the start of a step, both move by the
/// same displacement, stopped at the first contact of either (so neither enters the obstacle
/// or leaves the border, and their offset is kept); otherwise only A moves and passes freely
/// over B. Horizon 100 in both modes.
///
/// Train: A at [`START`], B and the goal uniform over free space (B may start near A).
/// Test: A at [`START`], B at [`PUSH_TEST_BLOCK`], goal [`TEST_GOAL`]. The paper does not
/// state B's test start; ours puts B in the lower arm, ahead of A on its way round the U,
/// so the task is: reach B, then push it around both corners into the upper arm.
///
/// The oracle (a [`PlaneOracle`]) measures goal-space distances, i.e. the shortest path of B
/// to the goal; it ignores the detour A needs to reach B first.
#[derive(Clone, Debug)]
pub struct Push2d {
    spec: EnvSpec,
    oracle: PlaneOracle,
    agent: Point,
    block: Point,
    goal: Point,
    clock: Clock,
}

impl Push2d {
    /// The env with `config`'s reward kind.
    pub fn new(config: &EnvConfig) -> Self {
        let arena = u_arena();
        Push2d {
            spec: plane_spec("push2d", &arena, 2, [100, 100], DELTA, config),
            oracle: PlaneOracle::new(arena),
            agent: START,
            block: PUSH_TEST_BLOCK,
            goal: TEST_GOAL,
            clock: Clock::default(),
        }
    }

    /// The arena (border and obstacle).
    pub fn arena(&self) -> &Arena {
        self.oracle.arena()
    }

    /// The agent A's position.
    pub fn agent(&self) -> Point {
        self.agent
    }

    /// The block B's position.
    pub fn block(&self) -> Point {
        self.block
    }

    /// The episode's goal (for B).
    pub fn goal(&self) -> Point {
        self.goal
    }

    /// Whether B moves with A on the next step.
    pub fn attached(&self) -> bool {
        let (dx, dy) = (self.agent[0] - self.block[0], self.agent[1] - self.block[1]);
        dx.hypot(dy) <= ATTACH_RADIUS
    }

    /// Start an episode in `mode` with A at `agent`, B at `block` and goal `goal` (all must
    /// be free).
    pub fn reset_to(&mut self, mode: Mode, agent: Point, block: Point, goal: Point) -> Result<Observation> {
        check_free(self.arena(), "agent", agent)?;
        check_free(self.arena(), "block", block)?;
        check_free(self.arena(), "goal", goal)?;
        self.agent = agent;
        self.block = block;
        self.goal = goal;
        self.clock.start(mode);
        Ok(self.observe())
    }

    fn observe(&self) -> Observation {
        Observation {
            obs: vec![self.agent[0], self.agent[1], self.block[0], self.block[1]],
            achieved_goal: self.block.to_vec(),
            desired_goal: self.goal.to_vec(),
        }
    }
}

impl GoalEnv for Push2d {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    /// The goal space is the block's position: `start` places the block, and A starts where
    /// every episode starts it.
    fn reset_pair(&mut self, mode: Mode, start: &[f32], goal: &[f32], _: &mut Rng) -> Result<Observation> {
        self.reset_to(mode, START, [start[0], start[1]], [goal[0], goal[1]])
    }

    fn reset(&mut self, mode: Mode, rng: &mut Rng) -> Observation {
        let (block, goal) = match mode {
            Mode::Train => {
                let block = self.arena().sample_free(rng);
                (block, self.arena().sample_free(rng))
            }
            Mode::Test => (PUSH_TEST_BLOCK, TEST_GOAL),
        };
        self.agent = START;
        self.block = block;
        self.goal = goal;
        self.clock.start(mode);
        self.observe()
    }

    fn step(&mut self, action: Action<'_>) -> Step {
        let d = displacement(&self.spec, action);
        let truncated = self.clock.tick(&self.spec);
        let arena = &self.oracle.arena;
        if self.attached() {
            let mut bodies = [self.agent, self.block];
            arena.move_bodies(&mut bodies, d);
            [self.agent, self.block] = bodies;
        } else {
            let mut body = [self.agent];
            arena.move_bodies(&mut body, d);
            self.agent = body[0];
        }
        Step {
            reward: self.compute_reward(&self.block, &self.goal),
            is_success: self.is_success(&self.block, &self.goal),
            truncated,
            observation: self.observe(),
        }
    }

    fn oracle(&self) -> Option<&dyn DistanceOracle> {
        Some(&self.oracle)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::geometry::Rect;
    use crate::env::{RewardKind, make};
    use crate::rng::rng;

    fn sparse() -> EnvConfig {
        EnvConfig { reward: RewardKind::Sparse, ..Default::default() }
    }

    fn dense() -> EnvConfig {
        EnvConfig { reward: RewardKind::Dense, ..Default::default() }
    }

    fn act(env: &mut dyn GoalEnv, d: [f32; 2]) -> Step {
        env.step(Action::Continuous(&d))
    }

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() < 1e-5
    }

    #[test]
    fn specs() {
        let r = Reach2d::new(&sparse());
        let s = r.spec();
        assert_eq!(s.name, "reach2d");
        assert_eq!((s.obs_dim(), s.goal_dim(), s.action.dim()), (2, 2, 2));
        assert_eq!((s.train_horizon, s.test_horizon, s.delta), (50, 50, 1.0));
        assert_eq!(s.action, ActionSpace::Continuous(BoxSpace::uniform(2, -1.0, 1.0)));
        assert_eq!(s.reward, RewardKind::Sparse);
        let p = Push2d::new(&dense());
        let s = p.spec();
        assert_eq!(s.name, "push2d");
        assert_eq!((s.obs_dim(), s.goal_dim(), s.action.dim()), (4, 2, 2));
        assert_eq!((s.train_horizon, s.test_horizon, s.delta), (100, 100, 1.0));
        assert_eq!(s.reward, RewardKind::Dense);
        for name in ["reach2d", "push2d"] {
            let env = make(name, &sparse()).unwrap();
            assert_eq!(env.spec().name, name);
            assert!(env.oracle().is_some());
        }
    }

    #[test]
    fn reach_resets() {
        let mut env = Reach2d::new(&sparse());
        let mut r = rng(1, 0);
        let o = env.reset(Mode::Test, &mut r);
        assert_eq!(o.obs, vec![2.5, 2.5]);
        assert_eq!(o.achieved_goal, vec![2.5, 2.5]);
        assert_eq!(o.desired_goal, vec![2.5, 12.5]);
        for _ in 0..1000 {
            let o = env.reset(Mode::Train, &mut r);
            assert_eq!(o.obs, vec![2.5, 2.5]);
            let g = [o.desired_goal[0], o.desired_goal[1]];
            assert!(env.arena().is_free(g));
            assert!(!(g[0] < 10.0 && g[1] > 5.0 && g[1] < 10.0), "goal {g:?} in the obstacle");
        }
    }

    #[test]
    fn same_seed_same_resets() {
        let mut a = Reach2d::new(&sparse());
        let mut b = Reach2d::new(&sparse());
        let (mut ra, mut rb) = (rng(42, 3), rng(42, 3));
        for _ in 0..10 {
            assert_eq!(a.reset(Mode::Train, &mut ra), b.reset(Mode::Train, &mut rb));
        }
        let mut c = Reach2d::new(&sparse());
        assert_ne!(a.reset(Mode::Train, &mut ra), c.reset(Mode::Train, &mut rng(43, 3)));
        let mut a = Push2d::new(&sparse());
        let mut b = Push2d::new(&sparse());
        let (mut ra, mut rb) = (rng(42, 3), rng(42, 3));
        for _ in 0..10 {
            assert_eq!(a.reset(Mode::Train, &mut ra), b.reset(Mode::Train, &mut rb));
        }
    }

    #[test]
    fn reach_steps_clip_and_collide() {
        let mut env = Reach2d::new(&sparse());
        env.reset(Mode::Test, &mut rng(0, 0));
        // Clipped to [−1, 1]²: only one unit in x.
        let s = act(&mut env, [5.0, 0.0]);
        assert_eq!(s.observation.obs, vec![3.5, 2.5]);
        assert_eq!(s.observation.achieved_goal, vec![3.5, 2.5]);
        assert_eq!(s.observation.desired_goal, vec![2.5, 12.5]);
        assert_eq!(s.reward, -1.0);
        assert!(!s.is_success && !s.truncated);
        // Up into the inner wall: 2.5 → 3.5 → 4.5 → stop at 5 exactly.
        act(&mut env, [0.0, 1.0]);
        act(&mut env, [0.0, 1.0]);
        let s = act(&mut env, [0.0, 1.0]);
        assert_eq!(s.observation.obs, vec![3.5, 5.0]);
        assert_eq!(env.position(), [3.5, 5.0]);
    }

    #[test]
    fn reach_truncates_at_the_horizon() {
        let mut env = Reach2d::new(&sparse());
        for mode in [Mode::Train, Mode::Test] {
            env.reset(mode, &mut rng(0, 0));
            for i in 1..=50 {
                let s = act(&mut env, [0.1, 0.0]);
                assert_eq!(s.truncated, i == 50, "step {i}");
            }
            // Reset restarts the clock.
            env.reset(mode, &mut rng(0, 0));
            assert!(!act(&mut env, [0.0, 0.0]).truncated);
        }
    }

    #[test]
    fn success_exactly_at_the_threshold() {
        let mut env = Reach2d::new(&sparse());
        env.reset_to(Mode::Test, [2.5, 2.5], [4.5, 2.5]).unwrap();
        let s = act(&mut env, [1.0, 0.0]); // now exactly δ = 1 away
        assert!(s.is_success);
        assert_eq!(s.reward, 0.0);
        assert!(env.is_success(&[3.5, 2.5], &[4.5, 2.5]));
        assert!(!env.is_success(&[3.49, 2.5], &[4.5, 2.5]));
        assert_eq!(env.compute_reward(&[3.49, 2.5], &[4.5, 2.5]), -1.0);
        assert_eq!(env.compute_reward(&[1.0, 1.0], &[1.0, 1.0]), 0.0);
        let dense = Reach2d::new(&dense());
        assert_eq!(dense.compute_reward(&[0.0, 0.0], &[3.0, 4.0]), -5.0);
        assert_eq!(dense.compute_reward(&[3.0, 4.0], &[3.0, 4.0]), 0.0);
        let mut out = [0.0; 2];
        env.compute_rewards(&[0.0, 0.0, 3.0, 4.0], &[0.0, 0.5, 0.0, 0.0], &mut out);
        assert_eq!(out, [0.0, -1.0]);
    }

    #[test]
    fn reset_to_rejects_points_outside_free_space() {
        let mut env = Reach2d::new(&sparse());
        assert!(matches!(env.reset_to(Mode::Train, [5.0, 7.0], [1.0, 1.0]), Err(Error::Input(_))));
        assert!(matches!(env.reset_to(Mode::Train, [1.0, 1.0], [16.0, 1.0]), Err(Error::Input(_))));
        let mut env = Push2d::new(&sparse());
        assert!(env.reset_to(Mode::Train, [1.0, 1.0], [5.0, 6.0], [1.0, 1.0]).is_err());
        assert!(env.reset_to(Mode::Train, [1.0, 1.0], [5.0, 5.0], [1.0, 1.0]).is_ok());
    }

    #[test]
    #[should_panic(expected = "before reset")]
    fn step_before_reset_panics() {
        Reach2d::new(&sparse()).step(Action::Continuous(&[0.0, 0.0]));
    }

    #[test]
    #[should_panic(expected = "continuous actions")]
    fn discrete_action_panics() {
        let mut env = Push2d::new(&sparse());
        env.reset(Mode::Test, &mut rng(0, 0));
        env.step(Action::Discrete(1));
    }

    #[test]
    #[should_panic(expected = "2-d actions")]
    fn wrong_action_length_panics() {
        let mut env = Reach2d::new(&sparse());
        env.reset(Mode::Test, &mut rng(0, 0));
        env.step(Action::Continuous(&[0.0]));
    }

    #[test]
    fn push_resets() {
        let mut env = Push2d::new(&sparse());
        let mut r = rng(5, 0);
        let o = env.reset(Mode::Test, &mut r);
        assert_eq!(o.obs, vec![2.5, 2.5, 7.5, 2.5]);
        assert_eq!(o.achieved_goal, vec![7.5, 2.5]);
        assert_eq!(o.desired_goal, vec![2.5, 12.5]);
        for _ in 0..500 {
            let o = env.reset(Mode::Train, &mut r);
            assert_eq!(&o.obs[..2], &[2.5, 2.5]);
            assert_eq!(&o.obs[2..], &o.achieved_goal[..]);
            assert!(env.arena().is_free(env.block()));
            assert!(env.arena().is_free(env.goal()));
        }
    }

    #[test]
    fn push_attaches_only_within_half_a_unit() {
        let mut env = Push2d::new(&sparse());
        // 0.6 apart: A moves alone (and passes over B).
        env.reset_to(Mode::Test, [6.9, 2.5], [7.5, 2.5], [2.5, 12.5]).unwrap();
        assert!(!env.attached());
        let s = act(&mut env, [1.0, 0.0]);
        assert_eq!(s.observation.obs, vec![7.9, 2.5, 7.5, 2.5]);
        // Now 0.4 apart: they move together.
        assert!(env.attached());
        let s = act(&mut env, [0.5, 1.0]);
        assert!(close(s.observation.obs[0], 8.4) && close(s.observation.obs[1], 3.5));
        assert_eq!(&s.observation.obs[2..], &[8.0, 3.5]);
        assert_eq!(s.observation.achieved_goal, vec![8.0, 3.5]);
        // Exactly 0.5 apart counts as attached.
        env.reset_to(Mode::Test, [7.0, 2.5], [7.5, 2.5], [2.5, 12.5]).unwrap();
        let s = act(&mut env, [1.0, 0.0]);
        assert_eq!(s.observation.obs, vec![8.0, 2.5, 8.5, 2.5]);
    }

    #[test]
    fn blocked_block_stops_the_agent_and_keeps_the_offset() {
        let mut env = Push2d::new(&sparse());
        // B (ahead, 0.4 above A) meets the inner wall after 0.4 of the move: A stops too.
        env.reset_to(Mode::Test, [5.0, 4.2], [5.0, 4.6], [2.5, 12.5]).unwrap();
        act(&mut env, [0.0, 1.0]);
        assert_eq!(env.block(), [5.0, 5.0]);
        assert!(close(env.agent()[1], 4.6) && env.agent()[0] == 5.0);
        // A ahead of B: A's contact stops B.
        env.reset_to(Mode::Test, [5.0, 4.6], [5.0, 4.2], [2.5, 12.5]).unwrap();
        act(&mut env, [0.0, 1.0]);
        assert_eq!(env.agent(), [5.0, 5.0]);
        assert!(close(env.block()[1], 4.6));
        // The border stops A, and B keeps its 0.4 offset behind it.
        env.reset_to(Mode::Test, [14.8, 2.0], [14.4, 2.0], [2.5, 12.5]).unwrap();
        act(&mut env, [1.0, 0.0]);
        assert_eq!(env.agent(), [15.0, 2.0]);
        assert!(close(env.block()[0], 14.6));
        assert!(close(env.agent()[0] - env.block()[0], 0.4));
        // Pushing B into the corner (10,5) diagonally from outside: both stop at contact.
        env.reset_to(Mode::Test, [11.0, 4.0], [10.7, 4.3], [2.5, 12.5]).unwrap();
        act(&mut env, [-1.0, 1.0]);
        let (a, b) = (env.agent(), env.block());
        assert!(close(b[0], 10.0) && close(b[1], 5.0), "{b:?}");
        assert!(!env.arena().obstacles()[0].contains_open(b));
        assert!(close(a[0], 10.3) && close(a[1], 4.7), "{a:?}");
    }

    #[test]
    fn push_success_and_rewards_use_the_block() {
        let mut env = Push2d::new(&dense());
        env.reset_to(Mode::Train, [1.0, 1.0], [2.0, 1.0], [3.0, 1.0]).unwrap();
        // A moves, B does not: the dense reward stays −‖B − g‖ = −1, which is a success.
        let s = act(&mut env, [0.5, 0.0]);
        assert_eq!(s.reward, -1.0);
        assert!(s.is_success);
        env.reset_to(Mode::Train, [1.0, 1.0], [2.0, 1.0], [3.5, 1.0]).unwrap();
        let s = act(&mut env, [0.5, 0.0]);
        assert_eq!(s.reward, -1.5);
        assert!(!s.is_success);
        // Attached now: pushing B 0.5 closer brings it to δ.
        let s = act(&mut env, [0.5, 0.0]);
        assert_eq!(s.observation.achieved_goal, vec![2.5, 1.0]);
        assert!(s.is_success);
    }

    #[test]
    fn push_truncates_at_the_horizon() {
        let mut env = Push2d::new(&sparse());
        env.reset(Mode::Test, &mut rng(0, 0));
        for i in 1..=100 {
            assert_eq!(act(&mut env, [0.0, 0.3]).truncated, i == 100, "step {i}");
        }
    }

    #[test]
    fn random_play_stays_in_free_space() {
        let mut reach = Reach2d::new(&sparse());
        let mut push = Push2d::new(&sparse());
        let mut r = rng(11, 0);
        use rand::Rng as _;
        for episode in 0..40 {
            reach.reset(Mode::Train, &mut r);
            push.reset(Mode::Train, &mut r);
            // Start attached half the time so the pair gets pushed into walls too.
            if episode % 2 == 0 {
                let b = push.block();
                let a = [(b[0] - 0.3).max(0.0), b[1]];
                if push.arena().is_free(a) {
                    push.reset_to(Mode::Train, a, b, push.goal()).unwrap();
                }
            }
            for _ in 0..100 {
                let d = [r.random_range(-1.5..1.5f32), r.random_range(-1.5..1.5f32)];
                act(&mut reach, d);
                let was_attached = push.attached();
                let before = [push.agent(), push.block()];
                act(&mut push, d);
                assert!(reach.arena().is_free(reach.position()));
                assert!(push.arena().is_free(push.agent()));
                assert!(push.arena().is_free(push.block()));
                if was_attached {
                    let (a, b) = (push.agent(), push.block());
                    for k in 0..2 {
                        let (off0, off1) = (before[0][k] - before[1][k], a[k] - b[k]);
                        assert!((off0 - off1).abs() < 1e-4, "offset {off0} → {off1}");
                    }
                } else {
                    assert_eq!(push.block(), before[1]);
                }
            }
        }
    }

    #[test]
    fn oracle_distances() {
        let env = Reach2d::new(&sparse());
        let o = env.oracle().unwrap();
        // Visible pair: straight line.
        assert!(close(o.distance(&[2.5, 2.5], &[12.5, 2.5]), 10.0));
        // Round the U via (10,5) and (10,10).
        let leg = (7.5f32 * 7.5 + 2.5 * 2.5).sqrt();
        assert!(close(o.distance(&[2.5, 2.5], &[2.5, 12.5]), 2.0 * leg + 5.0));
        // Inside the obstacle, outside the border, or malformed: infinity.
        assert_eq!(o.distance(&[5.0, 7.5], &[2.5, 2.5]), f32::INFINITY);
        assert_eq!(o.distance(&[2.5, 2.5], &[2.5, -1.0]), f32::INFINITY);
        assert_eq!(o.distance(&[2.5], &[2.5, 2.5]), f32::INFINITY);
        // Push2d's oracle measures B's path: from B's test start round the U to the goal,
        // |(7.5,2.5)-(10,5)| + 5 + |(10,10)-(2.5,12.5)|.
        let env = Push2d::new(&sparse());
        let o = env.oracle().unwrap();
        let first = (2.5f32 * 2.5 * 2.0).sqrt();
        assert!(close(o.distance(&PUSH_TEST_BLOCK, &TEST_GOAL), first + 5.0 + leg));
    }

    fn open(config: &EnvConfig) -> Reach2d {
        Reach2d::open(config)
    }

    #[test]
    fn open_spec_and_registry() {
        let e = open(&dense());
        let s = e.spec();
        assert_eq!(s.name, "plane-open");
        assert_eq!((s.obs_dim(), s.goal_dim(), s.action.dim()), (2, 2, 2));
        assert_eq!(s.observation, BoxSpace::uniform(2, 0.0, 5.0));
        assert_eq!(s.goal, BoxSpace::uniform(2, 0.0, 5.0));
        assert_eq!(s.action, ActionSpace::Continuous(BoxSpace::uniform(2, -1.0, 1.0)));
        assert_eq!((s.train_horizon, s.test_horizon, s.delta), (20, 20, 0.5));
        assert_eq!(s.reward, RewardKind::Dense);
        assert!(e.arena().obstacles().is_empty());
        assert_eq!(e.arena().bounds(), &Rect::new([0.0, 0.0], [5.0, 5.0]));
        let m = make("plane-open", &sparse()).unwrap();
        assert_eq!(m.spec(), open(&sparse()).spec());
        assert!(m.oracle().is_some());
        // The paper's specs are unchanged by the generalisation.
        assert_eq!(Reach2d::new(&sparse()).spec().observation, BoxSpace::uniform(2, 0.0, 15.0));
        assert_eq!(Push2d::new(&sparse()).spec().observation, BoxSpace::uniform(4, 0.0, 15.0));
    }

    #[test]
    fn open_resets_are_free_random_in_train_and_fixed_in_test() {
        let mut a = open(&sparse());
        let mut b = open(&sparse());
        let (mut ra, mut rb) = (rng(8, 0), rng(8, 0));
        let o = a.reset(Mode::Test, &mut ra);
        assert_eq!(o, b.reset(Mode::Test, &mut rb));
        assert_eq!(
            (o.obs, o.achieved_goal, o.desired_goal),
            (vec![0.5, 0.5], vec![0.5, 0.5], vec![4.5, 4.5])
        );
        let (mut far_starts, mut far_goals) = (0, 0);
        for _ in 0..1000 {
            let o = a.reset(Mode::Train, &mut ra);
            assert_eq!(o, b.reset(Mode::Train, &mut rb));
            assert_eq!(o.obs, o.achieved_goal);
            assert_eq!((a.position().to_vec(), a.goal().to_vec()), (o.obs.clone(), o.desired_goal.clone()));
            assert!(a.arena().is_free(a.position()) && a.arena().is_free(a.goal()));
            // Uniform on [0, 5]²: about half the points are right of x = 2.5.
            far_starts += usize::from(a.position()[0] > 2.5);
            far_goals += usize::from(a.goal()[0] > 2.5);
        }
        assert!(
            (400..600).contains(&far_starts) && (400..600).contains(&far_goals),
            "{far_starts} {far_goals}"
        );
        let mut c = open(&sparse());
        assert_ne!(a.reset(Mode::Train, &mut ra), c.reset(Mode::Train, &mut rng(9, 0)));
        // Test mode draws nothing: it leaves the RNG where it was.
        let mut r = rng(8, 1);
        let before = r.clone();
        c.reset(Mode::Test, &mut r);
        assert_eq!(r, before);
    }

    #[test]
    fn open_oracle_is_the_straight_line() {
        let e = open(&sparse());
        let o = e.oracle().unwrap();
        assert!(close(o.distance(&OPEN_TEST_START, &OPEN_TEST_GOAL), 4.0 * 2f32.sqrt()));
        assert_eq!(o.distance(&[0.0, 0.0], &[3.0, 4.0]), 5.0);
        assert_eq!(o.distance(&[5.0, 5.0], &[5.0, 5.0]), 0.0);
        assert_eq!(o.distance(&[2.0, 2.0], &[5.5, 2.0]), f32::INFINITY);
        assert_eq!(o.distance(&[2.0], &[2.0, 2.0]), f32::INFINITY);
    }

    #[test]
    fn open_episode_walks_corner_to_corner_and_stops_at_the_border() {
        let mut e = open(&sparse());
        e.reset(Mode::Test, &mut rng(0, 0));
        // 4√2 ≈ 5.66 to go at √2 per diagonal step: success (within 0.5) after the fourth.
        for i in 1..=4 {
            let s = act(&mut e, [1.0, 1.0]);
            assert_eq!(
                (s.is_success, s.reward),
                if i == 4 { (true, 0.0) } else { (false, -1.0) },
                "step {i}"
            );
        }
        assert_eq!(e.position(), [4.5, 4.5]);
        // Into the corner: stopped exactly on both borders.
        let s = act(&mut e, [1.0, 1.0]);
        assert_eq!(s.observation.obs, vec![5.0, 5.0]);
        assert!(!s.is_success); // √0.5 ≈ 0.71 > δ
        let s = act(&mut e, [-0.5, -0.5]);
        assert_eq!(s.observation.obs, vec![4.5, 4.5]);
        assert!(s.is_success);
        for i in 7..=20 {
            assert_eq!(act(&mut e, [0.0, 0.0]).truncated, i == 20, "step {i}");
        }
        assert!(e.reset_to(Mode::Train, [5.1, 1.0], [1.0, 1.0]).is_err());
        assert!(e.reset_to(Mode::Train, [5.0, 0.0], [0.0, 5.0]).is_ok());
    }

    #[test]
    #[should_panic(expected = "not in free space")]
    fn setting_with_a_blocked_fixed_point_panics() {
        let setting = ReachSetting {
            test: StartGoal { start: Placement::At([5.0, 7.5]), ..ReachSetting::reach2d().test },
            ..ReachSetting::reach2d()
        };
        Reach2d::with_setting(setting, &sparse());
    }
}
