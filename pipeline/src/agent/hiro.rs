//! HIRO's goal arithmetic (Nachum, Gu, Lee, Levine, "Data-Efficient Hierarchical Reinforcement
//! Learning", NeurIPS 2018, §3), in the goal space: the high level sets a relative subgoal `g`
//! (a desired displacement of the achieved goal) every `c` steps, which the goal transition
//! re-expresses from each later state; the low level is rewarded for the distance left; and the
//! off-policy correction relabels a stored high-level transition with the subgoal under which
//! today's low-level policy would most likely have taken the stored actions.
//!
//! These are the exact parts of HIRO, kept apart from its two TD3 learners ([`Hiro`], in
//! `learner`) so that each can be tested against hand-computed cases (docs/DESIGN.md, "HIRO").
use rand_distr::{Distribution, StandardNormal};

mod learner;
pub use learner::{Hiro, HiroConfig, HiroPolicy};

use crate::error::{Error, Result};
use crate::rng::Rng;

/// The goal transition `h(s, g, s') = s + g − s'` (HIRO eq. 2): the subgoal `g` set at achieved
/// goal `s`, seen from the next achieved goal `s'`, so that it keeps naming the same place.
pub fn goal_transition(s: &[f32], g: &[f32], s_next: &[f32]) -> Vec<f32> {
    assert!(s.len() == g.len() && g.len() == s_next.len(), "goal lengths differ");
    s.iter().zip(g).zip(s_next).map(|((s, g), n)| s + g - n).collect()
}

/// The low level's reward `r(s, g, a, s') = −‖s + g − s'‖₂` (HIRO eq. 3): minus the distance from
/// the next achieved goal to the place the subgoal names.
pub fn intrinsic_reward(s: &[f32], g: &[f32], s_next: &[f32]) -> f32 {
    -goal_transition(s, g, s_next).iter().map(|d| d * d).sum::<f32>().sqrt()
}

/// The candidates of the off-policy correction for one high-level transition (HIRO §3.3): the
/// stored subgoal, the displacement the low level achieved (`last − first`), and `draws` samples
/// around that displacement, each coordinate Gaussian with standard deviation `sigma · range`
/// and clipped to `[−range, range]` (the high level's action box). HIRO uses 8 draws (10
/// candidates); its reference code, `sigma = 0.5`.
pub fn correction_candidates(
    stored: &[f32],
    first: &[f32],
    last: &[f32],
    range: &[f32],
    draws: usize,
    sigma: f32,
    rng: &mut Rng,
) -> Vec<Vec<f32>> {
    let dim = stored.len();
    assert!(first.len() == dim && last.len() == dim && range.len() == dim, "goal lengths differ");
    let achieved: Vec<f32> = last.iter().zip(first).map(|(l, f)| l - f).collect();
    let mut out = vec![stored.to_vec(), achieved.clone()];
    for _ in 0..draws {
        let draw = achieved
            .iter()
            .zip(range)
            .map(|(&mean, &r)| {
                let z: f64 = StandardNormal.sample(rng);
                (mean + sigma * r * z as f32).clamp(-r, r)
            })
            .collect();
        out.push(draw);
    }
    out
}

/// One stored high-level transition's low-level segment: `c` steps of observations, achieved
/// goals and the actions taken, row-major.
pub struct Segment<'a> {
    /// Observations `s_t … s_{t+c−1}`, `c · obs_dim`.
    pub obs: &'a [f32],
    /// Achieved goals at those steps, `c · goal_dim`.
    pub achieved: &'a [f32],
    /// The actions taken there, `c · action_dim`.
    pub actions: &'a [f32],
}

/// The index of the candidate subgoal that makes `segment`'s stored actions most likely under
/// the low-level policy `policy` (HIRO eq. 5): with a Gaussian policy around `μ(s, g)`, the
/// log-likelihood is `−½ Σᵢ ‖aᵢ − μ(sᵢ, g̃ᵢ)‖²` plus a constant, where `g̃ᵢ` is the candidate
/// carried along the segment by the goal transition, `g̃ᵢ = g̃ + s_t − sᵢ` in the goal space. The
/// first candidate wins a tie, so the stored subgoal stays unless another fits strictly better.
///
/// `policy(obs, goals)` returns the deterministic actions for `n` rows of observations and
/// subgoals (`n · action_dim`); it is called once, on every candidate's rows together.
pub fn best_candidate(
    candidates: &[Vec<f32>],
    segment: &Segment<'_>,
    policy: impl FnOnce(&[f32], &[f32]) -> Result<Vec<f32>>,
) -> Result<usize> {
    let goal_dim = candidates.first().map_or(0, Vec::len);
    if candidates.is_empty() || goal_dim == 0 || !segment.achieved.len().is_multiple_of(goal_dim) {
        return Err(Error::input("off-policy correction: no candidates, or goal lengths that differ"));
    }
    let steps = segment.achieved.len() / goal_dim;
    if steps == 0 || !segment.obs.len().is_multiple_of(steps) || !segment.actions.len().is_multiple_of(steps)
    {
        return Err(Error::input("off-policy correction: a segment's rows differ in number"));
    }
    let start = &segment.achieved[..goal_dim];
    let (mut obs, mut goals) = (Vec::new(), Vec::new());
    for g in candidates {
        if g.len() != goal_dim {
            return Err(Error::input("off-policy correction: candidates of different lengths"));
        }
        obs.extend_from_slice(segment.obs);
        for here in segment.achieved.chunks_exact(goal_dim) {
            goals.extend(g.iter().zip(start).zip(here).map(|((g, s0), si)| g + s0 - si));
        }
    }
    let taken = policy(&obs, &goals)?;
    let per = segment.actions.len();
    if taken.len() != per * candidates.len() {
        return Err(Error::input("off-policy correction: the policy returned the wrong number of actions"));
    }
    let misfit = |k: usize| -> f32 {
        taken[k * per..(k + 1) * per].iter().zip(segment.actions).map(|(a, b)| (a - b) * (a - b)).sum()
    };
    let mut best = 0;
    for k in 1..candidates.len() {
        if misfit(k) < misfit(best) {
            best = k;
        }
    }
    Ok(best)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::rng;

    #[test]
    fn the_goal_transition_and_reward_by_hand() {
        // s = (1, 2), g = (3, −1), s' = (2, 0): the subgoal names (4, 1), now (2, 1) away.
        assert_eq!(goal_transition(&[1.0, 2.0], &[3.0, -1.0], &[2.0, 0.0]), vec![2.0, 1.0]);
        assert_eq!(intrinsic_reward(&[1.0, 2.0], &[3.0, -1.0], &[2.0, 0.0]), -(5.0f32).sqrt());
        // Reached: reward 0, and the subgoal left is zero.
        assert_eq!(intrinsic_reward(&[1.0, 2.0], &[3.0, -1.0], &[4.0, 1.0]), 0.0);
        // Carried along a path it keeps naming one place: g + s₀ − sᵢ at every step.
        let path = [[0.0f32, 0.0], [0.5, 1.0], [2.0, 1.5], [1.0, 3.0]];
        let mut g = vec![3.0f32, 2.0];
        for w in path.windows(2) {
            g = goal_transition(&w[0], &g, &w[1]);
            let closed: Vec<f32> = [3.0 + path[0][0] - w[1][0], 2.0 + path[0][1] - w[1][1]].to_vec();
            assert_eq!(g, closed);
        }
    }

    #[test]
    fn candidates_are_the_stored_goal_the_achieved_displacement_and_clipped_draws() {
        let (stored, first, last, range) = ([1.0f32, -1.0], [2.0f32, 2.0], [5.0f32, 1.0], [4.0f32, 4.0]);
        let c = correction_candidates(&stored, &first, &last, &range, 8, 0.5, &mut rng(1, 0));
        assert_eq!(c.len(), 10);
        assert_eq!((c[0].clone(), c[1].clone()), (vec![1.0, -1.0], vec![3.0, -1.0]));
        assert!(c[2..].iter().all(|g| g.iter().zip(range).all(|(x, r)| x.abs() <= r)));
        // Draws spread around the displacement, and differ from one another.
        assert!(c[2..].windows(2).all(|w| w[0] != w[1]));
        // Seeded: the same draws again.
        assert_eq!(c, correction_candidates(&stored, &first, &last, &range, 8, 0.5, &mut rng(1, 0)));
        // A wide spread is clipped to the box on every coordinate.
        let wide = correction_candidates(&stored, &first, &last, &range, 50, 100.0, &mut rng(2, 0));
        assert!(wide[2..].iter().flatten().all(|x| x.abs() == 4.0));
    }

    /// A low-level policy that steps straight at its subgoal, capped at 1 per coordinate.
    fn toward(_obs: &[f32], goals: &[f32]) -> Result<Vec<f32>> {
        Ok(goals.iter().map(|g| g.clamp(-1.0, 1.0)).collect())
    }

    /// `steps` steps of [`toward`] from the origin with subgoal `g`: the achieved goals (which
    /// are also the observations) and the actions.
    fn rollout(g: &[f32], steps: usize) -> (Vec<f32>, Vec<f32>) {
        let (mut s, mut achieved, mut actions) = (vec![0.0f32, 0.0], Vec::new(), Vec::new());
        for _ in 0..steps {
            let left = goal_transition(&[0.0, 0.0], g, &s);
            let a = toward(&s, &left).unwrap();
            achieved.extend_from_slice(&s);
            actions.extend_from_slice(&a);
            s = s.iter().zip(&a).map(|(s, a)| s + a).collect();
        }
        (achieved, actions)
    }

    #[test]
    fn the_correction_picks_the_subgoal_the_actions_came_from() {
        let steps = 4;
        let truth = [3.0f32, -2.0];
        let (achieved, actions) = rollout(&truth, steps);
        let segment = Segment { obs: &achieved, achieved: &achieved, actions: &actions };
        let wrong = vec![vec![-3.0, 2.0], vec![0.0, 0.0], vec![3.0, 2.0]];
        // The truth at each position of the list is found there.
        for at in 0..=wrong.len() {
            let mut candidates = wrong.clone();
            candidates.insert(at, truth.to_vec());
            assert_eq!(best_candidate(&candidates, &segment, toward).unwrap(), at);
        }
        // The control: actions from another subgoal move the choice to that one.
        let (achieved2, actions2) = rollout(&[-3.0, 2.0], steps);
        let other = Segment { obs: &achieved2, achieved: &achieved2, actions: &actions2 };
        let mut candidates = wrong.clone();
        candidates.insert(1, truth.to_vec());
        assert_eq!(best_candidate(&candidates, &other, toward).unwrap(), 0);
        // A tie keeps the first (the stored subgoal): equal candidates.
        assert_eq!(best_candidate(&[truth.to_vec(), truth.to_vec()], &segment, toward).unwrap(), 0);
        // The policy is asked once, for every candidate's rows.
        let mut calls = 0;
        best_candidate(&candidates, &segment, |o, g| {
            calls += 1;
            assert_eq!((o.len(), g.len()), (candidates.len() * steps * 2, candidates.len() * steps * 2));
            toward(o, g)
        })
        .unwrap();
        assert_eq!(calls, 1);
    }

    #[test]
    fn malformed_segments_are_errors_not_panics() {
        let policy = |_: &[f32], g: &[f32]| Ok(g.to_vec());
        let seg = Segment { obs: &[0.0; 4], achieved: &[0.0; 4], actions: &[0.0; 4] };
        assert!(best_candidate(&[], &seg, policy).is_err());
        assert!(best_candidate(&[vec![1.0, 2.0], vec![1.0]], &seg, policy).is_err());
        let odd = Segment { obs: &[0.0; 3], achieved: &[0.0; 4], actions: &[0.0; 4] };
        assert!(best_candidate(&[vec![1.0, 2.0]], &odd, policy).is_err());
        let short = |_: &[f32], _: &[f32]| Ok(vec![0.0]);
        assert!(best_candidate(&[vec![1.0, 2.0]], &seg, short).is_err());
    }
}
