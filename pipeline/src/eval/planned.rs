//! Planned episodes: the learner acting towards the subgoals the landmark planner picks
//! (paper §5.4), for training episodes, evaluations and the `evaluate`/`ablate` stages alike.
use std::collections::VecDeque;
use std::time::Instant;

use rand::Rng as _;

use crate::agent::Agent;
use crate::env::{ActionValue, GoalEnv, GoalMetric, Mode, Observation};
use crate::error::Result;
use crate::map::planner::Planner;
use crate::rng::Rng;

use super::episode::{Outcome, run_to_horizon, run_until_success};
use super::hops::{Hop, hops};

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
    /// When `Some`, each planned step's `(achieved goal, subgoal)` is appended (the
    /// episode's hops, [`super::hops`]).
    pub trace: Option<Vec<(Vec<f32>, Vec<f32>)>>,
}

/// The achieved goals of the last `steps + 1` steps towards one subgoal, to see the greedy
/// policy stalled (`planner.stall_steps`).
struct Stall {
    steps: usize,
    radius: f32,
    subgoal: Vec<f32>,
    trail: VecDeque<Vec<f32>>,
}

impl Stall {
    /// Record a step at `achieved` heading for `subgoal`; true when the last `steps` steps all
    /// headed for it and moved the achieved goal less than `radius` under `metric`.
    fn stalled(&mut self, achieved: &[f32], subgoal: &[f32], metric: &GoalMetric) -> bool {
        if self.subgoal != subgoal {
            self.subgoal = subgoal.to_vec();
            self.trail.clear();
        }
        self.trail.push_back(achieved.to_vec());
        if self.trail.len() > self.steps + 1 {
            self.trail.pop_front();
        }
        self.trail.len() == self.steps + 1
            && metric.distance(&self.trail[0], &self.trail[self.steps]) < self.radius
    }
}

/// Milliseconds since `t`.
pub fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// How a planned policy acts towards its subgoals.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlannedActing {
    /// The greedy policy, with the test-episode rules (`replan_stuck`, `stall_steps`).
    Test,
    /// The exploration policy (training episodes).
    Explore,
    /// The greedy policy without the test-episode rules (the planner's steps of a training
    /// episode under `planner.mix = "step"`).
    Greedy,
}

/// The policy of a planned episode: plan for the episode's goal when it is first seen, then
/// act towards the planner's subgoal at every step it is called for.
pub fn planned_policy<'a>(
    agent: &'a dyn Agent,
    planner: &'a mut Planner,
    acting: PlannedActing,
    timings: &'a mut PlanTimings,
) -> impl FnMut(&Observation, &mut Rng) -> Result<ActionValue> + 'a {
    let explore = acting == PlannedActing::Explore;
    let test = acting == PlannedActing::Test;
    let mut goal: Option<Vec<f32>> = None;
    // The previous step's observation and subgoal, to see the greedy policy stuck.
    let mut last: Option<(Vec<f32>, Vec<f32>)> = None;
    let replan_stuck = test && planner.config().replan_stuck;
    let stall_steps = planner.config().stall_steps as usize;
    let mut stall = (test && stall_steps > 0).then(|| Stall {
        steps: stall_steps,
        radius: planner.config().stall_radius as f32,
        subgoal: Vec::new(),
        trail: VecDeque::new(),
    });
    move |obs, r| {
        if goal.as_deref() != Some(obs.desired_goal.as_slice()) {
            let t = Instant::now();
            planner.set_goal(agent, &obs.desired_goal)?;
            timings.goal.0 += ms(t);
            timings.goal.1 += 1;
            goal = Some(obs.desired_goal.clone());
            last = None;
            if let Some(s) = stall.as_mut() {
                s.trail.clear();
            }
        }
        let t = Instant::now();
        let mut sub = planner.subgoal(agent, &obs.obs, &obs.achieved_goal, r)?;
        if replan_stuck
            && last.as_ref().is_some_and(|(o, s)| *o == obs.obs && *s == sub)
            && planner.block(&sub)?
        {
            sub = planner.subgoal(agent, &obs.obs, &obs.achieved_goal, r)?;
        }
        // Stalled towards a landmark: drop it. Towards the goal itself (nothing to drop): the
        // greedy policy holds a pose it will not leave, so act with the exploration policy
        // until the achieved goal moves again.
        let mut shake = false;
        if let Some(s) = stall.as_mut()
            && s.stalled(&obs.achieved_goal, &sub, planner.metric())
        {
            if planner.block(&sub)? {
                sub = planner.subgoal(agent, &obs.obs, &obs.achieved_goal, r)?;
            } else {
                shake = true;
            }
        }
        timings.step.0 += ms(t);
        timings.step.1 += 1;
        if let Some(trace) = timings.trace.as_mut() {
            trace.push((obs.achieved_goal.clone(), sub.clone()));
        }
        let action = agent.act(&obs.obs, &sub, explore || shake, r)?.remove(0);
        if replan_stuck {
            last = Some((obs.obs.clone(), sub));
        }
        Ok(action)
    }
}

/// The policy of a training episode under `planner.mix = "step"`: each step, with probability
/// `plan_prob`, the greedy actor towards the planner's subgoal ([`PlannedActing::Greedy`]), else
/// the exploration policy towards the episode's goal.
pub fn mixed_policy<'a>(
    agent: &'a dyn Agent,
    planner: &'a mut Planner,
    plan_prob: f64,
    timings: &'a mut PlanTimings,
) -> impl FnMut(&Observation, &mut Rng) -> Result<ActionValue> + 'a {
    let mut planned = planned_policy(agent, planner, PlannedActing::Greedy, timings);
    move |obs, r| match r.random_bool(plan_prob) {
        true => planned(obs, r),
        false => Ok(agent.act(&obs.obs, &obs.desired_goal, true, r)?.remove(0)),
    }
}

/// A greedy test episode driven by `planner` from an episode already started at `obs`, run to
/// the horizon ([`run_to_horizon`]), and its hops ([`super::hops::hops`], reached within δ).
pub fn planned_outcome_to_horizon(
    env: &mut dyn GoalEnv,
    obs: Observation,
    r: &mut Rng,
    escape_stuck: bool,
    agent: &dyn Agent,
    planner: &mut Planner,
) -> Result<(Outcome, Vec<Hop>)> {
    let mut timings = PlanTimings { trace: Some(Vec::new()), ..PlanTimings::default() };
    let outcome = run_to_horizon(
        env,
        obs,
        r,
        escape_stuck,
        planned_policy(agent, planner, PlannedActing::Test, &mut timings),
    )?;
    let (mut achieved, subgoals): (Vec<Vec<f32>>, Vec<Vec<f32>>) =
        timings.trace.unwrap_or_default().into_iter().unzip();
    achieved.push(outcome.end.clone());
    let hops = hops(&achieved, &subgoals, env.spec().delta, planner.metric());
    Ok((outcome, hops))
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
    run_until_success(
        env,
        Mode::Test,
        r,
        escape_stuck,
        planned_policy(agent, planner, PlannedActing::Test, timings),
    )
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
    use std::path::Path;
    use std::sync::atomic::{AtomicUsize, Ordering};

    use crate::agent::{Losses, Precision};
    use crate::env::euclidean;
    use crate::env::plane::Reach2d;
    use crate::map::PlannerConfig;
    use crate::map::planner::tests::{KnownDistance, euclidean_planner, map_of};
    use crate::replay::{Batch, Episode};

    /// The landmarks of the corner below: P1 … P6.
    const CORNER: [f32; 12] = [11.5, 3.5, 11.0, 7.0, 9.5, 10.5, 10.8, 10.8, 7.2, 12.5, 4.5, 12.2];

    /// 2DReach's planned test episode over landmarks at `points` (Euclidean distances).
    fn reach2d_test_outcome(points: &[f32], agent: &dyn Agent, cfg: &PlannerConfig) -> Outcome {
        let mut planner = euclidean_planner(map_of(points, agent, cfg), cfg, 1.0);
        let mut env: Box<dyn GoalEnv> = Box::new(Reach2d::new(&Default::default()));
        planned_test_outcome(env.as_mut(), &mut crate::rng::rng(1, 0), false, agent, &mut planner).unwrap()
    }

    #[test]
    fn a_test_episode_stuck_at_a_wall_drops_the_landmark_and_plans_again() {
        // 2DReach's test, (2.5, 2.5) → (2.5, 12.5), round the U: P1 (11.5, 3.5), P2 (11, 7) up
        // the right arm, then P3 (9.5, 10.5) just over the obstacle's top-right corner (10, 10),
        // or P4 (10.8, 10.8) a little further out, then P5 (7.2, 12.5) and P6 (4.5, 12.2) along
        // the top arm. From P2 the straight line to P3 cuts the corner: the agent stops against
        // the right face and, pressing on, never moves again.
        for replan_stuck in [false, true] {
            let cfg =
                PlannerConfig { tau: 4.0, best_incoming: false, replan_stuck, ..PlannerConfig::default() };
            let outcome = reach2d_test_outcome(&CORNER, &KnownDistance(euclidean), &cfg);
            assert_eq!(outcome.success, replan_stuck, "replan_stuck = {replan_stuck}: {outcome:?}");
        }
    }

    #[test]
    fn a_test_episode_stalled_at_a_wall_drops_the_landmark_and_plans_again() {
        // The corner above with `replan_stuck` off: the agent pressed into the right face no
        // longer moves, so after `stall_steps` steps within `stall_radius` P3 is dropped.
        // Stalling counts steps towards one subgoal, so the climb to P2 (moving) never trips it.
        for (stall_steps, stall_radius, success) in [(0, 0.5, false), (10, 0.5, true)] {
            let cfg = PlannerConfig {
                tau: 4.0,
                best_incoming: false,
                replan_stuck: false,
                stall_steps,
                stall_radius,
                ..PlannerConfig::default()
            };
            let outcome = reach2d_test_outcome(&CORNER, &KnownDistance(euclidean), &cfg);
            assert_eq!(
                outcome.success, success,
                "stall {stall_steps} steps within {stall_radius}: {outcome:?}"
            );
        }
    }

    /// [`KnownDistance`] whose exploration policy steps along +x at full speed, counting the
    /// steps it was asked to explore.
    struct Sidestep(KnownDistance, AtomicUsize);

    impl Agent for Sidestep {
        fn act(&self, obs: &[f32], goals: &[f32], explore: bool, r: &mut Rng) -> Result<Vec<ActionValue>> {
            if !explore {
                return self.0.act(obs, goals, false, r);
            }
            self.1.fetch_add(1, Ordering::SeqCst);
            Ok(vec![ActionValue::Continuous(vec![1.0, 0.0]); obs.len() / 2])
        }
        fn update(&mut self, batch: &Batch) -> Result<Losses> {
            self.0.update(batch)
        }
        fn observe(&mut self, episode: &Episode) {
            self.0.observe(episode)
        }
        fn values(&self, obs: &[f32], goals: &[f32], precision: Precision) -> Result<Vec<f32>> {
            self.0.values(obs, goals, precision)
        }
        fn gamma(&self) -> f64 {
            self.0.gamma()
        }
        fn save(&self, dir: &Path) -> Result<()> {
            self.0.save(dir)
        }
        fn load(&mut self, dir: &Path) -> Result<()> {
            self.0.load(dir)
        }
    }

    #[test]
    fn a_test_episode_stalled_towards_the_goal_itself_explores_until_it_moves() {
        // τ beyond the test pair's 10: the planner sends the agent straight for the goal, into
        // the U's inner wall, where it stops. There is no landmark to drop, so with the stall
        // rule on it takes exploration steps (sideways here) whenever it stalls, and only then.
        for stall_steps in [0, 10] {
            let cfg =
                PlannerConfig { tau: 100.0, replan_stuck: false, stall_steps, ..PlannerConfig::default() };
            let agent = Sidestep(KnownDistance(euclidean), AtomicUsize::new(0));
            let outcome = reach2d_test_outcome(&CORNER[..6], &agent, &cfg);
            let explored = agent.1.load(Ordering::SeqCst);
            match stall_steps {
                0 => assert_eq!((explored, outcome.success), (0, false), "{outcome:?}"),
                _ => assert!(
                    explored > 0 && explored < outcome.steps as usize / 2,
                    "{explored} of {outcome:?}"
                ),
            }
        }
    }

    #[test]
    fn a_mixed_training_policy_plans_a_plan_prob_share_of_steps_greedily() {
        let cfg = PlannerConfig { tau: 4.0, best_incoming: false, ..PlannerConfig::default() };
        let mut env = Reach2d::new(&Default::default());
        let mut r = crate::rng::rng(2, 0);
        let obs = env.reset(crate::env::Mode::Test, &mut r);
        for (plan_prob, planned) in [(0.0, 0..=0), (0.5, 70..=130), (1.0, 200..=200)] {
            let agent = Sidestep(KnownDistance(euclidean), AtomicUsize::new(0));
            let mut planner = euclidean_planner(map_of(&CORNER, &agent, &cfg), &cfg, 1.0);
            let mut timings = PlanTimings::default();
            let mut policy = mixed_policy(&agent, &mut planner, plan_prob, &mut timings);
            for _ in 0..200 {
                policy(&obs, &mut r).unwrap();
            }
            drop(policy);
            // Every step not planned explores; planned steps act greedily.
            let explored = agent.1.load(Ordering::SeqCst);
            assert!(planned.contains(&timings.step.1), "p = {plan_prob}: {} planned", timings.step.1);
            assert_eq!(explored as u64 + timings.step.1, 200, "p = {plan_prob}");
        }
    }

    #[test]
    fn stalling_counts_net_progress_over_steps_towards_one_subgoal() {
        let metric = GoalMetric::new(euclidean);
        let mut s = Stall { steps: 4, radius: 0.5, subgoal: Vec::new(), trail: VecDeque::new() };
        // Moving 0.2 a step: 0.8 over 4 steps is progress, however long it goes on.
        for t in 0..10 {
            assert!(!s.stalled(&[0.2 * t as f32, 0.0], &[9.0, 0.0], &metric), "moving, step {t}");
        }
        // Standing still: stalled once the last 4 steps all stayed at the spot, not before.
        let still: Vec<bool> = (0..6).map(|_| s.stalled(&[5.0, 0.0], &[9.0, 0.0], &metric)).collect();
        assert_eq!(still, [false, false, false, false, true, true]);
        // A new subgoal starts the count again.
        assert!(!s.stalled(&[5.0, 0.0], &[9.0, 9.0], &metric));
        let again: Vec<bool> = (0..4).map(|_| s.stalled(&[5.0, 0.0], &[9.0, 9.0], &metric)).collect();
        assert_eq!(again, [false, false, false, true]);
    }
}
