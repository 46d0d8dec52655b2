//! HER-DQN: a goal-conditioned Q-network `Q(s, g) ∈ ℝⁿ` with a target network, ε-greedy
//! exploration on a linear schedule, optional double-DQN targets and clamped TD targets.
use std::collections::BTreeMap;
use std::path::Path;

use rand::Rng as _;
use serde::{Deserialize, Serialize};
use tch::{Device, Kind, Tensor, nn, nn::Module};

use super::adam::Adam;
use super::mlp::{Bf16Copies, bf16_copy, mlp};
use super::tensors::{self, rows};
use super::{
    Agent, CHUNK_ROWS, Losses, Precision, count_update, finite, finite_loss, load_parts, save_parts,
    td_target,
};
use crate::check::{Check, Interval, Invalid, at_least, hidden_widths, in_range};
use crate::env::{ActionSpace, ActionValue, EnvSpec};
use crate::error::{Error, Result};
use crate::replay::{Batch, BatchActions, Episode};
use crate::rng::Rng;

/// DQN settings (`[dqn]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DqnConfig {
    /// Hidden layer widths of the Q-network.
    pub hidden: Vec<i64>,
    /// Learning rate.
    pub lr: f64,
    /// Target network tracking, as for DDPG.
    pub polyak: f64,
    /// Updates between target-network moves.
    pub target_update_every: u32,
    /// ε of the ε-greedy policy at the start of training.
    pub epsilon_start: f64,
    /// ε after `epsilon_decay_episodes` episodes (and from then on).
    pub epsilon_end: f64,
    /// Episodes over which ε decays linearly.
    pub epsilon_decay_episodes: u64,
    /// Choose the target's action with the online network (double DQN).
    pub double_dqn: bool,
    /// Clamp TD targets to `[−1/(1−γ), 0]`: the value range of rewards in `[−1, 0]`, so only
    /// with the sparse reward (refused with the dense one, which is unbounded below).
    pub clip_target: bool,
}

impl Default for DqnConfig {
    fn default() -> Self {
        DqnConfig {
            hidden: vec![256, 256],
            lr: 1e-3,
            polyak: 0.95,
            target_update_every: 1,
            epsilon_start: 1.0,
            epsilon_end: 0.1,
            epsilon_decay_episodes: 200,
            double_dqn: true,
            clip_target: true,
        }
    }
}

impl DqnConfig {
    /// Check every `[dqn]` value, naming the key of a rejected one.
    pub fn check(&self) -> Check {
        hidden_widths("dqn.hidden", &self.hidden)?;
        in_range("dqn.lr", self.lr, Interval::LearningRate)?;
        in_range("dqn.polyak", self.polyak, Interval::Polyak)?;
        at_least("dqn.target_update_every", self.target_update_every.into(), 1)?;
        in_range("dqn.epsilon_start", self.epsilon_start, Interval::Probability)?;
        in_range("dqn.epsilon_end", self.epsilon_end, Interval::Probability)?;
        if self.epsilon_end > self.epsilon_start {
            return Err(Invalid::across(
                &["dqn.epsilon_end", "dqn.epsilon_start"],
                format!(
                    "`dqn.epsilon_end` = {:?} exceeds `dqn.epsilon_start` = {:?}; ε only decays",
                    self.epsilon_end, self.epsilon_start
                ),
            ));
        }
        // `epsilon_decay_episodes`: any value; 0 means ε is `epsilon_end` from the start.
        Ok(())
    }
}

/// The online and target Q-networks and the optimiser.
pub struct Dqn {
    cfg: DqnConfig,
    gamma: f64,
    device: Device,
    obs_dim: usize,
    goal_dim: usize,
    n_actions: usize,
    q_vs: nn::VarStore,
    q: nn::Sequential,
    target_vs: nn::VarStore,
    target: nn::Sequential,
    opt: Adam,
    state: DqnState,
    bf16: Bf16Copies,
}

/// Counters saved beside the tensors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct DqnState {
    updates: u64,
    episodes_seen: u64,
}

impl Dqn {
    /// A freshly initialised learner for an env with discrete actions.
    pub fn new(cfg: &DqnConfig, spec: &EnvSpec, gamma: f64, device: Device) -> Result<Self> {
        let ActionSpace::Discrete(n_actions) = spec.action else {
            return Err(Error::input(format!(
                "DQN needs discrete actions; `{}` has continuous ones",
                spec.name
            )));
        };
        let (obs_dim, goal_dim) = (spec.obs_dim(), spec.goal_dim());
        let input = (obs_dim + goal_dim) as i64;
        let q_vs = nn::VarStore::new(device);
        let q = mlp(&q_vs.root(), input, &cfg.hidden, n_actions as i64);
        let mut target_vs = nn::VarStore::new(device);
        let target = mlp(&target_vs.root(), input, &cfg.hidden, n_actions as i64);
        target_vs.copy(&q_vs).map_err(|e| Error::caused("copying the target network", e))?;
        target_vs.freeze();
        let opt = Adam::new(q_vs.trainable_variables(), cfg.lr);
        Ok(Dqn {
            cfg: cfg.clone(),
            gamma,
            device,
            obs_dim,
            goal_dim,
            n_actions,
            q_vs,
            q,
            target_vs,
            target,
            opt,
            state: DqnState { updates: 0, episodes_seen: 0 },
            bf16: Bf16Copies::default(),
        })
    }

    /// ε of the ε-greedy policy now (linear from `epsilon_start` to `epsilon_end`).
    pub fn epsilon(&self) -> f64 {
        let span = self.cfg.epsilon_decay_episodes.max(1) as f64;
        let frac = (self.state.episodes_seen as f64 / span).min(1.0);
        self.cfg.epsilon_start + frac * (self.cfg.epsilon_end - self.cfg.epsilon_start)
    }

    fn inputs(&self, obs: &[f32], goals: &[f32]) -> Tensor {
        Tensor::cat(&[rows(obs, self.obs_dim, self.device), rows(goals, self.goal_dim, self.device)], 1)
    }

    /// Q-values for `n` rows, `n × n_actions`.
    pub fn q_values(&self, obs: &[f32], goals: &[f32]) -> Vec<f32> {
        self.q_rows(obs, goals, &self.q, Kind::Float)
    }

    /// Q-values of `net`, whose weights are of `kind`, chunked.
    fn q_rows(&self, obs: &[f32], goals: &[f32], net: &nn::Sequential, kind: Kind) -> Vec<f32> {
        let mut out = Vec::with_capacity(obs.len() / self.obs_dim.max(1) * self.n_actions);
        for (o, g) in obs.chunks(CHUNK_ROWS * self.obs_dim).zip(goals.chunks(CHUNK_ROWS * self.goal_dim)) {
            let q = tch::no_grad(|| net.forward(&self.inputs(o, g).to_kind(kind)).to_kind(Kind::Float));
            out.extend(tensors::to_vec(&q));
        }
        out
    }
}

/// Index of the largest value (the first on ties, so greedy actions are reproducible).
fn argmax(row: &[f32]) -> usize {
    let mut best = 0;
    for (i, v) in row.iter().enumerate() {
        if *v > row[best] {
            best = i;
        }
    }
    best
}

impl Agent for Dqn {
    fn act(&self, obs: &[f32], goals: &[f32], explore: bool, rng: &mut Rng) -> Result<Vec<ActionValue>> {
        let q = finite(self.q_values(obs, goals), "the DQN Q-network")?;
        let eps = self.epsilon();
        Ok(q.chunks_exact(self.n_actions)
            .map(|row| {
                if explore && rng.random_bool(eps) {
                    ActionValue::Discrete(rng.random_range(0..self.n_actions))
                } else {
                    ActionValue::Discrete(argmax(row))
                }
            })
            .collect())
    }

    fn update(&mut self, batch: &Batch) -> Result<Losses> {
        let BatchActions::Discrete(actions) = &batch.action else {
            return Err(Error::input("DQN got a batch of continuous actions"));
        };
        self.bf16.invalidate();
        let x = self.inputs(&batch.obs, &batch.goal);
        let x_next = self.inputs(&batch.next_obs, &batch.goal);
        let a = Tensor::from_slice(actions).to_device(self.device).unsqueeze(1);
        let r = rows(&batch.reward, 1, self.device);
        let target = tch::no_grad(|| {
            let q_next_target = self.target.forward(&x_next);
            let q_next = if self.cfg.double_dqn {
                let best = self.q.forward(&x_next).argmax(1, true);
                q_next_target.gather(1, &best, false)
            } else {
                q_next_target.amax([1].as_slice(), true)
            };
            td_target(r, q_next, self.gamma, self.cfg.clip_target)
        });
        let q = self.q.forward(&x).gather(1, &a.to_kind(Kind::Int64), false);
        let loss = (q - target).square().mean(None);
        let critic = finite_loss("DQN", &loss)?;
        self.opt.backward_step(&loss);
        count_update(
            &mut self.state.updates,
            self.cfg.target_update_every,
            self.cfg.polyak,
            &[(&self.target_vs, &self.q_vs)],
        );
        Ok(Losses { critic, actor: None })
    }

    fn observe(&mut self, _episode: &Episode) {
        self.state.episodes_seen += 1;
    }

    fn values(&self, obs: &[f32], goals: &[f32], precision: Precision) -> Result<Vec<f32>> {
        let q = match precision.on_this_cpu() {
            Precision::Bf16 => self.bf16.with(
                || {
                    Ok(vec![bf16_copy(
                        &self.q_vs,
                        (self.obs_dim + self.goal_dim) as i64,
                        &self.cfg.hidden,
                        self.n_actions as i64,
                    )?])
                },
                |nets| self.q_rows(obs, goals, nets[0], Kind::BFloat16),
            )?,
            _ => self.q_values(obs, goals),
        };
        Ok(q.chunks_exact(self.n_actions)
            .map(|row| row.iter().copied().fold(f32::NEG_INFINITY, f32::max))
            .collect())
    }

    fn gamma(&self) -> f64 {
        self.gamma
    }

    fn save(&self, dir: &Path) -> Result<()> {
        let mut out = BTreeMap::new();
        tensors::export(&mut out, "q", &self.q_vs);
        tensors::export(&mut out, "q_target", &self.target_vs);
        tensors::insert_prefixed(&mut out, "opt", self.opt.state());
        save_parts(dir, &out, &self.state)
    }

    fn load(&mut self, dir: &Path) -> Result<()> {
        let (saved, state): (_, DqnState) = load_parts(dir)?;
        let file = dir.join(super::TENSORS_FILE);
        tensors::import(&saved, "q", &self.q_vs, &file)?;
        tensors::import(&saved, "q_target", &self.target_vs, &file)?;
        self.opt.load_state(&tensors::sub(&saved, "opt"), &file)?;
        self.state = state;
        self.bf16.invalidate();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::{GoalEnv, Mode, make, random_action};
    use crate::replay::{HerConfig, HerSampler, ReplaySpec, ReplayStore};
    use crate::rng::rng;
    use crate::rollout::run_episode;

    /// A fresh DQN on FourRoom, and a replay of `episodes` random episodes of it.
    fn fourroom(cfg: &DqnConfig, episodes: u64) -> (Dqn, Box<dyn GoalEnv>, ReplayStore) {
        let mut env = make("fourroom", &Default::default()).unwrap();
        let spec = env.spec().clone();
        let mut store = ReplayStore::new(ReplaySpec::from_env(&spec), 10_000).unwrap();
        for i in 0..episodes {
            let ep = run_episode(env.as_mut(), Mode::Train, i, &mut rng(6, i), |_, r| {
                Ok(random_action(&spec.action, r))
            })
            .unwrap();
            store.push(ep).unwrap();
        }
        (Dqn::new(cfg, &spec, 0.98, Device::Cpu).unwrap(), env, store)
    }

    #[test]
    fn epsilon_falls_linearly_with_the_episodes_seen_then_holds() {
        let cfg = DqnConfig {
            epsilon_start: 1.0,
            epsilon_end: 0.2,
            epsilon_decay_episodes: 4,
            ..DqnConfig::default()
        };
        let (mut dqn, _, store) = fourroom(&cfg, 1);
        let mut seen = vec![dqn.epsilon()];
        for _ in 0..6 {
            dqn.observe(store.episode(0));
            seen.push(dqn.epsilon());
        }
        let want = [1.0, 0.8, 0.6, 0.4, 0.2, 0.2, 0.2];
        assert!(seen.iter().zip(want).all(|(s, w)| (s - w).abs() < 1e-12), "{seen:?}");
    }

    #[test]
    fn greedy_actions_and_values_read_the_q_rows() {
        assert_eq!((argmax(&[1.0, 3.0, 3.0, 2.0]), argmax(&[0.0, 0.0])), (1, 0), "the first on ties");
        let (dqn, _, store) = fourroom(&DqnConfig::default(), 2);
        let ep = store.episode(0);
        let (obs, goals) = (&ep.obs[..ep.obs_dim * 5], &ep.desired_goal[..ep.goal_dim * 5]);
        let q = dqn.q_values(obs, goals);
        let v = dqn.values(obs, goals, Precision::F32).unwrap();
        let greedy = dqn.act(obs, goals, false, &mut rng(0, 0)).unwrap();
        for (i, row) in q.chunks_exact(dqn.n_actions).enumerate() {
            assert_eq!(v[i], row.iter().copied().fold(f32::NEG_INFINITY, f32::max));
            assert_eq!(greedy[i], ActionValue::Discrete(argmax(row)));
        }
    }

    #[test]
    fn the_target_network_moves_only_every_target_update_every_updates() {
        let cfg = DqnConfig { target_update_every: 3, ..DqnConfig::default() };
        let (mut dqn, env, store) = fourroom(&cfg, 3);
        let batch = HerSampler::new(HerConfig::default())
            .unwrap()
            .sample(&store, env.as_ref(), 32, &mut rng(6, 9))
            .unwrap();
        let ep = store.episode(1);
        let (obs, goals) = (&ep.obs[..ep.obs_dim * 4], &ep.desired_goal[..ep.goal_dim * 4]);
        let target = |d: &Dqn| d.q_rows(obs, goals, &d.target, Kind::Float);
        let start = target(&dqn);
        for k in 1..=3 {
            dqn.update(&batch).unwrap();
            let moved = target(&dqn) != start;
            assert_eq!(moved, k == 3, "after {k} updates");
        }
        // The online network moved from the first update.
        assert_ne!(dqn.q_values(obs, goals), start);
    }
}
