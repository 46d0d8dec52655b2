//! Evaluation episodes: run a policy until the goal is reached or the horizon ends.
use crate::env::{GoalEnv, Mode, Observation};
use crate::error::Result;
use crate::rng::Rng;
use crate::rollout::ActionValue;

/// How one evaluation episode ended.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// Whether the achieved goal came within δ of the goal at any step.
    pub success: bool,
    /// Steps taken (to the first success, or the horizon).
    pub steps: u32,
    /// Goal distance at the last step.
    pub final_distance: f32,
    /// The achieved goal at the start.
    pub start: Vec<f32>,
    /// The episode's goal.
    pub goal: Vec<f32>,
}

/// Run one episode of `env` in `mode` from a reset drawn with `rng`, stopping at the first
/// success; `policy` sees each observation, and its first error ends the episode.
pub fn run_until_success(
    env: &mut dyn GoalEnv,
    mode: Mode,
    rng: &mut Rng,
    mut policy: impl FnMut(&Observation, &mut Rng) -> Result<ActionValue>,
) -> Result<Outcome> {
    let mut obs = env.reset(mode, rng);
    let start = obs.achieved_goal.clone();
    let goal = obs.desired_goal.clone();
    let mut steps = 0;
    loop {
        let action = policy(&obs, rng)?;
        let step = env.step(action.as_action());
        steps += 1;
        if step.is_success || step.truncated {
            let final_distance = env.goal_distance(&step.observation.achieved_goal, &goal);
            return Ok(Outcome { success: step.is_success, steps, final_distance, start, goal });
        }
        obs = step.observation;
    }
}

/// Fraction of successes among `outcomes` (0 when there are none).
pub fn success_rate(outcomes: &[Outcome]) -> f64 {
    if outcomes.is_empty() {
        return 0.0;
    }
    outcomes.iter().filter(|o| o.success).count() as f64 / outcomes.len() as f64
}
