//! Evaluation episodes: run a policy until the goal is reached or the horizon ends, or on to the
//! horizon to score success at the last step as well.
use crate::env::{ActionValue, GoalEnv, Mode, Observation, random_action};
use crate::error::Result;
use crate::rng::Rng;

/// How one evaluation episode ended.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// Whether the achieved goal came within δ of the goal at any step.
    pub success: bool,
    /// Whether it was within δ at the horizon's last step (the authors' score, stricter:
    /// an agent that reaches the goal and leaves it fails); `None` when the episode stopped at
    /// its first success.
    pub final_success: Option<bool>,
    /// Steps to the first success, or the horizon.
    pub steps: u32,
    /// Goal distance at the last step taken.
    pub final_distance: f32,
    /// The achieved goal at the start.
    pub start: Vec<f32>,
    /// The achieved goal after the last step taken.
    pub end: Vec<f32>,
    /// The episode's goal.
    pub goal: Vec<f32>,
}

/// Run one episode of `env` in `mode` from a reset drawn with `rng`, stopping at the first
/// success; `policy` sees each observation, and its first error ends the episode.
///
/// With `escape_stuck`, a step that would repeat the previous one exactly (the same observation
/// and the same action) takes one uniformly random action instead. The envs are deterministic,
/// so a greedy policy that repeats a step which left its observation unchanged — pressing into a
/// wall, say — would repeat it to the horizon; the random step is its only way out.
pub fn run_until_success(
    env: &mut dyn GoalEnv,
    mode: Mode,
    rng: &mut Rng,
    escape_stuck: bool,
    policy: impl FnMut(&Observation, &mut Rng) -> Result<ActionValue>,
) -> Result<Outcome> {
    let obs = env.reset(mode, rng);
    run_episode(env, obs, rng, escape_stuck, false, policy)
}

/// An episode already started at `obs` (by a reset of the caller's, e.g.
/// [`GoalEnv::reset_pair`]) run to the horizon, scored both ways: success at any step (with the
/// steps to the first) and at the last step ([`Outcome::final_success`]). `escape_stuck` as in
/// [`run_until_success`].
pub fn run_to_horizon(
    env: &mut dyn GoalEnv,
    obs: Observation,
    rng: &mut Rng,
    escape_stuck: bool,
    policy: impl FnMut(&Observation, &mut Rng) -> Result<ActionValue>,
) -> Result<Outcome> {
    run_episode(env, obs, rng, escape_stuck, true, policy)
}

/// The episode from `obs`, stopping at the first success unless `to_horizon`.
fn run_episode(
    env: &mut dyn GoalEnv,
    mut obs: Observation,
    rng: &mut Rng,
    escape_stuck: bool,
    to_horizon: bool,
    mut policy: impl FnMut(&Observation, &mut Rng) -> Result<ActionValue>,
) -> Result<Outcome> {
    let start = obs.achieved_goal.clone();
    let goal = obs.desired_goal.clone();
    let (mut t, mut first_success) = (0, None);
    let mut last: Option<(Vec<f32>, ActionValue)> = None;
    loop {
        let mut action = policy(&obs, rng)?;
        if escape_stuck {
            let stuck = last.as_ref().is_some_and(|(o, a)| *o == obs.obs && *a == action);
            last = Some((obs.obs.clone(), action.clone()));
            if stuck {
                action = random_action(&env.spec().action, rng);
            }
        }
        let step = env.step(action.as_action());
        t += 1;
        if step.is_success && first_success.is_none() {
            first_success = Some(t);
        }
        if step.truncated || (step.is_success && !to_horizon) {
            let final_distance = env.goal_distance(&step.observation.achieved_goal, &goal);
            return Ok(Outcome {
                success: first_success.is_some(),
                final_success: to_horizon.then_some(step.is_success),
                steps: first_success.unwrap_or(t),
                final_distance,
                start,
                end: step.observation.achieved_goal,
                goal,
            });
        }
        obs = step.observation;
    }
}

/// Fraction of successes (at any step) among `outcomes` (0 when there are none).
pub fn success_rate(outcomes: &[Outcome]) -> f64 {
    if outcomes.is_empty() {
        return 0.0;
    }
    outcomes.iter().filter(|o| o.success).count() as f64 / outcomes.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::{EnvConfig, make};
    use crate::rng::rng;

    /// Reach2d's test episode under a policy that always moves `d`; returns the outcome and the
    /// agent positions the policy saw.
    fn constant(d: [f32; 2], escape_stuck: bool, seed: u64) -> (Outcome, Vec<Vec<f32>>) {
        let mut env = make("reach2d", &EnvConfig::default()).unwrap();
        let mut seen = Vec::new();
        let outcome =
            run_until_success(env.as_mut(), Mode::Test, &mut rng(seed, 0), escape_stuck, |obs, _| {
                seen.push(obs.obs.clone());
                Ok(ActionValue::Continuous(d.to_vec()))
            })
            .unwrap();
        (outcome, seen)
    }

    #[test]
    fn a_repeated_step_against_a_wall_is_replaced_by_a_random_one() {
        // Straight up from (2.5, 2.5) stops for good under the obstacle at y = 5.
        let (stuck, seen) = constant([0.0, 1.0], false, 3);
        assert!(!stuck.success);
        assert!(seen.iter().skip(3).all(|o| o == &vec![2.5, 5.0]), "{:?}", &seen[..5]);
        let (escaped, seen) = constant([0.0, 1.0], true, 3);
        assert!(seen.iter().any(|o| o[0] != 2.5), "random steps move the agent sideways");
        assert_ne!(escaped.final_distance, stuck.final_distance);
        // Deterministic under the episode's RNG.
        assert_eq!(constant([0.0, 1.0], true, 3), (escaped, seen));
    }

    /// plane-open's test episode (corner to corner) under a policy that heads for the goal at
    /// full speed until it first comes within δ, then does `after` (a fixed action), run to the
    /// horizon or until success.
    fn reach_then(after: [f32; 2], to_horizon: bool) -> Outcome {
        let mut env = make("plane-open", &EnvConfig::default()).unwrap();
        let delta = env.spec().delta;
        let mut r = rng(5, 0);
        let obs = env.reset(Mode::Test, &mut r);
        let mut reached = false;
        let policy = |obs: &Observation, _: &mut Rng| {
            let (p, g) = (&obs.achieved_goal, &obs.desired_goal);
            let d = [g[0] - p[0], g[1] - p[1]];
            let norm = d[0].hypot(d[1]);
            reached |= norm <= delta;
            let toward = [d[0] / norm.max(1.0), d[1] / norm.max(1.0)];
            Ok(ActionValue::Continuous(if reached { after.to_vec() } else { toward.to_vec() }))
        };
        run_episode(env.as_mut(), obs, &mut r, false, to_horizon, policy).unwrap()
    }

    #[test]
    fn an_episode_run_to_the_horizon_is_scored_at_any_step_and_at_the_last() {
        let first = reach_then([0.0, 0.0], false);
        assert!(first.success && first.final_success.is_none(), "{first:?}");
        // Staying at the goal: a success both ways, counted at the first one.
        let stay = reach_then([0.0, 0.0], true);
        assert_eq!((stay.success, stay.final_success, stay.steps), (true, Some(true), first.steps));
        // Leaving it again: a success at some step, a failure at the last.
        let leave = reach_then([-1.0, -1.0], true);
        assert_eq!((leave.success, leave.final_success, leave.steps), (true, Some(false), first.steps));
        assert!(leave.final_distance > stay.final_distance);
        // Never reaching it: the steps are the horizon.
        let mut env = make("plane-open", &EnvConfig::default()).unwrap();
        let mut r = rng(5, 0);
        let obs = env.reset(Mode::Test, &mut r);
        let away = run_to_horizon(env.as_mut(), obs, &mut r, false, |_, _| {
            Ok(ActionValue::Continuous(vec![-1.0, -1.0]))
        })
        .unwrap();
        assert_eq!((away.success, away.final_success), (false, Some(false)));
        assert!(away.steps > first.steps);
    }

    #[test]
    fn escaping_leaves_an_episode_that_never_repeats_unchanged() {
        // Along the lower arm: moving (0.2, 0.0) never stops within the horizon.
        let (moving, escaped) = (constant([0.2, 0.0], false, 4), constant([0.2, 0.0], true, 4));
        assert!(moving.1.windows(2).all(|w| w[0] != w[1]));
        assert_eq!(moving, escaped);
    }
}
