//! A tiny synthetic runs folder written with the pipeline's own table writers.
#![allow(dead_code)]
use std::path::{Path, PathBuf};

use landmark::config::{PlannerConfig, Sampler};
use landmark::map::Weights;
use landmark::map::planner::{LandmarkMap, connect};
use landmark::map::tables::{MapCheckpoint, write_map};
use landmark::metrics::{MetricsLog, Phase};
use landmark::run::{map_dir, stage_map_dir};
use landmark::stages::ablate::{self, AblationRow, Cell, write_rows};
use landmark::stages::evaluate::{EvalReport, EvalRow, write_eval_file};

pub fn run_dir(root: &Path, exp: &str, seed: u64, env: &str, planner: bool, episodes: u64) -> PathBuf {
    let dir = root.join(exp).join(format!("seed-{seed}"));
    std::fs::create_dir_all(&dir).unwrap();
    let config = format!(
        "env = \"{env}\"\nalgo = \"ddpg\"\n[train]\nepisodes = {episodes}\nseed = {seed}\n[planner]\nenabled = {planner}\nlandmarks = 8\ntau = 4.0\nsampler = \"fps\"\n"
    );
    std::fs::write(dir.join("config.toml"), config).unwrap();
    dir
}

/// Eval points `(env_steps, value)` of `metric`, plus a train loss row.
pub fn metrics(dir: &Path, env: &str, series: &[(&str, &[(u64, f64)])]) {
    let mut log = MetricsLog::new(env);
    for (i, (metric, points)) in series.iter().enumerate() {
        for (j, &(steps, value)) in points.iter().enumerate() {
            log.record(steps, (j as u64 + 1) * 10, j as f64, Phase::Eval, metric, value);
            if i == 0 {
                log.record(steps, (j as u64 + 1) * 10, j as f64, Phase::Train, "critic_loss", 0.1);
            }
        }
    }
    log.write(&dir.join("metrics.parquet")).unwrap();
}

/// A map of `n` landmarks on a circle in `dir` (`map/` or `maps/ckpt-N/`), written by the
/// pipeline's `write_map`: estimates are 1 for i→i+1 and 10 otherwise, so with τ = 4 exactly
/// the n edges i→i+1 are kept.
pub fn map(dir: &Path, env: &str, n: u32, center: [f32; 2], radius: f32) {
    let k = n as usize;
    let mut goals = Vec::new();
    for i in 0..n {
        let a = i as f32 / n as f32 * std::f32::consts::TAU;
        goals.extend([center[0] + radius * a.cos(), center[1] + radius * a.sin()]);
    }
    let cfg = PlannerConfig { tau: 4.0, best_incoming: false, ..PlannerConfig::default() };
    let estimates = Weights::from_fn(k, |i, j| if j == (i + 1) % k { 1.0 } else { 10.0 }).unwrap();
    let (kept, paths) = connect(&estimates, &cfg).unwrap();
    let (obs, sources) = (goals.clone(), vec![(0, 0); k]);
    let map = LandmarkMap { k, obs_dim: 2, goal_dim: 2, obs, goals, sources, estimates, kept, paths };
    write_map(dir, env, &map, &cfg, MapCheckpoint { episode: 10, env_steps: 500 }).unwrap();
}

/// Eval rows: `(planner, level, success, steps)`, all at `trained` env steps, written by the
/// pipeline's `write_eval` as `dir/eval.parquet`.
pub fn eval(dir: &Path, env: &str, rows: &[(bool, Option<u8>, bool, u32)], trained: u64) {
    eval_as(dir, "eval.parquet", env, rows, trained);
}

/// [`eval`] under another file name in `dir` (as `evaluate --out NAME` writes).
pub fn eval_as(dir: &Path, name: &str, env: &str, rows: &[(bool, Option<u8>, bool, u32)], trained: u64) {
    let rows = rows
        .iter()
        .enumerate()
        .map(|(i, &(planner, level, success, steps))| EvalRow {
            episode: i as u64,
            planner,
            start: vec![0.0; 2],
            goal: vec![0.0; 2],
            success,
            steps,
            final_distance: 0.5,
            oracle_distance: None,
            level,
            planned_distance: planner.then_some(3.0),
            trained_env_steps: trained,
        })
        .collect();
    write_eval_file(&dir.join(name), &EvalReport { rows, env: env.to_string(), goal_dim: 2 }).unwrap();
}

/// Ablation rows `(tau, n_landmarks, sampler, seed, success_rate)`, written by the pipeline's
/// `write_rows` as `dir/ablation.parquet`.
pub fn ablation(dir: &Path, env: &str, rows: &[(f32, u32, Sampler, u64, f64)]) {
    let rows: Vec<AblationRow> = rows
        .iter()
        .map(|&(tau, landmarks, sampler, seed, success_rate)| AblationRow {
            cell: Cell { tau, landmarks, sampler, seed },
            episodes: 10,
            success_rate,
            mean_steps: 100.0 * (1.0 - success_rate),
            trained_env_steps: 8000,
        })
        .collect();
    write_rows(&dir.join(ablate::FILE), env, &[], &rows).unwrap();
}

/// The whole synthetic runs folder the report and notebook tests use.
pub fn synthetic_runs(root: &Path) {
    let curve = |scale: f64| -> Vec<(u64, f64)> {
        (1..=5).map(|i| (i * 1000, (scale * i as f64 / 5.0).min(1.0))).collect()
    };
    for seed in [1, 2] {
        let d = run_dir(root, "reach2d", seed, "reach2d", true, 50);
        let c = curve(0.8 + 0.1 * seed as f64);
        let nop = curve(0.5);
        metrics(&d, "reach2d", &[("success_rate", &c), ("success_rate_no_planner", &nop)]);
        map(&map_dir(&d), "reach2d", 12, [12.5, 7.5], 2.0);
        map(&stage_map_dir(&d, 20), "reach2d", 6, [7.5, 2.5], 1.5);
        if seed == 1 {
            // After ckpt-20 by episode, though "ckpt-100" sorts first as text.
            map(&stage_map_dir(&d, 100), "reach2d", 8, [10.0, 5.0], 1.5);
        }
    }
    let d = run_dir(root, "reach2d-her", 1, "reach2d", false, 50);
    metrics(&d, "reach2d", &[("success_rate", &curve(0.3))]);
    // The rule ablation: HER alone reaches 1 of 4 test pairs.
    let pairs = |planner: bool, reached: usize| -> Vec<(bool, Option<u8>, bool, u32)> {
        (0..4).map(|i| (planner, None, i < reached, 10)).collect()
    };
    eval_as(&d, "eval-rule-her-test.parquet", "reach2d", &pairs(false, 1), 5000);
    for seed in [1, 2] {
        let d = root.join("reach2d").join(format!("seed-{seed}"));
        // Paper's rule: 2 of 4 on validation, 2 of 4 on test; ours: 4 of 4 and 3 of 4.
        eval_as(&d, "eval-rule-paper-validation.parquet", "reach2d", &pairs(true, 2), 5000);
        eval_as(&d, "eval-rule-paper-test.parquet", "reach2d", &pairs(true, 2), 5000);
        eval_as(&d, "eval-rule-ours-validation.parquet", "reach2d", &pairs(true, 4), 5000);
        eval_as(&d, "eval-rule-ours-test.parquet", "reach2d", &pairs(true, 3), 5000);
    }
    let d = run_dir(root, "pointmaze", 1, "pointmaze", true, 50);
    metrics(&d, "pointmaze", &[("success_rate", &curve(0.6))]);
    map(&map_dir(&d), "pointmaze", 10, [4.0, 4.0], 3.0);
    let d = run_dir(root, "fourroom", 1, "fourroom", true, 50);
    let down = |a: f64| -> Vec<(u64, f64)> { (1..=5).map(|i| (i * 500, a / i as f64)).collect() };
    metrics(
        &d,
        "fourroom",
        &[
            ("success_rate", &curve(0.9)),
            ("mde", &down(2.0)),
            ("mde_network", &down(4.0)),
            ("max_distance", &down(10.0)),
            ("max_distance_network", &down(6.0)),
        ],
    );
    let marks: Vec<(u64, f64)> = (1..=8).map(|i| (i * 250_000, i as f64 / 10.0)).collect();
    let d = run_dir(root, "antmaze-large", 1, "antmaze-large", true, 4000);
    metrics(&d, "antmaze-large", &[("success_rate", &marks)]);
    let d = run_dir(root, "antmaze-large-dense", 1, "antmaze-large", true, 2000);
    metrics(&d, "antmaze-large", &[("success_rate", &marks[..4])]);
    let d = run_dir(root, "antmaze-levels", 1, "antmaze", true, 100);
    let mut rows = Vec::new();
    for level in 1..=6u8 {
        for k in 0..4u8 {
            rows.push((true, Some(level), k + level < 7, 50 * level as u32));
            rows.push((false, Some(level), k + level < 5, 80 * level as u32));
        }
    }
    eval(&d, "antmaze", &rows, 20_000);
    let d = run_dir(root, "antmaze-fps", 1, "antmaze", true, 100);
    let mut rows = Vec::new();
    for n in [50u32, 100] {
        for seed in [1u64, 2] {
            rows.push((4.0, n, Sampler::Fps, seed, 0.6 + 0.1 * seed as f64));
            rows.push((4.0, n, Sampler::Uniform, seed, 0.2));
        }
    }
    ablation(&d, "antmaze", &rows);
    let d = run_dir(root, "reach2d-heatmap", 1, "reach2d", true, 100);
    let mut rows = Vec::new();
    for tau in [2.0f32, 4.0, 8.0] {
        for n in [25u32, 50, 100] {
            rows.push((tau, n, Sampler::Fps, 1, (tau as f64 / 8.0) * (n as f64 / 100.0)));
        }
    }
    ablation(&d, "reach2d", &rows);
}
