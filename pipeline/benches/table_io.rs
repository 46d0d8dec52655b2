//! Replay tables on disk: how long the trainer's largest table takes to write and read back.
//!
//! A run appends one replay shard per checkpoint and reads every shard back on `--resume`, so
//! this is the table work a long run does (metrics, maps and evaluations are far smaller). The
//! shard holds `BENCH_EPISODES` (default 40) Large AntMaze episodes of the paper's 500 steps,
//! shaped by the env (observation, achieved and desired goals, actions, rewards, success
//! flags) with random values, as a paper run's checkpoint every 40 episodes writes. Written
//! `REPEATS` times to fresh files and read back as many, with the best time of each reported.
//! It exists to show that building arrow and parquet at a low opt-level (Cargo.toml) keeps
//! this cost negligible beside an episode (seconds).
//!
//! `cargo test --bench table_io`. One thread. Needs `make setup` for the env's model.
use std::time::Instant;

use landmark::config::ExperimentConfig;
use landmark::replay::{Actions, Episode, ReplaySpec, read_shard, shard_path, write_shard};
use rand::Rng;

mod common;

const REPEATS: usize = 3;

fn main() {
    println!("{}", common::machine());
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../experiments/antmaze-large.toml");
    let config = ExperimentConfig::load(&path, "paper", &[]).expect("the antmaze-large config");
    let env = landmark::env::make(&config.env, &config.env_config).expect("antmaze-large (run `make setup`)");
    let spec = ReplaySpec::from_env(env.spec());
    let episodes: usize =
        std::env::var("BENCH_EPISODES").ok().and_then(|v| v.parse().ok()).unwrap_or(common::sized(40, 2));
    let steps = 500;
    let mut rng = landmark::rng::rng(1, 0);
    let mut values = |n: usize| -> Vec<f32> { (0..n).map(|_| rng.random_range(-1.0..1.0)).collect() };
    let data: Vec<Episode> = (0..episodes)
        .map(|id| Episode {
            id: id as u64,
            obs_dim: spec.obs_dim,
            goal_dim: spec.goal_dim,
            obs: values((steps + 1) * spec.obs_dim),
            achieved_goal: values((steps + 1) * spec.goal_dim),
            desired_goal: values(steps * spec.goal_dim),
            actions: Actions::Continuous(values(steps * spec.action.dim())),
            reward: vec![-1.0; steps],
            is_success: vec![false; steps],
            subgoals: None,
        })
        .collect();
    let dir = tempfile::tempdir().expect("a temporary folder");
    let (mut write, mut read) = (f64::INFINITY, f64::INFINITY);
    for i in 0..common::sized(REPEATS, 1) {
        let file = shard_path(dir.path(), i as u32);
        let t = Instant::now();
        write_shard(&file, &spec, &data).expect("write the shard");
        write = write.min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        let (_, back) = read_shard(&file).expect("read the shard");
        read = read.min(t.elapsed().as_secs_f64());
        assert_eq!(back.len(), episodes, "episodes read back");
    }
    let bytes = std::fs::metadata(shard_path(dir.path(), 0)).map_or(0, |m| m.len());
    println!(
        "{episodes} episodes × {steps} steps of {} (obs {}, goal {}, action {}): shard {:.1} MB; write {:.0} ms, read {:.0} ms (best of {})",
        spec.env,
        spec.obs_dim,
        spec.goal_dim,
        spec.action.dim(),
        bytes as f64 / 1e6,
        write * 1e3,
        read * 1e3,
        common::sized(REPEATS, 1)
    );
}
