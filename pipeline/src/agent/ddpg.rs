//! HER-DDPG: a deterministic actor `π(s, g)` and a critic `Q(s, a, g)` with target networks,
//! clamped TD targets, Gaussian plus ε-uniform exploration, and optional input normalisation.
use std::collections::BTreeMap;
use std::path::Path;

use rand::Rng as _;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use tch::{Device, Kind, Tensor, nn, nn::Module};

use super::adam::{Adam, AdamSnapshot};
use super::mlp::{Bf16Copies, Layers, bf16_copy, mlp};
use super::normalizer::Normalizer;
use super::tensors::{self, rows};
use super::{
    Agent, CHUNK_ROWS, Losses, Precision, count_update, finite, finite_loss, load_parts, save_parts,
    td_target,
};
use crate::check::{Check, Interval, at_least, hidden_widths, in_range};
use crate::env::{ActionSpace, ActionValue, EnvSpec};
use crate::error::{Error, Result};
use crate::replay::{Batch, BatchActions, Episode};
use crate::rng::Rng;

/// DDPG settings (`[ddpg]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DdpgConfig {
    /// Hidden layer widths of the actor, and of the critic unless `critic_hidden` is set.
    pub hidden: Vec<i64>,
    /// Hidden layer widths of the critic when they differ from the actor's (the authors' critic
    /// is 5 × 400 beside a 4 × 400 actor).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub critic_hidden: Option<Vec<i64>>,
    /// What the critic's last layer outputs.
    pub critic_head: CriticHead,
    /// Weight of the authors' extra critic loss `Q(s, a, g = ag′)²`: the position the action
    /// reached is 0 steps away (0 = off).
    pub next_goal_loss: f64,
    /// Actor learning rate.
    pub actor_lr: f64,
    /// Critic learning rate.
    pub critic_lr: f64,
    /// Both learning rates halve every this many updates (0 = constant), as the authors halve
    /// theirs every 3,000 episodes.
    pub lr_halve_every: u64,
    /// The precision of the updates' matrix products: `f32`, or `bf16` (mixed precision: bfloat16
    /// products and activations, `f32` weights, gradients, Adam and losses), or `auto` (bf16
    /// where the CPU has it natively). Acting and the planner are unaffected.
    pub update_precision: Precision,
    /// Largest global gradient norm of each network's loss, scaled down to it before the
    /// Adam step (0 = off); the authors clip both at 0.8 (`ddpg_agent.py`, `clip_grad_norm_`).
    pub grad_clip: f64,
    /// Target networks track the online ones as `target ← polyak·target + (1 − polyak)·online`.
    pub polyak: f64,
    /// Updates between target-network moves.
    pub target_update_every: u32,
    /// Std of the Gaussian exploration noise, as a fraction of the action bound.
    pub action_noise: f64,
    /// Probability of a uniformly random action while exploring.
    pub random_eps: f64,
    /// Weight of the L2 penalty on the (normalised) actor output.
    pub action_l2: f64,
    /// Clamp TD targets to `[−1/(1−γ), 0]`: the value range of rewards in `[−1, 0]`, so only
    /// with the sparse reward (refused with the dense one, which is unbounded below).
    pub clip_target: bool,
    /// Normalise observations and goals with running statistics.
    pub normalize: bool,
    /// Bound on normalised inputs.
    pub norm_clip: f32,
    /// Observation indices of the achieved goal, one per goal dimension: when set, the networks
    /// see the goal relative to the state, `g − obs[idx]`, instead of `g` (unset: the absolute
    /// goal, as the paper's UVFA). In open space this makes "move towards the goal" the same
    /// function everywhere; the observation still says where the agent is.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub relative_goal: Option<Vec<usize>>,
    /// TD3's twin critics (Fujimoto et al. 2018): a second critic trained on the same targets,
    /// the target taking the smaller of the two target critics' values; the actor, the values
    /// and the planner's distances read the first. Both critics share one Adam, whose gradient
    /// clip then bounds their joint norm (as TD3's reference code, one module holding both).
    pub twin_critics: bool,
    /// TD3's delayed policy updates: the actor steps on every this-many-th update (1 = every
    /// update; TD3 uses 2, with `target_update_every` 2 for its delayed target moves).
    pub policy_delay: u32,
    /// TD3's target policy smoothing: Gaussian noise of this standard deviation (unit-box units)
    /// on the target actor's action, clipped to `±target_noise_clip` (0 = off; TD3 0.2 and 0.5).
    /// Drawn from the RNG stream of the training seed and the update count, so a resumed run
    /// draws the same noise.
    pub target_noise: f64,
    /// Bound on the target policy smoothing noise (TD3 0.5).
    pub target_noise_clip: f64,
}

impl Default for DdpgConfig {
    fn default() -> Self {
        DdpgConfig {
            hidden: vec![256, 256, 256],
            critic_hidden: None,
            critic_head: CriticHead::Q,
            next_goal_loss: 0.0,
            actor_lr: 1e-3,
            critic_lr: 1e-3,
            lr_halve_every: 0,
            update_precision: Precision::F32,
            grad_clip: 0.0,
            polyak: 0.95,
            target_update_every: 1,
            action_noise: 0.2,
            random_eps: 0.3,
            action_l2: 1.0,
            clip_target: true,
            normalize: true,
            norm_clip: 5.0,
            relative_goal: None,
            twin_critics: false,
            policy_delay: 1,
            target_noise: 0.0,
            target_noise_clip: 0.5,
        }
    }
}

impl DdpgConfig {
    /// The critic's hidden widths: `critic_hidden`, else `hidden`.
    pub fn critic_widths(&self) -> &[i64] {
        self.critic_hidden.as_deref().unwrap_or(&self.hidden)
    }

    /// Check every `[ddpg]` value, naming the key of a rejected one.
    pub fn check(&self) -> Check {
        hidden_widths("ddpg.hidden", &self.hidden)?;
        if let Some(h) = &self.critic_hidden {
            hidden_widths("ddpg.critic_hidden", h)?;
        }
        in_range("ddpg.next_goal_loss", self.next_goal_loss, Interval::NonNegative)?;
        in_range("ddpg.actor_lr", self.actor_lr, Interval::LearningRate)?;
        in_range("ddpg.critic_lr", self.critic_lr, Interval::LearningRate)?;
        in_range("ddpg.grad_clip", self.grad_clip, Interval::NonNegative)?;
        in_range("ddpg.polyak", self.polyak, Interval::Polyak)?;
        at_least("ddpg.target_update_every", self.target_update_every.into(), 1)?;
        in_range("ddpg.action_noise", self.action_noise, Interval::NonNegative)?;
        in_range("ddpg.random_eps", self.random_eps, Interval::Probability)?;
        in_range("ddpg.action_l2", self.action_l2, Interval::NonNegative)?;
        in_range("ddpg.norm_clip", self.norm_clip.into(), Interval::Positive)?;
        at_least("ddpg.policy_delay", self.policy_delay.into(), 1)?;
        in_range("ddpg.target_noise", self.target_noise, Interval::NonNegative)?;
        in_range("ddpg.target_noise_clip", self.target_noise_clip, Interval::NonNegative)
    }
}

/// What the critic's last layer outputs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CriticHead {
    /// `Q` itself.
    #[default]
    Q,
    /// A distance `x` in steps, read as `Q = −(1 − γˣ)/(1 − γ)`: the value of `x` steps of
    /// reward −1 (the authors' `criticWrapper`). Under `planner.distance = "discount-inverse"`
    /// the planner's distance is then `x` itself.
    Distance,
}

/// The actor's and critic's online and target networks with their optimisers.
pub struct Ddpg {
    cfg: DdpgConfig,
    gamma: f64,
    device: Device,
    obs_dim: usize,
    goal_dim: usize,
    action_dim: usize,
    low: Vec<f32>,
    high: Vec<f32>,
    actor_vs: nn::VarStore,
    actor: nn::Sequential,
    actor_target_vs: nn::VarStore,
    actor_target: nn::Sequential,
    critic_vs: nn::VarStore,
    critic: nn::Sequential,
    critic_target_vs: nn::VarStore,
    critic_target: nn::Sequential,
    /// TD3's second critic and its target, with `twin_critics`.
    twin: Option<Twin>,
    actor_opt: Adam,
    critic_opt: Adam,
    state: DdpgState,
    bf16: Bf16Copies,
    /// The networks' layers for bfloat16 updates, in [`Net`]'s order (the twin's last, when
    /// there is one), when `update_precision` resolves to bf16 on this CPU.
    bf16_layers: Option<Vec<Layers>>,
    /// The training seed, for the target policy smoothing noise's RNG streams.
    seed: u64,
}

/// TD3's second critic and its target network.
struct Twin {
    vs: nn::VarStore,
    net: nn::Sequential,
    target_vs: nn::VarStore,
    target: nn::Sequential,
}

/// The networks, in the order of [`Ddpg`]'s `bf16_layers`.
#[derive(Clone, Copy)]
enum Net {
    Actor,
    ActorTarget,
    Critic,
    CriticTarget,
    Critic2,
    Critic2Target,
}

/// The RNG stream of the target policy smoothing noise, or'ed with the update count.
const STREAM_TARGET_NOISE: u64 = 13 << 60;

/// The parts of a DDPG learner that are not tensors, saved as JSON in checkpoints.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct DdpgState {
    obs_norm: Normalizer,
    goal_norm: Normalizer,
    updates: u64,
}

impl Ddpg {
    /// A freshly initialised learner for an env with continuous actions.
    pub fn new(cfg: &DdpgConfig, spec: &EnvSpec, gamma: f64, device: Device) -> Result<Self> {
        let ActionSpace::Continuous(bounds) = &spec.action else {
            return Err(Error::input(format!(
                "DDPG needs continuous actions; `{}` has discrete ones",
                spec.name
            )));
        };
        let (obs_dim, goal_dim, action_dim) = (spec.obs_dim(), spec.goal_dim(), bounds.dim());
        if let Some(idx) = &cfg.relative_goal
            && (idx.len() != goal_dim || idx.iter().any(|&i| i >= obs_dim))
        {
            return Err(Error::input(format!(
                "`ddpg.relative_goal` = {idx:?} must name {goal_dim} observation indices below {obs_dim} (`{}` has goal_dim {goal_dim}, obs_dim {obs_dim})",
                spec.name
            )));
        }
        let (od, gd, ad) = (obs_dim as i64, goal_dim as i64, action_dim as i64);
        let net = |input: i64, output: i64| {
            let vs = nn::VarStore::new(device);
            let m = mlp(&vs.root(), input, &cfg.hidden, output);
            (vs, m)
        };
        let (actor_vs, actor) = net(od + gd, ad);
        let (mut actor_target_vs, actor_target) = net(od + gd, ad);
        let critic_net = || {
            let vs = nn::VarStore::new(device);
            let m = mlp(&vs.root(), od + gd + ad, cfg.critic_widths(), 1);
            (vs, m)
        };
        let (critic_vs, critic) = critic_net();
        let (mut critic_target_vs, critic_target) = critic_net();
        let copy_err = |e: tch::TchError| Error::caused("copying target networks", e);
        actor_target_vs.copy(&actor_vs).map_err(copy_err)?;
        critic_target_vs.copy(&critic_vs).map_err(copy_err)?;
        actor_target_vs.freeze();
        critic_target_vs.freeze();
        let twin = match cfg.twin_critics {
            true => {
                let (vs, net) = critic_net();
                let (mut target_vs, target) = critic_net();
                target_vs.copy(&vs).map_err(copy_err)?;
                target_vs.freeze();
                Some(Twin { vs, net, target_vs, target })
            }
            false => None,
        };
        let mut actor_opt = Adam::new(actor_vs.trainable_variables(), cfg.actor_lr);
        let mut critic_params = critic_vs.trainable_variables();
        if let Some(t) = &twin {
            critic_params.extend(t.vs.trainable_variables());
        }
        let mut critic_opt = Adam::new(critic_params, cfg.critic_lr);
        actor_opt.max_grad_norm = cfg.grad_clip;
        critic_opt.max_grad_norm = cfg.grad_clip;
        let bf16_layers = match cfg.update_precision.on_this_cpu() {
            Precision::Bf16 => {
                let (a, c) = (cfg.hidden.len() + 1, cfg.critic_widths().len() + 1);
                let mut layers = vec![
                    Layers::of(&actor_vs, a)?,
                    Layers::of(&actor_target_vs, a)?,
                    Layers::of(&critic_vs, c)?,
                    Layers::of(&critic_target_vs, c)?,
                ];
                if let Some(t) = &twin {
                    layers.extend([Layers::of(&t.vs, c)?, Layers::of(&t.target_vs, c)?]);
                }
                Some(layers)
            }
            _ => None,
        };
        Ok(Ddpg {
            cfg: cfg.clone(),
            gamma,
            device,
            obs_dim,
            goal_dim,
            action_dim,
            low: bounds.low.clone(),
            high: bounds.high.clone(),
            actor_vs,
            actor,
            actor_target_vs,
            actor_target,
            critic_vs,
            critic,
            critic_target_vs,
            critic_target,
            twin,
            actor_opt,
            critic_opt,
            state: DdpgState {
                obs_norm: Normalizer::new(obs_dim, cfg.norm_clip),
                goal_norm: Normalizer::new(goal_dim, cfg.norm_clip),
                updates: 0,
            },
            bf16: Bf16Copies::default(),
            bf16_layers,
            seed: 0,
        })
    }

    /// The same learner drawing its target policy smoothing noise from training seed `seed`.
    pub fn seeded(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// Updates taken so far.
    pub fn updates(&self) -> u64 {
        self.state.updates
    }

    /// [`Agent::values`] in chunks of `chunk_rows` rows instead of [`CHUNK_ROWS`]: the values
    /// are the same, the speed is not (`cargo test --bench value_chunks`).
    pub fn values_in_chunks(
        &self,
        obs: &[f32],
        goals: &[f32],
        precision: Precision,
        chunk_rows: usize,
    ) -> Result<Vec<f32>> {
        match precision.on_this_cpu() {
            Precision::Bf16 => self.bf16.with(
                || {
                    let (od, gd, ad) = (self.obs_dim as i64, self.goal_dim as i64, self.action_dim as i64);
                    let actor = bf16_copy(&self.actor_vs, od + gd, &self.cfg.hidden, ad)?;
                    Ok(vec![actor, bf16_copy(&self.critic_vs, od + gd + ad, self.cfg.critic_widths(), 1)?])
                },
                |nets| self.value_rows(obs, goals, nets[0], nets[1], Kind::BFloat16, chunk_rows),
            ),
            _ => Ok(self.value_rows(obs, goals, &self.actor, &self.critic, Kind::Float, chunk_rows)),
        }
    }

    /// `[obs, goal]` rows, normalised when configured, as a tensor.
    fn inputs(&self, obs: &[f32], goals: &[f32]) -> Tensor {
        let (mut o, mut g) = (obs.to_vec(), goals.to_vec());
        if let Some(idx) = &self.cfg.relative_goal {
            relative_to(&mut g, obs, self.obs_dim, idx);
        }
        if self.cfg.normalize {
            self.state.obs_norm.normalize(&mut o);
            self.state.goal_norm.normalize(&mut g);
        }
        Tensor::cat(&[rows(&o, self.obs_dim, self.device), rows(&g, self.goal_dim, self.device)], 1)
    }

    /// `Q(s, π(s, g), g)` of `actor` and `critic`, whose weights are of `kind`, in chunks of
    /// `chunk_rows` rows.
    fn value_rows(
        &self,
        obs: &[f32],
        goals: &[f32],
        actor: &nn::Sequential,
        critic: &nn::Sequential,
        kind: Kind,
        chunk_rows: usize,
    ) -> Vec<f32> {
        let mut out = Vec::with_capacity(obs.len() / self.obs_dim.max(1));
        let chunk_rows = chunk_rows.max(1);
        for (o, g) in obs.chunks(chunk_rows * self.obs_dim).zip(goals.chunks(chunk_rows * self.goal_dim)) {
            let q = tch::no_grad(|| {
                let x = self.inputs(o, g).to_kind(kind);
                let pi = actor.forward(&x).tanh();
                self.q(critic, &Tensor::cat(&[&x, &pi], 1))
            });
            out.extend(tensors::to_vec(&q));
        }
        out
    }

    /// `Q` of `critic` on `[obs, goal, action]` rows, in `f32` whatever the weights' kind.
    fn q(&self, critic: &nn::Sequential, input: &Tensor) -> Tensor {
        self.head(critic.forward(input))
    }

    /// Network `which` on `x` in the updates' precision.
    fn update_forward(&self, which: Net, x: &Tensor) -> Tensor {
        match &self.bf16_layers {
            Some(layers) => layers[which as usize].forward_bf16(x),
            None => {
                let twin = || self.twin.as_ref().expect("a twin critic with `twin_critics`");
                match which {
                    Net::Actor => self.actor.forward(x),
                    Net::ActorTarget => self.actor_target.forward(x),
                    Net::Critic => self.critic.forward(x),
                    Net::CriticTarget => self.critic_target.forward(x),
                    Net::Critic2 => twin().net.forward(x),
                    Net::Critic2Target => twin().target.forward(x),
                }
            }
        }
    }

    /// `Q` from the critic's raw output, in `f32`.
    fn head(&self, out: Tensor) -> Tensor {
        let out = out.to_kind(Kind::Float);
        match self.cfg.critic_head {
            CriticHead::Q => out,
            CriticHead::Distance => ((out * self.gamma.ln()).exp() - 1.0) / (1.0 - self.gamma),
        }
    }

    /// Both optimisers' learning rates at the current update count.
    fn schedule_lr(&mut self) {
        if let Some(halvings) = self.state.updates.checked_div(self.cfg.lr_halve_every) {
            let scale = 0.5f64.powf(halvings as f64);
            self.actor_opt.lr = self.cfg.actor_lr * scale;
            self.critic_opt.lr = self.cfg.critic_lr * scale;
        }
    }

    /// Env action → the actor's unit box `[−1, 1]`.
    pub(crate) fn env_to_unit(&self, actions: &[f32]) -> Vec<f32> {
        let d = self.action_dim;
        actions
            .iter()
            .enumerate()
            .map(|(i, a)| {
                let (lo, hi) = (self.low[i % d], self.high[i % d]);
                (2.0 * (a - lo) / (hi - lo) - 1.0).clamp(-1.0, 1.0)
            })
            .collect()
    }

    /// Unit box → env action.
    fn unit_to_env(&self, unit: &[f32]) -> Vec<f32> {
        unit.iter()
            .enumerate()
            .map(|(i, u)| {
                let (lo, hi) = (self.low[i % self.action_dim], self.high[i % self.action_dim]);
                lo + (u.clamp(-1.0, 1.0) + 1.0) * 0.5 * (hi - lo)
            })
            .collect()
    }

    /// The greedy policy's actions in the unit box, `n × action_dim`.
    pub(crate) fn policy_unit(&self, obs: &[f32], goals: &[f32]) -> Vec<f32> {
        tch::no_grad(|| tensors::to_vec(&self.actor.forward(&self.inputs(obs, goals)).tanh()))
    }

    /// The TD targets `r + γ·Q′(s′, π′(s′, g) [+ noise], g)` of a batch whose next inputs are
    /// `x_next`: `Q′` the target critic, or the smaller of the two target critics' values with
    /// `twin_critics`; the noise is TD3's target policy smoothing, with `target_noise`.
    fn td_targets(&self, x_next: &Tensor, r: Tensor, continues: Option<&Tensor>) -> Tensor {
        tch::no_grad(|| {
            let mut a_next = self.update_forward(Net::ActorTarget, x_next).tanh();
            if self.cfg.target_noise > 0.0 {
                let mut rng = crate::rng::rng(self.seed, STREAM_TARGET_NOISE | self.state.updates);
                let bound = self.cfg.target_noise_clip;
                let noise: Vec<f32> = (0..a_next.numel())
                    .map(|_| {
                        let z: f64 = StandardNormal.sample(&mut rng);
                        (self.cfg.target_noise * z).clamp(-bound, bound) as f32
                    })
                    .collect();
                a_next = (a_next + rows(&noise, self.action_dim, self.device)).clamp(-1.0, 1.0);
            }
            let xa = Tensor::cat(&[x_next, &a_next], 1);
            let mut q_next = self.head(self.update_forward(Net::CriticTarget, &xa));
            if self.twin.is_some() {
                q_next = q_next.minimum(&self.head(self.update_forward(Net::Critic2Target, &xa)));
            }
            if let Some(c) = continues {
                q_next *= c;
            }
            td_target(r, q_next, self.gamma, self.cfg.clip_target)
        })
    }

    /// The actor's step on inputs `x`, after the critics' step whose optimiser state before it
    /// is `before` (restored should the actor's loss fail, so a failed update changes nothing).
    fn actor_step(&mut self, x: &Tensor, before: &AdamSnapshot) -> Result<f64> {
        // The actor's loss needs gradients through the critic's activations, not for its
        // weights: the critic is frozen while the graph is built, which skips one matrix
        // product per critic layer in the backward pass (and leaves the actor's gradients as
        // they were, bit for bit).
        self.critic_vs.freeze();
        let pi = self.update_forward(Net::Actor, x).tanh();
        let q_pi = self.head(self.update_forward(Net::Critic, &Tensor::cat(&[x, &pi], 1)));
        self.critic_vs.unfreeze();
        let actor_loss = -q_pi.mean(None) + pi.square().mean(None) * self.cfg.action_l2;
        let actor =
            finite_loss("DDPG actor", &actor_loss).inspect_err(|_| self.critic_opt.restore(before))?;
        self.actor_opt.backward_step(&actor_loss);
        Ok(actor)
    }

    fn state_tensors(&self) -> BTreeMap<String, Tensor> {
        let mut out = BTreeMap::new();
        tensors::export(&mut out, "actor", &self.actor_vs);
        tensors::export(&mut out, "actor_target", &self.actor_target_vs);
        tensors::export(&mut out, "critic", &self.critic_vs);
        tensors::export(&mut out, "critic_target", &self.critic_target_vs);
        if let Some(t) = &self.twin {
            tensors::export(&mut out, "critic2", &t.vs);
            tensors::export(&mut out, "critic2_target", &t.target_vs);
        }
        tensors::insert_prefixed(&mut out, "actor_opt", self.actor_opt.state());
        tensors::insert_prefixed(&mut out, "critic_opt", self.critic_opt.state());
        out
    }
}

impl Agent for Ddpg {
    fn act(&self, obs: &[f32], goals: &[f32], explore: bool, rng: &mut Rng) -> Result<Vec<ActionValue>> {
        let mut unit = finite(self.policy_unit(obs, goals), "the DDPG actor")?;
        if explore {
            for row in unit.chunks_exact_mut(self.action_dim) {
                if rng.random_bool(self.cfg.random_eps) {
                    row.iter_mut().for_each(|u| *u = rng.random_range(-1.0..=1.0));
                } else {
                    for u in row.iter_mut() {
                        let noise: f64 = StandardNormal.sample(rng);
                        *u = (*u + (self.cfg.action_noise * noise) as f32).clamp(-1.0, 1.0);
                    }
                }
            }
        }
        Ok(self
            .unit_to_env(&unit)
            .chunks_exact(self.action_dim)
            .map(|a| ActionValue::Continuous(a.to_vec()))
            .collect())
    }

    fn update(&mut self, batch: &Batch) -> Result<Losses> {
        let BatchActions::Continuous(actions) = &batch.action else {
            return Err(Error::input("DDPG got a batch of discrete actions"));
        };
        self.bf16.invalidate();
        self.schedule_lr();
        let x = self.inputs(&batch.obs, &batch.goal);
        // A goal that moves with the state (HIRO's low level) is read at the next state.
        let next_goal = if batch.next_goal.is_empty() { &batch.goal } else { &batch.next_goal };
        let x_next = self.inputs(&batch.next_obs, next_goal);
        let a = rows(&self.env_to_unit(actions), self.action_dim, self.device);
        let r = rows(&batch.reward, 1, self.device);
        let continues = (!batch.continues.is_empty()).then(|| rows(&batch.continues, 1, self.device));
        let target = self.td_targets(&x_next, r, continues.as_ref());
        let critics: &[Net] = if self.twin.is_some() { &[Net::Critic, Net::Critic2] } else { &[Net::Critic] };
        // Built once for both critics: `[s, g, a]` and, for the next-goal term, `[s, ag′, a]`.
        let xa = Tensor::cat(&[&x, &a], 1);
        let reached = (self.cfg.next_goal_loss > 0.0)
            .then(|| Tensor::cat(&[&self.inputs(&batch.obs, &batch.next_achieved_goal), &a], 1));
        let one_critic = |net: Net| {
            let q = self.head(self.update_forward(net, &xa));
            let mut loss = (q - &target).square().mean(None);
            if let Some(reached) = &reached {
                let q_reached = self.head(self.update_forward(net, reached));
                loss += q_reached.square().mean(None) * self.cfg.next_goal_loss;
            }
            loss
        };
        // TD3 sums the two critics' losses (one optimiser over both).
        let critic_loss = critics.iter().map(|&net| one_critic(net)).reduce(|a, b| a + b).expect("a critic");
        let critic = finite_loss("DDPG critic", &critic_loss)?;
        // The actor's loss reads the stepped critic; should it fail, the critic's step is taken
        // back, so a failed update changes nothing (the `Agent` contract).
        let before = self.critic_opt.snapshot();
        self.critic_opt.backward_step(&critic_loss);
        // TD3's delayed policy updates: the actor steps on every `policy_delay`-th update only.
        let actor = match self.state.updates.is_multiple_of(u64::from(self.cfg.policy_delay)) {
            true => Some(self.actor_step(&x, &before)?),
            false => None,
        };
        let mut pairs =
            vec![(&self.actor_target_vs, &self.actor_vs), (&self.critic_target_vs, &self.critic_vs)];
        if let Some(t) = &self.twin {
            pairs.push((&t.target_vs, &t.vs));
        }
        count_update(&mut self.state.updates, self.cfg.target_update_every, self.cfg.polyak, &pairs);
        Ok(Losses { critic, actor })
    }

    fn observe(&mut self, episode: &Episode) {
        self.state.obs_norm.update(&episode.obs);
        match &self.cfg.relative_goal {
            None => {
                self.state.goal_norm.update(&episode.achieved_goal);
                self.state.goal_norm.update(&episode.desired_goal);
            }
            // The goals the networks see: each step's desired goal and the episode's last
            // achieved goal (a hindsight goal), both relative to the step's state.
            Some(idx) => {
                let (t, gd) = (episode.len(), episode.goal_dim);
                let states = &episode.obs[..t * episode.obs_dim];
                let mut desired = episode.desired_goal.clone();
                relative_to(&mut desired, states, episode.obs_dim, idx);
                let mut last = episode.achieved_goal[t * gd..].repeat(t);
                relative_to(&mut last, states, episode.obs_dim, idx);
                self.state.goal_norm.update(&desired);
                self.state.goal_norm.update(&last);
            }
        }
    }

    fn values(&self, obs: &[f32], goals: &[f32], precision: Precision) -> Result<Vec<f32>> {
        self.values_in_chunks(obs, goals, precision, CHUNK_ROWS)
    }

    fn gamma(&self) -> f64 {
        self.gamma
    }

    fn save(&self, dir: &Path) -> Result<()> {
        save_parts(dir, &self.state_tensors(), &self.state)
    }

    fn load(&mut self, dir: &Path) -> Result<()> {
        let (saved, state): (_, DdpgState) = load_parts(dir)?;
        let file = dir.join(super::TENSORS_FILE);
        tensors::import(&saved, "actor", &self.actor_vs, &file)?;
        tensors::import(&saved, "actor_target", &self.actor_target_vs, &file)?;
        tensors::import(&saved, "critic", &self.critic_vs, &file)?;
        tensors::import(&saved, "critic_target", &self.critic_target_vs, &file)?;
        if let Some(t) = &self.twin {
            tensors::import(&saved, "critic2", &t.vs, &file)?;
            tensors::import(&saved, "critic2_target", &t.target_vs, &file)?;
        }
        self.actor_opt.load_state(&tensors::sub(&saved, "actor_opt"), &file)?;
        self.critic_opt.load_state(&tensors::sub(&saved, "critic_opt"), &file)?;
        if state.obs_norm.dim() != self.obs_dim || state.goal_norm.dim() != self.goal_dim {
            return Err(Error::table(dir, "normaliser widths do not match the env"));
        }
        self.state = state;
        self.bf16.invalidate();
        Ok(())
    }
}

/// `goals ← goals − obs[idx]` row by row (`goals` `idx.len()` wide, `obs` `obs_dim` wide).
fn relative_to(goals: &mut [f32], obs: &[f32], obs_dim: usize, idx: &[usize]) {
    for (g, o) in goals.chunks_exact_mut(idx.len()).zip(obs.chunks_exact(obs_dim)) {
        for (x, &i) in g.iter_mut().zip(idx) {
            *x -= o[i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::{GoalEnv, Mode, plane::Reach2d, random_action};
    use crate::replay::{HerConfig, HerSampler, ReplaySpec, ReplayStore};
    use crate::rng::rng;
    use crate::rollout::run_episode;

    #[test]
    fn an_update_whose_actor_loss_fails_leaves_the_critic_as_it_was() {
        let mut env = Reach2d::new(&Default::default());
        let spec = env.spec().clone();
        let mut store = ReplayStore::new(ReplaySpec::from_env(&spec), 1000).unwrap();
        let episode =
            run_episode(&mut env, Mode::Train, 0, &mut rng(1, 0), |_, r| Ok(random_action(&spec.action, r)))
                .unwrap();
        store.push(episode).unwrap();
        let batch =
            HerSampler::new(HerConfig::default()).unwrap().sample(&store, &env, 32, &mut rng(1, 1)).unwrap();
        let (obs, goals) = (&batch.obs[..spec.obs_dim() * 8], &batch.goal[..spec.goal_dim() * 8]);

        // A finite critic loss, then a NaN actor loss (its action penalty is NaN).
        let cfg = DdpgConfig { action_l2: f64::NAN, ..DdpgConfig::default() };
        let mut agent = Ddpg::new(&cfg, &spec, 0.98, Device::Cpu).unwrap();
        let before = agent.values(obs, goals, Precision::F32).unwrap();
        let err = agent.update(&batch).unwrap_err();
        assert!(matches!(err, Error::Diverged(_)) && err.to_string().contains("actor"), "{err}");
        assert_eq!(agent.values(obs, goals, Precision::F32).unwrap(), before, "the critic moved");
        assert_eq!((agent.critic_opt.steps(), agent.actor_opt.steps()), (0, 0));

        // The control: with a finite penalty the same update moves the critic.
        let mut agent = Ddpg::new(&DdpgConfig::default(), &spec, 0.98, Device::Cpu).unwrap();
        let before = agent.values(obs, goals, Precision::F32).unwrap();
        agent.update(&batch).unwrap();
        assert_ne!(agent.values(obs, goals, Precision::F32).unwrap(), before);
    }

    /// A Reach2d env, a batch of 64 HER rows from one random episode, and the env's spec.
    fn reach2d_batch() -> (EnvSpec, Batch) {
        let mut env = Reach2d::new(&Default::default());
        let spec = env.spec().clone();
        let mut store = ReplayStore::new(ReplaySpec::from_env(&spec), 1000).unwrap();
        let episode =
            run_episode(&mut env, Mode::Train, 0, &mut rng(3, 0), |_, r| Ok(random_action(&spec.action, r)))
                .unwrap();
        store.push(episode).unwrap();
        let batch =
            HerSampler::new(HerConfig::default()).unwrap().sample(&store, &env, 64, &mut rng(3, 1)).unwrap();
        (spec, batch)
    }

    /// `from`'s four networks' weights into `to`.
    fn copy_weights(to: &mut Ddpg, from: &Ddpg) {
        for (t, f) in [
            (&mut to.actor_vs, &from.actor_vs),
            (&mut to.actor_target_vs, &from.actor_target_vs),
            (&mut to.critic_vs, &from.critic_vs),
            (&mut to.critic_target_vs, &from.critic_target_vs),
        ] {
            t.copy(f).unwrap();
        }
    }

    /// Mean `Q(s, a, ag′)²` over `batch`: how far the critic puts the position each action reached.
    fn next_goal_error(agent: &Ddpg, batch: &Batch) -> f64 {
        let BatchActions::Continuous(actions) = &batch.action else { unreachable!() };
        let x = agent.inputs(&batch.obs, &batch.next_achieved_goal);
        let a = rows(&agent.env_to_unit(actions), agent.action_dim, agent.device);
        tch::no_grad(|| {
            agent.q(&agent.critic, &Tensor::cat(&[&x, &a], 1)).square().mean(None).double_value(&[])
        })
    }

    #[test]
    fn a_distance_head_reads_its_output_as_steps_of_reward_minus_one() {
        let (spec, batch) = reach2d_batch();
        let (obs, goals) = (&batch.obs, &batch.goal);
        let gamma = 0.98;
        let mut agent = Ddpg::new(&DdpgConfig::default(), &spec, gamma, Device::Cpu).unwrap();
        let raw = agent.values(obs, goals, Precision::F32).unwrap();
        agent.cfg.critic_head = CriticHead::Distance;
        let v = agent.values(obs, goals, Precision::F32).unwrap();
        for (x, v) in raw.iter().zip(&v) {
            let want = -(1.0 - gamma.powf(f64::from(*x))) / (1.0 - gamma);
            assert!((f64::from(*v) - want).abs() < 1e-5 * (1.0 + want.abs()), "x = {x}: {v} vs {want}");
        }
    }

    #[test]
    fn the_next_goal_loss_pulls_the_reached_position_to_zero_steps() {
        let (spec, batch) = reach2d_batch();
        let with =
            DdpgConfig { critic_head: CriticHead::Distance, next_goal_loss: 10.0, ..DdpgConfig::default() };
        // Three initialisations, each trained with and without the term from the same weights.
        for _ in 0..3 {
            let mut a = Ddpg::new(&with, &spec, 0.98, Device::Cpu).unwrap();
            let without = DdpgConfig { next_goal_loss: 0.0, ..with.clone() };
            let mut b = Ddpg::new(&without, &spec, 0.98, Device::Cpu).unwrap();
            copy_weights(&mut b, &a);
            assert_eq!(next_goal_error(&a, &batch), next_goal_error(&b, &batch));
            for _ in 0..100 {
                a.update(&batch).unwrap();
                b.update(&batch).unwrap();
            }
            let (ea, eb) = (next_goal_error(&a, &batch), next_goal_error(&b, &batch));
            assert!(ea < 0.2 * eb, "with the term {ea}, without {eb}");
        }
    }

    #[test]
    fn bf16_updates_follow_the_f32_ones_within_bfloat16_rounding() {
        let (spec, batch) = reach2d_batch();
        let f32_cfg = DdpgConfig::default();
        let bf16_cfg = DdpgConfig { update_precision: Precision::Bf16, ..f32_cfg.clone() };
        let (obs, goals) = (&batch.obs, &batch.goal);
        // Five initialisations, each updated once in both precisions from the same weights.
        for _ in 0..5 {
            let mut a = Ddpg::new(&f32_cfg, &spec, 0.98, Device::Cpu).unwrap();
            let mut b = Ddpg::new(&bf16_cfg, &spec, 0.98, Device::Cpu).unwrap();
            assert!(a.bf16_layers.is_none() && b.bf16_layers.is_some());
            copy_weights(&mut b, &a);
            let before = a.values(obs, goals, Precision::F32).unwrap();
            let (la, lb) = (a.update(&batch).unwrap().critic, b.update(&batch).unwrap().critic);
            // The same loss to within bfloat16's rounding, not bit for bit: bfloat16 keeps 8
            // bits of mantissa, and over three layers of 256-wide products the two losses
            // were measured up to 2.4% apart (1 in 6 random initialisations beyond 2%).
            assert!((la - lb).abs() < 0.05 * la.abs() + 0.01, "critic loss f32 {la} bf16 {lb}");
            assert_ne!(la, lb, "the bf16 update ran in bf16");
            // One step moved the values the same way: Adam's first step is lr·sign(g) per
            // weight, so only weights whose gradient sign bfloat16 flipped move otherwise.
            let delta =
                |v: Vec<f32>| v.iter().zip(&before).map(|(x, y)| f64::from(x - y)).collect::<Vec<_>>();
            let (da, db) = (
                delta(a.values(obs, goals, Precision::F32).unwrap()),
                delta(b.values(obs, goals, Precision::F32).unwrap()),
            );
            let dot = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>();
            let cosine = dot(&da, &db) / (dot(&da, &da) * dot(&db, &db)).sqrt();
            assert!(cosine > 0.9, "the two updates' effects on the values: cosine {cosine}");
        }
    }

    #[test]
    fn learning_rates_halve_on_schedule_and_the_critic_has_its_own_widths() {
        let (spec, batch) = reach2d_batch();
        let cfg = DdpgConfig {
            lr_halve_every: 2,
            critic_hidden: Some(vec![16, 8, 4]),
            hidden: vec![32],
            ..DdpgConfig::default()
        };
        let mut agent = Ddpg::new(&cfg, &spec, 0.98, Device::Cpu).unwrap();
        let mut lrs = Vec::new();
        for _ in 0..5 {
            agent.update(&batch).unwrap();
            lrs.push((agent.actor_opt.lr, agent.critic_opt.lr));
        }
        let want: Vec<(f64, f64)> =
            [1.0, 1.0, 0.5, 0.5, 0.25].iter().map(|s| (cfg.actor_lr * s, cfg.critic_lr * s)).collect();
        assert_eq!(lrs, want);
        let widths = |vs: &nn::VarStore| {
            let mut w: Vec<(String, Vec<i64>)> = vs
                .variables()
                .into_iter()
                .filter(|(n, _)| n.ends_with("bias"))
                .map(|(n, t)| (n, t.size()))
                .collect();
            w.sort();
            w.into_iter().map(|(_, s)| s[0]).collect::<Vec<_>>()
        };
        assert_eq!(widths(&agent.critic_vs), [16, 8, 4, 1]);
        assert_eq!(widths(&agent.actor_vs), [32, spec.action.dim() as i64]);
        let bad = DdpgConfig { critic_hidden: Some(vec![]), ..DdpgConfig::default() };
        assert!(bad.check().unwrap_err().message.contains("ddpg.critic_hidden"));
    }

    #[test]
    fn relative_goals_feed_the_networks_goal_minus_state() {
        let spec = Reach2d::new(&Default::default()).spec().clone();
        let (obs, goals) = ([1.0f32, 2.0, 7.5, 3.0, 14.0, 0.5], [2.5f32, 12.5, 7.0, 4.0, 1.0, 1.0]);
        let shifted: Vec<f32> = goals.iter().zip(&obs).map(|(g, o)| g - o).collect();
        // One set of weights read both ways (a global tch seed would race with parallel tests).
        let cfg = DdpgConfig { normalize: false, ..DdpgConfig::default() };
        let mut agent = Ddpg::new(&cfg, &spec, 0.98, Device::Cpu).unwrap();
        let (on_shifted, on_goals) = (
            agent.values(&obs, &shifted, Precision::F32).unwrap(),
            agent.values(&obs, &goals, Precision::F32).unwrap(),
        );
        agent.cfg.relative_goal = Some(vec![0, 1]);
        let v = agent.values(&obs, &goals, Precision::F32).unwrap();
        assert_eq!(v, on_shifted);
        assert_ne!(v, on_goals);
        for bad in [vec![0], vec![0, 2]] {
            let cfg = DdpgConfig { relative_goal: Some(bad), ..DdpgConfig::default() };
            let err = Ddpg::new(&cfg, &spec, 0.98, Device::Cpu).err().unwrap();
            assert!(
                matches!(err, Error::Input(_)) && err.to_string().contains("ddpg.relative_goal"),
                "{err}"
            );
        }
    }

    fn td3(cfg: DdpgConfig) -> DdpgConfig {
        DdpgConfig { twin_critics: true, policy_delay: 2, target_noise: 0.2, ..cfg }
    }

    /// The TD targets of `batch` for `agent` as [`Ddpg::update`] computes them.
    fn targets_of(agent: &Ddpg, batch: &Batch) -> Vec<f32> {
        let x_next = agent.inputs(&batch.next_obs, &batch.goal);
        tensors::to_vec(&agent.td_targets(&x_next, rows(&batch.reward, 1, agent.device), None))
    }

    #[test]
    fn rows_that_end_their_task_target_their_reward_and_a_moving_goal_is_read_at_the_next_state() {
        let (spec, batch) = reach2d_batch();
        let cfg = DdpgConfig { clip_target: false, ..DdpgConfig::default() };
        let agent = Ddpg::new(&cfg, &spec, 0.98, Device::Cpu).unwrap();
        let n = batch.len();
        let plain = targets_of(&agent, &batch);
        // Every other row ends its task: its target is its reward; the others keep theirs.
        let ends: Vec<f32> = (0..n).map(|i| (i % 2) as f32).collect();
        let x_next = agent.inputs(&batch.next_obs, &batch.goal);
        let r = rows(&batch.reward, 1, agent.device);
        let masked = tensors::to_vec(&agent.td_targets(&x_next, r, Some(&rows(&ends, 1, agent.device))));
        for i in 0..n {
            let want = if i % 2 == 0 { batch.reward[i] } else { plain[i] };
            assert_eq!(masked[i], want, "row {i}");
        }
        // A batch's `next_goal` replaces its goal at the next state only: the loss equals that
        // of a batch whose goal is the next goal throughout exactly when the two goals agree.
        let mut moved = batch.clone();
        moved.next_goal = batch.goal.iter().map(|g| g + 1.0).collect();
        let twins = || {
            let dir = tempfile::tempdir().unwrap();
            let a = Ddpg::new(&cfg, &spec, 0.98, Device::Cpu).unwrap();
            a.save(dir.path()).unwrap();
            let mut b = Ddpg::new(&cfg, &spec, 0.98, Device::Cpu).unwrap();
            b.load(dir.path()).unwrap();
            (a, b)
        };
        let (mut a, mut b) = twins();
        assert_eq!(a.update(&batch).unwrap(), b.update(&batch).unwrap(), "the control: equal learners");
        let (mut a, mut b) = twins();
        assert_ne!(
            a.update(&batch).unwrap().critic,
            b.update(&moved).unwrap().critic,
            "the next goal reaches the target"
        );
    }

    #[test]
    fn twin_critics_target_the_smaller_target_value() {
        let (spec, batch) = reach2d_batch();
        let cfg = DdpgConfig { twin_critics: true, clip_target: false, ..DdpgConfig::default() };
        let mut agent = Ddpg::new(&cfg, &spec, 0.98, Device::Cpu).unwrap();
        // Run as built, then with the two target critics' weights swapped: whichever is lower,
        // one of the two runs takes its minimum from each, so reading either critic alone fails.
        for swap in [false, true] {
            if swap {
                let width = (agent.obs_dim + agent.goal_dim + agent.action_dim) as i64;
                let mut keep = nn::VarStore::new(Device::Cpu);
                let _ = mlp(&keep.root(), width, agent.cfg.critic_widths(), 1);
                keep.copy(&agent.critic_target_vs).unwrap();
                let twin = agent.twin.as_mut().unwrap();
                agent.critic_target_vs.copy(&twin.target_vs).unwrap();
                twin.target_vs.copy(&keep).unwrap();
            }
            // By hand: r + γ · min(Q′₁, Q′₂) at the target actor's action.
            let x_next = agent.inputs(&batch.next_obs, &batch.goal);
            let (q1, q2) = tch::no_grad(|| {
                let a = agent.actor_target.forward(&x_next).tanh();
                let xa = Tensor::cat(&[&x_next, &a], 1);
                let t = agent.twin.as_ref().unwrap();
                (tensors::to_vec(&agent.critic_target.forward(&xa)), tensors::to_vec(&t.target.forward(&xa)))
            });
            assert_ne!(q1, q2, "the critics were initialised apart");
            let by_hand: Vec<f32> =
                q1.iter().zip(&q2).zip(&batch.reward).map(|((a, b), r)| r + 0.98 * a.min(*b)).collect();
            let got = targets_of(&agent, &batch);
            assert!(
                got.iter().zip(&by_hand).all(|(g, h)| (g - h).abs() < 1e-5),
                "{got:?} against {by_hand:?}"
            );
        }
    }

    #[test]
    fn target_smoothing_noise_is_seeded_by_the_update_count_and_off_at_zero() {
        let (spec, batch) = reach2d_batch();
        // Unclamped: the clamp to [−1/(1−γ), 0] would hide the noise wherever the untrained
        // critic's targets are positive.
        let cfg = DdpgConfig { clip_target: false, ..DdpgConfig::default() };
        let plain = Ddpg::new(&cfg, &spec, 0.98, Device::Cpu).unwrap();
        let mut noisy = Ddpg::new(&DdpgConfig { target_noise: 0.2, ..cfg.clone() }, &spec, 0.98, Device::Cpu)
            .unwrap()
            .seeded(7);
        copy_weights(&mut noisy, &plain);
        let (a, b) = (targets_of(&noisy, &batch), targets_of(&noisy, &batch));
        assert_eq!(a, b, "the same seed and update count draw the same noise");
        assert_ne!(a, targets_of(&plain, &batch), "the noise moves the targets");
        noisy.state.updates = 1;
        assert_ne!(a, targets_of(&noisy, &batch), "another update draws other noise");
        noisy.state.updates = 0;
        noisy.cfg.target_noise = 0.0;
        assert_eq!(targets_of(&noisy, &batch), targets_of(&plain, &batch), "no noise at 0");
    }

    #[test]
    fn the_actor_steps_on_every_policy_delay_th_update() {
        let (spec, batch) = reach2d_batch();
        let mut agent = Ddpg::new(&td3(DdpgConfig::default()), &spec, 0.98, Device::Cpu).unwrap();
        // The actor's weights, not its outputs: outputs can differ in their last bits when
        // another test changes libtorch's thread count in between.
        let weights = |a: &Ddpg| -> Vec<f32> {
            a.actor_vs.trainable_variables().iter().flat_map(tensors::to_vec).collect()
        };
        let mut stepped = Vec::new();
        for _ in 0..5 {
            let before = weights(&agent);
            let losses = agent.update(&batch).unwrap();
            let moved = weights(&agent) != before;
            assert_eq!(losses.actor.is_some(), moved, "an actor loss exactly when the actor moved");
            stepped.push(moved);
        }
        assert_eq!(stepped, [true, false, true, false, true]);
        assert_eq!((agent.critic_opt.steps(), agent.actor_opt.steps()), (5, 3));
    }

    #[test]
    fn a_td3_learner_saves_and_loads_both_critics() {
        let (spec, batch) = reach2d_batch();
        let mut a = Ddpg::new(&td3(DdpgConfig::default()), &spec, 0.98, Device::Cpu).unwrap();
        for _ in 0..3 {
            a.update(&batch).unwrap();
        }
        let dir = tempfile::tempdir().unwrap();
        a.save(dir.path()).unwrap();
        let mut b = Ddpg::new(&td3(DdpgConfig::default()), &spec, 0.98, Device::Cpu).unwrap();
        b.load(dir.path()).unwrap();
        // The same next update from both: the twin, its target and the shared Adam came back.
        assert_eq!(targets_of(&a, &batch), targets_of(&b, &batch));
        assert_eq!(a.update(&batch).unwrap().critic, b.update(&batch).unwrap().critic);
        // A checkpoint without the twin is refused by a twin learner, naming the tensor.
        let single = Ddpg::new(&DdpgConfig::default(), &spec, 0.98, Device::Cpu).unwrap();
        let plain = tempfile::tempdir().unwrap();
        single.save(plain.path()).unwrap();
        let err = b.load(plain.path()).unwrap_err();
        assert!(err.to_string().contains("critic2"), "{err}");
    }
}
