//! The hops of a planned episode: each maximal run of steps towards one subgoal, and whether the
//! agent reached that subgoal. With the env's oracle length of each hop this says how long a hop
//! the greedy policy covers, which decides how dense a map must be (BENCHMARKS, Large AntMaze).
use crate::env::GoalMetric;

/// One run of consecutive steps towards the same subgoal.
#[derive(Clone, Debug, PartialEq)]
pub struct Hop {
    /// The hop's index within its episode (0-based).
    pub index: u32,
    /// The achieved goal where the hop began.
    pub start: Vec<f32>,
    /// The subgoal pursued (a landmark's goal, or the episode's goal).
    pub subgoal: Vec<f32>,
    /// Steps spent on it.
    pub steps: u32,
    /// Whether the achieved goal came within the radius of the subgoal after one of its steps.
    pub reached: bool,
}

/// The hops of an episode of `subgoals.len()` steps: `achieved[t]` is the achieved goal before
/// step `t` and `achieved[n]` the one after the last step; `subgoals[t]` the subgoal step `t`
/// acted towards. A hop is reached when some step of it ends within `radius` of its subgoal
/// under `metric`.
pub fn hops(achieved: &[Vec<f32>], subgoals: &[Vec<f32>], radius: f32, metric: &GoalMetric) -> Vec<Hop> {
    assert_eq!(achieved.len(), subgoals.len() + 1, "one achieved goal per step, and the last");
    let mut out: Vec<Hop> = Vec::new();
    for (t, sub) in subgoals.iter().enumerate() {
        let after = metric.distance(&achieved[t + 1], sub) <= radius;
        match out.last_mut() {
            Some(hop) if hop.subgoal == *sub => {
                hop.steps += 1;
                hop.reached |= after;
            }
            _ => out.push(Hop {
                index: out.len() as u32,
                start: achieved[t].clone(),
                subgoal: sub.clone(),
                steps: 1,
                reached: after,
            }),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::euclidean;

    #[test]
    fn hops_split_at_subgoal_changes_and_count_a_reach_after_any_step() {
        let p = |x: f32| vec![x, 0.0];
        // Towards 2 (reached after the second step, passed after the third), then towards 5
        // (never within 0.5), then back towards 2 (a new hop).
        let achieved = [p(0.0), p(1.0), p(2.0), p(3.0), p(4.0), p(3.5), p(2.4)];
        let subgoals = [p(2.0), p(2.0), p(2.0), p(5.0), p(5.0), p(2.0)];
        let got = hops(&achieved, &subgoals, 0.5, &GoalMetric::new(euclidean));
        let hop = |index, start, subgoal, steps, reached| Hop { index, start, subgoal, steps, reached };
        assert_eq!(
            got,
            [
                hop(0, p(0.0), p(2.0), 3, true),
                hop(1, p(3.0), p(5.0), 2, false),
                hop(2, p(3.5), p(2.0), 1, true)
            ]
        );
        assert!(hops(&[p(0.0)], &[], 0.5, &GoalMetric::new(euclidean)).is_empty());
    }
}
