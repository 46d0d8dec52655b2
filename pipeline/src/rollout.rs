//! Running episodes: one env, one policy, one episode's worth of transitions.
use rand::Rng as _;

use crate::env::{Action, ActionSpace, GoalEnv, Mode, Observation};
use crate::replay::{Episode, EpisodeBuilder, ReplaySpec};
use crate::rng::Rng;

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

/// Run one full episode of `env` in `mode` (to the mode's horizon), choosing actions with
/// `policy`, and return it as replay episode `id`. `rng` drives the env's reset and is handed
/// to the policy, so one RNG makes the whole episode reproducible.
pub fn run_episode(
    env: &mut dyn GoalEnv,
    mode: Mode,
    id: u64,
    rng: &mut Rng,
    mut policy: impl FnMut(&Observation, &mut Rng) -> ActionValue,
) -> Episode {
    let spec = ReplaySpec::from_env(env.spec());
    let mut obs = env.reset(mode, rng);
    let mut episode = EpisodeBuilder::new(id, &spec, &obs);
    loop {
        let action = policy(&obs, rng);
        let step = env.step(action.as_action());
        episode.push(action.as_action(), &step);
        if step.truncated {
            break;
        }
        obs = step.observation;
    }
    episode.finish()
}
