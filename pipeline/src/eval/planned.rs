//! Planned episodes: the learner acting towards the subgoals the landmark planner picks
//! (paper §5.4), for training episodes, evaluations and the `evaluate`/`ablate` stages alike.
use std::time::Instant;

use crate::agent::Agent;
use crate::env::{ActionValue, GoalEnv, Mode, Observation};
use crate::error::Result;
use crate::map::planner::Planner;
use crate::rng::Rng;

use super::episode::{Outcome, run_from, run_until_success};

/// Wall-clock sums of the planner's work, in milliseconds with counts: map refreshes, goal
/// settings (one per episode) and subgoal choices (one per step).
#[derive(Clone, Debug, Default)]
pub struct PlanTimings {
    /// Map refreshes: (ms, count).
    pub refresh: (f64, u64),
    /// Goal settings: (ms, count).
    pub goal: (f64, u64),
    /// Subgoal choices: (ms, count).
    pub step: (f64, u64),
}

/// Milliseconds since `t`.
pub fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// The policy of a planned episode: plan for the episode's goal when it is first seen, then
/// act towards the planner's subgoal at every step.
pub fn planned_policy<'a>(
    agent: &'a dyn Agent,
    planner: &'a mut Planner,
    explore: bool,
    timings: &'a mut PlanTimings,
) -> impl FnMut(&Observation, &mut Rng) -> Result<ActionValue> + 'a {
    let mut goal: Option<Vec<f32>> = None;
    // The previous step's observation and subgoal, to see the greedy policy stuck.
    let mut last: Option<(Vec<f32>, Vec<f32>)> = None;
    let replan_stuck = !explore && planner.config().replan_stuck;
    move |obs, r| {
        if goal.as_deref() != Some(obs.desired_goal.as_slice()) {
            let t = Instant::now();
            planner.set_goal(agent, &obs.desired_goal)?;
            timings.goal.0 += ms(t);
            timings.goal.1 += 1;
            goal = Some(obs.desired_goal.clone());
            last = None;
        }
        let t = Instant::now();
        let mut sub = planner.subgoal(agent, &obs.obs, &obs.achieved_goal, r)?;
        if replan_stuck
            && last.as_ref().is_some_and(|(o, s)| *o == obs.obs && *s == sub)
            && planner.block(&sub)?
        {
            sub = planner.subgoal(agent, &obs.obs, &obs.achieved_goal, r)?;
        }
        timings.step.0 += ms(t);
        timings.step.1 += 1;
        let action = agent.act(&obs.obs, &sub, explore, r)?.remove(0);
        if replan_stuck {
            last = Some((obs.obs.clone(), sub));
        }
        Ok(action)
    }
}

/// A greedy test episode driven by `planner` from an episode already started at `obs`.
pub fn planned_outcome_from(
    env: &mut dyn GoalEnv,
    obs: Observation,
    r: &mut Rng,
    escape_stuck: bool,
    agent: &dyn Agent,
    planner: &mut Planner,
) -> Result<Outcome> {
    let mut timings = PlanTimings::default();
    run_from(env, obs, r, escape_stuck, planned_policy(agent, planner, false, &mut timings))
}

/// A greedy test episode driven by `planner` from a test-mode reset drawn with `r`, its planner
/// work added to `timings`.
pub fn planned_outcome(
    env: &mut dyn GoalEnv,
    r: &mut Rng,
    escape_stuck: bool,
    agent: &dyn Agent,
    planner: &mut Planner,
    timings: &mut PlanTimings,
) -> Result<Outcome> {
    run_until_success(env, Mode::Test, r, escape_stuck, planned_policy(agent, planner, false, timings))
}

/// One test-mode episode driven by `planner` with the deterministic policy (as the trainer's
/// planned evaluation runs them); `escape_stuck` as in [`run_until_success`].
pub fn planned_test_outcome(
    env: &mut dyn GoalEnv,
    r: &mut Rng,
    escape_stuck: bool,
    agent: &dyn Agent,
    planner: &mut Planner,
) -> Result<Outcome> {
    planned_outcome(env, r, escape_stuck, agent, planner, &mut PlanTimings::default())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::euclidean;
    use crate::env::plane::Reach2d;
    use crate::map::PlannerConfig;
    use crate::map::planner::tests::{KnownDistance, euclidean_planner, map_of};

    #[test]
    fn a_test_episode_stuck_at_a_wall_drops_the_landmark_and_plans_again() {
        // 2DReach's test, (2.5, 2.5) → (2.5, 12.5), round the U: P1 (11.5, 3.5), P2 (11, 7) up
        // the right arm, then P3 (9.5, 10.5) just over the obstacle's top-right corner (10, 10),
        // or P4 (10.8, 10.8) a little further out, then P5 (7.2, 12.5) and P6 (4.5, 12.2) along
        // the top arm. From P2 the straight line to P3 cuts the corner: the agent stops against
        // the right face and, pressing on, never moves again.
        let points = [11.5, 3.5, 11.0, 7.0, 9.5, 10.5, 10.8, 10.8, 7.2, 12.5, 4.5, 12.2];
        for replan_stuck in [false, true] {
            let cfg =
                PlannerConfig { tau: 4.0, best_incoming: false, replan_stuck, ..PlannerConfig::default() };
            let agent = KnownDistance(euclidean);
            let mut planner = euclidean_planner(map_of(&points, &agent, &cfg), &cfg, 1.0);
            let mut env: Box<dyn GoalEnv> = Box::new(Reach2d::new(&Default::default()));
            let outcome =
                planned_test_outcome(env.as_mut(), &mut crate::rng::rng(1, 0), false, &agent, &mut planner)
                    .unwrap();
            assert_eq!(outcome.success, replan_stuck, "replan_stuck = {replan_stuck}: {outcome:?}");
        }
    }
}
