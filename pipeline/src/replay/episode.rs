//! One episode as flat row-major arrays, and the builder a rollout fills step by step.
use crate::env::{Action, Observation, Step};
use crate::error::{Error, Result};

use super::{ActionKind, ReplaySpec};

/// The actions of an episode, one per transition.
#[derive(Clone, Debug, PartialEq)]
pub enum Actions {
    /// Discrete action indices (`Int32` in the tables).
    Discrete(Vec<i32>),
    /// Continuous action vectors, `T · action_dim` values row after row.
    Continuous(Vec<f32>),
}

/// One episode of `T` transitions, as flat row-major arrays.
///
/// Index `t` of `obs` / `achieved_goal` is the state before action `t`; index `t + 1` is the
/// state after it, so those two arrays have `T + 1` rows and the per-transition arrays `T`.
#[derive(Clone, Debug, PartialEq)]
pub struct Episode {
    /// Episode id, unique within a run.
    pub id: u64,
    /// Observation length.
    pub obs_dim: usize,
    /// Goal length.
    pub goal_dim: usize,
    /// Observations, `(T + 1) · obs_dim`.
    pub obs: Vec<f32>,
    /// Achieved goals, `(T + 1) · goal_dim`.
    pub achieved_goal: Vec<f32>,
    /// Desired goal in force at each transition, `T · goal_dim`.
    pub desired_goal: Vec<f32>,
    /// The actions taken, `T` of them.
    pub actions: Actions,
    /// The env's reward of each transition, `T`.
    pub reward: Vec<f32>,
    /// Whether each transition ended within δ of the desired goal, `T`.
    pub is_success: Vec<bool>,
    /// The subgoal in force at each transition, `T · goal_dim`, in replays that record it
    /// ([`ReplaySpec::subgoals`]).
    pub subgoals: Option<Vec<f32>>,
}

impl Episode {
    /// Number of transitions `T`.
    pub fn len(&self) -> usize {
        self.reward.len()
    }

    /// Whether the episode has no transitions.
    pub fn is_empty(&self) -> bool {
        self.reward.is_empty()
    }

    /// Observation `t`, for `t` in `0..=T`.
    pub fn obs(&self, t: usize) -> &[f32] {
        &self.obs[t * self.obs_dim..(t + 1) * self.obs_dim]
    }

    /// Achieved goal `t`, for `t` in `0..=T`.
    pub fn achieved_goal(&self, t: usize) -> &[f32] {
        &self.achieved_goal[t * self.goal_dim..(t + 1) * self.goal_dim]
    }

    /// Desired goal of transition `t`, for `t` in `0..T`.
    pub fn desired_goal(&self, t: usize) -> &[f32] {
        &self.desired_goal[t * self.goal_dim..(t + 1) * self.goal_dim]
    }

    /// Action of transition `t`.
    pub fn action(&self, t: usize) -> Action<'_> {
        match &self.actions {
            Actions::Discrete(a) => Action::Discrete(a[t] as usize),
            Actions::Continuous(a) => {
                let dim = a.len() / self.len();
                Action::Continuous(&a[t * dim..(t + 1) * dim])
            }
        }
    }

    /// Check the episode against `spec`: array lengths ([`Error::Input`] naming the array),
    /// discrete action range, and finite values ([`Error::NonFinite`]).
    pub fn validate(&self, spec: &ReplaySpec) -> Result<()> {
        let bad = |msg: String| Error::input(format!("episode {}: {msg}", self.id));
        let t = self.len();
        if t == 0 {
            return Err(bad("has no transitions".into()));
        }
        if self.obs_dim != spec.obs_dim || self.goal_dim != spec.goal_dim {
            return Err(bad(format!(
                "obs_dim {} / goal_dim {} do not match the replay's {} / {}",
                self.obs_dim, self.goal_dim, spec.obs_dim, spec.goal_dim
            )));
        }
        let lengths = [
            ("obs", self.obs.len(), (t + 1) * spec.obs_dim),
            ("achieved_goal", self.achieved_goal.len(), (t + 1) * spec.goal_dim),
            ("desired_goal", self.desired_goal.len(), t * spec.goal_dim),
            ("is_success", self.is_success.len(), t),
        ];
        for (name, found, expected) in lengths {
            if found != expected {
                return Err(bad(format!("`{name}` holds {found} values, expected {expected}")));
            }
        }
        match (&self.actions, spec.action) {
            (Actions::Discrete(a), ActionKind::Discrete { n }) => {
                if a.len() != t {
                    return Err(bad(format!("{} actions for {t} transitions", a.len())));
                }
                if let Some(x) = a.iter().find(|&&x| x < 0 || x as usize >= n) {
                    return Err(bad(format!("discrete action {x} outside 0..{n}")));
                }
            }
            (Actions::Continuous(a), ActionKind::Continuous { dim }) => {
                if a.len() != t * dim {
                    return Err(bad(format!("`action` holds {} values, expected {}", a.len(), t * dim)));
                }
            }
            _ => return Err(bad(format!("actions are not {}", spec.action.name()))),
        }
        match (&self.subgoals, spec.subgoals) {
            (Some(g), true) if g.len() != t * spec.goal_dim => {
                return Err(bad(format!(
                    "`subgoal` holds {} values, expected {}",
                    g.len(),
                    t * spec.goal_dim
                )));
            }
            (Some(_), true) | (None, false) => {}
            (None, true) => return Err(bad("has no subgoals; the replay records them".into())),
            (Some(_), false) => return Err(bad("has subgoals; the replay does not record them".into())),
        }
        let floats: [(&str, &[f32]); 4] = [
            ("obs", &self.obs),
            ("achieved_goal", &self.achieved_goal),
            ("desired_goal", &self.desired_goal),
            ("reward", &self.reward),
        ];
        let continuous = match &self.actions {
            Actions::Continuous(a) => Some(("action", a.as_slice())),
            Actions::Discrete(_) => None,
        };
        let subgoals = self.subgoals.as_deref().map(|g| ("subgoal", g));
        for (name, values) in floats.into_iter().chain(continuous).chain(subgoals) {
            if let Some(v) = values.iter().find(|v| !v.is_finite()) {
                return Err(Error::NonFinite(format!("episode {} holds {v} in `{name}`", self.id)));
            }
        }
        Ok(())
    }
}

/// Builds an [`Episode`] from a rollout: the reset observation, then one `(action, step)` per
/// transition.
///
/// Mismatched lengths or action kinds panic: they are programming errors, like a wrong action
/// passed to [`crate::env::GoalEnv::step`].
#[derive(Clone, Debug)]
pub struct EpisodeBuilder {
    episode: Episode,
    action: ActionKind,
    // The goal the next action is conditioned on: that of the latest observation.
    goal: Vec<f32>,
}

impl EpisodeBuilder {
    /// Start episode `id` of a replay shaped `spec` from the observation `reset` returned.
    pub fn new(id: u64, spec: &ReplaySpec, reset: &Observation) -> Self {
        assert_eq!(reset.obs.len(), spec.obs_dim, "observation length");
        assert_eq!(reset.achieved_goal.len(), spec.goal_dim, "achieved goal length");
        assert_eq!(reset.desired_goal.len(), spec.goal_dim, "desired goal length");
        let actions = match spec.action {
            ActionKind::Discrete { .. } => Actions::Discrete(Vec::new()),
            ActionKind::Continuous { .. } => Actions::Continuous(Vec::new()),
        };
        EpisodeBuilder {
            episode: Episode {
                id,
                obs_dim: spec.obs_dim,
                goal_dim: spec.goal_dim,
                obs: reset.obs.clone(),
                achieved_goal: reset.achieved_goal.clone(),
                desired_goal: Vec::new(),
                actions,
                reward: Vec::new(),
                is_success: Vec::new(),
                // A hierarchical agent's acting loop knows the subgoals and attaches them.
                subgoals: None,
            },
            action: spec.action,
            goal: reset.desired_goal.clone(),
        }
    }

    /// Record that `action` was taken and produced `step`.
    pub fn push(&mut self, action: Action<'_>, step: &Step) {
        let e = &mut self.episode;
        let next = &step.observation;
        assert_eq!(next.obs.len(), e.obs_dim, "observation length");
        assert_eq!(next.achieved_goal.len(), e.goal_dim, "achieved goal length");
        assert_eq!(next.desired_goal.len(), e.goal_dim, "desired goal length");
        match (&mut e.actions, action, self.action) {
            (Actions::Discrete(a), Action::Discrete(i), ActionKind::Discrete { n }) => {
                assert!(i < n, "discrete action {i} outside 0..{n}");
                a.push(i32::try_from(i).expect("action index fits in i32"));
            }
            (Actions::Continuous(a), Action::Continuous(v), ActionKind::Continuous { dim }) => {
                assert_eq!(v.len(), dim, "action length");
                a.extend_from_slice(v);
            }
            _ => panic!("action {action:?} does not match the replay's {:?} actions", self.action),
        }
        e.desired_goal.extend_from_slice(&self.goal);
        e.obs.extend_from_slice(&next.obs);
        e.achieved_goal.extend_from_slice(&next.achieved_goal);
        e.reward.push(step.reward);
        e.is_success.push(step.is_success);
        self.goal.clone_from(&next.desired_goal);
    }

    /// Number of transitions pushed so far.
    pub fn len(&self) -> usize {
        self.episode.len()
    }

    /// Whether no transition was pushed yet.
    pub fn is_empty(&self) -> bool {
        self.episode.is_empty()
    }

    /// The finished episode.
    pub fn finish(self) -> Episode {
        self.episode
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::GoalEnv;
    use crate::replay::testutil::{Line, line_spec};
    use crate::rng::rng;

    #[test]
    fn builder_records_a_rollout() {
        let mut env = Line::new();
        let mut r = rng(1, 0);
        let spec = line_spec();
        let reset = env.reset(crate::env::Mode::Train, &mut r);
        let mut b = EpisodeBuilder::new(9, &spec, &reset);
        assert!(b.is_empty());
        let mut steps = Vec::new();
        for a in [0usize, 1, 1] {
            let s = env.step(Action::Discrete(a));
            b.push(Action::Discrete(a), &s);
            steps.push(s);
        }
        let e = b.finish();
        e.validate(&spec).unwrap();
        assert_eq!(e.id, 9);
        assert_eq!(e.len(), 3);
        assert_eq!(e.obs(0), reset.obs.as_slice());
        assert_eq!(e.achieved_goal(0), reset.achieved_goal.as_slice());
        for (t, s) in steps.iter().enumerate() {
            assert_eq!(e.obs(t + 1), s.observation.obs.as_slice());
            assert_eq!(e.achieved_goal(t + 1), s.observation.achieved_goal.as_slice());
            assert_eq!(e.desired_goal(t), reset.desired_goal.as_slice());
            assert_eq!(e.reward[t], s.reward);
            assert_eq!(e.is_success[t], s.is_success);
        }
        assert_eq!(e.actions, Actions::Discrete(vec![0, 1, 1]));
        assert_eq!(e.action(2), Action::Discrete(1));
    }

    #[test]
    #[should_panic(expected = "does not match")]
    fn builder_rejects_wrong_action_kind() {
        let spec = line_spec();
        let reset = Observation { obs: vec![0.0], achieved_goal: vec![0.0], desired_goal: vec![1.0] };
        let mut b = EpisodeBuilder::new(0, &spec, &reset);
        let step = Step { observation: reset.clone(), reward: -1.0, is_success: false, truncated: false };
        b.push(Action::Continuous(&[0.5]), &step);
    }

    #[test]
    fn validate_names_the_problem() {
        let spec = line_spec();
        let mut e = crate::replay::testutil::coded_episode(3, 4, &spec);
        e.validate(&spec).unwrap();
        e.desired_goal.pop();
        let msg = e.validate(&spec).err().unwrap().to_string();
        assert!(msg.contains("episode 3") && msg.contains("`desired_goal`"), "{msg}");

        let mut e = crate::replay::testutil::coded_episode(3, 4, &spec);
        e.obs[2] = f32::NAN;
        assert!(matches!(e.validate(&spec), Err(Error::NonFinite(_))));

        let mut e = crate::replay::testutil::coded_episode(3, 4, &spec);
        e.actions = Actions::Discrete(vec![0, 1, 2, 0]);
        let msg = e.validate(&spec).err().unwrap().to_string();
        assert!(msg.contains("discrete action 2 outside 0..2"), "{msg}");
    }
}
