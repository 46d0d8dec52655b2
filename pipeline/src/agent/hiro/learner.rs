//! HIRO's two levels as one learner: a high-level TD3 that proposes a relative subgoal in the
//! goal space every `c` steps, a low-level TD3 steering to it, the batches each level trains on
//! (rebuilt from the replay's episodes and their recorded subgoals), and the per-episode policy
//! that acts with both (docs/DESIGN.md, "HIRO").
use serde::{Deserialize, Deserializer, Serialize};
use tch::Device;

use super::{Segment, best_candidate, correction_candidates, goal_transition, intrinsic_reward};
use crate::agent::ddpg::{Ddpg, DdpgConfig};
use crate::agent::subgoals::{
    TwoLevels, check_level, continuous, level_over_defaults, push_origin, subgoal_point, two_levels,
};
use crate::agent::{Agent, EpisodePolicy, Losses, OwnBatches, finite};
use crate::check::{Check, Interval, Invalid, at_least, in_range};
use crate::env::{ActionValue, EnvSpec, Observation};
use crate::error::{Error, Result};
use crate::replay::{ActionKind, Actions, Batch, BatchActions, Episode, ReplayStore};
use crate::rng::Rng;

/// HIRO settings (`[hiro]`, with `algo = "hiro"`). The defaults are HIRO's (Nachum et al. 2018,
/// appendix C) as its public PyTorch re-implementation `watakandai/hiro_pytorch` sets them,
/// translated into this project's units where ours differ (noted at each key).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HiroConfig {
    /// Env steps per subgoal: the high level acts every `c` steps (HIRO c = 10).
    pub c: u32,
    /// The high level's action box: each coordinate of a relative subgoal lies in
    /// `[−range, range]` goal-space units (HIRO ±10 for the ant's x, y).
    pub range: f32,
    /// The high level's reward is this times the sum of the env's rewards over its `c` steps
    /// (HIRO 0.1; the low level's intrinsic reward is unscaled, HIRO 1.0).
    pub high_reward_scale: f64,
    /// Low-level updates per high-level update (HIRO trains the low level every env step and
    /// the high level every 10).
    pub high_every: u32,
    /// HIRO's off-policy correction of sampled high-level transitions (off: the stored subgoal).
    pub correction: bool,
    /// Gaussian draws around the achieved displacement among the correction's candidates (HIRO
    /// 8, with the stored subgoal and the displacement itself 10 candidates).
    pub correction_draws: u32,
    /// Standard deviation of those draws as a fraction of `range` (hiro_pytorch 0.5; the paper
    /// does not state it).
    pub correction_sigma: f64,
    /// The low level: TD3 over `[s, subgoal − ag]` inputs. Keys given in `[hiro.low]` replace
    /// those of [`HiroConfig::low_level`]; the rest keep its values.
    #[serde(deserialize_with = "low_level_over_defaults")]
    pub low: DdpgConfig,
    /// The high level: TD3 over `[s, g]` inputs with the subgoal box as its action. Keys given
    /// in `[hiro.high]` replace those of [`HiroConfig::high_level`].
    #[serde(deserialize_with = "high_level_over_defaults")]
    pub high: DdpgConfig,
}

impl Default for HiroConfig {
    fn default() -> Self {
        HiroConfig {
            c: 10,
            range: 10.0,
            high_reward_scale: 0.1,
            high_every: 10,
            correction: true,
            correction_draws: 8,
            correction_sigma: 0.5,
            low: HiroConfig::low_level(),
            high: HiroConfig::high_level(),
        }
    }
}

impl HiroConfig {
    /// TD3 as HIRO's levels use it (hiro_pytorch `TD3Controller`): two hidden layers of 300,
    /// actor lr 1e-4, critic lr 1e-3, τ = 0.005 (polyak 0.995) with actor and targets moved on
    /// every 2nd update, twin critics, target smoothing 0.2 clipped at 0.5, no input
    /// normalisation, no action penalty, no TD clamp (HIRO's rewards are not in [−1, 0]).
    /// `action_noise`, `target_noise` and `target_noise_clip` are given in the level's own
    /// units by HIRO and set by each level below.
    fn td3() -> DdpgConfig {
        DdpgConfig {
            hidden: vec![300, 300],
            actor_lr: 1e-4,
            critic_lr: 1e-3,
            polyak: 0.995,
            target_update_every: 2,
            policy_delay: 2,
            twin_critics: true,
            random_eps: 0.0,
            action_l2: 0.0,
            clip_target: false,
            normalize: false,
            ..DdpgConfig::default()
        }
    }

    /// The low level's defaults: HIRO explores with Gaussian noise of σ = 1 and smooths targets
    /// with 0.2 (clip 0.5) in torque units of its ant's ±30 actions; this project's ant has
    /// actions in ±1 with gear 30 (the same torques), so the fractions of the action bound are
    /// 1/30, 0.2/30 and 0.5/30.
    pub fn low_level() -> DdpgConfig {
        DdpgConfig {
            action_noise: 1.0 / 30.0,
            target_noise: 0.2 / 30.0,
            target_noise_clip: 0.5 / 30.0,
            ..HiroConfig::td3()
        }
    }

    /// The high level's defaults: σ = 1 exploration and 0.2 (clip 0.5) smoothing in goal-space
    /// units, as fractions of the default `range` 10.
    pub fn high_level() -> DdpgConfig {
        DdpgConfig { action_noise: 0.1, target_noise: 0.02, target_noise_clip: 0.05, ..HiroConfig::td3() }
    }

    /// Check every `[hiro]` value, naming the key of a rejected one.
    pub fn check(&self) -> Check {
        at_least("hiro.c", self.c.into(), 1)?;
        in_range("hiro.range", self.range.into(), Interval::Positive)?;
        in_range("hiro.high_reward_scale", self.high_reward_scale, Interval::NonNegative)?;
        at_least("hiro.high_every", self.high_every.into(), 1)?;
        in_range("hiro.correction_sigma", self.correction_sigma, Interval::NonNegative)?;
        check_level("hiro.low", &self.low)?;
        check_level("hiro.high", &self.high)?;
        if self.low.clip_target {
            return Err(Invalid::new(
                "hiro.low.clip_target",
                "`hiro.low.clip_target` = true: the low level's reward −‖s + g − s′‖ is not in [−1, 0], \
                 so the clamp [−1/(1−γ), 0] would cut real values; set it to false",
            ));
        }
        Ok(())
    }
}

fn low_level_over_defaults<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<DdpgConfig, D::Error> {
    level_over_defaults(d, HiroConfig::low_level())
}

fn high_level_over_defaults<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<DdpgConfig, D::Error> {
    level_over_defaults(d, HiroConfig::high_level())
}

/// HIRO's two levels.
pub struct Hiro {
    cfg: HiroConfig,
    low: Ddpg,
    high: Ddpg,
    goal_dim: usize,
}

/// Offset between the two levels' target-noise seeds, so they draw different noise.
const HIGH_SEED: u64 = 0x4849_524f;

impl Hiro {
    /// Both levels for an env with `spec` (continuous actions), freshly initialised.
    pub fn new(cfg: &HiroConfig, spec: &EnvSpec, gamma: f64, device: Device, seed: u64) -> Result<Self> {
        let levels = (&cfg.low, &cfg.high);
        let (low, high) =
            two_levels("HIRO", levels, cfg.range, spec, gamma, device, (seed, seed ^ HIGH_SEED))?;
        Ok(Hiro { cfg: cfg.clone(), low, high, goal_dim: spec.goal_dim() })
    }

    /// The policy of one episode: the high level's subgoal every `c` steps, the low level's
    /// actions towards it; with `explore`, each level's exploration noise.
    pub fn policy(&self, explore: bool) -> HiroPolicy<'_> {
        HiroPolicy { hiro: self, explore, t: 0, point: Vec::new(), subgoals: Vec::new() }
    }

    /// One low-level update on a batch of `n` transitions drawn from `store`, and every
    /// `high_every`-th time also one high-level update on `n` segments (corrected when
    /// `correction`). Returns the low level's losses.
    pub fn train_step(&mut self, store: &ReplayStore, n: usize, rng: &mut Rng) -> Result<Losses> {
        let batch = self.low_batch(store, n, rng)?;
        let losses = self.low.update(&batch)?;
        if self.low.updates().is_multiple_of(u64::from(self.cfg.high_every)) {
            let batch = self.high_batch(store, n, rng)?;
            self.high.update(&batch)?;
        }
        Ok(losses)
    }

    /// `n` low-level transitions drawn uniformly from `store`: the state, the relative subgoal
    /// `p − ag` of the point `p` in force, the action, reward `−‖p − ag′‖` and, as the next goal,
    /// the goal transition `p − ag′` (HIRO eqs. 2–3 with `s + g = p`).
    pub fn low_batch(&self, store: &ReplayStore, n: usize, rng: &mut Rng) -> Result<Batch> {
        let spec = store.spec();
        let mut b = Batch::empty(spec.obs_dim, self.goal_dim, spec.action);
        let mut actions = Vec::with_capacity(n * spec.action.dim());
        for _ in 0..n {
            let (e, t) = store.sample_index(rng);
            let ep = store.episode(e);
            let (ag, ag_next) = (ep.achieved_goal(t), ep.achieved_goal(t + 1));
            // The relative subgoal at t and, carried by the goal transition, at t + 1.
            let goal: Vec<f32> = subgoal_point(ep, t)?.iter().zip(ag).map(|(p, a)| p - a).collect();
            let next_goal = goal_transition(ag, &goal, ag_next);
            b.reward.push(intrinsic_reward(ag, &goal, ag_next));
            b.obs.extend_from_slice(ep.obs(t));
            b.next_obs.extend_from_slice(ep.obs(t + 1));
            b.goal.extend(goal);
            b.next_goal.extend(next_goal);
            actions.extend_from_slice(continuous(ep, t)?);
            push_origin(&mut b, ep, t, t + 1);
        }
        b.action = BatchActions::Continuous(actions);
        Ok(b)
    }

    /// `n` high-level transitions: a segment `[t₀, t₁)` of `c` steps (shorter at an episode's
    /// end) containing a uniformly drawn transition, with the state and desired goal at `t₀`,
    /// the relative subgoal proposed there (replaced by the correction's best candidate when
    /// `correction`), `high_reward_scale` times the env's rewards summed over the segment, and
    /// the state at `t₁`.
    pub fn high_batch(&self, store: &ReplayStore, n: usize, rng: &mut Rng) -> Result<Batch> {
        let spec = store.spec();
        let c = self.cfg.c as usize;
        let mut b = Batch::empty(spec.obs_dim, self.goal_dim, ActionKind::Continuous { dim: self.goal_dim });
        let mut proposals = Vec::with_capacity(n * self.goal_dim);
        for _ in 0..n {
            let (e, t) = store.sample_index(rng);
            let ep = store.episode(e);
            let t0 = t / c * c;
            let t1 = (t0 + c).min(ep.len());
            let stored: Vec<f32> =
                subgoal_point(ep, t0)?.iter().zip(ep.achieved_goal(t0)).map(|(p, a)| p - a).collect();
            let proposal = match self.cfg.correction {
                true => self.corrected(ep, t0, t1, &stored, rng)?,
                false => stored,
            };
            proposals.extend(proposal);
            b.obs.extend_from_slice(ep.obs(t0));
            b.next_obs.extend_from_slice(ep.obs(t1));
            b.goal.extend_from_slice(ep.desired_goal(t0));
            let reward: f64 = ep.reward[t0..t1].iter().map(|&r| f64::from(r)).sum();
            b.reward.push((self.cfg.high_reward_scale * reward) as f32);
            push_origin(&mut b, ep, t0, t1);
        }
        b.action = BatchActions::Continuous(proposals);
        Ok(b)
    }

    /// The correction's choice for segment `[t0, t1)` of `ep` whose stored relative subgoal is
    /// `stored`: the candidate under which today's low level most likely took the stored
    /// actions (compared in the unit box of the action bounds).
    fn corrected(
        &self,
        ep: &Episode,
        t0: usize,
        t1: usize,
        stored: &[f32],
        rng: &mut Rng,
    ) -> Result<Vec<f32>> {
        let (od, gd) = (ep.obs_dim, ep.goal_dim);
        let range = vec![self.cfg.range; gd];
        let (first, last) = (ep.achieved_goal(t0), ep.achieved_goal(t1));
        let draws = self.cfg.correction_draws as usize;
        let mut candidates =
            correction_candidates(stored, first, last, &range, draws, self.cfg.correction_sigma as f32, rng);
        let Actions::Continuous(taken) = &ep.actions else {
            return Err(Error::input("HIRO needs continuous actions"));
        };
        let ad = taken.len() / ep.len();
        let actions = self.low.env_to_unit(&taken[t0 * ad..t1 * ad]);
        let segment = Segment {
            obs: &ep.obs[t0 * od..t1 * od],
            achieved: &ep.achieved_goal[t0 * gd..t1 * gd],
            actions: &actions,
        };
        let best = best_candidate(&candidates, &segment, |obs, goals| {
            finite(self.low.policy_unit(obs, goals), "HIRO's low-level actor")
        })?;
        Ok(candidates.swap_remove(best))
    }
}

/// HIRO acting over one episode: the subgoal point in force and the step within the segment.
pub struct HiroPolicy<'a> {
    hiro: &'a Hiro,
    explore: bool,
    t: u64,
    point: Vec<f32>,
    subgoals: Vec<f32>,
}

impl EpisodePolicy for HiroPolicy<'_> {
    fn act(&mut self, obs: &Observation, rng: &mut Rng) -> Result<ActionValue> {
        let ag = &obs.achieved_goal;
        if self.t.is_multiple_of(u64::from(self.hiro.cfg.c)) {
            let ActionValue::Continuous(g) =
                self.hiro.high.act(&obs.obs, &obs.desired_goal, self.explore, rng)?.remove(0)
            else {
                unreachable!("the high level's action box is continuous")
            };
            self.point = ag.iter().zip(&g).map(|(a, g)| a + g).collect();
        }
        // The goal transition keeps the point: the low level sees what is left of it.
        let relative: Vec<f32> = self.point.iter().zip(ag).map(|(p, a)| p - a).collect();
        self.subgoals.extend_from_slice(&self.point);
        self.t += 1;
        Ok(self.hiro.low.act(&obs.obs, &relative, self.explore, rng)?.remove(0))
    }

    fn take_subgoals(&mut self) -> Option<Vec<f32>> {
        Some(std::mem::take(&mut self.subgoals))
    }
}

impl TwoLevels for Hiro {
    const NAME: &'static str = "HIRO";

    fn levels(&self) -> (&Ddpg, &Ddpg) {
        (&self.low, &self.high)
    }

    fn levels_mut(&mut self) -> (&mut Ddpg, &mut Ddpg) {
        (&mut self.low, &mut self.high)
    }

    fn two_level_policy(&self, explore: bool, _episode: u64) -> Box<dyn EpisodePolicy + '_> {
        Box::new(self.policy(explore))
    }
}

impl OwnBatches for Hiro {
    fn train_step(&mut self, store: &ReplayStore, n: usize, rng: &mut Rng) -> Result<Losses> {
        Hiro::train_step(self, store, n, rng)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::{self, GoalEnv, Mode};
    use crate::replay::ReplaySpec;
    use crate::rng::rng;

    fn small(c: u32, correction: bool) -> (HiroConfig, Box<dyn GoalEnv>) {
        let level = |base: DdpgConfig| DdpgConfig { hidden: vec![16], ..base };
        let cfg = HiroConfig {
            c,
            range: 2.5,
            correction,
            low: level(HiroConfig::low_level()),
            high: level(HiroConfig::high_level()),
            ..HiroConfig::default()
        };
        (cfg, env::make("plane-open", &Default::default()).unwrap())
    }

    /// One hand-made plane episode of `T = 5`: the agent walks (0,0) → (1,0) → (2,0) → (2,1) →
    /// (2,2) → (3,2) steering to the points in `points` (one per step), rewards −1 … −5.
    fn episode(points: &[[f32; 2]]) -> Episode {
        let path = [[0.0f32, 0.0], [1.0, 0.0], [2.0, 0.0], [2.0, 1.0], [2.0, 2.0], [3.0, 2.0]];
        let t = path.len() - 1;
        Episode {
            id: 7,
            obs_dim: 2,
            goal_dim: 2,
            obs: path.concat(),
            achieved_goal: path.concat(),
            desired_goal: [4.0f32, 4.0].repeat(t),
            actions: Actions::Continuous((0..t).flat_map(|i| [0.1 * i as f32, -0.2]).collect()),
            reward: (1..=t).map(|r| -(r as f32)).collect(),
            is_success: vec![false; t],
            subgoals: Some(points.concat()),
        }
    }

    fn store_of(env: &dyn GoalEnv, ep: Episode) -> ReplayStore {
        let mut store = ReplayStore::new(ReplaySpec::from_env(env.spec()).with_subgoals(true), 100).unwrap();
        store.push(ep).unwrap();
        store
    }

    /// Subgoal points, each within the ±2.5 box of the state where its segment starts (as the
    /// high level's actions are).
    const POINTS: [[f32; 2]; 5] = [[2.5, 0.0], [2.0, 0.0], [2.0, 2.5], [2.0, 2.5], [4.0, 4.0]];

    #[test]
    fn low_level_rows_carry_the_subgoal_by_the_goal_transition() {
        let (cfg, env) = small(2, false);
        let hiro = Hiro::new(&cfg, env.spec(), 0.9, Device::Cpu, 1).unwrap();
        let ep = episode(&POINTS);
        let store = store_of(env.as_ref(), ep.clone());
        let b = hiro.low_batch(&store, 40, &mut rng(3, 0)).unwrap();
        let mut seen = std::collections::BTreeSet::new();
        for i in 0..b.len() {
            let t = b.t[i] as usize;
            seen.insert(t);
            let (ag, next) = (ep.achieved_goal(t), ep.achieved_goal(t + 1));
            let point = POINTS[t];
            let rel = [point[0] - ag[0], point[1] - ag[1]];
            let left = [point[0] - next[0], point[1] - next[1]];
            assert_eq!(&b.goal[2 * i..2 * i + 2], &rel, "row {i} (t = {t})");
            assert_eq!(&b.next_goal[2 * i..2 * i + 2], &left);
            assert_eq!(b.reward[i], -(left[0] * left[0] + left[1] * left[1]).sqrt());
            assert_eq!(&b.obs[2 * i..2 * i + 2], ep.obs(t));
            assert_eq!(&b.next_obs[2 * i..2 * i + 2], ep.obs(t + 1));
            let BatchActions::Continuous(a) = &b.action else { unreachable!() };
            assert_eq!(&a[2 * i..2 * i + 2], &[0.1 * t as f32, -0.2]);
        }
        assert_eq!(seen.len(), 5, "every transition is drawn: {seen:?}");
        // At t = 1 the point (2, 0) is reached at the next state: reward 0, nothing left.
        let at1 = (0..b.len()).find(|&i| b.t[i] == 1).unwrap();
        assert_eq!((b.reward[at1], &b.next_goal[2 * at1..2 * at1 + 2]), (0.0, &[0.0f32, 0.0][..]));
    }

    #[test]
    fn high_level_rows_are_segments_of_c_steps_with_summed_scaled_rewards() {
        let (cfg, env) = small(2, false);
        let hiro = Hiro::new(&cfg, env.spec(), 0.9, Device::Cpu, 1).unwrap();
        let ep = episode(&POINTS);
        let store = store_of(env.as_ref(), ep.clone());
        let b = hiro.high_batch(&store, 60, &mut rng(4, 0)).unwrap();
        let BatchActions::Continuous(a) = &b.action else { unreachable!() };
        let mut seen = std::collections::BTreeSet::new();
        for i in 0..b.len() {
            let t0 = b.t[i] as usize;
            seen.insert(t0);
            // Segments [0, 2), [2, 4) and the episode's short last one [4, 5).
            let (t1, summed) = match t0 {
                0 => (2, -3.0),
                2 => (4, -7.0),
                4 => (5, -5.0),
                other => panic!("a segment starting at {other}"),
            };
            assert!((b.reward[i] - 0.1 * summed).abs() < 1e-6, "{} vs {}", b.reward[i], 0.1 * summed);
            assert_eq!(&b.obs[2 * i..2 * i + 2], ep.obs(t0));
            assert_eq!(&b.next_obs[2 * i..2 * i + 2], ep.obs(t1));
            assert_eq!(&b.next_achieved_goal[2 * i..2 * i + 2], ep.achieved_goal(t1));
            assert_eq!(&b.goal[2 * i..2 * i + 2], &[4.0, 4.0]);
            // Without the correction, the subgoal proposed at t0, relative to the state there.
            let ag = ep.achieved_goal(t0);
            assert_eq!(&a[2 * i..2 * i + 2], &[POINTS[t0][0] - ag[0], POINTS[t0][1] - ag[1]]);
        }
        assert_eq!(seen.into_iter().collect::<Vec<_>>(), vec![0, 2, 4]);
    }

    #[test]
    fn the_corrected_subgoal_is_one_of_the_candidates_and_stays_in_the_box() {
        let (cfg, env) = small(2, true);
        let hiro = Hiro::new(&cfg, env.spec(), 0.9, Device::Cpu, 1).unwrap();
        let ep = episode(&POINTS);
        let store = store_of(env.as_ref(), ep.clone());
        let b = hiro.high_batch(&store, 30, &mut rng(5, 0)).unwrap();
        let BatchActions::Continuous(a) = &b.action else { unreachable!() };
        assert!(a.iter().all(|x| x.abs() <= 2.5), "{a:?}");
        // The same draws give the same batch (the candidates come from the batch's RNG).
        let again = hiro.high_batch(&store, 30, &mut rng(5, 0)).unwrap();
        assert_eq!(b.action, again.action);
        // A replay without subgoals cannot train HIRO.
        let mut plain = ep;
        plain.subgoals = None;
        let mut store = ReplayStore::new(ReplaySpec::from_env(env.spec()), 100).unwrap();
        store.push(plain).unwrap();
        let err = hiro.low_batch(&store, 4, &mut rng(1, 0)).err().unwrap();
        assert!(err.to_string().contains("no recorded subgoals"), "{err}");
    }

    #[test]
    fn the_policy_holds_each_subgoal_point_for_c_steps() {
        let (cfg, mut env) = small(3, false);
        let hiro = Hiro::new(&cfg, env.spec(), 0.9, Device::Cpu, 1).unwrap();
        for explore in [false, true] {
            let mut r = rng(6, u64::from(explore));
            let mut policy = hiro.policy(explore);
            let mut obs = env.reset(Mode::Train, &mut r);
            let mut starts = Vec::new();
            for _ in 0..env.spec().train_horizon {
                starts.push(obs.achieved_goal.clone());
                let a = policy.act(&obs, &mut r).unwrap();
                obs = env.step(a.as_action()).observation;
            }
            let points = policy.take_subgoals().unwrap();
            assert_eq!(points.len(), 2 * starts.len());
            for (t, p) in points.chunks(2).enumerate() {
                let t0 = t / 3 * 3;
                assert_eq!(p, &points[2 * t0..2 * t0 + 2], "step {t} holds the point set at {t0}");
                if t == t0 {
                    let rel = [p[0] - starts[t][0], p[1] - starts[t][1]];
                    assert!(rel.iter().all(|x| x.abs() <= 2.5 + 1e-5), "{rel:?}");
                }
            }
            // A new point at each segment's start (the high level acts again).
            assert!(points.chunks(6).collect::<Vec<_>>().windows(2).any(|w| w[0][..2] != w[1][..2]));
        }
    }

    #[test]
    fn a_level_table_keeps_hiros_defaults_for_the_keys_it_omits() {
        let cfg: HiroConfig = toml::from_str("c = 4\n[low]\nhidden = [32]\n").unwrap();
        assert_eq!(cfg.c, 4);
        assert_eq!(cfg.low, DdpgConfig { hidden: vec![32], ..HiroConfig::low_level() });
        assert_eq!(cfg.high, HiroConfig::high_level());
        assert!(toml::from_str::<HiroConfig>("[low]\nhiddn = [32]\n").is_err(), "unknown keys are refused");
        let normalized =
            HiroConfig { low: DdpgConfig { normalize: true, ..HiroConfig::low_level() }, ..cfg.clone() };
        assert_eq!(normalized.check().unwrap_err().keys, vec!["hiro.low.normalize"]);
        let bad = HiroConfig { high: DdpgConfig { polyak: 2.0, ..HiroConfig::high_level() }, ..cfg };
        let err = bad.check().unwrap_err();
        assert_eq!(err.keys, vec!["hiro.high.polyak"]);
        assert!(err.message.contains("hiro.high.polyak"), "{}", err.message);
    }
}
