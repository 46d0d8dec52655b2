//! The `train` stage: rollouts in train mode → replay shards → HER updates → periodic
//! evaluation → `metrics.parquet`, with atomic checkpoints and exact resume.
//!
//! Every random draw comes from a stream derived from the run's seed and a counter (episode
//! number, evaluation index), never from a long-lived generator. A checkpoint therefore only
//! needs the counters to restore every RNG, and a resumed run replays the same draws.
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use indicatif::ProgressBar;
use rand::Rng as _;

use crate::agent::{Agent, DistanceKind, Precision, distances};
use crate::config::{ExperimentConfig, MAX_EVAL_EPISODES};
use crate::env::{self, GoalEnv, Mode};
use crate::error::{Error, Result};
use crate::eval::accuracy::{Accuracy, distance_accuracy};
use crate::eval::planned::{PlanTimings, PlannedActing, mixed_policy, ms, planned_outcome, planned_policy};
use crate::eval::{Outcome, run_until_success, success_rate};
use crate::map::PlanMix;
use crate::map::planner::{Planner, build_map};
use crate::map::tables;
use crate::metrics::{self, MetricsLog, Phase};
use crate::replay::{self, Episode, HerSampler, ReplaySpec, ReplayStore, ReplayWriter};
use crate::rng::{Rng, rng};
use crate::rollout::run_episode;
use crate::run::lock::{Access, RunLock};
use crate::run::{
    self, METRICS_FILE, Progress, TRAINER_FILE, checkpoint_dir, checkpoints, load_agent, push_warm_start,
    read_progress,
};

/// RNG stream families (high bits), combined with a counter in the low bits.
const STREAM_TRAIN: u64 = 1 << 60;
const STREAM_SAMPLE: u64 = 2 << 60;
const STREAM_EVAL_TEST: u64 = 3 << 60;
const STREAM_EVAL_TRAIN: u64 = 4 << 60;
const STREAM_PLAN: u64 = 5 << 60;
const STREAM_MAP: u64 = 6 << 60;
const STREAM_EVAL_MAP: u64 = 7 << 60;
// 8 and 9 are build-map's and evaluate's; 10 is ablate's.
const STREAM_ACCURACY: u64 = 11 << 60;
const STREAM_SELF_VALUE: u64 = 12 << 60;

/// The RNG of episode `i` of the evaluation after training episode `episode`, in stream family
/// `family`. Keyed by the episode, successive evaluations draw other reset noise and other
/// train-mode pairs instead of replaying the same few episodes on a changing agent; the planned
/// and the plain test episode `i` of one evaluation share it, so they start alike.
fn eval_rng(seed: u64, family: u64, episode: u64, i: u64) -> Rng {
    rng(seed, eval_stream(family, episode, i))
}

/// Stream `i` of `family` at the evaluation after training episode `episode` (episodes and maps).
fn eval_stream(family: u64, episode: u64, i: u64) -> u64 {
    // The config bounds `i` (`MAX_EVAL_EPISODES`, the low 16 bits); 2^44 episodes are out of reach.
    debug_assert!(i < u64::from(MAX_EVAL_EPISODES) && episode < 1 << 44);
    family | (episode << 16) | i
}

/// Goals × states per goal of the distance-accuracy pairs measured at each evaluation.
const ACCURACY_PAIRS: (usize, usize) = (20, 10);

/// Replay states whose value of their own achieved goal each evaluation measures.
const SELF_VALUE_STATES: usize = 256;

/// What a finished training reports.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainSummary {
    /// Final counters.
    pub progress: Progress,
    /// Test-mode success rate at the run's last evaluation (`None` before its first).
    pub success_rate: Option<f64>,
    /// Train-mode success rate (deterministic policy) at the run's last evaluation.
    pub success_rate_train_mode: Option<f64>,
}

/// Where a trainer's wall-clock time went since it was opened, in seconds. Training episodes
/// split into env stepping (`physics`, with the episode's bookkeeping), the learner's action
/// calls (`policy`) and the planner (map refreshes, goal columns, per-step routes); then HER
/// batch sampling, gradient updates, evaluations (every evaluation episode and its maps) and
/// checkpoints (replay shards, weights, metrics).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepTimes {
    /// Env steps and episode bookkeeping in training episodes.
    pub physics: f64,
    /// Learner action calls in training episodes.
    pub policy: f64,
    /// Planner work for training episodes: refreshes, goal columns and subgoal searches.
    pub planner: f64,
    /// Drawing relabelled batches from the replay.
    pub sampling: f64,
    /// Gradient updates.
    pub update: f64,
    /// Evaluations.
    pub evaluation: f64,
    /// Checkpoints.
    pub checkpoint: f64,
}

impl StepTimes {
    /// The parts by name, in display order.
    pub fn parts(&self) -> [(&'static str, f64); 7] {
        [
            ("physics", self.physics),
            ("policy", self.policy),
            ("planner", self.planner),
            ("sampling", self.sampling),
            ("update", self.update),
            ("evaluation", self.evaluation),
            ("checkpoint", self.checkpoint),
        ]
    }

    /// All parts together.
    pub fn total(&self) -> f64 {
        self.parts().iter().map(|(_, s)| s).sum()
    }
}

impl std::fmt::Display for StepTimes {
    /// `physics 12.0 s (31%), policy …`
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let total = self.total().max(f64::MIN_POSITIVE);
        let parts: Vec<String> =
            self.parts().iter().map(|(n, s)| format!("{n} {s:.1} s ({:.0}%)", 100.0 * s / total)).collect();
        f.write_str(&parts.join(", "))
    }
}

/// Test-mode and train-mode success of the last evaluation recorded in `log`.
fn last_evaluation(log: &MetricsLog) -> Option<(f64, f64)> {
    let last = |metric| log.series(Phase::Eval, metric).last().copied();
    match (last(metrics::SUCCESS_RATE), last(metrics::SUCCESS_RATE_TRAIN_MODE)) {
        (Some((a, test)), Some((b, train))) if a == b => Some((test, train)),
        _ => None,
    }
}

/// A training run in progress.
pub struct Trainer {
    config: ExperimentConfig,
    run: PathBuf,
    env: Box<dyn GoalEnv>,
    agent: Box<dyn Agent>,
    store: ReplayStore,
    sampler: HerSampler,
    writer: ReplayWriter,
    pending: Vec<Episode>,
    metrics: MetricsLog,
    progress: Progress,
    /// Test-mode and train-mode success of the run's last evaluation, from its metrics on
    /// resume, so a finished run reopened reports what it measured.
    last_eval: Option<(f64, f64)>,
    /// Mean critic and actor losses over the last evaluation window.
    last_losses: (f64, f64),
    /// The exploration planner and the episode its map was built at.
    planner: Option<(Planner, u64)>,
    /// Set from outside (a signal handler) to stop at the next episode boundary.
    stop: Option<Arc<AtomicBool>>,
    /// The episode of the run's latest checkpoint, if it has one.
    checkpointed: Option<u64>,
    /// Planner timings since the last evaluation: (refresh ms, per-goal ms, per-step ms) sums
    /// and counts.
    timings: PlanTimings,
    /// Where the time went since the trainer was opened.
    times: StepTimes,
    /// The run folder is ours while the trainer lives.
    _lock: RunLock,
}

fn mean((sum, n): (f64, u64)) -> f64 {
    if n > 0 { sum / n as f64 } else { f64::NAN }
}

fn secs(t: Instant) -> f64 {
    t.elapsed().as_secs_f64()
}

/// `f()`, adding its wall-clock seconds to `total`.
fn timed<T>(total: &mut f64, f: impl FnOnce() -> T) -> T {
    let t = Instant::now();
    let out = f();
    *total += secs(t);
    out
}

impl Trainer {
    /// Start a new run in `run` (which must not hold one), or with `resume` continue the run
    /// there from its latest checkpoint (from zero when it stopped before its first one). A fresh run saves the resolved config as `config.toml`;
    /// a resumed run uses the saved one, and `config` must equal it.
    pub fn open(config: &ExperimentConfig, run: &Path, resume: bool) -> Result<Trainer> {
        crate::run::set_threads(config.train.threads);
        let env = env::make(&config.env, &config.env_config)?;
        let spec = ReplaySpec::from_env(env.spec()).with_subgoals(config.algo.is_hierarchical());
        let mut store = ReplayStore::new(spec.clone(), config.train.replay_capacity)?;
        push_warm_start(&mut store, config, env.as_ref())?;
        let replay_dir = replay::replay_dir(run);
        let (lock, progress, ckpt, metrics) = if resume {
            let saved = ExperimentConfig::load_resolved(run)?;
            // The budget alone may change: nothing before the last episode depends on it, so a
            // run extended from 1,000 to 4,000 episodes equals one trained to 4,000 throughout.
            let mut same_budget = saved.clone();
            same_budget.train.episodes = config.train.episodes;
            if &same_budget != config {
                return Err(Error::input(format!(
                    "the config differs from the one {} was started with ({}) in {}; resume with the same config",
                    run.display(),
                    run.join("config.toml").display(),
                    config
                        .differing_keys(&saved)
                        .iter()
                        .map(|k| format!("`{k}`"))
                        .collect::<Vec<_>>()
                        .join(", ")
                )));
            }
            // Before anything is removed: another writer may be using these shards.
            let lock = RunLock::acquire(run, "train", Access::Exclusive)?;
            if saved.train.episodes != config.train.episodes {
                config.note_budget_change(run, saved.train.episodes)?;
                tracing::info!("train.episodes {} → {}", saved.train.episodes, config.train.episodes);
            }
            let (progress, ckpt, metrics) = match checkpoints(run)?.pop() {
                Some((_, ckpt)) => {
                    let metrics = MetricsLog::read(&ckpt.join(METRICS_FILE))?;
                    (read_progress(&ckpt)?, Some(ckpt), metrics)
                }
                // Stopped before its first checkpoint: nothing of it is kept, so it starts over
                // from zero, which is exactly what an uninterrupted run did.
                None => (Progress::default(), None, MetricsLog::new(&config.env)),
            };
            // Shards written after the checkpoint are dropped: the resumed run regenerates them.
            for (index, path) in replay::list_shards(&replay_dir)? {
                if index >= progress.replay_shards {
                    std::fs::remove_file(&path).map_err(|e| Error::io(&path, e))?;
                }
            }
            (lock, progress, ckpt, metrics)
        } else {
            let lock = RunLock::acquire(run, "train", Access::Exclusive)?;
            if run.join("config.toml").exists() || !checkpoints(run)?.is_empty() {
                return Err(Error::input(format!(
                    "{} already holds a run; pass --resume to continue it or choose another --out",
                    run.display()
                )));
            }
            if !replay::list_shards(&replay_dir)?.is_empty() {
                return Err(Error::input(format!(
                    "{} already holds a replay; use it with `train.warm_start` from another run folder",
                    run.display()
                )));
            }
            config.save_resolved(run)?;
            (lock, Progress::default(), None, MetricsLog::new(&config.env))
        };
        if progress.replay_shards > 0 {
            let (own_spec, episodes) = replay::read_replay(&replay_dir)?;
            own_spec.check_matches(&spec)?;
            for e in episodes {
                store.push(e)?;
            }
        }
        let agent = load_agent(config, env.as_ref(), ckpt.as_deref())?;
        if config.planner.enabled && config.planner.precision == Precision::Auto {
            // Which format `auto` took decides the refresh cost and its numerics on this CPU.
            tracing::info!("planner.precision auto: {:?} on this CPU", Precision::Auto.on_this_cpu());
        }
        Ok(Trainer {
            config: config.clone(),
            run: run.to_path_buf(),
            env,
            agent,
            store,
            sampler: HerSampler::new(config.her.clone())?,
            writer: ReplayWriter::open(&replay_dir, spec)?,
            pending: Vec::new(),
            last_eval: last_evaluation(&metrics),
            metrics,
            checkpointed: ckpt.is_some().then_some(progress.episode),
            progress,
            last_losses: (f64::NAN, f64::NAN),
            planner: None,
            stop: None,
            timings: PlanTimings::default(),
            times: StepTimes::default(),
            _lock: lock,
        })
    }

    /// The counters so far.
    pub fn progress(&self) -> &Progress {
        &self.progress
    }

    /// The learner.
    pub fn agent(&self) -> &dyn Agent {
        self.agent.as_ref()
    }

    /// The learner, mutably (tests poison it to check the non-finite path).
    pub fn agent_mut(&mut self) -> &mut dyn Agent {
        self.agent.as_mut()
    }

    /// The replay in memory.
    pub fn store(&self) -> &ReplayStore {
        &self.store
    }

    /// Where the wall-clock time went since the trainer was opened.
    pub fn step_times(&self) -> &StepTimes {
        &self.times
    }

    /// Stop [`Trainer::run`] once `flag` is set: after the episode under way, with a
    /// checkpoint there, so `--resume` loses nothing.
    pub fn stop_on(&mut self, flag: Arc<AtomicBool>) {
        self.stop = Some(flag);
    }

    /// Train until `config.train.episodes` episodes are done, or `stop_after` more episodes
    /// (for tests that interrupt a run), or the flag of [`Trainer::stop_on`] is set: then the
    /// trainer checkpoints at the episode boundary and returns [`Error::Interrupted`].
    /// `progress` counts episodes.
    pub fn run(&mut self, stop_after: Option<u64>, bar: &ProgressBar) -> Result<TrainSummary> {
        let total = self.config.train.episodes;
        let until = stop_after.map_or(total, |n| (self.progress.episode + n).min(total));
        bar.set_length(total);
        bar.set_position(self.progress.episode);
        let started = Instant::now();
        let wall_before = self.progress.wall_s;
        while self.progress.episode < until {
            if self.stop.as_ref().is_some_and(|f| f.load(Ordering::SeqCst)) {
                return Err(self.interrupt());
            }
            self.train_episode()?;
            self.progress.wall_s = wall_before + started.elapsed().as_secs_f64();
            let e = self.progress.episode;
            if e.is_multiple_of(self.config.train.eval_every) || e == total {
                let t = Instant::now();
                self.evaluate()?;
                self.times.evaluation += secs(t);
                let (test, train) = self.last_eval.unwrap_or((f64::NAN, f64::NAN));
                bar.set_message(format!(
                    "steps {} test {test:.2} train-mode {train:.2} critic {:.3} actor {:.3}",
                    self.progress.env_steps, self.last_losses.0, self.last_losses.1
                ));
            }
            if e.is_multiple_of(self.config.train.checkpoint_every) || e == total {
                let t = Instant::now();
                self.checkpoint()?;
                self.times.checkpoint += secs(t);
            }
            bar.inc(1);
        }
        if self.progress.episode == total {
            bar.finish_and_clear();
        }
        Ok(TrainSummary {
            progress: self.progress.clone(),
            success_rate: self.last_eval.map(|e| e.0),
            success_rate_train_mode: self.last_eval.map(|e| e.1),
        })
    }

    /// Checkpoint at this episode unless there is one (or nothing to keep), and say how to
    /// go on.
    fn interrupt(&mut self) -> Error {
        let e = self.progress.episode;
        if e > 0
            && self.checkpointed != Some(e)
            && let Err(err) = self.checkpoint()
        {
            return err;
        }
        Error::Interrupted(format!(
            "stopped on request after episode {e} ({} env steps); its checkpoint is in {}, continue with `--resume`",
            self.progress.env_steps,
            self.run.display()
        ))
    }

    fn train_episode(&mut self) -> Result<()> {
        let id = self.progress.episode;
        let cfg = &self.config.planner;
        let per_step = cfg.mix == PlanMix::Step;
        let plan = cfg.enabled
            && id >= cfg.warmup_episodes
            && (per_step || rng(self.config.train.seed, STREAM_PLAN | id).random_bool(cfg.plan_prob));
        let plan_prob = cfg.plan_prob;
        if plan {
            let t = Instant::now();
            self.refresh_planner(id)?;
            self.times.planner += secs(t);
        }
        let mut r = rng(self.config.train.seed, STREAM_TRAIN | id);
        let agent = self.agent.as_ref();
        let env_ptr: &mut dyn GoalEnv = self.env.as_mut();
        let (started, before) = (Instant::now(), self.timings.clone());
        // Time inside the policy: the planner's share of it is in `timings`.
        let mut acting = 0.0;
        let episode = match self.planner.as_mut().filter(|_| plan) {
            Some((planner, _)) if per_step => {
                let mut policy = mixed_policy(agent, planner, plan_prob, &mut self.timings);
                run_episode(env_ptr, Mode::Train, id, &mut r, |obs, r| timed(&mut acting, || policy(obs, r)))
            }
            Some((planner, _)) => {
                let mut policy = planned_policy(agent, planner, PlannedActing::Explore, &mut self.timings);
                run_episode(env_ptr, Mode::Train, id, &mut r, |obs, r| timed(&mut acting, || policy(obs, r)))
            }
            None => {
                let mut policy = agent.episode_policy(true, id);
                run_episode(env_ptr, Mode::Train, id, &mut r, |obs, r| {
                    timed(&mut acting, || policy.act(obs, r))
                })
                .map(|mut episode| {
                    episode.subgoals = policy.take_subgoals();
                    episode
                })
            }
        }
        .map_err(|e| self.stopped(e))?;
        let planning = (self.timings.goal.0 - before.goal.0 + self.timings.step.0 - before.step.0) / 1e3;
        self.times.physics += secs(started) - acting;
        self.times.policy += acting - planning;
        self.times.planner += planning;
        self.agent.observe(&episode);
        self.progress.env_steps += episode.len() as u64;
        self.progress.window.episodes += 1;
        self.progress.window.successes += u64::from(episode.is_success.iter().any(|s| *s));
        let moved = self.env.goal_distance(episode.achieved_goal(0), episode.achieved_goal(episode.len()));
        self.progress.window.displacement.0 += f64::from(moved);
        self.progress.window.displacement.1 += 1;
        self.store.push(episode.clone())?;
        self.pending.push(episode);
        self.progress.episode += 1;

        if self.progress.episode > self.config.train.warmup_episodes {
            let mut r = rng(self.config.train.seed, STREAM_SAMPLE | self.progress.episode);
            for _ in 0..self.config.train.updates_per_episode {
                let n = self.config.train.batch_size;
                let losses = match self.agent.own_batches() {
                    // HIRO and HAC draw their levels' batches themselves: that counts as update time.
                    Some(own) => timed(&mut self.times.update, || own.train_step(&self.store, n, &mut r)),
                    None => {
                        let t = Instant::now();
                        let batch = self.sampler.sample(&self.store, self.env.as_ref(), n, &mut r)?;
                        self.times.sampling += secs(t);
                        timed(&mut self.times.update, || self.agent.update(&batch))
                    }
                }
                .map_err(|e| self.stopped(e))?;
                self.progress.window.critic.0 += losses.critic;
                self.progress.window.critic.1 += 1;
                if let Some(a) = losses.actor {
                    self.progress.window.actor.0 += a;
                    self.progress.window.actor.1 += 1;
                }
                self.progress.updates += 1;
            }
        }
        Ok(())
    }

    /// Rebuild the exploration map when it is missing or `refresh_every` episodes old.
    fn refresh_planner(&mut self, episode: u64) -> Result<()> {
        let every = self.config.planner.refresh_every;
        if self.planner.as_ref().is_some_and(|(_, built)| episode < built + every) {
            return Ok(());
        }
        self.planner = Some((self.fresh_planner(STREAM_MAP | episode)?, episode));
        Ok(())
    }

    /// A planner over a map of the whole replay built now from RNG stream `stream`, timed.
    fn fresh_planner(&mut self, stream: u64) -> Result<Planner> {
        let mut r = rng(self.config.train.seed, stream);
        let t = Instant::now();
        let metric = self.env.goal_metric();
        let map = build_map(
            &self.store,
            self.agent.as_ref(),
            &self.config.planner,
            self.config.distance,
            &metric,
            &mut r,
        )
        .map_err(|e| self.stopped(e))?;
        self.timings.refresh.0 += ms(t);
        self.timings.refresh.1 += 1;
        Ok(Planner::new(map, &self.config.planner, self.config.distance, metric, self.env.spec().delta))
    }

    /// Say where the last good state is when training has to stop.
    fn stopped(&self, e: Error) -> Error {
        let last = checkpoints(&self.run).ok().and_then(|mut c| c.pop());
        let kept = match last {
            Some((_, dir)) => format!("the last good checkpoint is {}", dir.display()),
            None => "no checkpoint was written yet".to_string(),
        };
        match e {
            Error::Diverged(m) => {
                Error::Diverged(format!("{m} (episode {}); training stopped, {kept}", self.progress.episode))
            }
            other => other,
        }
    }

    /// Deterministic-policy episodes in test mode and in train mode; records the metrics.
    fn evaluate(&mut self) -> Result<()> {
        let n = self.config.train.eval_episodes as u64;
        let test = self.eval_episodes(Mode::Test, STREAM_EVAL_TEST, n)?;
        let train = self.eval_episodes(Mode::Train, STREAM_EVAL_TRAIN, n)?;
        let (planned, accuracy) = match self.config.planner.enabled {
            true => {
                let (outcomes, accuracy) = self.eval_planned(n)?;
                (Some(outcomes), accuracy)
            }
            false => (None, None),
        };
        let w = std::mem::take(&mut self.progress.window);
        let p = &self.progress;
        let row = |m: &mut MetricsLog, phase, name: &str, value: f64| {
            m.record(p.env_steps, p.episode, p.wall_s, phase, name, value);
        };
        if let Some(a) = accuracy {
            row(&mut self.metrics, Phase::Eval, metrics::MDE_NETWORK, a.mde_network);
            row(&mut self.metrics, Phase::Eval, metrics::MAX_DISTANCE_NETWORK, a.max_distance_network);
            if let (Some(mde), Some(max)) = (a.mde, a.max_distance) {
                row(&mut self.metrics, Phase::Eval, metrics::MDE, mde);
                row(&mut self.metrics, Phase::Eval, metrics::MAX_DISTANCE, max);
            }
        }
        let self_value = self.self_value()?;
        row(&mut self.metrics, Phase::Eval, metrics::SELF_VALUE, self_value);
        let (plain_rate, train_rate) = (success_rate(&test), success_rate(&train));
        let test_rate = planned.as_deref().map_or(plain_rate, success_rate);
        row(&mut self.metrics, Phase::Eval, metrics::SUCCESS_RATE, test_rate);
        row(&mut self.metrics, Phase::Eval, metrics::SUCCESS_RATE_NO_PLANNER, plain_rate);
        row(&mut self.metrics, Phase::Eval, metrics::SUCCESS_RATE_TRAIN_MODE, train_rate);
        if w.episodes > 0 {
            row(
                &mut self.metrics,
                Phase::Train,
                metrics::SUCCESS_RATE,
                w.successes as f64 / w.episodes as f64,
            );
        }
        if w.displacement.1 > 0 {
            row(&mut self.metrics, Phase::Train, metrics::GOAL_DISPLACEMENT, mean(w.displacement));
        }
        if w.critic.1 > 0 {
            row(&mut self.metrics, Phase::Train, metrics::CRITIC_LOSS, w.critic.0 / w.critic.1 as f64);
        }
        if w.actor.1 > 0 {
            row(&mut self.metrics, Phase::Train, metrics::ACTOR_LOSS, w.actor.0 / w.actor.1 as f64);
        }
        self.last_losses = (mean(w.critic), mean(w.actor));
        let t = std::mem::take(&mut self.timings);
        for (name, v) in [
            (metrics::PLANNER_REFRESH_MS, t.refresh),
            (metrics::PLANNER_GOAL_MS, t.goal),
            (metrics::PLANNER_STEP_MS, t.step),
        ] {
            if v.1 > 0 {
                row(&mut self.metrics, Phase::Map, name, mean(v));
            }
        }
        self.last_eval = Some((test_rate, train_rate));
        tracing::info!(
            episode = p.episode,
            env_steps = p.env_steps,
            "eval: test success {test_rate:.2}, train-mode success {train_rate:.2}, \
             own-goal −V {self_value:.1}"
        );
        Ok(())
    }

    /// Mean `−V(s, ag(s))` over [`SELF_VALUE_STATES`] replay states ([`metrics::SELF_VALUE`]);
    /// the draw has its own stream, keyed by the episode.
    fn self_value(&self) -> Result<f64> {
        let mut r = rng(self.config.train.seed, STREAM_SELF_VALUE | self.progress.episode);
        let (mut obs, mut goals) = (Vec::new(), Vec::new());
        for _ in 0..SELF_VALUE_STATES {
            let (e, t) = self.store.sample_index(&mut r);
            let ep = self.store.episode(e);
            obs.extend_from_slice(ep.obs(t));
            goals.extend_from_slice(ep.achieved_goal(t));
        }
        let d = distances(self.agent.as_ref(), &obs, &goals, DistanceKind::NegV, Precision::F32)
            .map_err(|e| self.stopped(e))?;
        Ok(d.iter().map(|&x| f64::from(x)).sum::<f64>() / d.len() as f64)
    }

    /// Test-mode episodes driven by planners over maps built now from the whole replay (the
    /// episodes spread evenly over `planner.eval_maps` maps), and, where the env has an oracle,
    /// the last planner's and the network's distance accuracy.
    fn eval_planned(&mut self, n: u64) -> Result<(Vec<Outcome>, Option<Accuracy>)> {
        // Map j serves episodes ⌈j·n/maps⌉ ..< ⌈(j+1)·n/maps⌉ (n ≥ 1: the config asks for it).
        let maps = u64::from(self.config.planner.eval_maps).min(n);
        let escape = self.config.train.escape_stuck;
        let mut out = Vec::new();
        let mut last = None;
        for j in 0..maps {
            let mut planner = self.fresh_planner(eval_stream(STREAM_EVAL_MAP, self.progress.episode, j))?;
            for i in (j * n).div_ceil(maps)..((j + 1) * n).div_ceil(maps) {
                let mut r = eval_rng(self.config.train.seed, STREAM_EVAL_TEST, self.progress.episode, i);
                let agent = self.agent.as_ref();
                let o = planned_outcome(
                    self.env.as_mut(),
                    &mut r,
                    escape,
                    agent,
                    &mut planner,
                    &mut self.timings,
                );
                out.push(o.map_err(|e| self.stopped(e))?);
            }
            last = Some(planner);
        }
        let mut planner = last.expect("eval_episodes and eval_maps are at least 1");
        let agent = self.agent.as_ref();
        let episode = self.progress.episode;
        if episode.is_multiple_of(self.config.train.checkpoint_every) {
            let dir = run::stage_map_dir(&self.run, episode);
            let from = self.progress.map_checkpoint();
            tables::write_map(&dir, &self.config.env, planner.map(), &self.config.planner, from)?;
        }
        let accuracy = match self.env.oracle() {
            Some(oracle) if oracle.counts_steps() => {
                let mut r = rng(self.config.train.seed, STREAM_ACCURACY | self.progress.episode);
                let (goals, per_goal) = ACCURACY_PAIRS;
                let kind = self.config.distance;
                distance_accuracy(&mut planner, agent, &self.store, oracle, kind, goals, per_goal, &mut r)
                    .map_err(|e| self.stopped(e))?
            }
            _ => None,
        };
        Ok((out, accuracy))
    }

    fn eval_episodes(&mut self, mode: Mode, stream: u64, n: u64) -> Result<Vec<Outcome>> {
        let (agent, escape) = (self.agent.as_ref(), self.config.train.escape_stuck);
        (0..n)
            .map(|i| {
                let mut r = eval_rng(self.config.train.seed, stream, self.progress.episode, i);
                let mut policy = agent.episode_policy(false, i);
                run_until_success(self.env.as_mut(), mode, &mut r, escape, |obs, r| policy.act(obs, r))
            })
            .collect::<Result<_>>()
            .map_err(|e| self.stopped(e))
    }

    /// Flush the pending episodes as a shard, then write the checkpoint folder atomically
    /// (`ckpt-N.tmp` renamed to `ckpt-N`), then the run's metrics table; old checkpoints
    /// beyond `keep_checkpoints` are removed, except those at multiples of `keep_every`.
    fn checkpoint(&mut self) -> Result<()> {
        self.writer.write(&self.pending)?;
        self.pending.clear();
        self.progress.replay_shards = self.writer.next_index();
        let dir = checkpoint_dir(&self.run, self.progress.episode);
        let tmp = dir.with_extension("tmp");
        let _ = std::fs::remove_dir_all(&tmp);
        std::fs::create_dir_all(&tmp).map_err(|e| Error::io(&tmp, e))?;
        self.agent.save(&tmp)?;
        let state = serde_json::to_string_pretty(&self.progress)
            .map_err(|e| Error::caused("cannot write the trainer state", e))?;
        std::fs::write(tmp.join(TRAINER_FILE), state).map_err(|e| Error::io(tmp.join(TRAINER_FILE), e))?;
        self.metrics.write(&tmp.join(METRICS_FILE))?;
        if dir.exists() {
            std::fs::remove_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        }
        std::fs::rename(&tmp, &dir).map_err(|e| Error::io(&dir, e))?;
        self.checkpointed = Some(self.progress.episode);
        self.metrics.write(&run::metrics_file(&self.run))?;
        let all = checkpoints(&self.run)?;
        let keep = self.config.train.keep_checkpoints.max(1) as usize;
        let every = self.config.train.keep_every;
        for (episode, old) in all.iter().take(all.len().saturating_sub(keep)) {
            if every == 0 || !episode.is_multiple_of(every) {
                std::fs::remove_dir_all(old).map_err(|e| Error::io(old, e))?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn draws(mut r: Rng) -> [u64; 4] {
        std::array::from_fn(|_| r.random())
    }

    #[test]
    fn eval_streams_change_with_the_evaluation_and_pair_plain_with_planned() {
        let base = draws(eval_rng(1, STREAM_EVAL_TEST, 50, 3));
        // The planned and the plain test episode 3 of the same evaluation: the same stream.
        assert_eq!(base, draws(eval_rng(1, STREAM_EVAL_TEST, 50, 3)));
        // Another evaluation, another episode index, family or seed: other streams.
        for other in [
            eval_rng(1, STREAM_EVAL_TEST, 100, 3),
            eval_rng(1, STREAM_EVAL_TEST, 50, 4),
            eval_rng(1, STREAM_EVAL_TRAIN, 50, 3),
            eval_rng(2, STREAM_EVAL_TEST, 50, 3),
            eval_rng(1, STREAM_EVAL_TEST, 51, 3),
        ] {
            assert_ne!(base, draws(other));
        }
        // The largest episode index of one evaluation stays clear of the next evaluation's first.
        let last = u64::from(MAX_EVAL_EPISODES) - 1;
        assert_ne!(
            draws(eval_rng(1, STREAM_EVAL_TEST, 50, last)),
            draws(eval_rng(1, STREAM_EVAL_TEST, 51, 0))
        );
    }
}
