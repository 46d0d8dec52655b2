//! Goal-conditioned learners on tch: HER-DDPG (continuous actions), HER-DQN (discrete) and
//! HIRO (two TD3 levels), their shared pieces, and the value-to-distance conversion the planner
//! uses. Each learner's config section (`[ddpg]`, `[dqn]`, `[hiro]`) lives beside it, with its
//! defaults and checks.
use std::fmt;
use std::path::Path;

use serde::{Deserialize, Serialize};
use tch::{Device, Tensor, nn};

use crate::env::{ActionValue, EnvSpec, Observation};
use crate::error::{Error, Result};
use crate::replay::{Batch, Episode};
use crate::rng::Rng;

pub mod adam;
pub mod ddpg;
pub mod dqn;
pub mod hac;
pub mod hiro;
pub mod mkl;
pub mod mlp;
pub mod normalizer;
mod subgoals;
pub mod tensors;

pub use ddpg::{CriticHead, DdpgConfig};
pub use dqn::DqnConfig;
pub use hac::{Hac, HacConfig};
pub use hiro::{Hiro, HiroConfig};

/// Which learner a run trains.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Algo {
    /// HER-DDPG, for continuous actions.
    Ddpg,
    /// HER-DQN, for discrete actions.
    Dqn,
    /// HIRO (Nachum et al. 2018), two TD3 levels, for continuous actions.
    Hiro,
    /// HAC (Levy et al. 2019), two DDPG levels with hindsight, for continuous actions.
    Hac,
}

impl Algo {
    /// The name used in configs: `ddpg` or `dqn`.
    pub fn name(self) -> &'static str {
        match self {
            Algo::Ddpg => "ddpg",
            Algo::Dqn => "dqn",
            Algo::Hiro => "hiro",
            Algo::Hac => "hac",
        }
    }

    /// Whether the learner sets its own subgoals (HIRO, HAC): no landmark planner then, and the
    /// replay records the subgoal of every step.
    pub fn is_hierarchical(self) -> bool {
        matches!(self, Algo::Hiro | Algo::Hac)
    }
}

impl fmt::Display for Algo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// How a value `V(s, g)` becomes the planner's distance `d(s, g)`, the unit of every map
/// distance and of `planner.tau` / `planner.min_edge`.
///
/// Under the sparse reward (−1 per step until within δ) a goal `k` steps away has value
/// `V = −(1 − γᵏ)/(1 − γ)`. `discount-inverse` solves that for `k`, so distances are steps and
/// add up along a path, as the shortest-path solve assumes. `neg-v` is the paper's `d = −V`,
/// which counts steps only for `k ≪ 1/(1 − γ)`: at γ = 0.99 a value of −38 is 48 steps
/// ([`neg_v_in_steps`]). Under the dense reward `−‖ag − g‖` no conversion gives steps: `V` is a
/// discounted sum of goal distances, only `neg-v` is accepted, and τ is in that unit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DistanceKind {
    /// `d = −V`, the paper's approximation for γ ≈ 1 (and the only reading of a dense value).
    NegV,
    /// `d = ln(1 + (1 − γ)·V) / ln γ`, the exact inverse of a discounted −1 stream: steps.
    #[default]
    DiscountInverse,
}

/// The steps `k` behind a `neg-v` distance `d = −V` at discount `gamma`: the `k` with
/// `(1 − γᵏ)/(1 − γ) = d` (`+∞` at and beyond `1/(1 − γ)`). Converts the authors' thresholds,
/// which are in `−V` units, into steps.
pub fn neg_v_in_steps(d: f64, gamma: f64) -> f64 {
    let inner = 1.0 - (1.0 - gamma) * d;
    if inner <= 0.0 { f64::INFINITY } else { inner.ln() / gamma.ln() }
}

/// Number format of the planner's large distance calls: the landmark pairs of a map refresh
/// and the goal column. A step's small batches, training and acting always use `f32`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    /// The trained weights as they are.
    #[default]
    F32,
    /// A bfloat16 copy of the weights and activations (accumulation stays `f32`): about 2.7×
    /// the matrix throughput on CPUs with AVX-512 BF16, at ~0.4% relative rounding per layer.
    /// Where the CPU lacks bfloat16 arithmetic it is emulated and far slower (14× slower than
    /// `f32` on an AVX2-only AMD EPYC, BENCHMARKS.md).
    Bf16,
    /// `Bf16` where this CPU multiplies bfloat16 natively (AVX-512 BF16 on x86-64, the BF16
    /// extension on AArch64), `F32` elsewhere: the fast format on each machine, never the
    /// emulated one. Results then depend on the CPU, as floating point does anyway.
    Auto,
}

impl Precision {
    /// The format this machine computes in: `Auto` resolved, the others as they are.
    pub fn on_this_cpu(self) -> Precision {
        match self {
            Precision::Auto if native_bf16() => Precision::Bf16,
            Precision::Auto => Precision::F32,
            fixed => fixed,
        }
    }
}

/// Whether this CPU has bfloat16 arithmetic (the standard library caches the detection).
fn native_bf16() -> bool {
    #[cfg(target_arch = "x86_64")]
    return std::arch::is_x86_feature_detected!("avx512bf16");
    #[cfg(target_arch = "aarch64")]
    return std::arch::is_aarch64_feature_detected!("bf16");
    #[allow(unreachable_code)]
    false
}

/// Losses of one update.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Losses {
    /// Critic (or Q-network) TD loss.
    pub critic: f64,
    /// Actor loss (DDPG only).
    pub actor: Option<f64>,
}

/// Rows of network input are processed in chunks of this many. Small enough that a chunk's
/// activations (1,024 × 256 floats, 1 MiB a layer) stay in cache: a 400-landmark AntMaze map
/// refresh (160,000 rows) took 3.2 s in chunks of 16,384 and 1.2 s in chunks of 1,024 on one
/// Zen 3 core, with bit-equal values (`cargo test --bench value_chunks`, BENCHMARKS.md).
pub const CHUNK_ROWS: usize = 1_024;

/// What acts over one episode: a learner's policy with whatever it keeps from step to step
/// (HIRO's subgoal in force). Episode policies of the one-level learners keep nothing.
pub trait EpisodePolicy {
    /// The action at the episode's next step, at `obs`.
    fn act(&mut self, obs: &Observation, rng: &mut Rng) -> Result<ActionValue>;

    /// The subgoal point in force at each step so far (`steps · goal_dim`), taken out, for
    /// learners that set subgoals; `None` for the others.
    fn take_subgoals(&mut self) -> Option<Vec<f32>> {
        None
    }
}

/// A learner that draws its own batches from a replay with subgoals (HIRO's and HAC's levels).
pub trait OwnBatches {
    /// One training step on batches of `n` rows drawn from `store` with `rng`; the lowest
    /// level's losses.
    fn train_step(&mut self, store: &crate::replay::ReplayStore, n: usize, rng: &mut Rng) -> Result<Losses>;
}

/// The episode policy of a learner that acts on each step alone.
struct Stateless<'a, A: ?Sized> {
    agent: &'a A,
    explore: bool,
}

impl<A: Agent + ?Sized> EpisodePolicy for Stateless<'_, A> {
    fn act(&mut self, obs: &Observation, rng: &mut Rng) -> Result<ActionValue> {
        Ok(self.agent.act(&obs.obs, &obs.desired_goal, self.explore, rng)?.remove(0))
    }
}

/// What the training loop, the planner and evaluation need from a learner.
pub trait Agent: Send {
    /// Actions for `n` rows of observations and goals (row-major); with `explore` the
    /// exploration policy (noise, ε-random actions) is used, else the greedy one. Non-finite
    /// network outputs are an error ([`Error::Diverged`]), never an action.
    fn act(&self, obs: &[f32], goals: &[f32], explore: bool, rng: &mut Rng) -> Result<Vec<ActionValue>>;

    /// The policy for training episode (or evaluation episode) `episode` towards its desired
    /// goal, exploring with `explore`: each step's [`Agent::act`] for the one-level learners;
    /// the hierarchical ones keep their subgoal (HAC also draws its subgoal tests from the
    /// episode number, so that its batches can tell which segments were tested).
    fn episode_policy(&self, explore: bool, episode: u64) -> Box<dyn EpisodePolicy + '_> {
        let _ = episode;
        Box::new(Stateless { agent: self, explore })
    }

    /// The learner as one that trains on batches it draws itself (HIRO, HAC), if it is one.
    fn own_batches(&mut self) -> Option<&mut dyn OwnBatches> {
        None
    }

    /// One gradient update on a replay batch. Non-finite losses are an error
    /// ([`Error::Diverged`]) and leave the networks as they were before the update.
    fn update(&mut self, batch: &Batch) -> Result<Losses>;

    /// Take in a collected training episode (input statistics, exploration schedule).
    fn observe(&mut self, episode: &Episode);

    /// `V(s, g)` for `n` rows: `max_a Q` (DQN) or `Q(s, π(s, g), g)` (DDPG), chunked, computed
    /// in `precision`.
    fn values(&self, obs: &[f32], goals: &[f32], precision: Precision) -> Result<Vec<f32>>;

    /// The discount factor the values are computed with.
    fn gamma(&self) -> f64;

    /// Save everything needed to continue exactly (networks, optimisers, statistics) in `dir`.
    fn save(&self, dir: &Path) -> Result<()>;

    /// Restore what [`Agent::save`] wrote.
    fn load(&mut self, dir: &Path) -> Result<()>;
}

/// File names of an agent's part of a checkpoint folder.
const TENSORS_FILE: &str = "agent.pt";
const STATE_FILE: &str = "agent.json";

/// Write an agent's tensors and its non-tensor state into checkpoint folder `dir`.
fn save_parts<T: serde::Serialize>(
    dir: &Path,
    tensors: &std::collections::BTreeMap<String, tch::Tensor>,
    state: &T,
) -> Result<()> {
    tensors::save(tensors, &dir.join(TENSORS_FILE))?;
    let path = dir.join(STATE_FILE);
    let json = serde_json::to_string(state)
        .map_err(|e| Error::caused(format!("cannot write {}", path.display()), e))?;
    std::fs::write(&path, json).map_err(|e| Error::io(&path, e))
}

/// Read what [`save_parts`] wrote; errors name the file.
fn load_parts<T: serde::de::DeserializeOwned>(
    dir: &Path,
) -> Result<(std::collections::BTreeMap<String, tch::Tensor>, T)> {
    let tensors = tensors::load(&dir.join(TENSORS_FILE))?;
    let path = dir.join(STATE_FILE);
    let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
    let state =
        serde_json::from_str(&text).map_err(|e| Error::table(&path, format!("not an agent state: {e}")))?;
    Ok((tensors, state))
}

/// `Ok(values)` when all are finite, else an [`Error::Diverged`] naming `what`.
fn finite(values: Vec<f32>, what: &str) -> Result<Vec<f32>> {
    match values.iter().find(|v| !v.is_finite()) {
        None => Ok(values),
        Some(v) => Err(Error::Diverged(format!("{what} produced {v}"))),
    }
}

/// The TD target `r + γ·q_next` of both learners, clamped to `[−1/(1−γ), 0]` (the value range
/// of rewards in `[−1, 0]`) when `clip`.
fn td_target(reward: Tensor, q_next: Tensor, gamma: f64, clip: bool) -> Tensor {
    let y = reward + q_next * gamma;
    if clip { y.clamp(-1.0 / (1.0 - gamma), 0.0) } else { y }
}

/// The value of `loss`, or [`Error::Diverged`] naming `what` when it is not finite; checked
/// before the optimiser steps, so a failed update changes nothing.
fn finite_loss(what: &str, loss: &Tensor) -> Result<f64> {
    let v = loss.double_value(&[]);
    if v.is_finite() {
        Ok(v)
    } else {
        Err(Error::Diverged(format!("{what} loss is {v}; stopping before the update")))
    }
}

/// Count one update and, every `every` updates, move each `(target, online)` pair of networks
/// towards the online one by `polyak`.
fn count_update(updates: &mut u64, every: u32, polyak: f64, pairs: &[(&nn::VarStore, &nn::VarStore)]) {
    *updates += 1;
    if updates.is_multiple_of(u64::from(every)) {
        for (target, online) in pairs {
            tensors::polyak(target, online, polyak);
        }
    }
}

/// Parse `cpu`, `cuda` or `cuda:N`; CUDA must be usable in this process.
pub fn parse_device(name: &str) -> Result<Device> {
    let device = match name {
        "cpu" => return Ok(Device::Cpu),
        "cuda" => Device::Cuda(0),
        other => match other.strip_prefix("cuda:").and_then(|n| n.parse::<usize>().ok()) {
            Some(i) => Device::Cuda(i),
            None => return Err(Error::input(format!("unknown device `{name}` (cpu, cuda or cuda:N)"))),
        },
    };
    load_cuda();
    if !tch::Cuda::is_available() {
        return Err(Error::input(format!(
            "device `{name}` asked for, but libtorch sees no CUDA device (install the CUDA build with \
             `GPU=1 make setup`, or on a machine with its own torch set LANDMARK_LIBTORCH_CUDA to its \
             lib/libtorch_cuda.so)"
        )));
    }
    let Device::Cuda(i) = device else { unreachable!("only CUDA devices reach here") };
    if i >= tch::Cuda::device_count() as usize {
        return Err(Error::input(format!(
            "device `{name}`: only {} CUDA devices",
            tch::Cuda::device_count()
        )));
    }
    Ok(device)
}

/// Load libtorch's CUDA backend. The linker drops `libtorch_cuda.so` from our binaries because
/// no symbol of it is referenced directly, so it is opened at run time; once loaded it
/// registers itself with libtorch and CUDA tensors work.
fn load_cuda() {
    let candidates = [
        std::env::var("LANDMARK_LIBTORCH_CUDA").ok(),
        option_env!("LANDMARK_LIBTORCH_LIB").map(|d| format!("{d}/libtorch_cuda.so")),
        Some("libtorch_cuda.so".to_string()),
    ];
    for path in candidates.into_iter().flatten() {
        let Ok(c) = std::ffi::CString::new(path) else { continue };
        // SAFETY: dlopen with a valid C string; the handle is deliberately never closed.
        let handle = unsafe { libc::dlopen(c.as_ptr(), libc::RTLD_NOW | libc::RTLD_GLOBAL) };
        if !handle.is_null() {
            return;
        }
    }
}

/// Turn values into the planner's distances, in place, by `kind` (see [`DistanceKind`]):
/// steps under `discount-inverse`, `−V` under `neg-v`. Positive values count as 0.
/// `discount-inverse` clamps to the sparse value floor `−1/(1−γ)` first, where a goal is
/// infinitely far; `neg-v` has no floor, since a dense value goes below it.
pub fn values_to_distances(values: &mut [f32], gamma: f64, kind: DistanceKind) {
    let floor = -1.0 / (1.0 - gamma);
    for v in values.iter_mut() {
        let x = (*v as f64).min(0.0);
        *v = match kind {
            DistanceKind::NegV => -x,
            DistanceKind::DiscountInverse => {
                let inner = 1.0 + (1.0 - gamma) * x.max(floor);
                // Within rounding of the floor counts as the floor: 1 − γ is inexact in binary.
                if inner <= 4.0 * f64::EPSILON { f64::INFINITY } else { inner.ln() / gamma.ln() }
            }
        } as f32;
    }
}

/// Batched distance estimates `d(s, g)` from a learner's values computed in `precision`;
/// non-finite values (a diverged network) are an error.
pub fn distances(
    agent: &dyn Agent,
    obs: &[f32],
    goals: &[f32],
    kind: DistanceKind,
    precision: Precision,
) -> Result<Vec<f32>> {
    let mut v = finite(agent.values(obs, goals, precision)?, "the value network")?;
    values_to_distances(&mut v, agent.gamma(), kind);
    Ok(v)
}

/// Which learner to build, with its settings (an experiment config's
/// `ExperimentConfig::learner`).
#[derive(Clone, Copy, Debug)]
pub enum LearnerConfig<'a> {
    /// HER-DDPG with its `[ddpg]` settings.
    Ddpg(&'a DdpgConfig),
    /// HER-DQN with its `[dqn]` settings.
    Dqn(&'a DqnConfig),
    /// HIRO with its `[hiro]` settings.
    Hiro(&'a HiroConfig),
    /// HAC with its `[hac]` settings.
    Hac(&'a HacConfig),
}

/// Build `learner` for an env with `spec`, discounting by `gamma`, on `device`. Network
/// weights are initialised from `seed` (libtorch's generator, seeded here).
pub fn build(
    learner: LearnerConfig<'_>,
    spec: &EnvSpec,
    gamma: f64,
    device: Device,
    seed: u64,
) -> Result<Box<dyn Agent>> {
    // libtorch's generator is process-wide: hold the lock from seeding to the last initialised
    // weight, so learners built on other threads at the same time cannot interleave draws.
    static INIT: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _guard = INIT.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    tch::manual_seed(seed as i64);
    match learner {
        LearnerConfig::Ddpg(cfg) => Ok(Box::new(ddpg::Ddpg::new(cfg, spec, gamma, device)?.seeded(seed))),
        LearnerConfig::Dqn(cfg) => Ok(Box::new(dqn::Dqn::new(cfg, spec, gamma, device)?)),
        LearnerConfig::Hiro(cfg) => Ok(Box::new(Hiro::new(cfg, spec, gamma, device, seed)?)),
        LearnerConfig::Hac(cfg) => Ok(Box::new(Hac::new(cfg, spec, gamma, device, seed)?)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_precision_resolves_to_a_format_this_cpu_has() {
        assert_eq!(Precision::F32.on_this_cpu(), Precision::F32);
        assert_eq!(Precision::Bf16.on_this_cpu(), Precision::Bf16);
        assert_ne!(Precision::Auto.on_this_cpu(), Precision::Auto);
        // Linux names the same CPU flags (avx512_bf16 on x86-64, bf16 on AArch64).
        if let Ok(flags) = std::fs::read_to_string("/proc/cpuinfo") {
            let native = flags.split_whitespace().any(|f| f == "avx512_bf16" || f == "bf16");
            let want = if native { Precision::Bf16 } else { Precision::F32 };
            assert_eq!(Precision::Auto.on_this_cpu(), want, "cpuinfo says native bf16: {native}");
        }
        #[derive(Deserialize)]
        struct Key {
            precision: Precision,
        }
        let key: Key = toml::from_str("precision = \"auto\"").unwrap();
        assert_eq!(key.precision, Precision::Auto);
    }

    #[test]
    fn distance_conversions_match_the_closed_forms() {
        let gamma: f64 = 0.9;
        // A −1 stream of k steps has value −(1 − γᵏ)/(1 − γ).
        let v = |k: i32| (-(1.0 - gamma.powi(k)) / (1.0 - gamma)) as f32;
        let mut values = vec![0.0, v(1), v(5), v(20), -10.0, -3.0, 2.0];
        let mut neg = values.clone();
        values_to_distances(&mut values, gamma, DistanceKind::DiscountInverse);
        for (got, k) in values.iter().zip([0.0, 1.0, 5.0, 20.0]) {
            assert!((got - k).abs() < 1e-3, "{got} vs {k}");
        }
        assert!(values[4].is_infinite(), "the value floor is infinitely far");
        assert_eq!(values[6], 0.0, "positive values clamp to 0");
        values_to_distances(&mut neg, gamma, DistanceKind::NegV);
        assert_eq!(neg[5], 3.0);
        assert_eq!(neg[4], 10.0);
        let mut dense = vec![-250.0f32];
        values_to_distances(&mut dense, gamma, DistanceKind::NegV);
        assert_eq!(dense[0], 250.0, "a dense value below the sparse floor keeps its size");
        assert_eq!(neg[6], 0.0);
    }

    #[test]
    fn unknown_devices_are_rejected() {
        assert!(matches!(parse_device("cpu"), Ok(Device::Cpu)));
        assert!(matches!(parse_device("tpu"), Err(Error::Input(_))));
        assert!(matches!(parse_device("cuda:x"), Err(Error::Input(_))));
    }
}
