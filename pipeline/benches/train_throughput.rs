//! Whole-loop training throughput with an experiment's paper settings, and where the time goes:
//! env stepping, the learner's action calls, the planner, HER sampling, gradient updates,
//! evaluation and checkpoints ([`landmark::train::StepTimes`], measured inside the trainer).
//!
//! For each experiment a fresh run in a temporary folder trains `WARM` episodes (past the
//! planner's warm-up, so half the episodes are planned as in a long run), then `EPISODES`
//! more, ending in one evaluation. The steady-state cost of an episode is the measured
//! training parts per episode plus the evaluation's cost spread over the config's
//! `eval_every` episodes; env steps/s is the episode length over that.
//!
//! `cargo test --bench train_throughput [-- EXPERIMENT...]` (default `pointmaze antmaze`;
//! `BENCH_EPISODES` sets the measured episodes, default 20). Needs `make setup` for the models.
//! One thread, as the paper runs are; numbers from a machine busy with other runs are not
//! comparable.
//!
//! A/B in one run: `BENCH_BASELINE=<an older build's train_throughput binary>` runs that binary
//! on each experiment right before this build's measurement (same machine, same hour) and
//! prints both env steps/s and their ratio. Copy the old binary aside first
//! (`target/debug/deps/train_throughput-*`); any build that prints the "steady state" line works.
//! Both read the experiment configs of this tree (`BENCH_EXPERIMENTS`, which this bench sets for
//! the baseline); a binary older than that variable reads the `experiments/` folder of the tree
//! it was built in, so that tree must still be there (or a link to this one in its place).
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use indicatif::ProgressBar;
use landmark::config::ExperimentConfig;
use landmark::stages::train::{StepTimes, Trainer};

mod common;

/// Episodes before the measurement: the planner drives episodes from here on.
const WARM: u64 = 6;

fn per_episode(t: &StepTimes, before: &StepTimes, episodes: u64) -> Vec<(&'static str, f64)> {
    t.parts().iter().zip(before.parts()).map(|((n, a), (_, b))| (*n, (a - b) / episodes as f64)).collect()
}

/// Train `name`'s paper config as the module says, print where the time goes, and return the
/// steady-state env steps/s.
fn measure(name: &str, episodes: u64) -> f64 {
    let path = experiments().join(format!("{name}.toml"));
    let paper = ExperimentConfig::load(&path, "paper", &[]).expect("the experiment's paper config");
    let warm = common::sized(WARM, 3);
    let total = warm + episodes;
    let mut sets = common::fresh_run_overrides(total);
    sets.extend([
        "train.warmup_episodes=2".to_string(),
        format!("planner.warmup_episodes={}", warm.min(paper.planner.warmup_episodes)),
    ]);
    let config = ExperimentConfig::load(&path, "paper", &sets).expect("the bench overrides");
    tch::set_num_threads(1);
    let dir = tempfile::tempdir().expect("a temporary run folder");
    let run = dir.path().join("run");
    let mut trainer = Trainer::open(&config, &run, false).expect("a trainer");
    let bar = ProgressBar::hidden();
    trainer.run(Some(warm), &bar).expect("warm-up episodes");
    let (before, steps_before) = (trainer.step_times().clone(), trainer.progress().env_steps);
    trainer.run(Some(episodes), &bar).expect("measured episodes");
    let after = trainer.step_times().clone();
    let horizon = (trainer.progress().env_steps - steps_before) as f64 / episodes as f64;
    let parts = per_episode(&after, &before, episodes);
    // The one evaluation (and checkpoint) at the end recur every `eval_every`
    // (`checkpoint_every`) episodes in the paper run.
    let every = |part: &str| match part {
        "evaluation" => paper.train.eval_every as f64 / episodes as f64,
        "checkpoint" => paper.train.checkpoint_every as f64 / episodes as f64,
        _ => 1.0,
    };
    let steady: Vec<(&str, f64)> = parts.iter().map(|(n, s)| (*n, s / every(n))).collect();
    let episode_s: f64 = steady.iter().map(|(_, s)| s).sum();
    println!(
        "{name}: {} landmarks, {} updates/episode, batch {}, eval every {} episodes ({} episodes each)",
        config.planner.landmarks,
        config.train.updates_per_episode,
        config.train.batch_size,
        paper.train.eval_every,
        config.train.eval_episodes
    );
    println!(
        "  steady state: {episode_s:.2} s per {horizon}-step episode = {:.0} env steps/s",
        horizon / episode_s
    );
    for (n, s) in &steady {
        println!("  {n:<10} {:>8.1} ms/episode  {:>4.1}%", s * 1e3, 100.0 * s / episode_s);
    }
    let hours = 1e6 / (horizon / episode_s) / 3600.0;
    println!("  1M env steps: {hours:.1} h on one core");
    horizon / episode_s
}

/// The folder of experiment configs: `BENCH_EXPERIMENTS`, else this tree's `experiments/`.
fn experiments() -> PathBuf {
    std::env::var_os("BENCH_EXPERIMENTS")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../experiments"))
}

/// Run the baseline binary on `name` and return its env steps/s, read from its "steady state"
/// line (`… = N env steps/s`).
fn baseline(binary: &OsStr, name: &str) -> f64 {
    let out = Command::new(binary)
        .arg(name)
        .env_remove("BENCH_BASELINE")
        .env("BENCH_EXPERIMENTS", experiments())
        .stderr(Stdio::inherit())
        .output()
        .expect("the baseline binary runs");
    assert!(out.status.success(), "the baseline binary failed on {name}: {}", out.status);
    let text = String::from_utf8_lossy(&out.stdout);
    for line in text.lines() {
        println!("  baseline | {line}");
    }
    text.lines()
        .find_map(|l| l.split(" = ").nth(1)?.strip_suffix(" env steps/s")?.trim().parse().ok())
        .expect("the baseline printed a steady-state line")
}

fn main() {
    println!("{}", common::machine());
    let names: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with('-')).collect();
    let names = if names.is_empty() { vec!["pointmaze".into(), "antmaze".into()] } else { names };
    let episodes =
        std::env::var("BENCH_EPISODES").ok().and_then(|v| v.parse().ok()).unwrap_or(common::sized(20, 1));
    let base = std::env::var_os("BENCH_BASELINE");
    for name in names {
        let old = base.as_deref().map(|b| baseline(b, &name));
        let new = measure(&name, episodes);
        if let Some(old) = old {
            println!("{name} A/B: this build {new:.0} env steps/s, baseline {old:.0}: {:.2}×", new / old);
        }
    }
}
