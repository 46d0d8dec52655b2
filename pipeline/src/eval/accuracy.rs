//! How well the planner's and the network's distances match an env's ground-truth oracle
//! (paper §6.1, Fig. 2): the mean distortion error `|D(s, g) − D_gt(s, g)| / D_gt(s, g)` and
//! the largest estimate, over state–goal pairs drawn from the replay.
use crate::agent::{Agent, distances};
use crate::agent::{DistanceKind, Precision};
use crate::env::DistanceOracle;
use crate::error::Result;
use crate::replay::ReplayStore;
use crate::rng::Rng;

use crate::map::planner::Planner;

/// Distance accuracy over a set of pairs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Accuracy {
    /// Mean distortion error of the planner's distances, over the pairs it has a route for
    /// (`None` when it has none).
    pub mde: Option<f64>,
    /// Mean distortion error of the network's direct estimates `d(s, g)`.
    pub mde_network: f64,
    /// Largest finite planner distance.
    pub max_distance: Option<f64>,
    /// Largest network distance.
    pub max_distance_network: f64,
    /// Pairs measured.
    pub pairs: usize,
    /// Pairs the planner had a route for.
    pub routed: usize,
}

/// Measure [`Accuracy`] on `goals × states_per_goal` pairs: goals are achieved goals of replay
/// states, states are replay states; pairs at oracle distance 0 or ∞ are skipped (and redrawn,
/// up to ten times as many draws as pairs asked for). `None` when no pair qualifies.
#[allow(clippy::too_many_arguments)]
pub fn distance_accuracy(
    planner: &mut Planner,
    agent: &dyn Agent,
    store: &ReplayStore,
    oracle: &dyn DistanceOracle,
    kind: DistanceKind,
    goals: usize,
    states_per_goal: usize,
    rng: &mut Rng,
) -> Result<Option<Accuracy>> {
    let mut planned_err = (0.0, 0usize);
    let mut network_err = 0.0;
    let (mut max_planned, mut max_network) = (None::<f64>, 0.0f64);
    let mut pairs = 0;
    for _ in 0..goals {
        let (e, t) = store.sample_index(rng);
        let goal = store.episode(e).achieved_goal(t).to_vec();
        planner.set_goal(agent, &goal)?;
        let mut found = 0;
        for _ in 0..states_per_goal * 10 {
            if found == states_per_goal {
                break;
            }
            let (e, t) = store.sample_index(rng);
            let ep = store.episode(e);
            let truth = oracle.distance(ep.achieved_goal(t), &goal) as f64;
            if !(truth.is_finite() && truth > 0.0) {
                continue;
            }
            found += 1;
            let network = distances(agent, ep.obs(t), &goal, kind, Precision::F32)?[0] as f64;
            network_err += (network - truth).abs() / truth;
            max_network = max_network.max(network);
            let planned = planner.distance(agent, ep.obs(t), ep.achieved_goal(t))? as f64;
            if planned.is_finite() {
                planned_err.0 += (planned - truth).abs() / truth;
                planned_err.1 += 1;
                max_planned = Some(max_planned.map_or(planned, |m| m.max(planned)));
            }
        }
        pairs += found;
    }
    if pairs == 0 {
        return Ok(None);
    }
    Ok(Some(Accuracy {
        mde: (planned_err.1 > 0).then(|| planned_err.0 / planned_err.1 as f64),
        mde_network: network_err / pairs as f64,
        max_distance: max_planned,
        max_distance_network: max_network,
        pairs,
        routed: planned_err.1,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::plane::Reach2d;
    use crate::env::{GoalEnv, Mode, euclidean, random_action};
    use crate::map::PlannerConfig;
    use crate::map::planner::tests::{KnownDistance, euclidean_planner, map_of};
    use crate::replay::{ReplaySpec, ReplayStore};
    use crate::rng::rng;
    use crate::rollout::run_episode;

    fn twice(a: &[f32], b: &[f32]) -> f32 {
        2.0 * euclidean(a, b)
    }

    /// Accuracy of `agent` on plane-open (whose oracle is the straight line) over a replay of
    /// random episodes, planning over a 4 × 4 lattice of landmarks with τ `tau`.
    fn accuracy_of(agent: &KnownDistance, tau: f64) -> Accuracy {
        let mut env = Reach2d::open(&Default::default());
        let mut store = ReplayStore::new(ReplaySpec::from_env(env.spec()), 10_000).unwrap();
        for i in 0..5 {
            let spec = env.spec().clone();
            let ep = run_episode(&mut env, Mode::Train, i, &mut rng(4, i), |_, r| {
                Ok(random_action(&spec.action, r))
            })
            .unwrap();
            store.push(ep).unwrap();
        }
        let points: Vec<f32> =
            (0..16).flat_map(|i| [1.0 + 4.0 * (i % 4) as f32, 1.0 + 4.0 * (i / 4) as f32]).collect();
        let cfg = PlannerConfig { tau, best_incoming: false, ..PlannerConfig::default() };
        let mut planner = euclidean_planner(map_of(&points, agent, &cfg), &cfg, 0.1);
        let oracle = env.oracle().unwrap();
        distance_accuracy(&mut planner, agent, &store, oracle, DistanceKind::NegV, 6, 5, &mut rng(4, 99))
            .unwrap()
            .expect("pairs at a positive distance")
    }

    #[test]
    fn distortion_is_zero_for_the_oracle_and_one_for_twice_it() {
        // τ beyond the arena: every planned distance is the direct estimate.
        let exact = accuracy_of(&KnownDistance(euclidean), 100.0);
        assert_eq!((exact.pairs, exact.routed), (30, 30));
        assert!(exact.mde_network < 1e-6 && exact.mde.unwrap() < 1e-6, "{exact:?}");
        let doubled = accuracy_of(&KnownDistance(twice), 100.0);
        assert!((doubled.mde_network - 1.0).abs() < 1e-5, "{doubled:?}");
        assert!((doubled.max_distance_network - 2.0 * exact.max_distance_network).abs() < 1e-3);
        // A short τ routes through the lattice: never shorter than the straight line (the
        // triangle inequality), so the planner's error is positive and the network's unchanged.
        let routed = accuracy_of(&KnownDistance(euclidean), 4.5);
        assert!(routed.mde.unwrap() > 1e-3 && routed.mde_network < 1e-6, "{routed:?}");
        assert!(routed.max_distance.unwrap() >= exact.max_distance.unwrap());
    }
}
