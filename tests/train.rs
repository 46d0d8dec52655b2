//! The learners and the `train` stage: checkpoints restore learners exactly, a run resumed
//! after a kill equals an uninterrupted one, non-finite losses stop a run without harming its
//! last checkpoint, bad configs are rejected by name, and small instances learn.
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use indicatif::ProgressBar;
use landmark::agent::Precision;
use landmark::agent::{self, Agent, tensors};
use landmark::config::ExperimentConfig;
use landmark::env::{self, Mode};
use landmark::error::Error;
use landmark::eval::pairs::PairSource;
use landmark::metrics::MetricsLog;
use landmark::replay::{self, Episode};
use landmark::rng::rng;
use landmark::run as train;
use landmark::stages::evaluate::{EvalOptions, PlannerSetting, evaluate};
use landmark::stages::train::{TrainSummary, Trainer};

fn experiment(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../experiments").join(format!("{name}.toml"))
}

/// A config from `experiments/NAME.toml` with small-budget overrides.
fn config(name: &str, overrides: &[&str]) -> ExperimentConfig {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    ExperimentConfig::load(&experiment(name), "quick", &o).expect("config")
}

fn train_bin(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_train")).env_clear().args(args).output().expect("run train")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Probe states for comparing learners: the first observations of a few train-mode resets.
fn probe_observations(name: &str) -> Vec<env::Observation> {
    let mut env = env::make(name, &Default::default()).unwrap();
    (0..8).map(|i| env.reset(Mode::Train, &mut rng(99, i))).collect()
}

/// The probes as rows of observations and desired goals.
fn probes(name: &str) -> (Vec<f32>, Vec<f32>) {
    let all = probe_observations(name);
    (
        all.iter().flat_map(|o| o.obs.clone()).collect(),
        all.iter().flat_map(|o| o.desired_goal.clone()).collect(),
    )
}

/// The greedy first action of an episode from each probe, through the learner's episode
/// policy (HIRO's sets a subgoal first).
fn greedy(agent: &dyn Agent, probes: &[env::Observation]) -> Vec<landmark::env::ActionValue> {
    probes.iter().map(|o| agent.episode_policy(false, 0).act(o, &mut rng(0, 0)).unwrap()).collect()
}

fn assert_same_learner(a: &dyn Agent, b: &dyn Agent, env_name: &str) {
    let observations = probe_observations(env_name);
    assert_eq!(greedy(a, &observations), greedy(b, &observations), "greedy actions differ");
    let (obs, goals) = probes(env_name);
    assert_eq!(
        a.values(&obs, &goals, Precision::F32).unwrap(),
        b.values(&obs, &goals, Precision::F32).unwrap(),
        "values differ"
    );
}

/// Train the `name` experiment for 8 episodes (checkpoints every 4) in a fresh folder.
fn short_run(name: &str) -> (tempfile::TempDir, ExperimentConfig, Trainer) {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = config(
        name,
        &[
            "train.episodes=8",
            "train.warmup_episodes=1",
            "train.updates_per_episode=5",
            "train.checkpoint_every=4",
            "train.eval_every=4",
            "train.eval_episodes=2",
        ],
    );
    let mut t = Trainer::open(&cfg, &tmp.path().join("run"), false).unwrap();
    t.run(None, &ProgressBar::hidden()).unwrap();
    (tmp, cfg, t)
}

#[test]
fn checkpoints_restore_actions_and_values_exactly() {
    for (name, env_name) in [("reach2d", "reach2d"), ("fourroom", "fourroom")] {
        let (tmp, cfg, t) = short_run(name);
        let (episode, ckpt) = train::latest_checkpoint(&tmp.path().join("run")).unwrap();
        assert_eq!(episode, 8);
        let env = env::make(env_name, &Default::default()).unwrap();
        let loaded = train::load_agent(&cfg, env.as_ref(), Some(&ckpt)).unwrap();
        assert_same_learner(t.agent(), loaded.as_ref(), env_name);
        // A fresh learner is different, so the comparison can fail.
        let fresh = train::load_agent(&cfg, env.as_ref(), None).unwrap();
        let (obs, goals) = probes(env_name);
        assert_ne!(
            fresh.values(&obs, &goals, Precision::F32).unwrap(),
            loaded.values(&obs, &goals, Precision::F32).unwrap()
        );
    }
}

#[test]
fn distortion_is_recorded_only_where_the_oracle_counts_steps() {
    for (name, counts_steps) in [("fourroom", true), ("reach2d", false)] {
        let (tmp, _, _) = short_run(name);
        let log = MetricsLog::read(&tmp.path().join("run/metrics.parquet")).unwrap();
        let mde: Vec<f64> =
            log.rows().iter().filter(|r| r.metric == "mde_network").map(|r| r.value).collect();
        // Evaluations at episodes 4 and 8.
        assert_eq!(mde.len(), if counts_steps { 2 } else { 0 }, "{name}");
        assert!(mde.iter().all(|e| e.is_finite() && *e >= 0.0), "{name}: {mde:?}");
    }
}

/// The bfloat16 values of `agent` on the probes, checked against its `f32` values: within
/// bfloat16 rounding (2% of the value plus 0.05).
fn bf16_values(agent: &dyn Agent, env_name: &str) -> Vec<f32> {
    let (obs, goals) = probes(env_name);
    let exact = agent.values(&obs, &goals, Precision::F32).unwrap();
    let low = agent.values(&obs, &goals, Precision::Bf16).unwrap();
    for (x, y) in exact.iter().zip(&low) {
        assert!((x - y).abs() <= 0.02 * x.abs() + 0.05, "bf16 value {y} for f32 value {x}");
    }
    // `auto` is exactly one of the two, the one this CPU computes natively.
    let auto = agent.values(&obs, &goals, Precision::Auto).unwrap();
    assert_eq!(auto, if Precision::Auto.on_this_cpu() == Precision::Bf16 { low.clone() } else { exact });
    low
}

#[test]
fn bf16_values_follow_the_f32_network_through_loads_and_updates() {
    for (name, env_name) in [("reach2d", "reach2d"), ("fourroom", "fourroom")] {
        let (tmp, cfg, t) = short_run(name);
        let run = tmp.path().join("run");
        let trained = bf16_values(t.agent(), env_name);
        let env = env::make(env_name, &Default::default()).unwrap();
        let mut agent = train::load_agent(&cfg, env.as_ref(), None).unwrap();
        let fresh = bf16_values(agent.as_ref(), env_name);
        assert_ne!(fresh, trained);
        // Loading drops the copies made of the fresh weights: same weights, same bf16 values.
        agent.load(&train::latest_checkpoint(&run).unwrap().1).unwrap();
        assert_eq!(bf16_values(agent.as_ref(), env_name), trained);
        // So does every update.
        let mut store = replay::ReplayStore::new(replay::ReplaySpec::from_env(env.spec()), 10_000).unwrap();
        for ep in replay_of(&run) {
            store.push(ep).unwrap();
        }
        let sampler = replay::HerSampler::new(cfg.her.clone()).unwrap();
        for i in 0..20 {
            let batch = sampler.sample(&store, env.as_ref(), 64, &mut rng(5, i)).unwrap();
            agent.update(&batch).unwrap();
        }
        assert_ne!(bf16_values(agent.as_ref(), env_name), trained);
    }
}

fn small_reach(extra: &[&str]) -> ExperimentConfig {
    let mut o = vec![
        "train.episodes=12",
        "train.warmup_episodes=2",
        "train.updates_per_episode=10",
        "train.checkpoint_every=4",
        "train.eval_every=4",
        "train.eval_episodes=3",
        "train.threads=1",
    ];
    o.extend_from_slice(extra);
    config("reach2d", &o)
}

fn replay_of(run: &Path) -> Vec<Episode> {
    replay::read_replay(&replay::replay_dir(run)).unwrap().1
}

/// Metrics without wall-clock time and planner timings, which legitimately differ between runs.
fn metrics_of(run: &Path) -> Vec<(u64, u64, String, String, u64)> {
    let log = MetricsLog::read(&run.join("metrics.parquet")).unwrap();
    log.rows()
        .iter()
        .filter(|r| !r.metric.ends_with("_ms"))
        .map(|r| (r.env_steps, r.episode, r.phase.as_str().to_string(), r.metric.clone(), r.value.to_bits()))
        .collect()
}

/// Train `cfg` whole in one folder, and in another stopped after 6 episodes (the last
/// checkpoint at 4, episodes 5–6 only in memory, as after a kill) then resumed; the two runs
/// must end equal: progress, replay, metrics and learner (`env_name`'s probes).
fn assert_resume_exact(cfg: &ExperimentConfig, env_name: &str) {
    let tmp = tempfile::tempdir().unwrap();
    let (whole, split) = (tmp.path().join("whole"), tmp.path().join("split"));
    let mut a = Trainer::open(cfg, &whole, false).unwrap();
    let done = a.run(None, &ProgressBar::hidden()).unwrap();

    let mut b = Trainer::open(cfg, &split, false).unwrap();
    b.run(Some(6), &ProgressBar::hidden()).unwrap();
    drop(b);
    let mut c = Trainer::open(cfg, &split, true).unwrap();
    assert_eq!(c.progress().episode, 4, "resumes from the checkpoint at episode 4");
    let resumed = c.run(None, &ProgressBar::hidden()).unwrap();

    assert_eq!(resumed.progress.episode, done.progress.episode);
    assert_eq!(resumed.progress.env_steps, done.progress.env_steps);
    assert_eq!(resumed.progress.updates, done.progress.updates);
    assert_eq!(replay_of(&split), replay_of(&whole), "replay contents");
    assert_eq!(c.store().len(), a.store().len());
    assert_eq!(metrics_of(&split), metrics_of(&whole), "metrics");
    assert_same_learner(a.agent(), c.agent(), env_name);
}

#[test]
fn a_resumed_run_equals_an_uninterrupted_one() {
    assert_resume_exact(&small_reach(&[]), "reach2d");
}

#[test]
fn a_resumed_td3_run_equals_an_uninterrupted_one() {
    // Twin critics, delayed actor steps and target noise drawn by update count: all must
    // come back from a checkpoint.
    let td3 = [
        "ddpg.twin_critics=true",
        "ddpg.policy_delay=2",
        "ddpg.target_update_every=2",
        "ddpg.target_noise=0.2",
    ];
    assert_resume_exact(&small_reach(&td3), "reach2d");
}

#[test]
fn a_resumed_dqn_run_equals_an_uninterrupted_one() {
    let cfg = config(
        "fourroom",
        &[
            "train.episodes=12",
            "train.warmup_episodes=2",
            "train.updates_per_episode=10",
            "train.checkpoint_every=4",
            "train.eval_every=4",
            "train.eval_episodes=3",
            "train.threads=1",
            "planner.enabled=false",
        ],
    );
    assert_eq!(cfg.algo, landmark::agent::Algo::Dqn);
    assert_resume_exact(&cfg, "fourroom");
}

#[test]
fn a_resumed_run_that_plans_equals_an_uninterrupted_one() {
    // The planner drives training episodes from episode 2 on, before and after the resume, by
    // whole episodes and by single steps; the map is rebuilt after the resume, not saved.
    for mix in ["episode", "step"] {
        let mix = format!("planner.mix={mix:?}");
        let cfg = small_reach(&[
            "planner.enabled=true",
            "planner.warmup_episodes=2",
            "planner.landmarks=20",
            "planner.candidates=60",
            mix.as_str(),
        ]);
        assert!(cfg.planner.enabled);
        assert_resume_exact(&cfg, "reach2d");
    }
}

#[test]
fn a_run_resumed_with_a_larger_budget_equals_one_trained_to_it() {
    let tmp = tempfile::tempdir().unwrap();
    let (whole, extended) = (tmp.path().join("whole"), tmp.path().join("extended"));
    let mut a = Trainer::open(&small_reach(&[]), &whole, false).unwrap();
    a.run(None, &ProgressBar::hidden()).unwrap();
    let mut b = Trainer::open(&small_reach(&["train.episodes=8"]), &extended, false).unwrap();
    b.run(None, &ProgressBar::hidden()).unwrap();
    drop(b);
    let mut c = Trainer::open(&small_reach(&[]), &extended, true).unwrap();
    assert_eq!(c.progress().episode, 8);
    c.run(None, &ProgressBar::hidden()).unwrap();
    assert_same_run(&extended, &whole);
    assert_same_learner(a.agent(), c.agent(), "reach2d");
    let text = std::fs::read_to_string(extended.join("config.toml")).unwrap();
    assert!(text.contains("# landmark.budget_change = train.episodes 8 → 12"), "{text}");
    assert!(text.starts_with("# landmark.command = "), "the original provenance stays: {text}");
    assert_eq!(ExperimentConfig::load_resolved(&extended).unwrap(), small_reach(&[]));
}

#[test]
fn a_resume_with_a_changed_config_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    let mut t = Trainer::open(&small_reach(&[]), &run, false).unwrap();
    t.run(Some(4), &ProgressBar::hidden()).unwrap();
    drop(t);
    let changed = small_reach(&["ddpg.actor_lr=0.0005"]);
    let err = Trainer::open(&changed, &run, true).err().expect("a changed config resumed");
    assert_eq!(err.exit_code(), 2, "{err}");
    assert!(err.to_string().ends_with("in `ddpg.actor_lr`; resume with the same config"), "{err}");
    // The control: the same config resumes.
    Trainer::open(&small_reach(&[]), &run, true).unwrap();
}

#[test]
fn a_fork_continues_exactly_as_its_source_would_have_and_records_what_changed() {
    let tmp = tempfile::tempdir().unwrap();
    let (whole, source) = (tmp.path().join("whole"), tmp.path().join("source"));
    let mut a = Trainer::open(&small_reach(&[]), &whole, false).unwrap();
    a.run(None, &ProgressBar::hidden()).unwrap();
    let mut s = Trainer::open(&small_reach(&[]), &source, false).unwrap();
    s.run(Some(8), &ProgressBar::hidden()).unwrap();
    drop(s);
    let source_replay = replay_of(&source);

    // Unchanged, forked at episode 4 (the source went on to 8): the fork ends as the whole run.
    let same = tmp.path().join("same");
    assert_eq!(train::fork::fork(&source, Some(4), &same, &small_reach(&[])).unwrap(), 4);
    let mut f = Trainer::open(&small_reach(&[]), &same, true).unwrap();
    assert_eq!(f.progress().episode, 4);
    f.run(None, &ProgressBar::hidden()).unwrap();
    assert_same_run(&same, &whole);
    assert_same_learner(a.agent(), f.agent(), "reach2d");
    let text = std::fs::read_to_string(same.join("config.toml")).unwrap();
    assert!(
        text.contains(&format!("# landmark.forked_from = {} at episode 4; changed: none", source.display())),
        "{text}"
    );
    // The source is untouched: its checkpoints and replay as they were.
    let kept: Vec<u64> = train::checkpoints(&source).unwrap().iter().map(|(e, _)| *e).collect();
    assert_eq!(kept, [4, 8]);
    assert_eq!(replay_of(&source), source_replay);

    // Changed: the key is recorded, the saved config has it, and the learner goes elsewhere.
    let lower = small_reach(&["ddpg.actor_lr=0.0002"]);
    let changed = tmp.path().join("changed");
    train::fork::fork(&source, None, &changed, &lower).unwrap();
    let text = std::fs::read_to_string(changed.join("config.toml")).unwrap();
    assert!(text.contains("at episode 8; changed: ddpg.actor_lr\n"), "{text}");
    assert_eq!(ExperimentConfig::load_resolved(&changed).unwrap(), lower);
    let mut g = Trainer::open(&lower, &changed, true).unwrap();
    assert_eq!(g.progress().episode, 8);
    g.run(None, &ProgressBar::hidden()).unwrap();
    let (obs, goals) = probes("reach2d");
    assert_ne!(
        a.agent().values(&obs, &goals, Precision::F32).unwrap(),
        g.agent().values(&obs, &goals, Precision::F32).unwrap(),
        "the control: another learning rate from episode 8 on changes the learner"
    );

    // Into a folder that holds a run, or from a checkpoint the source does not keep: refused.
    drop((f, g));
    let err = train::fork::fork(&source, Some(4), &same, &small_reach(&[])).unwrap_err();
    assert!(err.exit_code() == 2 && err.to_string().contains("already holds a run"), "{err}");
    let err = train::fork::fork(&source, Some(6), &tmp.path().join("none"), &small_reach(&[])).unwrap_err();
    assert!(err.to_string().contains("no checkpoint at episode 6 (it keeps: 4, 8)"), "{err}");
}

#[test]
fn the_binary_forks_a_run_and_resumes_without_a_config() {
    let tmp = tempfile::tempdir().unwrap();
    let (source, fork) = (tmp.path().join("source"), tmp.path().join("fork"));
    let sets =
        ["train.episodes=8", "train.checkpoint_every=4", "train.eval_every=4", "train.eval_episodes=1"];
    let o = train_with(&reach_args(&source, false, &sets));
    assert!(o.status.success(), "{}", stderr(&o));
    let (src, out) = (source.to_str().unwrap(), fork.to_str().unwrap());
    let o = train_bin(&["--fork-from", src, "--fork-at", "4", "--set", "ddpg.polyak=0.99", "--out", out]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(train::latest_checkpoint(&fork).unwrap().0, 8, "the fork trained on to the budget");
    assert_eq!(ExperimentConfig::load_resolved(&fork).unwrap().ddpg().polyak, 0.99);
    // More episodes, from the run's own config.
    let o = train_bin(&["--out", out, "--resume", "--set", "train.episodes=12"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(train::latest_checkpoint(&fork).unwrap().0, 12);
    // A missing config with neither flag is a usage error.
    let o = train_bin(&["--out", out]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
fn a_run_stopped_on_request_between_evaluations_resumes_exactly() {
    let tmp = tempfile::tempdir().unwrap();
    let (whole, split) = (tmp.path().join("whole"), tmp.path().join("split"));
    let cfg = small_reach(&[]);
    let mut a = Trainer::open(&cfg, &whole, false).unwrap();
    a.run(None, &ProgressBar::hidden()).unwrap();

    // Evaluations and checkpoints fall on multiples of 4. Stopped at 6, the run holds two train
    // episodes and their losses that only the evaluation at 8 records.
    let stop = Arc::new(AtomicBool::new(false));
    let mut b = Trainer::open(&cfg, &split, false).unwrap();
    b.stop_on(Arc::clone(&stop));
    b.run(Some(6), &ProgressBar::hidden()).unwrap();
    stop.store(true, Ordering::SeqCst);
    for _ in 0..2 {
        // Asked again at once, it writes nothing new and says the same.
        let err = b.run(None, &ProgressBar::hidden()).unwrap_err();
        assert!(matches!(err, Error::Interrupted(_)), "{err}");
        assert_eq!(err.exit_code(), 130);
        assert!(err.to_string().contains("after episode 6") && err.to_string().contains("--resume"), "{err}");
        assert_eq!(b.progress().episode, 6);
    }
    drop(b);
    let (episode, ckpt) = train::latest_checkpoint(&split).unwrap();
    assert_eq!(episode, 6);
    let window = train::read_progress(&ckpt).unwrap().window;
    assert_eq!((window.episodes, window.critic.1), (2, 20), "{window:?}");

    let mut c = Trainer::open(&cfg, &split, true).unwrap();
    assert_eq!(c.progress().episode, 6);
    c.run(None, &ProgressBar::hidden()).unwrap();
    assert_eq!(replay_of(&split), replay_of(&whole), "replay contents");
    assert_eq!(metrics_of(&split), metrics_of(&whole), "metrics");
    assert_same_learner(a.agent(), c.agent(), "reach2d");

    // A fresh run stopped before its first episode has nothing to keep and writes nothing.
    let early = tmp.path().join("early");
    let mut d = Trainer::open(&cfg, &early, false).unwrap();
    d.stop_on(stop);
    assert!(matches!(d.run(None, &ProgressBar::hidden()), Err(Error::Interrupted(_))));
    assert!(train::checkpoints(&early).unwrap().is_empty());
}

#[test]
fn step_times_account_for_the_run_part_by_part() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = small_reach(&["planner.warmup_episodes=2", "planner.plan_prob=1.0", "planner.candidates=200"]);
    let mut t = Trainer::open(&cfg, &tmp.path().join("run"), false).unwrap();
    assert_eq!(t.step_times().total(), 0.0);
    let started = Instant::now();
    t.run(None, &ProgressBar::hidden()).unwrap();
    let wall = started.elapsed().as_secs_f64();
    let s = t.step_times();
    for (name, v) in s.parts() {
        assert!(v > 0.0, "{name} took no time: {s}");
    }
    // Parts are disjoint spans of the run: together no more than its wall time, and most of it.
    assert!(s.total() <= wall, "{s} accounted in {wall:.3} s");
    assert!(s.total() >= 0.5 * wall, "{s} accounted in {wall:.3} s");
}

#[test]
fn a_finished_run_resumed_reports_its_recorded_last_evaluation() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    let cfg = small_reach(&["env=plane-open", "planner.enabled=false", "train.eval_episodes=10"]);
    let done = Trainer::open(&cfg, &run, false).unwrap().run(None, &ProgressBar::hidden()).unwrap();
    let train_mode = done.success_rate_train_mode.expect("evaluated at the last episode");
    // A non-zero rate, so a summary that forgot the run's state (0.00) is told apart.
    assert!(train_mode > 0.0, "{done:?}");
    let again = Trainer::open(&cfg, &run, true).unwrap().run(None, &ProgressBar::hidden()).unwrap();
    assert_eq!(again, done);
    // Before its first evaluation a run has nothing to report, and says so.
    let early = tmp.path().join("early");
    let cfg = small_reach(&["train.eval_every=100"]);
    let mut t = Trainer::open(&cfg, &early, false).unwrap();
    let partial = t.run(Some(4), &ProgressBar::hidden()).unwrap();
    assert_eq!((partial.success_rate, partial.success_rate_train_mode), (None, None));
}

/// `train` flags for reach2d in `out` with `sets` overrides.
fn reach_args(out: &Path, resume: bool, sets: &[&str]) -> Vec<String> {
    let mut v = vec!["--config".to_string(), experiment("reach2d").to_str().unwrap().into()];
    v.extend(["--out".into(), out.to_str().unwrap().into()]);
    for s in sets {
        v.extend(["--set".into(), s.to_string()]);
    }
    if resume {
        v.push("--resume".into());
    }
    v
}

/// Run `train` with `args` to its end.
fn train_with(args: &[String]) -> Output {
    train_bin(&args.iter().map(String::as_str).collect::<Vec<_>>())
}

/// Start `train` with `args` in the background, quiet, and wait until `run` holds `n`
/// checkpoints (or the process ends, or two minutes pass).
fn spawn_until_checkpoints(args: &[String], run: &Path, n: usize) -> std::process::Child {
    let mut child = Command::new(env!("CARGO_BIN_EXE_train"))
        .env_clear()
        .env("LANDMARK_LOG", "warn")
        .args(args)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(120);
    while train::checkpoints(run).unwrap().len() < n
        && Instant::now() < deadline
        && child.try_wait().unwrap().is_none()
    {
        std::thread::sleep(Duration::from_millis(20));
    }
    child
}

/// The run in `a` ended where the one in `b` did, with the same replay and metrics.
fn assert_same_run(a: &Path, b: &Path) {
    assert_eq!(replay_of(a), replay_of(b));
    assert_eq!(metrics_of(a), metrics_of(b));
    let (pa, pb) = (
        train::read_progress(&train::latest_checkpoint(a).unwrap().1).unwrap(),
        train::read_progress(&train::latest_checkpoint(b).unwrap().1).unwrap(),
    );
    assert_eq!((pa.episode, pa.env_steps, pa.updates), (pb.episode, pb.env_steps, pb.updates));
}

const KILLED_RUN: [&str; 5] = [
    "train.episodes=40",
    "train.updates_per_episode=20",
    "train.checkpoint_every=5",
    "train.eval_every=10",
    "train.eval_episodes=2",
];

#[test]
fn resume_after_kill_9_of_the_binary_loses_and_duplicates_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let (whole, killed) = (tmp.path().join("whole"), tmp.path().join("killed"));
    let out = train_with(&reach_args(&whole, false, &KILLED_RUN));
    assert!(out.status.success(), "{}", stderr(&out));

    // Kill -9 once the second checkpoint exists and before the run ends.
    let mut child = spawn_until_checkpoints(&reach_args(&killed, false, &KILLED_RUN), &killed, 2);
    assert!(child.try_wait().unwrap().is_none(), "the run ended before it could be killed");
    child.kill().unwrap();
    let status = child.wait().unwrap();
    assert_eq!(std::os::unix::process::ExitStatusExt::signal(&status), Some(9), "{status:?}");
    // Killed part-way: its last checkpoint is short of the whole run's end.
    let at_kill = train::read_progress(&train::latest_checkpoint(&killed).unwrap().1).unwrap().episode;
    assert!(at_kill < 40, "killed at episode {at_kill}, after the end");
    let out = train_with(&reach_args(&killed, true, &KILLED_RUN));
    assert!(out.status.success(), "{}", stderr(&out));
    assert_same_run(&killed, &whole);
}

#[test]
fn sigterm_or_sigint_checkpoints_the_episode_under_way_exits_130_and_resumes_exactly() {
    let tmp = tempfile::tempdir().unwrap();
    let whole = tmp.path().join("whole");
    let out = train_with(&reach_args(&whole, false, &KILLED_RUN));
    assert!(out.status.success(), "{}", stderr(&out));

    for (signal, name) in [(libc::SIGTERM, "term"), (libc::SIGINT, "int")] {
        let stopped = tmp.path().join(name);
        let child = spawn_until_checkpoints(&reach_args(&stopped, false, &KILLED_RUN), &stopped, 1);
        // SAFETY: kill(2) on our own child's pid.
        assert_eq!(unsafe { libc::kill(child.id() as i32, signal) }, 0);
        let out = child.wait_with_output().unwrap();
        assert_eq!(out.status.code(), Some(130), "{name}: {}", stderr(&out));
        assert!(stderr(&out).contains("--resume"), "{}", stderr(&out));
        let (episode, _) = train::latest_checkpoint(&stopped).unwrap();
        assert!((5..40).contains(&episode), "{name}: stopped at episode {episode}");

        let out = train_with(&reach_args(&stopped, true, &KILLED_RUN));
        assert!(out.status.success(), "{}", stderr(&out));
        assert_same_run(&stopped, &whole);
    }
}

#[test]
fn a_second_signal_ends_the_run_at_once_with_exit_1() {
    // Two signals a gap apart: the first asks for a checkpoint at the end of the episode under
    // way, the second does not wait for it. Two signals that arrive before the first is
    // delivered merge into one (on a loaded machine a child may not run for milliseconds), and
    // an episode and its checkpoint may beat a late second signal (exit 130 either way), so the
    // race is run again with a longer gap each time.
    let tmp = tempfile::tempdir().unwrap();
    let mut codes = Vec::new();
    for (attempt, gap_ms) in [2, 5, 10, 20, 40, 80].into_iter().enumerate() {
        let run = tmp.path().join(format!("run-{attempt}"));
        let child = spawn_until_checkpoints(&reach_args(&run, false, &KILLED_RUN), &run, 1);
        for _ in 0..2 {
            // SAFETY: kill(2) on our own child's pid.
            assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGINT) }, 0);
            std::thread::sleep(Duration::from_millis(gap_ms));
        }
        let out = child.wait_with_output().unwrap();
        codes.push(out.status.code());
        if out.status.code() == Some(1) {
            // The checkpoints written before the signals still resume.
            let out = train_with(&reach_args(&run, true, &KILLED_RUN));
            assert!(out.status.success(), "{}", stderr(&out));
            return;
        }
        assert_eq!(out.status.code(), Some(130), "{}", stderr(&out));
    }
    panic!("the second signal never ended the run at once: exit codes {codes:?}");
}

#[test]
fn a_non_finite_loss_stops_the_run_and_keeps_the_last_good_checkpoint() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    let cfg = small_reach(&[]);
    let mut t = Trainer::open(&cfg, &run, false).unwrap();
    t.run(Some(4), &ProgressBar::hidden()).unwrap();
    let (_, good) = train::latest_checkpoint(&run).unwrap();

    // Poison the learner: save it, set every tensor to NaN, load it back.
    let poisoned = tmp.path().join("poisoned");
    std::fs::create_dir_all(&poisoned).unwrap();
    t.agent().save(&poisoned).unwrap();
    let file = poisoned.join("agent.pt");
    let mut saved = tensors::load(&file).unwrap();
    for v in saved.values_mut() {
        if v.kind() == tch::Kind::Float {
            *v = v.full_like(f64::NAN);
        }
    }
    tensors::save(&saved, &file).unwrap();
    t.agent_mut().load(&poisoned).unwrap();

    let err = t.run(None, &ProgressBar::hidden()).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, landmark::Error::Diverged(_)), "{msg}");
    assert_eq!(err.exit_code(), 1, "a diverged run is a run-time failure, not bad input");
    assert!(msg.contains("last good checkpoint") && msg.contains(good.to_str().unwrap()), "{msg}");
    // The last good checkpoint is intact and still the latest.
    assert_eq!(train::latest_checkpoint(&run).unwrap().1, good);
    let env = env::make("reach2d", &Default::default()).unwrap();
    let restored = train::load_agent(&cfg, env.as_ref(), Some(&good)).unwrap();
    let (obs, goals) = probes("reach2d");
    assert!(restored.values(&obs, &goals, Precision::F32).unwrap().iter().all(|v| v.is_finite()));
}

#[test]
fn bad_configs_and_runs_exit_2_naming_the_problem() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = experiment("reach2d");
    let c = cfg.to_str().unwrap();
    let out_dir = tmp.path().join("run");
    let o = out_dir.to_str().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["--set", "train.gamma=1.5"], "train.gamma"),
        (&["--set", "train.gama=0.9"], "train.gama"),
        (&["--set", "ddpg.actor_lr=-1"], "ddpg.actor_lr"),
        (&["--set", "her.relabel_prob=2"], "her.relabel_prob"),
        (&["--set", "env=moon"], "moon"),
        (&["--set", "algo=dqn"], "algo"),
        (&["--resume"], "config.toml"),
    ];
    for (extra, needle) in cases {
        let mut args = vec!["--config", c, "--out", o];
        args.extend_from_slice(extra);
        let out = train_bin(&args);
        assert_eq!(out.status.code(), Some(2), "{extra:?}: {}", stderr(&out));
        assert!(stderr(&out).contains(needle), "{extra:?}: {}", stderr(&out));
        assert!(!stderr(&out).contains("panicked"), "{}", stderr(&out));
    }
    let bad_file = tmp.path().join("bad.toml");
    std::fs::write(&bad_file, "env = \"reach2d\"\nalgo = \"ddpg\"\n[train]\nepisodes = 5\nwarp = 9\n")
        .unwrap();
    let out = train_bin(&["--config", bad_file.to_str().unwrap(), "--out", o]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("warp") && stderr(&out).contains("bad.toml"), "{}", stderr(&out));
    let missing = train_bin(&["--config", "no/such.toml", "--out", o]);
    assert_eq!(missing.status.code(), Some(2), "{}", stderr(&missing));

    // A finished run is not overwritten.
    let ok = train_bin(&[
        "--config",
        c,
        "--out",
        o,
        "--set",
        "train.episodes=2",
        "--set",
        "train.warmup_episodes=5",
    ]);
    assert!(ok.status.success(), "{}", stderr(&ok));
    let again = train_bin(&[
        "--config",
        c,
        "--out",
        o,
        "--set",
        "train.episodes=2",
        "--set",
        "train.warmup_episodes=5",
    ]);
    assert_eq!(again.status.code(), Some(2));
    assert!(stderr(&again).contains("--resume"), "{}", stderr(&again));
}

#[test]
fn distances_convert_values_by_hand_computed_rules() {
    // Positive values clamp to 0; −100 is the floor at γ = 0.99, never reached in finite steps.
    let values = [0.5f32, 0.0, -1.0, -38.0, -100.0, -150.0];
    let convert = |kind| {
        let mut v = values.to_vec();
        agent::values_to_distances(&mut v, 0.99, kind);
        v
    };
    assert_eq!(convert(landmark::agent::DistanceKind::NegV), [0.0, 0.0, 1.0, 38.0, 100.0, 150.0]);
    let steps = convert(landmark::agent::DistanceKind::DiscountInverse);
    // (1 − 0.99ᵏ)/0.01 = 1 at k = 1 and = 38 at k = ln 0.62 / ln 0.99 ≈ 47.56.
    let want = [0.0, 0.0, 1.0, 47.565, f32::INFINITY, f32::INFINITY];
    for (got, want) in steps.iter().zip(want) {
        assert!(*got == want || (got - want).abs() < 1e-3, "{steps:?} vs {want:?}");
    }
    // A learner's distances are those of its values.
    let cfg = config("fourroom", &[]);
    let env = env::make("fourroom", &Default::default()).unwrap();
    let a = train::load_agent(&cfg, env.as_ref(), None).unwrap();
    let (obs, goals) = probes("fourroom");
    let d = agent::distances(a.as_ref(), &obs, &goals, landmark::agent::DistanceKind::NegV, Precision::F32)
        .unwrap();
    let v = a.values(&obs, &goals, Precision::F32).unwrap();
    assert_eq!(d, v.iter().map(|v| -v.min(0.0)).collect::<Vec<_>>());
}

/// Train `name`'s config with `sets` and `train.seed=seed` into `RUN = tmp/run`, a fresh
/// temporary folder; returns the folder's guard, RUN and the run's summary.
fn train_small(name: &str, sets: &[&str], seed: u64) -> (tempfile::TempDir, PathBuf, TrainSummary) {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    let seed = format!("train.seed={seed}");
    let mut all = sets.to_vec();
    all.push(seed.as_str());
    let summary =
        Trainer::open(&config(name, &all), &run, false).unwrap().run(None, &ProgressBar::hidden()).unwrap();
    (tmp, run, summary)
}

/// `f` of each of `items`, in their order, computed two at a time. The learning tests' runs
/// are independent and single-threaded (`train.threads = 1`), so each result is what a run
/// alone gives; two at once keep both cores of a small machine busy to the end of the suite,
/// where these long tests would otherwise run alone.
fn two_at_a_time<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let next = AtomicUsize::new(0);
    let mut out: Vec<Option<R>> = items.iter().map(|_| None).collect();
    std::thread::scope(|scope| {
        let workers: Vec<_> = (0..2)
            .map(|_| {
                scope.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let i = next.fetch_add(1, Ordering::SeqCst);
                        let Some(item) = items.get(i) else { break };
                        mine.push((i, f(item)));
                    }
                    mine
                })
            })
            .collect();
        for worker in workers {
            for (i, r) in worker.join().expect("a learning run panicked") {
                out[i] = Some(r);
            }
        }
    });
    out.into_iter().map(|r| r.expect("every item computed")).collect()
}

/// Train `name`'s config on a small instance with each of `seeds` and return the final test
/// and train-mode success rates, one pair per seed.
fn learn(name: &str, sets: &[&str], seeds: &[u64]) -> Vec<(f64, f64)> {
    two_at_a_time(seeds, |&seed| {
        let (_tmp, _, s) = train_small(name, sets, seed);
        (s.success_rate.expect("evaluated"), s.success_rate_train_mode.expect("evaluated"))
    })
}

fn mean(xs: impl Iterator<Item = f64>) -> f64 {
    let v: Vec<f64> = xs.collect();
    v.iter().sum::<f64>() / v.len() as f64
}

// Budgets and bars of the two learning tests were measured under the numeric variations one
// machine can produce (MKL_CBWR=AVX2 and COMPATIBLE, ATEN_CPU_CAPABILITY=avx2, 1 and 2
// threads, four seeds; BENCHMARKS.md "Learning tests across numerics"): each asserts the mean
// over seeds, with the bar well below the worst mean measured, and a floor per seed.

#[test]
fn her_dqn_learns_an_open_grid() {
    let rates = learn(
        "fourroom",
        &[
            "env=grid-open",
            "planner.enabled=false",
            "train.episodes=300",
            "train.updates_per_episode=40",
            "train.eval_every=300",
            "train.eval_episodes=50",
            "dqn.epsilon_decay_episodes=30",
            "her.future_window=30",
        ],
        &[1, 2, 3],
    );
    // Random pairs in a 7×7 room within 30 steps: a random walk manages about a fifth.
    let test = mean(rates.iter().map(|r| r.0));
    assert!(test >= 0.85, "grid-open success {rates:?}");
    assert!(rates.iter().all(|r| r.0 >= 0.75), "grid-open success {rates:?}");
}

#[test]
fn her_ddpg_learns_an_open_plane() {
    let rates = learn(
        "reach2d",
        &[
            "env=plane-open",
            "planner.enabled=false",
            "train.episodes=60",
            "train.updates_per_episode=20",
            "train.eval_every=60",
            "train.eval_episodes=50",
            "ddpg.hidden=[64, 64]",
            "her.future_window=20",
        ],
        &[1, 2],
    );
    // Test mode is one corner-to-corner pair run by the deterministic policy in a deterministic
    // env, so each seed scores exactly 0 or 1 there: every seed must reach it. Train mode draws
    // 50 random pairs, where a rate is a rate: a mean bar and a floor per seed.
    assert!(rates.iter().all(|r| r.0 == 1.0), "plane-open corner-to-corner success {rates:?}");
    assert!(mean(rates.iter().map(|r| r.1)) >= 0.9, "plane-open train-mode success {rates:?}");
    assert!(rates.iter().all(|r| r.1 >= 0.7), "plane-open train-mode success {rates:?}");
}

/// Far pairs per learner in [`the_planner_beats_her_alone_on_held_out_far_2dreach_pairs_learn`].
const FAR_PAIRS: usize = 30;

/// Success of `run`'s final learner on [`FAR_PAIRS`] held-out far pairs (pairs seed 2; the
/// budget and bars were chosen on seed 1's), with one fresh map when `planner`, greedy HER alone
/// otherwise.
fn far_pair_success(run: &Path, planner: bool) -> f64 {
    let mut o = EvalOptions::new(if planner { PlannerSetting::On } else { PlannerSetting::Off });
    o.pairs = Some(PairSource::Far(FAR_PAIRS));
    o.pairs_seed = 2;
    o.maps = planner.then_some(1);
    evaluate(run, &o, &ProgressBar::hidden()).unwrap().success_rate(planner).unwrap()
}

// The paper's claim on its first env (Fig. 4a): on 2DReach's far pairs, from one arm of the U to
// the other, the planner over landmarks gets there sooner than HER alone. Both learners train on
// the same budget and seeds, the planner's run planning in its training episodes too, as in the
// paper. A smaller learner than the paper's (3 × 128, batch 128) keeps each run to about a
// minute. The budget is where the planner's lead is widest: on the 30 validation pairs (seed 1)
// at 120 episodes, seeds 1–4 scored 0.67 / 0.77 / 1.00 / 0.97 with the planner against 0.40 /
// 0.33 / 0.30 / 0.17 alone, and under MKL_CBWR=AVX2 (seed 1) 0.47 against 0.60: a seed can lose,
// so the bars are on the means over three seeds, below the worst three-seed mean measured
// (BENCHMARKS.md, "Learning tests across numerics"). By 160 episodes HER alone catches up on
// some seeds (0.87, 1.00).
#[test]
fn the_planner_beats_her_alone_on_held_out_far_2dreach_pairs_learn() {
    let sets = [
        "train.episodes=120",
        "train.eval_every=120",
        "train.eval_episodes=1",
        "ddpg.hidden=[128, 128, 128]",
        "train.batch_size=128",
    ];
    let runs: Vec<(u64, bool)> =
        [1u64, 2, 3].into_iter().flat_map(|seed| [(seed, true), (seed, false)]).collect();
    let rates = two_at_a_time(&runs, |&(seed, planner)| {
        let enabled = format!("planner.enabled={planner}");
        let mut all = sets.to_vec();
        all.push(enabled.as_str());
        let (_tmp, run, _) = train_small("reach2d", &all, seed);
        far_pair_success(&run, planner)
    });
    let planned: Vec<f64> = rates.iter().step_by(2).copied().collect();
    let alone: Vec<f64> = rates.iter().skip(1).step_by(2).copied().collect();
    let (p, h) = (mean(planned.iter().copied()), mean(alone.iter().copied()));
    eprintln!("far-pair success: planner {planned:?} (mean {p:.2}), HER alone {alone:?} (mean {h:.2})");
    assert!(p >= 0.55, "far-pair success with the planner: {planned:?}");
    assert!(p - h >= 0.15, "far-pair success: planner {planned:?}, HER alone {alone:?}");
}

#[test]
fn a_learned_critic_puts_a_state_at_its_own_goal_and_training_episodes_move() {
    let tmp = tempfile::tempdir().unwrap();
    let sets = [
        "env=plane-open",
        "planner.enabled=false",
        "train.episodes=60",
        "train.updates_per_episode=20",
        "train.eval_every=20",
        "train.eval_episodes=5",
        "ddpg.hidden=[64, 64]",
        "her.future_window=20",
    ];
    let cfg = config("reach2d", &sets);
    let mut t = Trainer::open(&cfg, &tmp.path().join("run"), false).unwrap();
    t.run(None, &ProgressBar::hidden()).unwrap();
    let log = MetricsLog::read(&tmp.path().join("run/metrics.parquet")).unwrap();
    let series = |name: &str| -> Vec<f64> {
        log.rows().iter().filter(|r| r.metric == name).map(|r| r.value).collect()
    };
    let (own, moved) = (series("self_value"), series("goal_displacement"));
    assert_eq!((own.len(), moved.len()), (3, 3), "one of each per evaluation: {own:?} {moved:?}");
    // The same learner's −V from replay states to achieved goals more than 4δ (2.0) away. At its
    // own goal the point can hold still (reward 0 at once); a far goal takes several steps.
    let (store, agent) = (t.store(), t.agent());
    let plane = env::make("plane-open", &Default::default()).unwrap();
    let mut r = rng(7, 0);
    let (mut obs, mut goals) = (Vec::new(), Vec::new());
    while goals.len() < 2 * 256 {
        let (e, i) = store.sample_index(&mut r);
        let (f, j) = store.sample_index(&mut r);
        let (s, g) = (store.episode(e), store.episode(f).achieved_goal(j));
        if plane.goal_distance(s.achieved_goal(i), g) > 2.0 {
            obs.extend_from_slice(s.obs(i));
            goals.extend_from_slice(g);
        }
    }
    let d = agent::distances(agent, &obs, &goals, agent::DistanceKind::NegV, Precision::F32).unwrap();
    let far = mean(d.iter().map(|&x| f64::from(x)));
    let last = *own.last().unwrap();
    // Measured 0.43–0.53 of `far` over seeds 1–4; a draw of other goals in place of the own would
    // be ≈ 0.85 of it.
    assert!(last < 0.7 * far, "own goal −V {own:?}, goals beyond 4δ {far}");
    // Each window's displacement is its 20 episodes' mean first-to-last achieved-goal distance,
    // by hand in the plane; the control: the window without its first episode reads otherwise.
    let window_mean = |episodes: std::ops::Range<usize>| {
        mean(episodes.map(|e| {
            let ep = store.episode(e);
            let (a, b) = (ep.achieved_goal(0), ep.achieved_goal(ep.len()));
            f64::from((b[0] - a[0]).hypot(b[1] - a[1]))
        }))
    };
    for (w, &m) in moved.iter().enumerate() {
        let want = window_mean(20 * w..20 * (w + 1));
        assert!((m - want).abs() < 1e-6 * want && m > 0.0, "window {w}: recorded {m}, replay {want}");
        let short = window_mean(20 * w + 1..20 * (w + 1));
        assert!((m - short).abs() > 1e-6 * want, "window {w}: 19 of its episodes give the same {short}");
    }
}

#[test]
fn a_warm_start_preloads_a_collected_replay() {
    let tmp = tempfile::tempdir().unwrap();
    let demo = tmp.path().join("demo");
    let opts = landmark::stages::collect::CollectOptions {
        env: "reach2d".into(),
        env_config: Default::default(),
        episodes: 4,
        seed: 5,
        out: demo.clone(),
        append: false,
        shard_episodes: 100,
    };
    landmark::stages::collect::collect(&opts, &ProgressBar::hidden()).unwrap();
    let warm = format!("train.warm_start=\"{}\"", demo.display());
    let cfg = small_reach(&[warm.as_str(), "train.episodes=2", "planner.enabled=false"]);
    let mut t = Trainer::open(&cfg, &tmp.path().join("run"), false).unwrap();
    assert_eq!(t.store().len(), 4 * 50, "the collected transitions are in the replay before training");
    t.run(None, &ProgressBar::hidden()).unwrap();
    assert_eq!(t.store().len(), 6 * 50);
    // The run's own replay holds only its own episodes.
    assert_eq!(replay_of(&tmp.path().join("run")).len(), 2);
}

#[test]
fn progress_survives_its_json_round_trip_bit_for_bit() {
    // 1.3963260659999999 came back one ulp off before serde_json's float_roundtrip.
    for wall_s in [1.3963260659999999, 0.1 + 0.2, 1e-300, 12_345.678_901_234_567] {
        let p = train::Progress { wall_s, ..Default::default() };
        let back: train::Progress = serde_json::from_str(&serde_json::to_string(&p).unwrap()).unwrap();
        assert_eq!(back.wall_s.to_bits(), wall_s.to_bits(), "{wall_s}");
    }
}

#[test]
fn a_checkpoint_missing_a_tensor_is_a_bad_table_naming_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    let cfg = small_reach(&[]);
    Trainer::open(&cfg, &run, false).unwrap().run(Some(4), &ProgressBar::hidden()).unwrap();
    let (_, ckpt) = train::latest_checkpoint(&run).unwrap();
    let env = env::make("reach2d", &Default::default()).unwrap();
    for missing in ["critic.", "critic_opt.m.0"] {
        let copy = tmp.path().join(format!("copy-{missing}"));
        std::fs::create_dir_all(&copy).unwrap();
        for f in ["agent.pt", "agent.json"] {
            std::fs::copy(ckpt.join(f), copy.join(f)).unwrap();
        }
        let file = copy.join("agent.pt");
        let mut saved = tensors::load(&file).unwrap();
        let key = saved.keys().find(|k| k.starts_with(missing)).unwrap().clone();
        saved.remove(&key);
        tensors::save(&saved, &file).unwrap();
        let err = train::load_agent(&cfg, env.as_ref(), Some(&copy)).err().expect("a tensor is missing");
        assert!(matches!(err, landmark::Error::Table { .. }), "{err:?}");
        assert_eq!(err.exit_code(), 2);
        let msg = err.to_string();
        assert!(msg.contains(file.to_str().unwrap()) && msg.contains(&key), "{msg}");
    }
}

#[test]
fn a_run_stopped_before_its_first_checkpoint_resumes_from_zero() {
    let tmp = tempfile::tempdir().unwrap();
    let (stopped, whole) = (tmp.path().join("stopped"), tmp.path().join("whole"));
    let cfg = small_reach(&["train.episodes=6"]);
    // Opened (config.toml written) and killed before any checkpoint.
    drop(Trainer::open(&cfg, &stopped, false).unwrap());
    assert!(stopped.join("config.toml").exists() && train::checkpoints(&stopped).unwrap().is_empty());
    assert!(Trainer::open(&cfg, &stopped, false).is_err(), "a fresh start is still refused");
    Trainer::open(&cfg, &stopped, true).unwrap().run(None, &ProgressBar::hidden()).unwrap();
    Trainer::open(&cfg, &whole, false).unwrap().run(None, &ProgressBar::hidden()).unwrap();
    assert_eq!(metrics_of(&stopped), metrics_of(&whole));
    assert_eq!(replay_of(&stopped), replay_of(&whole));
}

/// `tests/fixtures/NAME.toml` with `overrides`, or the error it is refused with.
fn fixture_config(name: &str, overrides: &[&str]) -> landmark::error::Result<ExperimentConfig> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../tests/fixtures/{name}.toml"));
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    ExperimentConfig::load(&path, "quick", &o)
}

/// The HIRO test instance (`tests/fixtures/hiro-plane.toml`) with `overrides`.
fn hiro_config(overrides: &[&str]) -> ExperimentConfig {
    fixture_config("hiro-plane", overrides).expect("HIRO config")
}

/// Test-mode and train-mode success of `fixture` trained whole with each of `seeds`, two at a time.
fn fixture_rates(fixture: &str, seeds: &[u64]) -> Vec<(f64, f64)> {
    two_at_a_time(seeds, |&seed| {
        let tmp = tempfile::tempdir().unwrap();
        let seed = format!("train.seed={seed}");
        let cfg = fixture_config(fixture, &[seed.as_str()]).unwrap();
        let s = Trainer::open(&cfg, &tmp.path().join("run"), false)
            .unwrap()
            .run(None, &ProgressBar::hidden())
            .unwrap();
        (s.success_rate.expect("evaluated"), s.success_rate_train_mode.expect("evaluated"))
    })
}

/// A short hierarchical run for the resume tests: 8 episodes, checkpoints every 4.
const SHORT_HIERARCHICAL: &[&str] = &[
    "train.episodes=8",
    "train.warmup_episodes=1",
    "train.updates_per_episode=6",
    "train.checkpoint_every=4",
    "train.eval_every=4",
    "train.eval_episodes=2",
];

#[test]
fn a_resumed_hiro_run_equals_an_uninterrupted_one() {
    // Both levels, their TD3 noise, the correction's draws and the recorded subgoals must all
    // come back from a checkpoint and the replay.
    let cfg = hiro_config(&[SHORT_HIERARCHICAL, &["hiro.high_every=2"]].concat());
    assert_resume_exact(&cfg, "plane-open");
    let tmp = tempfile::tempdir().unwrap();
    Trainer::open(&cfg, &tmp.path().join("run"), false).unwrap().run(None, &ProgressBar::hidden()).unwrap();
    let replay = replay_of(&tmp.path().join("run"));
    assert!(replay.iter().all(|e| e.subgoals.as_ref().is_some_and(|s| s.len() == e.len() * 2)));
}

#[test]
fn hiro_runs_refuse_what_does_not_apply_to_them() {
    let load =
        |sets: &[&str]| fixture_config("hiro-plane", sets).err().map(|e| e.to_string()).unwrap_or_default();
    for (sets, needle) in [
        (&["planner.enabled=true"][..], "planner.enabled"),
        (&["hiro.low.normalize=true"][..], "hiro.low.normalize"),
        (&["hiro.high.polyak=3"][..], "hiro.high.polyak"),
        (&["hiro.c=0"][..], "hiro.c"),
        (&["ddpg.hidden=[8]"][..], "[ddpg]"),
        (&["env=grid-open"][..], "algo"),
    ] {
        let msg = load(sets);
        assert!(msg.contains(needle), "{sets:?}: {msg:?}");
    }
    // A trained HIRO run evaluates without the planner, and refuses planner options by name.
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    let cfg = hiro_config(&["train.episodes=2", "train.warmup_episodes=1", "train.updates_per_episode=2"]);
    Trainer::open(&cfg, &run, false).unwrap().run(None, &ProgressBar::hidden()).unwrap();
    let off = evaluate(&run, &EvalOptions::new(PlannerSetting::Off), &ProgressBar::hidden()).unwrap();
    assert_eq!(off.rows.len(), cfg.train.eval_episodes as usize);
    for options in [
        EvalOptions::new(PlannerSetting::Both),
        EvalOptions { maps: Some(2), ..EvalOptions::new(PlannerSetting::Off) },
    ] {
        let msg = evaluate(&run, &options, &ProgressBar::hidden()).err().unwrap().to_string();
        assert!(msg.contains("HIRO") && msg.contains("--planner off"), "{msg}");
    }
    let out = Command::new(env!("CARGO_BIN_EXE_build-map"))
        .env_clear()
        .args(["--run", run.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("HIRO run"), "{}", stderr(&out));
}

#[test]
fn hiro_learns_an_open_plane() {
    let rates = fixture_rates("hiro-plane", &[1, 2]);
    eprintln!("HIRO plane-open (test, train-mode) success by seed: {rates:?}");
    // Train mode: 50 random pairs in the 5 × 5 square within 20 steps, δ = 0.5. Untrained
    // (100 episodes at a tenth of the updates) seeds 1–3 scored 0.00, 0.12 and 0.04; with this
    // budget 0.64, 0.76 and 0.74 (BENCHMARKS.md, "HIRO and HAC").
    assert!(mean(rates.iter().map(|r| r.1)) >= 0.5, "plane-open train-mode success {rates:?}");
    assert!(rates.iter().all(|r| r.1 >= 0.4), "plane-open train-mode success {rates:?}");
}

#[test]
fn a_resumed_hac_run_equals_an_uninterrupted_one() {
    let cfg = fixture_config("hac-plane", SHORT_HIERARCHICAL).unwrap();
    assert_resume_exact(&cfg, "plane-open");
    let msg = fixture_config("hac-plane", &["planner.enabled=true"]).err().unwrap().to_string();
    assert!(msg.contains("planner.enabled") && msg.contains("HAC"), "{msg}");
}

#[test]
fn hac_learns_an_open_plane() {
    // Seeds 5–6: the high level's action penalty was chosen on seeds 1–4.
    let rates = fixture_rates("hac-plane", &[5, 6]);
    eprintln!("HAC plane-open (test, train-mode) success by seed: {rates:?}");
    // Train mode: 50 random pairs. Untrained: 0.02; seeds 5–8 trained, under MKL's default
    // path and MKL_CBWR=AVX2: 0.94–1.00 (BENCHMARKS.md, "HIRO and HAC").
    assert!(mean(rates.iter().map(|r| r.1)) >= 0.8, "plane-open train-mode success {rates:?}");
    assert!(rates.iter().all(|r| r.1 >= 0.7), "plane-open train-mode success {rates:?}");
}
