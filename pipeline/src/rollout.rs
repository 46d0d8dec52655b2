//! Running episodes: one env, one policy, one episode's worth of transitions; or many envs in
//! lock-step, stepped in parallel, with one batched policy call per step.
use rayon::prelude::*;

use crate::env::{ActionValue, GoalEnv, Mode, Observation};
use crate::error::Result;
use crate::replay::{Episode, EpisodeBuilder, ReplaySpec};
use crate::rng::Rng;

/// Run one full episode of `env` in `mode` (to the mode's horizon), choosing actions with
/// `policy`, and return it as replay episode `id`. `rng` drives the env's reset and is handed
/// to the policy, so one RNG makes the whole episode reproducible. A policy error (e.g. a
/// non-finite action from a diverged network) ends the episode with that error.
pub fn run_episode(
    env: &mut dyn GoalEnv,
    mode: Mode,
    id: u64,
    rng: &mut Rng,
    mut policy: impl FnMut(&Observation, &mut Rng) -> Result<ActionValue>,
) -> Result<Episode> {
    let spec = ReplaySpec::from_env(env.spec());
    let mut obs = env.reset(mode, rng);
    let mut episode = EpisodeBuilder::new(id, &spec, &obs);
    loop {
        let action = policy(&obs, rng)?;
        let step = env.step(action.as_action());
        episode.push(action.as_action(), &step);
        if step.truncated {
            break;
        }
        obs = step.observation;
    }
    Ok(episode.finish())
}

/// Run one full episode on each of `envs` in lock-step, in `mode`: every step makes one batched
/// `policy` call on all the current observations (row `i` is env `i`'s), then steps the envs in
/// parallel on rayon's current pool. Env `i` becomes replay episode `ids[i]`, reset with and
/// handing the policy `rngs[i]`, exactly as [`run_episode`] does with one env and one RNG: the
/// episodes equal those of `run_episode(envs[i], mode, ids[i], rngs[i], p)` for any policy `p`
/// that treats each row alone, whatever the number of threads.
///
/// Panics unless `envs`, `ids` and `rngs` have the same length, all envs have the same horizon
/// in `mode`, and the policy returns one action per env (programming errors). A policy error
/// ends all the episodes with that error.
pub fn run_episodes_parallel(
    envs: &mut [Box<dyn GoalEnv>],
    mode: Mode,
    ids: &[u64],
    rngs: &mut [Rng],
    mut policy: impl FnMut(&[&Observation], &mut [Rng]) -> Result<Vec<ActionValue>>,
) -> Result<Vec<Episode>> {
    assert!(envs.len() == ids.len() && envs.len() == rngs.len(), "one id and one RNG per env");
    let Some(first) = envs.first() else {
        return Ok(Vec::new());
    };
    let horizon = first.spec().horizon(mode);
    assert!(envs.iter().all(|e| e.spec().horizon(mode) == horizon), "envs stepped together need one horizon");
    // Each env resets with its own RNG, so the parallel order cannot change a draw.
    let mut slots: Vec<(Observation, EpisodeBuilder)> = envs
        .par_iter_mut()
        .zip(rngs.par_iter_mut())
        .zip(ids.par_iter())
        .map(|((env, rng), &id)| {
            let obs = env.reset(mode, rng);
            let builder = EpisodeBuilder::new(id, &ReplaySpec::from_env(env.spec()), &obs);
            (obs, builder)
        })
        .collect();
    for _ in 0..horizon {
        let observations: Vec<&Observation> = slots.iter().map(|(obs, _)| obs).collect();
        let actions = policy(&observations, rngs)?;
        assert_eq!(actions.len(), envs.len(), "the policy must return one action per env");
        envs.par_iter_mut().zip(slots.par_iter_mut()).zip(actions.par_iter()).for_each(
            |((env, (obs, builder)), action)| {
                let step = env.step(action.as_action());
                builder.push(action.as_action(), &step);
                *obs = step.observation;
            },
        );
    }
    Ok(slots.into_iter().map(|(_, builder)| builder.finish()).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::{ActionSpace, EnvConfig, make, random_action};
    use crate::rng::rng;

    /// A policy that reads its row and its RNG: a random action nudged by the observation.
    fn one(obs: &Observation, rng: &mut Rng, space: &ActionSpace) -> ActionValue {
        match random_action(space, rng) {
            ActionValue::Continuous(mut a) => {
                a[0] = (a[0] + 0.1 * obs.obs[0]).clamp(-1.0, 1.0);
                ActionValue::Continuous(a)
            }
            discrete => discrete,
        }
    }

    fn envs(names: &[&str]) -> Vec<Box<dyn GoalEnv>> {
        names.iter().map(|n| make(n, &EnvConfig::default()).unwrap()).collect()
    }

    #[test]
    fn parallel_episodes_equal_sequential_ones_for_any_thread_count() {
        // Mixed envs with a shared 200-step train horizon.
        let names = ["pointmaze", "acrobot", "antmaze", "pointmaze", "acrobot"];
        let ids: Vec<u64> = (10..15).collect();
        let sequential: Vec<Episode> = envs(&names)
            .iter_mut()
            .zip(&ids)
            .map(|(env, &id)| {
                let space = env.spec().action.clone();
                run_episode(env.as_mut(), Mode::Train, id, &mut rng(5, id), |o, r| Ok(one(o, r, &space)))
                    .unwrap()
            })
            .collect();
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let mut batch = envs(&names);
            let spaces: Vec<ActionSpace> = batch.iter().map(|e| e.spec().action.clone()).collect();
            let mut rngs: Vec<Rng> = ids.iter().map(|&id| rng(5, id)).collect();
            let mut calls = 0;
            let parallel = pool
                .install(|| {
                    run_episodes_parallel(&mut batch, Mode::Train, &ids, &mut rngs, |obs, rngs| {
                        calls += 1;
                        Ok(obs
                            .iter()
                            .zip(rngs.iter_mut())
                            .zip(&spaces)
                            .map(|((o, r), s)| one(o, r, s))
                            .collect())
                    })
                })
                .unwrap();
            assert_eq!(calls, 200, "one policy call per step");
            assert_eq!(parallel, sequential, "{threads} threads");
        }
    }

    #[test]
    fn policy_errors_end_the_batch() {
        let mut batch = envs(&["acrobot", "acrobot"]);
        let mut rngs = vec![rng(0, 0), rng(0, 1)];
        let out = run_episodes_parallel(&mut batch, Mode::Test, &[0, 1], &mut rngs, |_, _| {
            Err(crate::Error::Diverged("action".into()))
        });
        assert!(out.is_err());
        assert!(
            run_episodes_parallel(&mut [], Mode::Test, &[], &mut [], |_, _| Ok(vec![])).unwrap().is_empty()
        );
    }

    #[test]
    #[should_panic(expected = "one horizon")]
    fn mixed_horizons_panic() {
        let mut batch = envs(&["acrobot", "antmaze-large"]);
        let mut rngs = vec![rng(0, 0), rng(0, 1)];
        let _ = run_episodes_parallel(&mut batch, Mode::Train, &[0, 1], &mut rngs, |_, _| Ok(vec![]));
    }
}
