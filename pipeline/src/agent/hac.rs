//! HAC, Hierarchical Actor-Critic (Levy, Konidaris, Platt, Saenko, "Learning Multi-Level
//! Hierarchies with Hindsight", ICLR 2019), with two levels: a high level that proposes a
//! subgoal in the goal space, a low level that has at most `h` steps to reach it, and HAC's three
//! kinds of transition — hindsight action (the high level's action replaced by the subgoal the
//! low level actually achieved), hindsight goal (goals replaced by the achieved end of the
//! segment or episode) and subgoal testing (a proposal the greedy low level missed costs `−h`
//! with no bootstrap).
//!
//! Every transition is rebuilt from the replay: the subgoal point in force at each step is the
//! replay's `subgoal` column, a segment ends when its point is reached (within
//! `subgoal_delta`) or after `h` steps, the same rule the policy acts by ([`segments`]), and
//! whether a segment was a subgoal test is drawn from the training seed, the episode and the
//! segment's index ([`Hac::tested`]), so the batches know it without a column of their own.
use rand::Rng as _;
use serde::{Deserialize, Deserializer, Serialize};
use tch::Device;

use crate::agent::ddpg::{Ddpg, DdpgConfig};
use crate::agent::subgoals::{
    TwoLevels, check_level, continuous, level_over_defaults, push_origin, subgoal_point, two_levels,
};
use crate::agent::{Agent, EpisodePolicy, Losses, OwnBatches};
use crate::check::{Check, Interval, Invalid, at_least, in_range};
use crate::env::{ActionValue, EnvSpec, Observation};
use crate::error::Result;
use crate::replay::{ActionKind, Batch, BatchActions, Episode, ReplayStore};
use crate::rng::{Rng, rng};

/// HAC settings (`[hac]`, with `algo = "hac"`). Defaults follow the paper and its reference
/// code as re-implemented publicly (`nikhilbarhate99/Hierarchical-Actor-Critic-HAC-PyTorch`):
/// subgoal testing with λ = 0.3, penalty `−h`, a fifth of actions uniformly random at each level.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HacConfig {
    /// Most low-level steps per subgoal (HAC's `H` of the lowest level). 10 by default, HIRO's
    /// `c`, so that the two baselines hand the low level the same reach.
    pub h: u32,
    /// The high level proposes a subgoal displacement within `[−range, range]` of the state in
    /// each goal coordinate (HAC proposes an absolute state; a box around the agent is HIRO's,
    /// and keeps the two baselines' high-level actions alike).
    pub range: f32,
    /// Radius within which a subgoal counts as reached (unset: the env's δ).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub subgoal_delta: Option<f32>,
    /// Probability that a proposed subgoal is tested: the low level then acts greedily, and a
    /// missed subgoal adds a penalty transition (HAC λ = 0.3).
    pub test_prob: f64,
    /// Share of sampled rows whose goal is replaced by the achieved end of their segment (low
    /// level) or episode (high level): HAC's hindsight goal transitions.
    pub relabel_prob: f64,
    /// The low level: DDPG over `[s, subgoal − ag]` inputs; keys given in `[hac.low]` replace
    /// those of [`HacConfig::level`].
    #[serde(deserialize_with = "over_level_defaults")]
    pub low: DdpgConfig,
    /// The high level: DDPG over `[s, g]` with the subgoal box as its action; keys given in
    /// `[hac.high]` replace those of [`HacConfig::high_level`].
    #[serde(deserialize_with = "over_high_level_defaults")]
    pub high: DdpgConfig,
}

impl Default for HacConfig {
    fn default() -> Self {
        HacConfig {
            h: 10,
            range: 10.0,
            subgoal_delta: None,
            test_prob: 0.3,
            relabel_prob: 0.5,
            low: HacConfig::level(),
            high: HacConfig::high_level(),
        }
    }
}

fn over_level_defaults<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<DdpgConfig, D::Error> {
    level_over_defaults(d, HacConfig::level())
}

fn over_high_level_defaults<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<DdpgConfig, D::Error> {
    level_over_defaults(d, HacConfig::high_level())
}

impl HacConfig {
    /// DDPG as HAC's levels use it: three hidden layers of 64, learning rates 1e-3, τ = 0.05
    /// (polyak 0.95), Gaussian noise of 0.1 of the bound and a uniformly random action 20% of
    /// the time, targets clamped to `[−1/(1−γ), 0]` (HAC bounds its values by `−H`: at
    /// γ = 1 − 1/h the two agree), no input normalisation, no action penalty.
    pub fn level() -> DdpgConfig {
        DdpgConfig {
            hidden: vec![64, 64, 64],
            actor_lr: 1e-3,
            critic_lr: 1e-3,
            polyak: 0.95,
            action_noise: 0.1,
            random_eps: 0.2,
            action_l2: 0.0,
            clip_target: true,
            normalize: false,
            ..DdpgConfig::default()
        }
    }

    /// The high level's defaults: [`HacConfig::level`] with the actor's action penalty of
    /// HER-DDPG (`action_l2` = 1). Without it the high level's tanh saturated in 2 of 8
    /// `plane-open` runs (seeds 1–4, MKL's default path and `MKL_CBWR=AVX2`): 47–52% of its
    /// subgoals lay on the box's edge and 88–92% outside the arena, against 1–3% and 23–26% in
    /// the runs that learned, and those two never learned (train-mode success 0.04 and 0.08);
    /// with it all 8 reached 0.96–1.00 (BENCHMARKS.md, "HIRO and HAC").
    pub fn high_level() -> DdpgConfig {
        DdpgConfig { action_l2: 1.0, ..HacConfig::level() }
    }

    /// Check every `[hac]` value, naming the key of a rejected one; `gamma` is the run's
    /// discount, which must leave room for the testing penalty below the value bound.
    pub fn check(&self, gamma: f64) -> Check {
        at_least("hac.h", self.h.into(), 1)?;
        in_range("hac.range", self.range.into(), Interval::Positive)?;
        if let Some(d) = self.subgoal_delta {
            in_range("hac.subgoal_delta", d.into(), Interval::Positive)?;
        }
        in_range("hac.test_prob", self.test_prob, Interval::Probability)?;
        in_range("hac.relabel_prob", self.relabel_prob, Interval::Probability)?;
        check_level("hac.low", &self.low)?;
        check_level("hac.high", &self.high)?;
        if self.high.clip_target && f64::from(self.h) > 1.0 / (1.0 - gamma) {
            return Err(Invalid::across(
                &["hac.h", "train.gamma"],
                format!(
                    "`hac.h` = {} with `train.gamma` = {gamma}: the testing penalty −h lies below the \
                     clamped value range [−1/(1−γ), 0] = [{:.1}, 0]; lower h or raise γ",
                    self.h,
                    -1.0 / (1.0 - gamma)
                ),
            ));
        }
        Ok(())
    }
}

/// Whether `ag` lies within `delta` of `point`: the one test of "subgoal reached" that both the
/// policy and the batches use, so that they cut an episode into the same segments.
fn reached(ag: &[f32], point: &[f32], delta: f32) -> bool {
    ag.iter().zip(point).map(|(a, p)| (a - p) * (a - p)).sum::<f32>().sqrt() <= delta
}

/// An episode's segments `[t₀, t₁)`, in order.
pub type Segments = Vec<(usize, usize)>;

/// The segments `[t₀, t₁)` of `ep` under subgoal points `points` (`T · goal_dim`): a segment
/// ends at the first step whose achieved goal is within `delta` of its point, after `h` steps,
/// or at the episode's end.
pub fn segments(ep: &Episode, points: &[f32], h: u32, delta: f32) -> Segments {
    let gd = ep.goal_dim;
    let (mut out, mut t0) = (Vec::new(), 0);
    for t in 1..=ep.len() {
        let point = &points[t0 * gd..(t0 + 1) * gd];
        if t == ep.len() || t - t0 == h as usize || reached(ep.achieved_goal(t), point, delta) {
            out.push((t0, t));
            t0 = t;
        }
    }
    out
}

/// HAC's two levels.
pub struct Hac {
    cfg: HacConfig,
    low: Ddpg,
    high: Ddpg,
    goal_dim: usize,
    /// Subgoal radius.
    subgoal_delta: f32,
    /// The env's success radius, for the high level's goals.
    delta: f32,
    seed: u64,
}

/// RNG stream family of the subgoal tests, with the episode and segment in the low bits.
const STREAM_SUBGOAL_TEST: u64 = 14 << 60;
/// Offset between the two levels' seeds.
const HIGH_SEED: u64 = 0x4841_4300;

impl Hac {
    /// Both levels for an env with `spec` (continuous actions), freshly initialised; `seed` is
    /// the run's, from which the subgoal tests are drawn.
    pub fn new(cfg: &HacConfig, spec: &EnvSpec, gamma: f64, device: Device, seed: u64) -> Result<Self> {
        let levels = (&cfg.low, &cfg.high);
        let (low, high) =
            two_levels("HAC", levels, cfg.range, spec, gamma, device, (seed, seed ^ HIGH_SEED))?;
        Ok(Hac {
            cfg: cfg.clone(),
            low,
            high,
            goal_dim: spec.goal_dim(),
            subgoal_delta: cfg.subgoal_delta.unwrap_or(spec.delta),
            delta: spec.delta,
            seed,
        })
    }

    /// Whether segment `segment` of training episode `episode` tests its subgoal: a draw from
    /// the run's seed keyed by both, so acting and batches agree without storing it.
    pub fn tested(&self, episode: u64, segment: u64) -> bool {
        debug_assert!(segment < 1 << 24 && episode < 1 << 36);
        rng(self.seed, STREAM_SUBGOAL_TEST | (episode << 24) | segment).random_bool(self.cfg.test_prob)
    }

    /// The policy of one episode (`episode` numbers its subgoal tests when exploring).
    pub fn policy(&self, explore: bool, episode: u64) -> HacPolicy<'_> {
        HacPolicy {
            hac: self,
            explore,
            episode,
            segment: 0,
            steps: 0,
            point: Vec::new(),
            tested: false,
            subgoals: Vec::new(),
        }
    }

    /// The segments of `ep` and its subgoal points.
    fn cut<'e>(&self, ep: &'e Episode) -> Result<(Segments, &'e [f32])> {
        subgoal_point(ep, 0)?;
        let points = ep.subgoals.as_deref().expect("checked above");
        Ok((segments(ep, points, self.cfg.h, self.subgoal_delta), points))
    }

    /// `n` low-level rows drawn uniformly from `store`: state, relative subgoal `p − ag` and its
    /// goal transition `p − ag′`, action, reward 0 and no bootstrap where `ag′` reaches `p`
    /// (else −1); with probability `relabel_prob` the point is the segment's achieved end
    /// instead, reached exactly at the segment's last step (HAC's hindsight goal transitions).
    pub fn low_batch(&self, store: &ReplayStore, n: usize, rng: &mut Rng) -> Result<Batch> {
        let spec = store.spec();
        let gd = self.goal_dim;
        let mut b = Batch::empty(spec.obs_dim, gd, spec.action);
        let mut actions = Vec::new();
        for _ in 0..n {
            let (e, t) = store.sample_index(rng);
            let ep = store.episode(e);
            let (segs, points) = self.cut(ep)?;
            let &(_, t1) =
                segs.iter().find(|&&(t0, t1)| t0 <= t && t < t1).expect("segments cover the episode");
            let (ag, next) = (ep.achieved_goal(t), ep.achieved_goal(t + 1));
            let (point, done) = match rng.random_bool(self.cfg.relabel_prob) {
                true => (ep.achieved_goal(t1), t + 1 == t1),
                false => {
                    let p = &points[t * gd..(t + 1) * gd];
                    (p, reached(next, p, self.subgoal_delta))
                }
            };
            b.goal.extend(point.iter().zip(ag).map(|(p, a)| p - a));
            b.next_goal.extend(point.iter().zip(next).map(|(p, a)| p - a));
            b.reward.push(if done { 0.0 } else { -1.0 });
            b.continues.push(if done { 0.0 } else { 1.0 });
            b.obs.extend_from_slice(ep.obs(t));
            b.next_obs.extend_from_slice(ep.obs(t + 1));
            actions.extend_from_slice(continuous(ep, t)?);
            push_origin(&mut b, ep, t, t + 1);
        }
        b.action = BatchActions::Continuous(actions);
        Ok(b)
    }

    /// `n` high-level rows, one per drawn segment `[t₀, t₁)` (containing a uniformly drawn
    /// transition): state at `t₀`, next state at `t₁`, and as action the displacement the low
    /// level achieved (HAC's hindsight action), rewarded 0 without bootstrap where `ag(t₁)` is
    /// within δ of the goal (else −1); the goal is the episode's, or with probability
    /// `relabel_prob` its last achieved goal (reached at the last segment). A tested segment
    /// whose subgoal was missed yields, half the time, its penalty row instead: the proposed
    /// subgoal as action, reward `−h`, no bootstrap (HAC stores both rows).
    pub fn high_batch(&self, store: &ReplayStore, n: usize, rng: &mut Rng) -> Result<Batch> {
        let spec = store.spec();
        let gd = self.goal_dim;
        let mut b = Batch::empty(spec.obs_dim, gd, ActionKind::Continuous { dim: gd });
        let mut actions = Vec::new();
        let clip = |d: f32| d.clamp(-self.cfg.range, self.cfg.range);
        for _ in 0..n {
            let (e, t) = store.sample_index(rng);
            let ep = store.episode(e);
            let (segs, points) = self.cut(ep)?;
            let k = segs.iter().position(|&(t0, t1)| t0 <= t && t < t1).expect("segments cover the episode");
            let (t0, t1) = segs[k];
            let (start, end) = (ep.achieved_goal(t0), ep.achieved_goal(t1));
            let point = &points[t0 * gd..(t0 + 1) * gd];
            let penalty = self.tested(ep.id, k as u64)
                && !reached(end, point, self.subgoal_delta)
                && rng.random_bool(0.5);
            let (goal, reward, continues) = if penalty {
                actions.extend(point.iter().zip(start).map(|(p, a)| clip(p - a)));
                (ep.desired_goal(t0), -(self.cfg.h as f32), 0.0)
            } else {
                actions.extend(end.iter().zip(start).map(|(e, a)| clip(e - a)));
                let (goal, done) = match rng.random_bool(self.cfg.relabel_prob) {
                    true => (ep.achieved_goal(ep.len()), k + 1 == segs.len()),
                    false => (ep.desired_goal(t0), reached(end, ep.desired_goal(t0), self.delta)),
                };
                (goal, if done { 0.0 } else { -1.0 }, if done { 0.0 } else { 1.0 })
            };
            b.goal.extend_from_slice(goal);
            b.reward.push(reward);
            b.continues.push(continues);
            b.obs.extend_from_slice(ep.obs(t0));
            b.next_obs.extend_from_slice(ep.obs(t1));
            push_origin(&mut b, ep, t0, t1);
        }
        b.action = BatchActions::Continuous(actions);
        Ok(b)
    }
}

/// HAC acting over one episode: the subgoal point in force, the steps taken towards it, and
/// whether it is being tested.
pub struct HacPolicy<'a> {
    hac: &'a Hac,
    explore: bool,
    episode: u64,
    segment: u64,
    steps: u32,
    point: Vec<f32>,
    tested: bool,
    subgoals: Vec<f32>,
}

impl EpisodePolicy for HacPolicy<'_> {
    fn act(&mut self, obs: &Observation, rng: &mut Rng) -> Result<ActionValue> {
        let ag = &obs.achieved_goal;
        let first = self.point.is_empty();
        if first || self.steps == self.hac.cfg.h || reached(ag, &self.point, self.hac.subgoal_delta) {
            if !first {
                self.segment += 1;
            }
            let ActionValue::Continuous(g) =
                self.hac.high.act(&obs.obs, &obs.desired_goal, self.explore, rng)?.remove(0)
            else {
                unreachable!("the high level's action box is continuous")
            };
            self.point = ag.iter().zip(&g).map(|(a, g)| a + g).collect();
            self.tested = self.explore && self.hac.tested(self.episode, self.segment);
            self.steps = 0;
        }
        let relative: Vec<f32> = self.point.iter().zip(ag).map(|(p, a)| p - a).collect();
        self.subgoals.extend_from_slice(&self.point);
        self.steps += 1;
        // A tested subgoal is pursued greedily, so that a miss says the subgoal is out of reach.
        Ok(self.hac.low.act(&obs.obs, &relative, self.explore && !self.tested, rng)?.remove(0))
    }

    fn take_subgoals(&mut self) -> Option<Vec<f32>> {
        Some(std::mem::take(&mut self.subgoals))
    }
}

impl TwoLevels for Hac {
    const NAME: &'static str = "HAC";

    fn levels(&self) -> (&Ddpg, &Ddpg) {
        (&self.low, &self.high)
    }

    fn levels_mut(&mut self) -> (&mut Ddpg, &mut Ddpg) {
        (&mut self.low, &mut self.high)
    }

    fn two_level_policy(&self, explore: bool, episode: u64) -> Box<dyn EpisodePolicy + '_> {
        Box::new(self.policy(explore, episode))
    }
}

impl OwnBatches for Hac {
    /// One update of each level, each on `n` rows.
    fn train_step(&mut self, store: &ReplayStore, n: usize, rng: &mut Rng) -> Result<Losses> {
        let low = self.low_batch(store, n, rng)?;
        let high = self.high_batch(store, n, rng)?;
        let losses = self.low.update(&low)?;
        self.high.update(&high)?;
        Ok(losses)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::{self, GoalEnv, Mode};
    use crate::replay::{Actions, ReplaySpec};
    use crate::rng::rng;

    fn small(cfg: HacConfig) -> (Hac, Box<dyn GoalEnv>) {
        let env = env::make("plane-open", &Default::default()).unwrap();
        let level = DdpgConfig { hidden: vec![16], ..HacConfig::level() };
        let cfg = HacConfig { range: 2.5, low: level.clone(), high: level, ..cfg };
        (Hac::new(&cfg, env.spec(), 0.9, Device::Cpu, 1).unwrap(), env)
    }

    /// A walk along x from 0 to 6 in steps of 1 with goal (9, 0): points (2, 0) at t = 0–1,
    /// (5.2, 0) at t = 2–4 (reached within 0.5 at t = 5), then (9, 0).
    fn episode() -> Episode {
        let t = 6;
        let xs: Vec<f32> = (0..=t).map(|x| x as f32).collect();
        let path: Vec<f32> = xs.iter().flat_map(|&x| [x, 0.0]).collect();
        let points: Vec<f32> =
            [[2.0, 0.0], [2.0, 0.0], [5.2, 0.0], [5.2, 0.0], [5.2, 0.0], [9.0, 0.0]].concat();
        Episode {
            id: 3,
            obs_dim: 2,
            goal_dim: 2,
            obs: path.clone(),
            achieved_goal: path,
            desired_goal: [9.0f32, 0.0].repeat(t),
            actions: Actions::Continuous([1.0f32, 0.0].repeat(t)),
            reward: vec![-1.0; t],
            is_success: vec![false; t],
            subgoals: Some(points),
        }
    }

    fn store_of(env: &dyn GoalEnv, ep: Episode) -> ReplayStore {
        let mut store = ReplayStore::new(ReplaySpec::from_env(env.spec()).with_subgoals(true), 100).unwrap();
        store.push(ep).unwrap();
        store
    }

    #[test]
    fn segments_end_at_a_reached_point_after_h_steps_or_with_the_episode() {
        let ep = episode();
        let points = ep.subgoals.clone().unwrap();
        // Reached (2, 0) at t = 2, (5.2, 0) at t = 5; the episode ends at 6.
        assert_eq!(segments(&ep, &points, 10, 0.5), vec![(0, 2), (2, 5), (5, 6)]);
        // With h = 2 the second segment is cut after two steps, and its successor keeps the
        // point recorded at its own start.
        assert_eq!(segments(&ep, &points, 2, 0.5), vec![(0, 2), (2, 4), (4, 5), (5, 6)]);
        // A tighter radius misses (5.2, 0): the segment runs on to the episode's end.
        assert_eq!(segments(&ep, &points, 10, 0.1), vec![(0, 2), (2, 6)]);
    }

    #[test]
    fn low_rows_reward_a_reached_subgoal_and_hindsight_rows_the_segment_end() {
        let (hac, env) =
            small(HacConfig { relabel_prob: 0.0, subgoal_delta: Some(0.5), ..HacConfig::default() });
        let ep = episode();
        let store = store_of(env.as_ref(), ep.clone());
        let b = hac.low_batch(&store, 60, &mut rng(1, 0)).unwrap();
        for i in 0..b.len() {
            let t = b.t[i] as usize;
            let reached = t == 1 || t == 4; // ag′ = (2, 0) and (5, 0)
            assert_eq!(
                (b.reward[i], b.continues[i]),
                if reached { (0.0, 0.0) } else { (-1.0, 1.0) },
                "t = {t}"
            );
            let p = ep.subgoals.as_ref().unwrap()[2 * t];
            assert_eq!(&b.goal[2 * i..2 * i + 2], &[p - t as f32, 0.0]);
            assert_eq!(&b.next_goal[2 * i..2 * i + 2], &[p - (t + 1) as f32, 0.0]);
        }
        let (hac, _) =
            small(HacConfig { relabel_prob: 1.0, subgoal_delta: Some(0.5), ..HacConfig::default() });
        let b = hac.low_batch(&store, 60, &mut rng(2, 0)).unwrap();
        for i in 0..b.len() {
            let t = b.t[i] as usize;
            let end = [2, 2, 5, 5, 5, 6][t];
            assert_eq!(&b.goal[2 * i..2 * i + 2], &[(end - t) as f32, 0.0], "t = {t}");
            let last = t + 1 == end;
            assert_eq!((b.reward[i], b.continues[i]), if last { (0.0, 0.0) } else { (-1.0, 1.0) });
        }
    }

    #[test]
    fn high_rows_take_the_achieved_displacement_and_missed_tests_cost_h() {
        let cfg = HacConfig {
            relabel_prob: 0.0,
            test_prob: 0.0,
            subgoal_delta: Some(0.5),
            h: 10,
            ..HacConfig::default()
        };
        let (hac, env) = small(cfg.clone());
        let ep = episode();
        let store = store_of(env.as_ref(), ep.clone());
        let b = hac.high_batch(&store, 60, &mut rng(3, 0)).unwrap();
        let BatchActions::Continuous(a) = &b.action else { unreachable!() };
        for i in 0..b.len() {
            let (t0, t1) = match b.t[i] {
                0 => (0, 2),
                2 => (2, 5),
                5 => (5, 6),
                other => panic!("a segment at {other}"),
            };
            // The hindsight action, clipped to ±2.5; the goal (9, 0) is never within δ = 0.5.
            assert_eq!(&a[2 * i..2 * i + 2], &[((t1 - t0) as f32).min(2.5), 0.0]);
            assert_eq!((b.reward[i], b.continues[i]), (-1.0, 1.0));
            assert_eq!(&b.next_obs[2 * i..2 * i + 2], ep.obs(t1));
        }
        // Every segment tested: (5.2, 0) was reached within 0.5, (2, 0) too, but (9, 0) was not
        // (the episode ended at 6): half of the last segment's rows are its penalty row.
        let (hac, _) = small(HacConfig { test_prob: 1.0, ..cfg });
        let b = hac.high_batch(&store, 200, &mut rng(4, 0)).unwrap();
        let BatchActions::Continuous(a) = &b.action else { unreachable!() };
        let penalties: Vec<usize> = (0..b.len()).filter(|&i| b.reward[i] == -10.0).collect();
        assert!(!penalties.is_empty() && penalties.len() < b.len() / 3, "{} of {}", penalties.len(), b.len());
        for &i in &penalties {
            assert_eq!((b.t[i], b.continues[i]), (5, 0.0));
            assert_eq!(&a[2 * i..2 * i + 2], &[2.5, 0.0], "the proposed (9, 0) − (5, 0), clipped");
        }
    }

    #[test]
    fn the_policy_cuts_its_episode_into_the_segments_the_batches_read() {
        let (hac, mut env) = small(HacConfig { h: 4, ..HacConfig::default() });
        for explore in [false, true] {
            let mut r = rng(6, u64::from(explore));
            let mut policy = hac.policy(explore, 9);
            let episode =
                crate::rollout::run_episode(env.as_mut(), Mode::Train, 9, &mut r, |o, r| policy.act(o, r));
            let mut episode = episode.unwrap();
            let points = policy.take_subgoals().unwrap();
            assert_eq!(points.len(), 2 * episode.len());
            let segs = segments(&episode, &points, 4, env.spec().delta);
            for &(t0, t1) in &segs {
                assert!(t1 - t0 <= 4);
                for t in t0..t1 {
                    assert_eq!(
                        points[2 * t..2 * t + 2],
                        points[2 * t0..2 * t0 + 2],
                        "step {t} of [{t0}, {t1})"
                    );
                }
            }
            assert!(segs.len() > 1, "{segs:?}");
            episode.subgoals = Some(points);
            // The batches find the same cuts in the stored episode.
            assert_eq!(hac.cut(&episode).unwrap().0, segs);
        }
    }

    #[test]
    fn the_config_check_keeps_the_penalty_inside_the_value_range() {
        assert!(HacConfig::default().check(0.95).is_ok());
        let err = HacConfig { h: 30, ..HacConfig::default() }.check(0.95).unwrap_err();
        assert_eq!(err.keys, vec!["hac.h", "train.gamma"]);
        let cfg: HacConfig = toml::from_str("[high]\nhidden = [8]\n").unwrap();
        assert_eq!(cfg.high, DdpgConfig { hidden: vec![8], ..HacConfig::high_level() });
        assert_eq!(cfg.low, HacConfig::level());
        let err =
            HacConfig { low: DdpgConfig { normalize: true, ..HacConfig::level() }, ..HacConfig::default() }
                .check(0.95)
                .unwrap_err();
        assert_eq!(err.keys, vec!["hac.low.normalize"]);
    }
}
