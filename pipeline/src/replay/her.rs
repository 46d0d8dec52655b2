//! Hindsight experience replay with the paper's near-future relabeling: a relabeled goal is an
//! achieved goal at most `future_window` steps after the transition, in the same episode.
use rand::Rng as _;
use serde::{Deserialize, Serialize};

use crate::check::{Check, Interval, at_least, in_range};
use crate::env::GoalEnv;
use crate::error::{Error, Result};
use crate::rng::Rng;

use super::{ActionKind, Actions, Episode, ReplayStore};

/// HER options (the `[her]` table of a config).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HerConfig {
    /// Probability that a sampled transition's goal is replaced by a future achieved goal.
    /// The default 0.8 is HER's `k = 4` (`1 − 1/(1 + k)`); the authors use k = 5 (≈ 0.83).
    pub relabel_prob: f64,
    /// How far ahead a relabeled goal may come from: the future index is uniform in
    /// `[t + 1, min(T, t + future_window)]`. The authors use 80–200.
    pub future_window: u32,
    /// Share of each batch drawn from episodes whose achieved goal ended more than δ from where
    /// it started; 0 (the default) is plain HER. Where the goal is an object's position
    /// (push2d), most early episodes never touch it, and all their relabeled goals are its
    /// resting place, already achieved: they teach nothing about moving it. Rows are found by
    /// rejection, up to 64 draws each, else any transition is taken.
    pub moved_share: f64,
    /// The radius within which the learner's sparse reward counts a goal as reached, for stored
    /// and relabeled rows alike; unset, the env's success δ. The authors' code rewards within
    /// 0.1 in every maze (their `--distance`) and keeps δ for success only. Where the agent's
    /// exploration moves less than δ within the relabel window (the ant: 0.2–0.6% of hindsight
    /// goals lie beyond δ = 2.5), rewarding within δ makes nearly every relabeled goal already
    /// reached, and the critic learns nothing about moving.
    pub reward_delta: Option<f64>,
}

impl Default for HerConfig {
    fn default() -> Self {
        HerConfig { relabel_prob: 0.8, future_window: 80, moved_share: 0.0, reward_delta: None }
    }
}

impl HerConfig {
    /// Check every `[her]` value: `relabel_prob` and `moved_share` in `[0, 1]`,
    /// `future_window ≥ 1`, `reward_delta` positive where set.
    pub fn check(&self) -> Check {
        in_range("her.relabel_prob", self.relabel_prob, Interval::Probability)?;
        at_least("her.future_window", self.future_window.into(), 1)?;
        in_range("her.moved_share", self.moved_share, Interval::Probability)?;
        match self.reward_delta {
            Some(d) => in_range("her.reward_delta", d, Interval::Positive),
            None => Ok(()),
        }
    }
}

/// The actions of a batch.
#[derive(Clone, Debug, PartialEq)]
pub enum BatchActions {
    /// Discrete action indices, as `i64` (the index type of tensor gathers).
    Discrete(Vec<i64>),
    /// Continuous actions, `len · action_dim` values row after row.
    Continuous(Vec<f32>),
}

/// A batch of (possibly relabeled) transitions as flat row-major arrays, ready for a learner.
#[derive(Clone, Debug, PartialEq)]
pub struct Batch {
    /// Observation length.
    pub obs_dim: usize,
    /// Goal length.
    pub goal_dim: usize,
    /// Observations, `len · obs_dim`.
    pub obs: Vec<f32>,
    /// Actions.
    pub action: BatchActions,
    /// Next observations, `len · obs_dim`.
    pub next_obs: Vec<f32>,
    /// The goal each row is conditioned on (desired or relabeled), `len · goal_dim`.
    pub goal: Vec<f32>,
    /// The goal of each row's next state, `len · goal_dim`, where it differs from `goal`: HIRO's
    /// low level, whose relative subgoal moves with the state (its goal transition). Empty for
    /// HER batches, whose goal stays put within a transition.
    pub next_goal: Vec<f32>,
    /// Whether each row's next-state value counts in its TD target (1) or the row ends its
    /// task (0: HAC's reached subgoals and subgoal-testing penalties), `len`. Empty for HER
    /// batches, whose every row bootstraps.
    pub continues: Vec<f32>,
    /// Reward recomputed from `next_achieved_goal` and `goal`, `len`.
    pub reward: Vec<f32>,
    /// Achieved goal before the action, `len · goal_dim`.
    pub achieved_goal: Vec<f32>,
    /// Achieved goal after the action, `len · goal_dim`.
    pub next_achieved_goal: Vec<f32>,
    /// Episode id each row came from.
    pub episode: Vec<u64>,
    /// Step index of each row within its episode.
    pub t: Vec<u32>,
    /// Whether each row's goal was relabeled.
    pub relabeled: Vec<bool>,
    /// For relabeled rows, the achieved-goal index the goal came from.
    pub future: Vec<Option<u32>>,
}

impl Batch {
    /// An empty batch for data of these widths.
    pub fn empty(obs_dim: usize, goal_dim: usize, action: ActionKind) -> Self {
        Batch {
            obs_dim,
            goal_dim,
            obs: Vec::new(),
            action: match action {
                ActionKind::Discrete { .. } => BatchActions::Discrete(Vec::new()),
                ActionKind::Continuous { .. } => BatchActions::Continuous(Vec::new()),
            },
            next_obs: Vec::new(),
            goal: Vec::new(),
            next_goal: Vec::new(),
            continues: Vec::new(),
            reward: Vec::new(),
            achieved_goal: Vec::new(),
            next_achieved_goal: Vec::new(),
            episode: Vec::new(),
            t: Vec::new(),
            relabeled: Vec::new(),
            future: Vec::new(),
        }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.reward.len()
    }

    /// Whether the batch has no rows.
    pub fn is_empty(&self) -> bool {
        self.reward.is_empty()
    }

    fn clear(&mut self) {
        self.obs.clear();
        match &mut self.action {
            BatchActions::Discrete(a) => a.clear(),
            BatchActions::Continuous(a) => a.clear(),
        }
        self.next_obs.clear();
        self.goal.clear();
        self.next_goal.clear();
        self.continues.clear();
        self.reward.clear();
        self.achieved_goal.clear();
        self.next_achieved_goal.clear();
        self.episode.clear();
        self.t.clear();
        self.relabeled.clear();
        self.future.clear();
    }
}

/// Draws HER batches from a [`ReplayStore`].
#[derive(Clone, Debug)]
pub struct HerSampler {
    config: HerConfig,
}

impl HerSampler {
    /// A sampler with a validated `config`.
    pub fn new(config: HerConfig) -> Result<Self> {
        config.check()?;
        Ok(HerSampler { config })
    }

    /// The sampler's options.
    pub fn config(&self) -> &HerConfig {
        &self.config
    }

    /// Sample `batch_size` transitions; see [`HerSampler::sample_into`].
    pub fn sample<E: GoalEnv + ?Sized>(
        &self,
        store: &ReplayStore,
        env: &E,
        batch_size: usize,
        rng: &mut Rng,
    ) -> Result<Batch> {
        let spec = store.spec();
        let mut batch = Batch::empty(spec.obs_dim, spec.goal_dim, spec.action);
        self.sample_into(store, env, batch_size, rng, &mut batch)?;
        Ok(batch)
    }

    /// Fill `out` (reusing its buffers) with `batch_size` transitions drawn uniformly over the
    /// store. Each row's goal is, with probability `relabel_prob`, the achieved goal at an index
    /// `f` uniform in `[t + 1, min(T, t + future_window)]` of the same episode, else the desired
    /// goal. Every row's reward is then recomputed by one `env.compute_rewards_within(
    /// next_achieved_goal, goal, reward_delta)` call, so the env's reward kind and the learner's
    /// radius apply to stored and relabeled rows alike.
    ///
    /// The draws per row are: transition, relabel coin, future index (if relabeled); the batch
    /// is a function of the store contents and the RNG state.
    pub fn sample_into<E: GoalEnv + ?Sized>(
        &self,
        store: &ReplayStore,
        env: &E,
        batch_size: usize,
        rng: &mut Rng,
        out: &mut Batch,
    ) -> Result<()> {
        let spec = store.spec();
        if store.is_empty() {
            return Err(Error::input("cannot sample a batch from an empty replay"));
        }
        if env.spec().goal_dim() != spec.goal_dim {
            return Err(Error::input(format!(
                "env `{}` has goal_dim {}, the replay {}",
                env.spec().name,
                env.spec().goal_dim(),
                spec.goal_dim
            )));
        }
        if out.obs_dim != spec.obs_dim
            || out.goal_dim != spec.goal_dim
            || matches!(out.action, BatchActions::Discrete(_)) != spec.action.is_discrete()
        {
            *out = Batch::empty(spec.obs_dim, spec.goal_dim, spec.action);
        }
        out.clear();
        let window = self.config.future_window as usize;
        let delta = env.spec().delta;
        for _ in 0..batch_size {
            let (i, t) = self.draw(store, delta, rng);
            let e = store.episode(i);
            let relabel = rng.random_bool(self.config.relabel_prob);
            out.obs.extend_from_slice(e.obs(t));
            out.next_obs.extend_from_slice(e.obs(t + 1));
            out.achieved_goal.extend_from_slice(e.achieved_goal(t));
            out.next_achieved_goal.extend_from_slice(e.achieved_goal(t + 1));
            if relabel {
                let f = rng.random_range(t + 1..=e.len().min(t + window));
                out.goal.extend_from_slice(e.achieved_goal(f));
                out.future.push(Some(f as u32));
            } else {
                out.goal.extend_from_slice(e.desired_goal(t));
                out.future.push(None);
            }
            match (&mut out.action, &e.actions) {
                (BatchActions::Discrete(a), Actions::Discrete(src)) => a.push(i64::from(src[t])),
                (BatchActions::Continuous(a), Actions::Continuous(src)) => {
                    let dim = spec.action.dim();
                    a.extend_from_slice(&src[t * dim..(t + 1) * dim]);
                }
                _ => unreachable!("the store validates action kinds"),
            }
            out.episode.push(e.id);
            out.t.push(t as u32);
            out.relabeled.push(relabel);
        }
        out.reward.resize(batch_size, 0.0);
        let reached = self.config.reward_delta.map_or(delta, |d| d as f32);
        env.compute_rewards_within(&out.next_achieved_goal, &out.goal, reached, &mut out.reward);
        Ok(())
    }

    /// A transition: uniform, or with probability `moved_share` uniform among the episodes whose
    /// achieved goal moved more than `delta` (when 64 draws find one). No extra draw at share 0.
    fn draw(&self, store: &ReplayStore, delta: f32, rng: &mut Rng) -> (usize, usize) {
        if self.config.moved_share > 0.0 && rng.random_bool(self.config.moved_share) {
            for _ in 0..MOVED_TRIES {
                let (i, t) = store.sample_index(rng);
                if moved(store.episode(i), delta) {
                    return (i, t);
                }
            }
        }
        store.sample_index(rng)
    }
}

/// Draws [`HerSampler`] tries per row for an episode whose achieved goal moved.
const MOVED_TRIES: usize = 64;

/// Whether `e`'s achieved goal ended more than `delta` from where it started.
fn moved(e: &Episode, delta: f32) -> bool {
    let (first, last) = (e.achieved_goal(0), e.achieved_goal(e.len()));
    first.iter().zip(last).map(|(a, b)| (a - b) * (a - b)).sum::<f32>() > delta * delta
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::{ActionSpace, BoxSpace, EnvSpec, Mode, Observation, RewardKind, Step};
    use crate::replay::testutil::{Line, code, coded_episode, decode, line_spec};
    use crate::replay::{Episode, ReplaySpec};
    use crate::rng::rng;

    fn store(lengths: &[usize]) -> ReplayStore {
        let spec = line_spec();
        let episodes: Vec<Episode> =
            lengths.iter().enumerate().map(|(id, &len)| coded_episode(id as u64 + 1, len, &spec)).collect();
        ReplayStore::from_episodes(spec, 10_000, episodes).unwrap()
    }

    fn sampler(relabel_prob: f64, future_window: u32) -> HerSampler {
        HerSampler::new(HerConfig { relabel_prob, future_window, ..HerConfig::default() }).unwrap()
    }

    #[test]
    fn moved_share_draws_that_share_from_episodes_whose_goal_moved() {
        let spec = line_spec();
        let still = |id: u64, len: usize| {
            let mut e = coded_episode(id, len, &spec);
            let start = e.achieved_goal[..spec.goal_dim].to_vec();
            for g in e.achieved_goal.chunks_mut(spec.goal_dim) {
                g.copy_from_slice(&start);
            }
            e
        };
        // Only episode 2 moves its goal (by 10 ≫ δ = 0.5): 10 of the 100 transitions.
        let episodes = [still(1, 40), coded_episode(2, 10, &spec), still(3, 50)];
        let s = ReplayStore::from_episodes(spec.clone(), 1000, episodes).unwrap();
        let env = Line::new();
        for share in [0.0, 0.5, 1.0] {
            let her = HerSampler::new(HerConfig { moved_share: share, ..HerConfig::default() }).unwrap();
            let b = her.sample(&s, &env, 20_000, &mut rng(3, 1)).unwrap();
            let from_moved = b.episode.iter().filter(|&&id| id == 2).count() as f64 / 20_000.0;
            let want = share + (1.0 - share) * 0.1;
            assert!((from_moved - want).abs() < 0.015, "share {share}: {from_moved} from the moving episode");
        }
        assert!(HerSampler::new(HerConfig { moved_share: 1.5, ..HerConfig::default() }).is_err());
    }

    #[test]
    fn relabeled_goals_come_from_the_near_future_of_the_same_episode() {
        let s = store(&[1, 7, 30, 50, 3]);
        let env = Line::new();
        let window = 5;
        let b = sampler(0.8, window).sample(&s, &env, 5000, &mut rng(7, 1)).unwrap();
        assert_eq!(b.len(), 5000);
        let lens: std::collections::HashMap<u64, usize> = s.episodes().map(|e| (e.id, e.len())).collect();
        let mut relabeled = 0;
        for k in 0..b.len() {
            let (id, t) = (b.episode[k], b.t[k] as usize);
            let len = lens[&id];
            // The row's own arrays are those of (id, t).
            assert_eq!(decode(b.achieved_goal[k]), (id, t));
            assert_eq!(decode(b.next_achieved_goal[k]), (id, t + 1));
            assert_eq!(b.obs[k], code(id, t) + 0.0625);
            assert_eq!(b.next_obs[k], code(id, t + 1) + 0.0625);
            if b.relabeled[k] {
                relabeled += 1;
                let (gid, f) = decode(b.goal[k]);
                assert_eq!(gid, id, "relabeled goal from another episode");
                assert!(f > t && f <= len.min(t + window as usize), "t={t} f={f} T={len}");
                assert_eq!(b.future[k], Some(f as u32));
            } else {
                assert_eq!(b.goal[k], -3.0, "unrelabeled rows keep the desired goal");
                assert_eq!(b.future[k], None);
            }
        }
        assert!(relabeled > 0);
    }

    #[test]
    fn future_indices_cover_the_whole_window() {
        // One long episode, window 4: every offset 1..=4 shows up; none beyond.
        let s = store(&[100]);
        let b = sampler(1.0, 4).sample(&s, &Line::new(), 4000, &mut rng(1, 1)).unwrap();
        let mut seen = [0usize; 5];
        for k in 0..b.len() {
            let f = b.future[k].unwrap() as usize;
            seen[f - b.t[k] as usize] += 1;
        }
        assert_eq!(seen[0], 0);
        assert!(seen[1..].iter().all(|&c| c > 800), "{seen:?}");
    }

    #[test]
    fn relabel_fraction_matches_the_probability() {
        let s = store(&[10, 20, 40]);
        let b = sampler(0.8, 10).sample(&s, &Line::new(), 20_000, &mut rng(11, 1)).unwrap();
        let frac = b.relabeled.iter().filter(|&&r| r).count() as f64 / b.len() as f64;
        assert!((frac - 0.8).abs() < 0.02, "{frac}");
        let none = sampler(0.0, 10).sample(&s, &Line::new(), 2000, &mut rng(11, 1)).unwrap();
        assert!(none.relabeled.iter().all(|&r| !r));
    }

    #[test]
    fn rewards_are_recomputed_for_the_goal_used() {
        let s = store(&[10, 20]);
        let b = sampler(0.8, 3).sample(&s, &Line::new(), 3000, &mut rng(5, 1)).unwrap();
        let mut hits = 0;
        for k in 0..b.len() {
            // Codes of different indices differ by ≥ 1 > δ = 0.5: success only for f = t + 1.
            let at_next = b.future[k] == Some(b.t[k] + 1);
            assert_eq!(b.goal[k] == b.next_achieved_goal[k], at_next);
            assert_eq!(b.reward[k], if at_next { 0.0 } else { -1.0 }, "row {k}");
            hits += at_next as usize;
        }
        assert!(hits > 0);
    }

    #[test]
    fn the_reward_radius_replaces_delta_for_the_learner() {
        let s = store(&[10, 20]);
        // Codes of different indices differ by ≥ 1: within a radius of 1e6 every row is reached,
        // where δ = 0.5 reaches only f = t + 1 (the test above).
        let wide = HerConfig {
            relabel_prob: 0.8,
            future_window: 3,
            reward_delta: Some(1e6),
            ..HerConfig::default()
        };
        let b =
            HerSampler::new(wide.clone()).unwrap().sample(&s, &Line::new(), 3000, &mut rng(5, 1)).unwrap();
        assert!(b.reward.iter().all(|&r| r == 0.0));
        let tight = HerConfig { reward_delta: Some(1e-3), ..wide.clone() };
        let b = HerSampler::new(tight).unwrap().sample(&s, &Line::new(), 3000, &mut rng(5, 1)).unwrap();
        for k in 0..b.len() {
            assert_eq!(b.reward[k], if b.goal[k] == b.next_achieved_goal[k] { 0.0 } else { -1.0 }, "row {k}");
        }
        assert!(b.reward.contains(&-1.0) && b.reward.contains(&0.0));
        assert!(HerConfig { reward_delta: Some(0.0), ..HerConfig::default() }.check().is_err());
        assert!(HerConfig { reward_delta: Some(f64::NAN), ..HerConfig::default() }.check().is_err());
    }

    /// A continuous 1-D env with a dense reward, to check the env's reward kind is used.
    struct DenseLine(EnvSpec);

    impl GoalEnv for DenseLine {
        fn spec(&self) -> &EnvSpec {
            &self.0
        }
        fn reset(&mut self, _: Mode, _: &mut Rng) -> Observation {
            unimplemented!()
        }
        fn step(&mut self, _: crate::env::Action<'_>) -> Step {
            unimplemented!()
        }
    }

    #[test]
    fn continuous_actions_and_dense_rewards() {
        let env = DenseLine(EnvSpec {
            name: "dense-line".into(),
            observation: BoxSpace::uniform(2, -1e6, 1e6),
            goal: BoxSpace::uniform(1, -1e6, 1e6),
            action: ActionSpace::Continuous(BoxSpace::uniform(3, -1.0, 1.0)),
            train_horizon: 50,
            test_horizon: 50,
            delta: 0.5,
            reward: RewardKind::Dense,
        });
        let spec = ReplaySpec::from_env(env.spec());
        let s = ReplayStore::from_episodes(spec.clone(), 1000, (0..3).map(|id| coded_episode(id, 12, &spec)))
            .unwrap();
        let b = sampler(0.5, 6).sample(&s, &env, 500, &mut rng(2, 1)).unwrap();
        let BatchActions::Continuous(actions) = &b.action else { panic!("continuous batch expected") };
        assert_eq!(actions.len(), 3 * b.len());
        for k in 0..b.len() {
            let e = s.episodes().find(|e| e.id == b.episode[k]).unwrap();
            let crate::env::Action::Continuous(a) = e.action(b.t[k] as usize) else { unreachable!() };
            assert_eq!(&actions[3 * k..3 * k + 3], a);
            assert_eq!(b.reward[k], -(b.next_achieved_goal[k] - b.goal[k]).abs());
        }
    }

    #[test]
    fn batches_are_deterministic_and_buffers_reusable() {
        let s = store(&[5, 9, 13]);
        let h = sampler(0.8, 4);
        let a = h.sample(&s, &Line::new(), 256, &mut rng(42, 1)).unwrap();
        let b = h.sample(&s, &Line::new(), 256, &mut rng(42, 1)).unwrap();
        assert_eq!(a, b);
        let mut r = rng(42, 1);
        let mut out = Batch::empty(9, 9, ActionKind::Continuous { dim: 1 });
        h.sample_into(&s, &Line::new(), 256, &mut r, &mut out).unwrap();
        assert_eq!(out, a);
        h.sample_into(&s, &Line::new(), 16, &mut r, &mut out).unwrap();
        assert_eq!(out.len(), 16);
        let BatchActions::Discrete(actions) = &out.action else { panic!() };
        assert_eq!(actions.len(), 16);
    }

    #[test]
    fn config_validation_and_serde() {
        assert!(
            HerSampler::new(HerConfig {
                relabel_prob: 1.5,
                future_window: 3,
                moved_share: 0.0,
                reward_delta: None
            })
            .is_err()
        );
        assert!(
            HerSampler::new(HerConfig {
                relabel_prob: f64::NAN,
                future_window: 3,
                moved_share: 0.0,
                reward_delta: None
            })
            .is_err()
        );
        assert!(
            HerSampler::new(HerConfig {
                relabel_prob: 0.5,
                future_window: 0,
                moved_share: 0.0,
                reward_delta: None
            })
            .is_err()
        );
        let c: HerConfig = toml::from_str("future_window = 200").unwrap();
        assert_eq!(
            c,
            HerConfig { relabel_prob: 0.8, future_window: 200, moved_share: 0.0, reward_delta: None }
        );
        assert!(toml::from_str::<HerConfig>("future_windw = 2").is_err());
        let empty = crate::replay::ReplayStore::new(line_spec(), 10).unwrap();
        assert!(sampler(0.5, 2).sample(&empty, &Line::new(), 4, &mut rng(0, 0)).is_err());
    }
}
