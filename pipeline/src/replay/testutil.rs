//! Test-only helpers: a tiny 1-D line env (for rewards and rollouts) and synthetic episodes whose
//! achieved goals encode `(episode, index)` so a relabeled goal can be traced back exactly.
use rand::Rng as _;

use crate::env::{Action, ActionSpace, BoxSpace, EnvSpec, GoalEnv, Mode, Observation, RewardKind, Step};
use crate::rng::Rng;

use super::{ActionKind, Actions, Episode, ReplaySpec};

/// A point on the integer line moving left (action 0) or right (action 1); goal is a position.
pub struct Line {
    spec: EnvSpec,
    x: f32,
    goal: f32,
    t: u32,
}

impl Line {
    pub fn new() -> Self {
        Line {
            spec: EnvSpec {
                name: "line".into(),
                observation: BoxSpace::uniform(1, -1e6, 1e6),
                goal: BoxSpace::uniform(1, -1e6, 1e6),
                action: ActionSpace::Discrete(2),
                train_horizon: 20,
                test_horizon: 20,
                delta: 0.5,
                reward: RewardKind::Sparse,
            },
            x: 0.0,
            goal: 0.0,
            t: 0,
        }
    }

    fn observe(&self) -> Observation {
        Observation { obs: vec![self.x], achieved_goal: vec![self.x], desired_goal: vec![self.goal] }
    }
}

impl GoalEnv for Line {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, _mode: Mode, rng: &mut Rng) -> Observation {
        self.x = 0.0;
        self.goal = rng.random_range(-5..=5) as f32;
        self.t = 0;
        self.observe()
    }

    fn step(&mut self, action: Action<'_>) -> Step {
        match action {
            Action::Discrete(0) => self.x -= 1.0,
            Action::Discrete(1) => self.x += 1.0,
            other => panic!("bad action {other:?}"),
        }
        self.t += 1;
        let observation = self.observe();
        let reward = self.compute_reward(&observation.achieved_goal, &observation.desired_goal);
        let is_success = self.is_success(&observation.achieved_goal, &observation.desired_goal);
        Step { observation, reward, is_success, truncated: self.t >= self.spec.train_horizon }
    }
}

/// The replay shape of [`Line`].
pub fn line_spec() -> ReplaySpec {
    ReplaySpec::from_env(Line::new().spec())
}

/// The first goal component of index `t` in episode `id`: exact in f32 for id < 16 000, t < 1000.
pub fn code(id: u64, t: usize) -> f32 {
    (id * 1000 + t as u64) as f32
}

/// Inverse of [`code`].
pub fn decode(v: f32) -> (u64, usize) {
    let c = v as u64;
    (c / 1000, (c % 1000) as usize)
}

/// A synthetic episode of `len` transitions shaped `spec`: achieved goal `t` starts with
/// `code(id, t)`, every other value is distinct and finite, the desired goal is never reached.
pub fn coded_episode(id: u64, len: usize, spec: &ReplaySpec) -> Episode {
    let mut obs = Vec::new();
    let mut achieved_goal = Vec::new();
    for t in 0..=len {
        obs.extend((0..spec.obs_dim).map(|k| code(id, t) + 0.125 * k as f32 + 0.0625));
        achieved_goal.extend((0..spec.goal_dim).map(|k| code(id, t) + 0.25 * k as f32));
    }
    let desired_goal = (0..len).flat_map(|_| (0..spec.goal_dim).map(|k| -3.0 - k as f32)).collect();
    let actions = match spec.action {
        ActionKind::Discrete { n } => {
            Actions::Discrete((0..len).map(|t| ((t + id as usize) % n) as i32).collect())
        }
        ActionKind::Continuous { dim } => {
            Actions::Continuous((0..len * dim).map(|i| ((i as f32) * 0.37).sin()).collect())
        }
    };
    Episode {
        id,
        obs_dim: spec.obs_dim,
        goal_dim: spec.goal_dim,
        obs,
        achieved_goal,
        desired_goal,
        actions,
        reward: (0..len).map(|t| -1.0 + (t % 3 == 0) as u8 as f32).collect(),
        subgoals: spec.subgoals.then(|| {
            (0..len).flat_map(|t| (0..spec.goal_dim).map(move |k| code(id, t) + 0.5 + k as f32)).collect()
        }),
        is_success: (0..len).map(|t| t % 3 == 0).collect(),
    }
}
